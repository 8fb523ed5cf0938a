#!/usr/bin/env bash
# Runs every command of docs/kitti00.md on a simulated stand-in of KITTI odometry
# (configs/sim/kitti00_standin.yaml: sequences 00, 03, 05-09, CMRNet-format pose files) and
# times each step: wall time and peak memory into $OUT/steps.md. Sequence 00 has FRAMES frames
# (600 by default; 4541 is KITTI-00's length), and the evaluation reads the first FRAMES rows of the
# shipped fixed perturbations. A rerun skips the simulation when $OUT/dataset exists.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
OUT=${OUT:-out/kitti00_standin}
TRAIN_STEPS=${TRAIN_STEPS:-2}
FRAMES=${FRAMES:-600}
bash scripts/build.sh
LHMAP="$BUILD_DIR/apps/lhmap"
mkdir -p "$OUT"
echo "| step | wall s | peak MiB |" > "$OUT/steps.md"
echo "|---|---|---|" >> "$OUT/steps.md"
step() {  # step NAME COMMAND...: runs and times one command of the recipe
  local name=$1
  shift
  echo
  echo "== $name: $*"
  /usr/bin/time -f "%e %M" -o "$OUT/time.txt" "$@"
  read -r wall kb < "$OUT/time.txt"
  echo "| $name | $wall | $((kb / 1024)) |" >> "$OUT/steps.md"
}

if [[ ! -f "$OUT/dataset/poses/00.txt" ]]; then
  step "simulate ($FRAMES + 6 x 20 frames)" "$LHMAP" simulate --config configs/sim/kitti00_standin.yaml \
    --set "sim.frames=[$FRAMES, 20, 20, 20, 20, 20, 20]" --out "$OUT/dataset" --quiet
fi
# The recipe's variables, pointed at the stand-in (docs/kitti00.md sets them for real KITTI).
KITTI="$OUT/dataset"
POSES="$OUT/dataset/poses"
RT=data/kitti00/test_RT_seq00_10.00_2.00.csv
MAPS="$OUT/maps"
mkdir -p "$MAPS"

step "build-map 00" "$LHMAP" build-map --dataset "$KITTI" --sequence 00 \
  --poses "$POSES/kitti-00.csv" --out "$MAPS/map00.pcd" --quiet
step "make-lhmap 00" "$LHMAP" make-lhmap --dataset "$KITTI" --sequence 00 \
  --poses "$POSES/kitti-00.csv" --map "$MAPS/map00.pcd" --select random \
  --points-per-frame 1500 --out "$MAPS/map00.lhmap" --quiet
for s in 03 05 06 07 08 09; do
  step "build-map $s" "$LHMAP" build-map --dataset "$KITTI" --sequence $s \
    --poses "$POSES/kitti-$s.csv" --out "$MAPS/map$s.pcd" --quiet
done
step "train (paper preset, $TRAIN_STEPS steps, batch 2, CPU)" "$LHMAP" train \
  --config configs/train/paper_kitti.yaml --set train.dataset="$KITTI" \
  --set "train.train_maps=[$MAPS/map03.pcd,$MAPS/map05.pcd,$MAPS/map06.pcd,$MAPS/map07.pcd,$MAPS/map08.pcd,$MAPS/map09.pcd]" \
  --poses 03="$POSES/kitti-03.csv" --poses 05="$POSES/kitti-05.csv" --poses 06="$POSES/kitti-06.csv" \
  --poses 07="$POSES/kitti-07.csv" --poses 08="$POSES/kitti-08.csv" --poses 09="$POSES/kitti-09.csv" \
  --set train.batch_size=2 --set train.out_dir="$OUT/train" --max-steps "$TRAIN_STEPS" --quiet
step "evaluate ($FRAMES frames, hybrid + mlp, full map every 10th)" "$LHMAP" evaluate \
  --config configs/eval/kitti00.yaml --set eval.dataset="$KITTI" \
  --set eval.poses="$POSES/kitti-00.csv" --set eval.perturbations="$RT" \
  --set eval.frame_count="$FRAMES" --set eval.map="$MAPS/map00.lhmap" \
  --set eval.full_map="$MAPS/map00.pcd" --set eval.out_dir="$OUT/eval" --quiet
rm -f "$OUT/time.txt"
echo
cat "$OUT/steps.md"
echo "outputs in $OUT (report: $OUT/eval/report.md)"
