#!/usr/bin/env bash
# The README's main job: installs dependencies and builds when needed, then runs the lhmap pipeline
# on the embedded synthetic default, as far as it exists today (see README.md, "Status").
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
OUT=${OUT:-out/demo}
bash scripts/build.sh
LHMAP="$BUILD_DIR/apps/lhmap"
DATA="$OUT/dataset"
mkdir -p "$OUT"

echo
echo "== 1/5 Simulate the demo test sequence (KITTI layout, configs/sim/demo.yaml) =="
"$LHMAP" simulate --config configs/sim/demo.yaml --out "$DATA"
"$LHMAP" dataset-info "$DATA" --sequence 00

echo
echo "== 2/5 Build its LiDAR map =="
"$LHMAP" build-map --dataset "$DATA" --sequence 00 --out "$OUT/map.pcd"

echo
echo "== 3/5 Project the map: alignment with the image at the truth and 0.3 m / 1.5 deg off =="
"$LHMAP" project --dataset "$DATA" --frame 100 --map "$OUT/map.pcd" --out-depth "$OUT/depth_000100.png"
echo -n "ground truth:  "
"$LHMAP" overlay --dataset "$DATA" --frame 100 --map "$OUT/map.pcd" --score --out "$OUT/overlay_000100.png" | tail -1
echo -n "perturbed:     "
"$LHMAP" overlay --dataset "$DATA" --frame 100 --map "$OUT/map.pcd" --perturb 0.3,1.5 --seed 1 --score \
  --out "$OUT/overlay_000100_perturbed.png" | tail -1

echo
echo "== 4/5 Ceres refinement on synthetic 3D-2D correspondences vs OpenCV PnP =="
"$BUILD_DIR/benchmarks/refine_vs_pnp" --trials 10 | tee "$OUT/refine_vs_pnp.md"

echo
echo "== 5/5 SLAM back-end: lhmap relocalization factors in a drifting pose graph =="
"$LHMAP" posegraph-demo --config configs/posegraph_demo.yaml --out "$OUT"

cat <<'MISSING'

Not yet in lhmap (README.md, "Status"): trained weights (`lhmap train` and `make-lhmap` exist, no
model is shipped yet), the 3-pass localizer (`localize`) and `lhmap evaluate` with the paper's
table. Until they exist this job runs the simulator, map building
and projection, the solver and the SLAM-factor demo above; it grows with every step.
MISSING
echo "outputs in $OUT"
