#!/usr/bin/env bash
# Fine-tunes the shipped model on real frames (docs/real_frames.md, docs/training.md): the raw drive
# of ../shared/data/kitti-raw-0009 is split into a training block (frames 0-35, sequence 91) and a
# contiguous validation block (frames 36-50, sequence 92), laid out as KITTI odometry sequences of
# links under $SPLIT, with the poses refined by scripts/real_drive.sh (run it first). Trains with
# configs/train/kitti_finetune.yaml; rerunning resumes from its checkpoint.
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

echo "== 1/2 The training block (frames 0-35), the validation block (36-50), the training block's own map and random LHMap =="
make_real_split

echo "== 2/2 Fine-tune (configs/train/kitti_finetune.yaml) =="
RESUME=false
[[ -f out/train/kitti_finetune/checkpoint.ckpt ]] && RESUME=true
"$LHMAP" train --config configs/train/kitti_finetune.yaml --set train.resume=$RESUME "$@"
