#!/usr/bin/env bash
# Trains the shipped localization model from scratch (docs/training.md): simulates the training
# sequences, builds each one's map and random LHMap, trains the cpu preset in six stages (the
# latent flow decoder from scratch, then the match decoder from its weights, then the match
# decoder's fine level from those, then those weights with a decaying learning rate, then a warm
# restart of that decay) and copies the final weights (no optimizer state) to models/.
# Resumable: rerun it and training continues from the stage's checkpoint. About 10 min of data
# preparation and 75 + 70 + 80 + 90 + 90 + 55 min of training on 2 cores; stages 3, 4 and 5 stop at
# 3900, 3600 and 3400 steps, which took a second run of this script for each (50, 2 and 6 more
# minutes) on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
DATA=${DATA:-data/sim_train}
POINTS_PER_FRAME=${POINTS_PER_FRAME:-1500}
bash scripts/build.sh
LHMAP="$BUILD_DIR/apps/lhmap"
if [[ ! -f "$DATA/poses/04.txt" ]]; then
  "$LHMAP" simulate --config configs/sim/train.yaml --out "$DATA"
fi
mkdir -p "$DATA/maps"
for seq in 03 05 06 07 04; do
  if [[ ! -f "$DATA/maps/$seq.lhmap.pcd" ]]; then
    "$LHMAP" build-map --dataset "$DATA" --sequence "$seq" --out "$DATA/maps/$seq.pcd"
    "$LHMAP" make-lhmap --dataset "$DATA" --sequence "$seq" --map "$DATA/maps/$seq.pcd" \
      --select random --points-per-frame "$POINTS_PER_FRAME" --out "$DATA/maps/$seq.lhmap"
  fi
done
# Trains one stage from its config, resuming from its checkpoint when there is one; skipped once
# the next stage (its out_dir the third argument) has started.
train_stage() {
  local config=$1 out=$2 next=${3:-}
  [[ -n "$next" && -f "$next/checkpoint.ckpt" ]] && return 0
  local resume=()
  [[ -f "$out/checkpoint.ckpt" ]] && resume=(--set train.resume=true)
  "$LHMAP" train --config "$config" "${resume[@]}"
}
# Stage 1: the latent decoder from scratch.
train_stage configs/train/cpu.yaml out/train/cpu out/train/cpu_match
# Stage 2: the match decoder from stage 1's weights.
train_stage configs/train/cpu_match.yaml out/train/cpu_match out/train/cpu_refine
# Stage 3: the match decoder's fine level, from stage 2's weights.
train_stage configs/train/cpu_refine.yaml out/train/cpu_refine out/train/cpu_anneal
# Stage 4: stage 3's weights with the learning rate decaying to 1e-5.
train_stage configs/train/cpu_anneal.yaml out/train/cpu_anneal out/train/cpu_restart
# Stage 5: stage 4's weights, the learning rate back at 1.5e-4 and decaying to 5e-6.
train_stage configs/train/cpu_restart.yaml out/train/cpu_restart out/train/cpu_coarse
# Stage 6: stage 5's weights with a coarse 1/16 matching level, whose heads alone are trained.
train_stage configs/train/cpu_coarse.yaml out/train/cpu_coarse
mkdir -p models && cp out/train/cpu_coarse/model.ckpt models/posenet_cpu.ckpt
