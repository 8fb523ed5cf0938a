#!/usr/bin/env bash
# Fine-tunes the shipped model on real frames (docs/real_frames.md, docs/training.md): the raw drive
# of ../shared/data/kitti-raw-0009 is split into a training block (frames 0-35, sequence 91) and a
# contiguous validation block (frames 36-50, sequence 92), laid out as KITTI odometry sequences of
# links under $SPLIT, with the poses refined by scripts/real_drive.sh (run it first). Trains with
# configs/train/kitti_finetune.yaml; rerunning resumes from its checkpoint.
# Environment: DRIVE (../shared/data/kitti-raw-0009), REAL (out/real), SPLIT (data/real_split).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
DRIVE=${DRIVE:-../shared/data/kitti-raw-0009}
REAL=${REAL:-out/real}
SPLIT=${SPLIT:-data/real_split}
LHMAP="$BUILD_DIR/apps/lhmap"
[[ -f "$REAL/poses_refined.txt" ]] || { echo "real_finetune.sh: run scripts/real_drive.sh first ($REAL/poses_refined.txt)" >&2; exit 1; }
DRIVE_ABS=$(cd "$DRIVE" && pwd)

# make_block SEQ FIRST LAST: frames FIRST..LAST of sequence 90 as sequence SEQ (links, renumbered).
make_block() {
  local seq=$1 first=$2 last=$3 dir="$SPLIT/sequences/$1"
  [[ -f "$SPLIT/poses/$seq.txt" ]] && return 0
  mkdir -p "$dir/image_2" "$dir/velodyne" "$SPLIT/poses"
  cp "$DRIVE_ABS/sequences/90/calib.txt" "$dir/calib.txt"
  for ((i = first; i <= last; ++i)); do
    local src new
    src=$(printf '%06d' "$i"); new=$(printf '%06d' $((i - first)))
    ln -sf "$DRIVE_ABS/sequences/90/image_2/$src.png" "$dir/image_2/$new.png"
    ln -sf "$DRIVE_ABS/sequences/90/velodyne/$src.bin" "$dir/velodyne/$new.bin"
  done
  sed -n "$((first + 1)),$((last + 1))p" "$DRIVE_ABS/sequences/90/times.txt" > "$dir/times.txt"
  sed -n "$((first + 1)),$((last + 1))p" "$REAL/poses_refined.txt" > "$SPLIT/poses/$seq.tmp"
  mv "$SPLIT/poses/$seq.tmp" "$SPLIT/poses/$seq.txt"
}

echo "== 1/3 The training block (frames 0-35) and the validation block (36-50) =="
make_block 91 0 35
make_block 92 36 50

echo "== 2/3 The training block's own map and random LHMap (its scans only) =="
mkdir -p "$SPLIT/maps"
if [[ ! -f "$SPLIT/maps/91.lhmap" ]]; then
  "$LHMAP" build-map --dataset "$SPLIT" --sequence 91 --out "$SPLIT/maps/91.pcd"
  "$LHMAP" make-lhmap --dataset "$SPLIT" --sequence 91 --map "$SPLIT/maps/91.pcd" \
    --select random --points-per-frame 1500 --out "$SPLIT/maps/91.lhmap"
fi

echo "== 3/3 Fine-tune (configs/train/kitti_finetune.yaml) =="
RESUME=false
[[ -f out/train/kitti_finetune/checkpoint.ckpt ]] && RESUME=true
"$LHMAP" train --config configs/train/kitti_finetune.yaml --set train.resume=$RESUME "$@"
