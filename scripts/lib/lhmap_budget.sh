# shellcheck shell=bash
# Shared by the LHMap scripts (source it): an LHMap cut to a point budget (make-lhmap --max-points).

# pcd_points FILE: the POINTS count of a PCD file's header.
pcd_points() { head -c 2000 "$1" | grep -a '^POINTS' | cut -d' ' -f2; }

# budget_of VOXEL KEEP: KEEP (a share) of the voxel map's points, rounded.
budget_of() {
  awk -v n="$(pcd_points "$1")" -v k="$2" 'BEGIN { printf "%d", n * k + 0.5 }'
}

# make_lhmap_at_budget LHMAP OUT BUDGET PER_FRAME LABEL MAKE_LHMAP_ARGS...: `LHMAP make-lhmap
# MAKE_LHMAP_ARGS --points-per-frame N --max-points BUDGET` into OUT (and OUT.pcd), through
# temporary files; a union short of the budget is made again with twice the points a frame (up to
# three times), so that selections are compared at the same number of points. Its lines are
# prefixed with "  [LABEL] ".
make_lhmap_at_budget() {
  local lhmap=$1 out=$2 budget=$3 per_frame=$4 label=$5 tries
  shift 5
  for tries in 1 2 3 4; do
    "$lhmap" make-lhmap "$@" --points-per-frame "$per_frame" --max-points "$budget" \
      --out "$out.tmp.lhmap" --quiet | sed "s|^|  [$label] |"
    (($(pcd_points "$out.tmp.lhmap.pcd") >= budget || tries == 4)) && break
    per_frame=$((per_frame * 2))
  done
  mv "$out.tmp.lhmap.pcd" "$out.pcd"
  mv "$out.tmp.lhmap" "$out"
}
