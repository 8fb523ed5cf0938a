#!/usr/bin/env bash
# Fine-tunes the LHMap generation network on real frames (docs/lhmap.md, "The LHMap network trained
# on the real drive"; docs/training.md): scripts/real_finetune.sh's blocks (frames 0-35 train,
# 36-50 validate; run scripts/real_drive.sh first) with configs/train/lhmap_kitti.yaml; rerunning
# resumes. The weights stay in out/train/lhmap_kitti; scripts/lhmap_ablation.sh measures them
# (MODEL=out/train/lhmap_kitti/model.ckpt). Environment and arguments: as real_finetune.sh's.
set -euo pipefail
cd "$(dirname "$0")/.."
TRAIN_CONFIG=configs/train/lhmap_kitti.yaml exec bash scripts/real_finetune.sh "$@"
