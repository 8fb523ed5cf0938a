#!/usr/bin/env bash
# The shipped model on the 51 real KITTI frames of ../shared/data/kitti-raw-0009 (docs/real_frames.md):
# refines the drive's drifting GPS/IMU poses by LiDAR registration, builds the map from the refined
# poses, makes a random LHMap, and evaluates with configs/eval/kitti.yaml from the protocol's
# +-2 m / +-10 deg and from a tracking prior (+-0.3 m / +-1.5 deg). Outputs under out/real/.
# Environment: DRIVE (default ../shared/data/kitti-raw-0009), SEQ (90), OUT (out/real), SEED (1).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
DRIVE=${DRIVE:-../shared/data/kitti-raw-0009}
SEQ=${SEQ:-90}
OUT=${OUT:-out/real}
SEED=${SEED:-1}
[[ -d "$DRIVE/sequences/$SEQ" ]] || { echo "real_drive.sh: no sequence $SEQ under $DRIVE" >&2; exit 1; }
bash scripts/build.sh
LHMAP="$BUILD_DIR/apps/lhmap"
mkdir -p "$OUT"

echo "== 1/4 Refine the GPS/IMU poses by LiDAR registration =="
if [[ ! -f "$OUT/poses_refined.txt" ]]; then
  "$LHMAP" refine-poses --dataset "$DRIVE" --sequence "$SEQ" --out "$OUT/poses_refined.txt"
fi

echo "== 2/4 Build the map from the refined poses, and a random LHMap =="
if [[ ! -f "$OUT/map.pcd" ]]; then
  "$LHMAP" build-map --dataset "$DRIVE" --sequence "$SEQ" --poses "$OUT/poses_refined.txt" \
    --out "$OUT/map.pcd"
fi
if [[ ! -f "$OUT/map.lhmap" ]]; then
  "$LHMAP" make-lhmap --dataset "$DRIVE" --sequence "$SEQ" --poses "$OUT/poses_refined.txt" \
    --map "$OUT/map.pcd" --select random --points-per-frame 1500 --out "$OUT/map.lhmap"
fi

echo "== 3/4 Evaluate from +-2 m / +-10 deg (the protocol's iteration 1) =="
"$LHMAP" evaluate --config configs/eval/kitti.yaml --set eval.dataset="$DRIVE" \
  --set eval.sequence="$SEQ" --set eval.poses="$OUT/poses_refined.txt" \
  --set eval.map="$OUT/map.lhmap" --set eval.seed="$SEED" --set eval.out_dir="$OUT/eval_2m" --quiet

echo "== 4/4 Evaluate from a tracking prior (+-0.3 m / +-1.5 deg) =="
"$LHMAP" evaluate --config configs/eval/kitti.yaml --set eval.dataset="$DRIVE" \
  --set eval.sequence="$SEQ" --set eval.poses="$OUT/poses_refined.txt" \
  --set eval.map="$OUT/map.lhmap" --set eval.seed="$SEED" --set eval.max_t_m=0.3 \
  --set eval.max_r_deg=1.5 --set eval.modes=[hybrid] --set eval.out_dir="$OUT/eval_0.3m" --quiet
echo "outputs in $OUT"
