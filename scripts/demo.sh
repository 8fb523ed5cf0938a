#!/usr/bin/env bash
# The README's main job: installs dependencies and builds when needed, then runs lhmap end to end
# on the embedded synthetic default with the shipped model (models/posenet_cpu.ckpt): simulate the
# demo test sequence, build its map, make the LHMap, evaluate with the paper's protocol.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
OUT=${OUT:-out/demo}
bash scripts/build.sh
LHMAP="$BUILD_DIR/apps/lhmap"
DATA="$OUT/dataset"
mkdir -p "$OUT"

echo
echo "== 1/5 Simulate the demo test sequence (KITTI layout, configs/sim/demo.yaml; never trained on) =="
"$LHMAP" simulate --config configs/sim/demo.yaml --out "$DATA"
"$LHMAP" dataset-info "$DATA" --sequence 00

echo
echo "== 2/5 Build its LiDAR map =="
"$LHMAP" build-map --dataset "$DATA" --sequence 00 --out "$OUT/map.pcd"

echo
echo "== 3/5 Make the LHMap (random selection, 1500 points per frame at the network's half scale) =="
"$LHMAP" make-lhmap --dataset "$DATA" --sequence 00 --map "$OUT/map.pcd" --select random \
  --points-per-frame 1500 --out "$OUT/demo.lhmap"
echo -n "map alignment with the image at the truth:      "
"$LHMAP" overlay --dataset "$DATA" --frame 100 --map "$OUT/map.pcd" --score \
  --out "$OUT/overlay_000100.png" | tail -1
echo -n "map alignment with the image 0.3 m / 1.5 deg off: "
"$LHMAP" overlay --dataset "$DATA" --frame 100 --map "$OUT/map.pcd" --perturb 0.3,1.5 --seed 1 \
  --score --out "$OUT/overlay_000100_perturbed.png" | tail -1

echo
echo "== 4/5 Evaluate: the paper's protocol, 3 passes, hybrid and MLP-only, LHMap and full map =="
"$LHMAP" evaluate --config configs/eval/demo.yaml --set eval.dataset="$DATA" \
  --set eval.map="$OUT/demo.lhmap" --set eval.full_map="$OUT/map.pcd" \
  --set eval.out_dir="$OUT/eval"

echo
echo "== 5/5 SLAM back-end: lhmap relocalization factors in a drifting pose graph =="
"$LHMAP" posegraph-demo --config configs/posegraph_demo.yaml --out "$OUT"

echo "outputs in $OUT (report: $OUT/eval/report.md)"
