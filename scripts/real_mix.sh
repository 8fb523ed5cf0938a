#!/usr/bin/env bash
# An experiment (docs/training.md, "The real-frame model with simulated frames mixed in"): the
# real-frame fine-tune of scripts/real_finetune.sh with simulated frames beside the real ones.
# Lays out $MIX as KITTI odometry sequences of links: 91 and 92 (the raw drive's training and
# validation blocks, from scripts/real_finetune.sh's $SPLIT) and 93 (every 8th frame of the
# simulated training sequence 03 of $SIM, made by scripts/train_model.sh, with a random LHMap of
# its map), then trains with configs/train/kitti_mix.yaml; rerunning resumes from its checkpoint.
# Arguments go on to `lhmap train`. Environment: DRIVE, REAL, SPLIT (as real_finetune.sh), SIM
# (data/sim_train), MIX (data/real_mix).
set -euo pipefail
cd "$(dirname "$0")/.."
SIM=${SIM:-data/sim_train}
MIX=${MIX:-data/real_mix}
# shellcheck source=scripts/lib/real_split.sh
source scripts/lib/real_split.sh

echo "== 1/3 The raw drive's blocks (sequences 91, 92) =="
make_real_split
[[ -f "$SIM/maps/03.pcd" ]] || {
  echo "real_mix.sh: run scripts/train_model.sh first ($SIM/maps/03.pcd)" >&2
  exit 1
}
mkdir -p "$MIX/sequences" "$MIX/poses" "$MIX/maps"
for seq in 91 92; do
  ln -sfn "$(cd "$SPLIT/sequences/$seq" && pwd)" "$MIX/sequences/$seq"
  cp "$SPLIT/poses/$seq.txt" "$MIX/poses/$seq.txt"
done

echo "== 2/3 Every 8th frame of the simulated sequence 03 (sequence 93) and its random LHMap =="
if [[ ! -f "$MIX/poses/93.txt" ]]; then
  src=$(cd "$SIM/sequences/03" && pwd)
  dir="$MIX/sequences/93"
  mkdir -p "$dir/image_2" "$dir/velodyne"
  cp "$src/calib.txt" "$dir/calib.txt"
  frames=$(wc -l < "$SIM/poses/03.txt")
  : > "$dir/times.txt"
  : > "$MIX/poses/93.tmp"
  n=0
  for ((i = 0; i < frames; i += 8)); do
    old=$(printf '%06d' "$i"); new=$(printf '%06d' "$n")
    ln -sf "$src/image_2/$old.png" "$dir/image_2/$new.png"
    ln -sf "$src/velodyne/$old.bin" "$dir/velodyne/$new.bin"
    sed -n "$((i + 1))p" "$src/times.txt" >> "$dir/times.txt"
    sed -n "$((i + 1))p" "$SIM/poses/03.txt" >> "$MIX/poses/93.tmp"
    n=$((n + 1))
  done
  mv "$MIX/poses/93.tmp" "$MIX/poses/93.txt"
fi
# The LHMap of the whole simulated sequence: its frames' poses are in the same map frame.
[[ -f "$MIX/maps/93.lhmap" ]] ||
  "$LHMAP" make-lhmap --dataset "$SIM" --sequence 03 --map "$SIM/maps/03.pcd" --select random \
    --points-per-frame 1500 --out "$MIX/maps/93.lhmap"

echo "== 3/3 Train (configs/train/kitti_mix.yaml) =="
CONFIG=configs/train/kitti_mix.yaml
# The data where this script laid it out (the config names the default folders).
PLACES=(--set "train.dataset=$MIX" --set "train.train_maps=[$SPLIT/maps/91.lhmap.pcd,$MIX/maps/93.lhmap.pcd]")
OUT_DIR=$("$LHMAP" train --config "$CONFIG" "${PLACES[@]}" "$@" --print-config |
  awk '$1 == "out_dir:" { print $2 }')
RESUME=false
[[ -f "$OUT_DIR/checkpoint.ckpt" ]] && RESUME=true
"$LHMAP" train --config "$CONFIG" "${PLACES[@]}" --set train.resume=$RESUME "$@"
