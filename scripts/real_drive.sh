#!/usr/bin/env bash
# The shipped model on the 51 real KITTI frames of ../shared/data/kitti-raw-0009 (docs/real_frames.md):
# refines the drive's drifting GPS/IMU poses by LiDAR registration, builds the map from the refined
# poses, makes a random LHMap, measures the rig's height and tilt above the road on the training
# block (calibrate-ground: the configs' ground values), and evaluates the validation block (frames
# 36-50; the model was fine-tuned on frames 0-35, scripts/real_finetune.sh) with configs/eval/kitti.yaml from the
# protocol's +-2 m / +-10 deg and with configs/eval/kitti_tracking.yaml from a tracking prior
# (+-0.3 m / +-1.5 deg), once per perturbation seed, and prints the medians pooled over the seeds.
# Outputs under out/real/. Environment: DRIVE (default ../shared/data/kitti-raw-0009), SEQ (90),
# OUT (out/real), SEEDS ("1 2 3 4 5 6 7 8 9": 135 runs a config; 3 seeds left medians that moved by
# ~0.1 m between seed sets, docs/real_frames.md), DESKEW (false: true de-skews the drive's sweeps
# in refine-poses and build-map, docs/maps.md, "De-skewing scans").
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
DRIVE=${DRIVE:-../shared/data/kitti-raw-0009}
SEQ=${SEQ:-90}
OUT=${OUT:-out/real}
SEEDS=${SEEDS:-1 2 3 4 5 6 7 8 9}
DESKEW=${DESKEW:-false}
[[ -d "$DRIVE/sequences/$SEQ" ]] || { echo "real_drive.sh: no sequence $SEQ under $DRIVE" >&2; exit 1; }
bash scripts/build.sh
LHMAP="$BUILD_DIR/apps/lhmap"
# shellcheck source=scripts/lib/medians.sh
source scripts/lib/medians.sh
mkdir -p "$OUT"

echo "== 1/4 Refine the GPS/IMU poses by LiDAR registration =="
if [[ ! -f "$OUT/poses_refined.txt" ]]; then
  "$LHMAP" refine-poses --dataset "$DRIVE" --sequence "$SEQ" --set refine_poses.deskew="$DESKEW" \
    --set overlap.deskew="$DESKEW" --out "$OUT/poses_refined.txt"
fi

echo "== 2/4 Build the map from the refined poses, and a random LHMap =="
if [[ ! -f "$OUT/map.pcd" ]]; then
  "$LHMAP" build-map --dataset "$DRIVE" --sequence "$SEQ" --poses "$OUT/poses_refined.txt" \
    --set map.deskew="$DESKEW" --out "$OUT/map.pcd"
fi
if [[ ! -f "$OUT/map.lhmap" ]]; then
  "$LHMAP" make-lhmap --dataset "$DRIVE" --sequence "$SEQ" --poses "$OUT/poses_refined.txt" \
    --map "$OUT/map.pcd" --select random --points-per-frame 1500 --out "$OUT/map.lhmap"
fi
# The rig's height and tilt above the road on the training block, where the ground sections of
# configs/eval/kitti*.yaml took their values from (docs/localizer.md, "The ground step").
"$LHMAP" calibrate-ground --dataset "$DRIVE" --sequence "$SEQ" --poses "$OUT/poses_refined.txt" \
  --map "$OUT/map.lhmap" --first-frame 0 --last-frame 35 --out "$OUT/ground.yaml"

# pooled_medians FILES: per pass, the median translation and rotation error over every row of the
# errors CSVs FILES names (the seeds' runs pooled) and how many end beyond 3 m; then how many frames
# the localizer flagged successful.
pooled_medians() {
  # shellcheck disable=SC2086
  column_medians() { pass_medians "$1" $FILES; }
  local FILES=$1
  # shellcheck disable=SC2086
  join <(column_medians 3) <(column_medians 4) | join - <(awk -F, 'FNR > 1 { far[$2] += ($3 > 3); ok[$2] += $5 } END { for (q in far) print q, far[q], ok[q] }' $FILES | sort -k1,1) |
    sort -k1,1n | awk '{ printf "  pass %d: %.3f m / %.2f deg (median of %d), %d beyond 3 m\n", $1, $2, $4, $3, $6; ok = $7 }
      END { printf "  flagged successful: %d\n", ok }'
}

# pooled_nees FILES: over the covariances CSVs FILES names, the frames flagged successful with a
# covariance, their median NEES and the share within the 95% bound (docs/localizer.md,
# "Covariance").
pooled_nees() {
  # shellcheck disable=SC2086
  awk -F, 'FNR > 1 && $3 == 1 && $4 != "" { print $4 }' $1 | sort -g |
    awk '{ v[NR] = $1; within += ($1 <= 12.592) }
      END { if (NR == 0) { print "  covariance: no flagged frame"; exit }
            m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
            printf "  covariance: %d flagged, median NEES %.2f (5.35 if consistent), %.0f%% within the 95%% bound\n", NR, m, 100 * within / NR }'
}

# seed_files NAME CSV: that CSV of each of this run's seeds.
seed_files() { for seed in $SEEDS; do printf '%s ' "$OUT/$1_s$seed/$2"; done; }

# evaluate_seeds CONFIG NAME: the config on the drive once per seed, into $OUT/NAME_sSEED.
evaluate_seeds() {
  for seed in $SEEDS; do
    "$LHMAP" evaluate --config "$1" --set eval.dataset="$DRIVE" --set eval.sequence="$SEQ" \
      --set eval.poses="$OUT/poses_refined.txt" --set eval.map="$OUT/map.lhmap" \
      --set eval.seed="$seed" --set eval.out_dir="$OUT/$2_s$seed" --quiet
  done
}

echo "== 3/4 Evaluate from +-2 m / +-10 deg (the protocol's iteration 1), validation block, seeds $SEEDS =="
evaluate_seeds configs/eval/kitti.yaml eval_2m
echo "hybrid, pooled over the seeds:"; pooled_medians "$(seed_files eval_2m hybrid_errors.csv)"
pooled_nees "$(seed_files eval_2m hybrid_covariances.csv)"
echo "mlp, pooled over the seeds:"; pooled_medians "$(seed_files eval_2m mlp_errors.csv)"

echo "== 4/4 Evaluate from a tracking prior (+-0.3 m / +-1.5 deg), configs/eval/kitti_tracking.yaml =="
evaluate_seeds configs/eval/kitti_tracking.yaml eval_tracking
echo "hybrid, pooled over the seeds:"; pooled_medians "$(seed_files eval_tracking hybrid_errors.csv)"
pooled_nees "$(seed_files eval_tracking hybrid_covariances.csv)"
echo "outputs in $OUT"
