#!/usr/bin/env bash
# The README's main job: installs dependencies and builds when needed, then runs the lhmap pipeline
# on the embedded synthetic default, as far as it exists today (see README.md, "Status").
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
OUT=${OUT:-out/demo}
bash scripts/build.sh
LHMAP="$BUILD_DIR/apps/lhmap"
mkdir -p "$OUT"

echo
echo "== 1/2 Ceres refinement on synthetic 3D-2D correspondences vs OpenCV PnP =="
"$BUILD_DIR/benchmarks/refine_vs_pnp" --trials 10 | tee "$OUT/refine_vs_pnp.md"

echo
echo "== 2/2 SLAM back-end: lhmap relocalization factors in a drifting pose graph =="
"$LHMAP" posegraph-demo --config configs/posegraph_demo.yaml --out "$OUT"

cat <<'MISSING'

Not yet in lhmap (README.md, "Status"): the driving simulator (lhmap simulate), map building and
projection (build-map, project, overlay), the LibTorch networks and training, LHMap generation,
the 3-pass localizer and `lhmap evaluate`. Until they exist this job runs the solver and the
SLAM-factor demo above; it grows with every step.
MISSING
echo "outputs in $OUT"
