#!/usr/bin/env bash
# Issue #27's experiment (docs/lhmap.md, "The localizer fine-tuned on learned LHMaps"): LHMaps of
# the simulated training and validation worlds chosen by the LHMap network (MODEL) at 90% fewer
# points than each voxel map, then the shipped simulated localizer fine-tuned on them
# (configs/train/cpu_on_learned.yaml). Needs scripts/train_model.sh's data/sim_train. Rerunning
# reuses the maps made and resumes the training. Evaluate the result with
#   LOCALIZER=out/train/cpu_on_learned/model.ckpt WORLDS=sim bash scripts/lhmap_ablation.sh
# Environment: MODEL (models/lhmap_cpu.ckpt), KEEP (0.10: the kept share of each voxel map),
# PER_FRAME (6000 points a frame before the cut), OUT (out/on_learned).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
MODEL=${MODEL:-models/lhmap_cpu.ckpt}
KEEP=${KEEP:-0.10}
PER_FRAME=${PER_FRAME:-6000}
OUT=${OUT:-out/on_learned}
LHMAP="$BUILD_DIR/apps/lhmap"
[[ -x "$LHMAP" ]] || bash scripts/build.sh
[[ -d data/sim_train/sequences/04 ]] || {
  echo "localizer_on_learned.sh: no data/sim_train (run scripts/train_model.sh's simulate step)" >&2
  exit 1
}
# shellcheck source=scripts/lib/lhmap_budget.sh
source scripts/lib/lhmap_budget.sh

echo "== 1/2 Learned LHMaps at $KEEP of each voxel map's points ($MODEL) =="
mkdir -p "$OUT"
for seq in 03 05 06 07 04; do
  voxel=data/sim_train/maps/$seq.pcd map=$OUT/$seq.lhmap
  [[ -f "$voxel" ]] || "$LHMAP" build-map --dataset data/sim_train --sequence "$seq" --out "$voxel"
  [[ -f "$map" ]] && continue
  make_lhmap_at_budget "$LHMAP" "$map" "$(budget_of "$voxel" "$KEEP")" "$PER_FRAME" "$seq" \
    --dataset data/sim_train --sequence "$seq" --map "$voxel" --select network \
    --config configs/make_lhmap.yaml --model "$MODEL"
done

echo "== 2/2 Fine-tune the localizer on them (configs/train/cpu_on_learned.yaml) =="
RESUME=false
[[ -f out/train/cpu_on_learned/checkpoint.ckpt ]] && RESUME=true
"$LHMAP" train --config configs/train/cpu_on_learned.yaml --set train.resume=$RESUME "$@"
