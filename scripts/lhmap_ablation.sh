#!/usr/bin/env bash
# The LHMap ablation (docs/lhmap.md), laid out as the paper's Table IV: random selection, the
# learned selection (the LHMap network, MODEL) and the full voxel map, at point budgets of 80%, 90%
# and 95% fewer points than the voxel map, each evaluated with the hybrid localizer, once per
# perturbation seed; per row the median error after each pass (the seeds pooled) and the file's
# size against the voxel map's PCD. Two worlds:
#   sim:  the simulated validation world (sequence 04 of data/sim_train: scripts/train_model.sh's
#         data), configs/eval/val04.yaml, seeds 4 5 6;
#   real: the raw KITTI drive's validation block (scripts/real_drive.sh's refined poses and map),
#         configs/eval/kitti.yaml, seeds 1 2 3.
# Outputs under $OUT/WORLD/ and the table in $OUT/table.md. Rerunning reuses the maps and runs made.
# Environment: MODEL (models/lhmap_cpu.ckpt), KEEP ("0.20 0.10 0.05": the budgets as kept shares of
# the voxel map's points), PER_FRAME (6000 points a frame before the cut), WORLDS ("sim real"),
# SELECTIONS ("random network"), SPREAD (0: one ranking of the union; > 0: the cut spread over
# cubes of this edge in metres, make_lhmap.spread_cell_m, for both selections),
# TILE (0: the network's top N a frame; > 0: the network's selection keeps the same share of every
# image tile of this many pixels a side, make_lhmap.image_tile_px; random is unchanged),
# EDGE_SHARE (0: none; > 0: that share of each budget is an edge layer, make-lhmap --select edges,
# which the edge alignment uses, eval.edge_map, and the selection gets the rest; the same layer
# for both selections; the full map's row is unchanged),
# SIM_SEEDS, REAL_SEEDS, DRIVE (../shared/data/kitti-raw-0009), REAL (out/real), OUT (out/ablation),
# LOCALIZER (empty: each world's config's model; else the localizer checkpoint for every world).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
MODEL=${MODEL:-models/lhmap_cpu.ckpt}
KEEP=${KEEP:-0.20 0.10 0.05}
PER_FRAME=${PER_FRAME:-6000}
WORLDS=${WORLDS:-sim real}
SELECTIONS=${SELECTIONS:-random network}
SPREAD=${SPREAD:-0}
SPREAD_LABEL="" SPREAD_TAG=""  # a spread run's rows, maps and runs are its own, in the same OUT
[[ $SPREAD != 0 ]] && SPREAD_LABEL=", spread over ${SPREAD} m cubes" SPREAD_TAG="_spread$SPREAD"
TILE=${TILE:-0}
TILE_LABEL="" TILE_TAG=""  # the network's rows only: random ignores the tiles
[[ $TILE != 0 ]] && TILE_LABEL=", by ${TILE} px image tiles" TILE_TAG="_tile$TILE"
EDGE_SHARE=${EDGE_SHARE:-0}
[[ $EDGE_SHARE != 0 ]] && SPREAD_LABEL+=" + edge layer (${EDGE_SHARE} of the budget)" \
  SPREAD_TAG+="_edges$EDGE_SHARE"
SIM_SEEDS=${SIM_SEEDS:-4 5 6}
REAL_SEEDS=${REAL_SEEDS:-1 2 3}
DRIVE=${DRIVE:-../shared/data/kitti-raw-0009}
REAL=${REAL:-out/real}
OUT=${OUT:-out/ablation}
LOCALIZER=${LOCALIZER:-}
LHMAP="$BUILD_DIR/apps/lhmap"
# shellcheck source=scripts/lib/medians.sh
source scripts/lib/medians.sh
# shellcheck source=scripts/lib/lhmap_budget.sh
source scripts/lib/lhmap_budget.sh
[[ -x "$LHMAP" ]] || bash scripts/build.sh

# world WORLD: sets the world's dataset, sequence, pose and map files, eval config and seeds.
world() {
  case $1 in
    sim)
      DATASET=data/sim_train SEQ=04 POSES="" VOXEL=data/sim_train/maps/04.pcd
      CONFIG=configs/eval/val04.yaml SEEDS=$SIM_SEEDS ;;
    real)
      DATASET=$DRIVE SEQ=90 POSES=$REAL/poses_refined.txt VOXEL=$REAL/map.pcd
      CONFIG=configs/eval/kitti.yaml SEEDS=$REAL_SEEDS ;;
    *) echo "lhmap_ablation.sh: unknown world '$1' (sim or real)" >&2; exit 1 ;;
  esac
  [[ -f "$VOXEL" ]] || {
    echo "lhmap_ablation.sh: no voxel map $VOXEL (run scripts/train_model.sh or scripts/real_drive.sh)" >&2
    exit 1
  }
}

# tag_of SELECT: the suffix of SELECT's maps and runs (SPREAD, EDGE_SHARE, and TILE for network).
tag_of() { if [[ $1 == network ]]; then echo "$SPREAD_TAG$TILE_TAG"; else echo "$SPREAD_TAG"; fi; }

# make_map SELECT KEEP: the world's LHMap of that selection at that budget, into $MAP
# (make_lhmap_at_budget, scripts/lib/lhmap_budget.sh); with EDGE_SHARE the budget's edge layer
# into $EDGE_MAP first (a world holding fewer edge points gives them all) and the rest of the
# budget to the selection.
make_map() {
  local select=$1 keep=$2 budget
  budget=$(budget_of "$VOXEL" "$keep")
  local args=(--dataset "$DATASET" --sequence "$SEQ" --map "$VOXEL")
  [[ -n "$POSES" ]] && args+=(--poses "$POSES")
  EDGE_MAP=""
  if [[ $EDGE_SHARE != 0 ]]; then
    EDGE_MAP="$OUT/$W/edges_${keep}_$EDGE_SHARE.lhmap"
    [[ -f "$EDGE_MAP" ]] || "$LHMAP" make-lhmap "${args[@]}" --select edges --quiet \
      --max-points "$(awk -v b="$budget" -v s="$EDGE_SHARE" 'BEGIN { printf "%d", b * s + 0.5 }')" \
      --out "$EDGE_MAP" | sed "s|^|  [$W edge layer $keep] |"
    budget=$((budget - $(pcd_points "$EDGE_MAP.pcd")))
  fi
  MAP="$OUT/$W/${select}_$keep$(tag_of "$select").lhmap"
  [[ -f "$MAP" ]] && return 0
  args+=(--select "$select" --set make_lhmap.spread_cell_m="$SPREAD")
  [[ $select == network ]] && args+=(--config configs/make_lhmap.yaml --model "$MODEL"
    --set make_lhmap.image_tile_px="$TILE")
  make_lhmap_at_budget "$LHMAP" "$MAP" "$budget" "$PER_FRAME" "$W $select $keep" "${args[@]}"
}

# evaluate NAME MAPFILE [EDGE_MAP]: the hybrid localizer on MAPFILE (its edge alignment on
# EDGE_MAP when given) once per seed, into $OUT/$W/eval_NAME_sSEED.
evaluate() {
  local name=$1 map=$2 edge_map=${3:-} seed args
  for seed in $SEEDS; do
    local dir="$OUT/$W/eval_${name}_s$seed"
    [[ -f "$dir/hybrid_errors.csv" ]] && continue
    args=(--config "$CONFIG" --set eval.dataset="$DATASET" --set eval.sequence="$SEQ"
      --set eval.map="$map" --set eval.seed="$seed" --set eval.modes=[hybrid]
      --set eval.overlays=0 --set eval.out_dir="$dir" --quiet)
    [[ -n "$POSES" ]] && args+=(--set eval.poses="$POSES")
    [[ -n "$LOCALIZER" ]] && args+=(--set "localizer.models=[$LOCALIZER]")
    [[ -n "$edge_map" ]] && args+=(--set eval.edge_map="$edge_map")
    "$LHMAP" evaluate "${args[@]}" > /dev/null
  done
}

# row NAME LABEL MAPFILE [EDGE_MAP]: the table row of evaluate NAME's runs (points and bytes those
# of the map and its edge layer together).
row() {
  local name=$1 label=$2 map=$3 edge_map=${4:-} files=() seed points bytes voxel_points voxel_bytes
  local passes
  for seed in $SEEDS; do files+=("$OUT/$W/eval_${name}_s$seed/hybrid_errors.csv"); done
  voxel_points=$(pcd_points "$VOXEL")
  voxel_bytes=$(stat -c %s "$VOXEL")
  bytes=$(stat -c %s "$map")
  if [[ $map == *.pcd ]]; then points=$voxel_points; else points=$(pcd_points "$map.pcd"); fi
  if [[ -n "$edge_map" ]]; then
    bytes=$((bytes + $(stat -c %s "$edge_map")))
    points=$((points + $(pcd_points "$edge_map.pcd")))
  fi
  passes=$(join <(pass_medians 3 "${files[@]}") <(pass_medians 4 "${files[@]}") |
    awk '$1 > 0 { printf " %.3f m / %.2f deg |", $2, $4 }')
  awk -v w="$W" -v l="$label" -v p="$points" -v vp="$voxel_points" -v b="$bytes" -v vb="$voxel_bytes" \
    -v r="$passes" -v n="${#files[@]}" 'BEGIN { printf "| %s | %s | %d (%.1f%% fewer) | %.2f MB (%.1f%% smaller) |%s %d |\n",
      w, l, p, 100 * (1 - p / vp), b / 1e6, 100 * (1 - b / vb), r, n }'
}

mkdir -p "$OUT"
TABLE="$OUT/table.md"
{
  echo "| world | selection | points | bytes | pass 1 | pass 2 | pass 3 | seeds |"
  echo "|---|---|---|---|---|---|---|---|"
} > "$TABLE.tmp"
for W in $WORLDS; do
  world "$W"
  mkdir -p "$OUT/$W"
  echo "== $W: the full voxel map =="
  evaluate full "$VOXEL"
  row full "full voxel map" "$VOXEL" >> "$TABLE.tmp"
  for keep in $KEEP; do
    for select in $SELECTIONS; do
      echo "== $W: $select selection, keeping $keep of the voxel map's points =="
      make_map "$select" "$keep"
      tag=$(tag_of "$select") label=$select$SPREAD_LABEL
      [[ $select == network ]] && label+=$TILE_LABEL
      evaluate "${select}_$keep$tag" "$MAP" "$EDGE_MAP"
      row "${select}_$keep$tag" "$label" "$MAP" "$EDGE_MAP" >> "$TABLE.tmp"
    done
  done
done
mv "$TABLE.tmp" "$TABLE"
cat "$TABLE"
echo "table in $TABLE"
