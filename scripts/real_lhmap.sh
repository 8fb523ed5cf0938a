#!/usr/bin/env bash
# Fine-tunes the LHMap generation network on real frames (docs/training.md, "The LHMap network on
# real frames"): the raw drive of ../shared/data/kitti-raw-0009 split as scripts/real_finetune.sh
# splits it (frames 0-35 train, 36-50 validate; run scripts/real_drive.sh first), then
# configs/train/lhmap_kitti.yaml; rerunning resumes from its checkpoint. The weights stay in
# out/train/lhmap_kitti; scripts/lhmap_ablation.sh measures them (MODEL=...).
# Environment: DRIVE (../shared/data/kitti-raw-0009), REAL (out/real), SPLIT (data/real_split).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
DRIVE=${DRIVE:-../shared/data/kitti-raw-0009}
REAL=${REAL:-out/real}
SPLIT=${SPLIT:-data/real_split}
LHMAP="$BUILD_DIR/apps/lhmap"
# shellcheck source=scripts/lib/real_split.sh
source scripts/lib/real_split.sh

echo "== 1/2 The training block (frames 0-35), the validation block (36-50), the training block's own map =="
make_real_split

echo "== 2/2 Train (configs/train/lhmap_kitti.yaml) =="
RESUME=false
[[ -f out/train/lhmap_kitti/checkpoint.ckpt ]] && RESUME=true
"$LHMAP" train --config configs/train/lhmap_kitti.yaml --set train.resume=$RESUME "$@"
