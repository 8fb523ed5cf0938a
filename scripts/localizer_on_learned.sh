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
pcd_points() { head -c 2000 "$1" | grep -a '^POINTS' | cut -d' ' -f2; }

echo "== 1/2 Learned LHMaps at $KEEP of each voxel map's points ($MODEL) =="
mkdir -p "$OUT"
for seq in 03 05 06 07 04; do
  voxel=data/sim_train/maps/$seq.pcd map=$OUT/$seq.lhmap
  [[ -f "$voxel" ]] || "$LHMAP" build-map --dataset data/sim_train --sequence "$seq" --out "$voxel"
  [[ -f "$map" ]] && continue
  budget=$(awk -v n="$(pcd_points "$voxel")" -v k="$KEEP" 'BEGIN { printf "%d", n * k + 0.5 }')
  per_frame=$PER_FRAME
  for tries in 1 2 3 4; do  # a union short of the budget is made again with twice the points a frame
    "$LHMAP" make-lhmap --dataset data/sim_train --sequence "$seq" --map "$voxel" --select network \
      --config configs/make_lhmap.yaml --model "$MODEL" --points-per-frame "$per_frame" \
      --max-points "$budget" --out "$map.tmp.lhmap" --quiet | sed "s|^|  [$seq] |"
    (($(pcd_points "$map.tmp.lhmap.pcd") >= budget || tries == 4)) && break
    per_frame=$((per_frame * 2))
  done
  mv "$map.tmp.lhmap.pcd" "$map.pcd"
  mv "$map.tmp.lhmap" "$map"
done

echo "== 2/2 Fine-tune the localizer on them (configs/train/cpu_on_learned.yaml) =="
RESUME=false
[[ -f out/train/cpu_on_learned/checkpoint.ckpt ]] && RESUME=true
"$LHMAP" train --config configs/train/cpu_on_learned.yaml --set train.resume=$RESUME "$@"
