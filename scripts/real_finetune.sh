#!/usr/bin/env bash
# Fine-tunes the shipped model on real frames (docs/real_frames.md, docs/training.md): the raw drive
# of ../shared/data/kitti-raw-0009 is split into a training block (frames 0-35, sequence 91) and a
# contiguous validation block (frames 36-50, sequence 92), laid out as KITTI odometry sequences of
# links under $SPLIT, with the poses refined by scripts/real_drive.sh (run it first). Trains with
# $TRAIN_CONFIG (configs/train/kitti_finetune.yaml; configs/train/kitti_tracking_finetune.yaml
# makes models/posenet_kitti_tracking.ckpt from its result; scripts/real_lhmap.sh sets the LHMap
# network's); rerunning resumes from its checkpoint. Arguments go on to `lhmap train`.
# Environment: DRIVE (../shared/data/kitti-raw-0009), REAL (out/real), SPLIT (data/real_split),
# TRAIN_CONFIG.
set -euo pipefail
cd "$(dirname "$0")/.."
TRAIN_CONFIG=${TRAIN_CONFIG:-configs/train/kitti_finetune.yaml}
# shellcheck source=scripts/lib/real_split.sh
source scripts/lib/real_split.sh

echo "== 1/2 The training block (frames 0-35), the validation block (36-50), the training block's own map and random LHMap =="
make_real_split

echo "== 2/2 Train ($TRAIN_CONFIG) =="
OUT_DIR=$("$LHMAP" train --config "$TRAIN_CONFIG" "$@" --print-config | awk '$1 == "out_dir:" { print $2 }')
RESUME=false
[[ -f "$OUT_DIR/checkpoint.ckpt" ]] && RESUME=true
"$LHMAP" train --config "$TRAIN_CONFIG" --set train.resume=$RESUME "$@"
