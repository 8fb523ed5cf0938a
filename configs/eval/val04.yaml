# Tuning on the training data's validation sequence (04, never the test sequence): how the
# localizer's options were chosen (docs/training.md). Needs scripts/train_model.sh's data.
eval:
  dataset: data/sim_train
  sequence: "04"
  map: data/sim_train/maps/04.lhmap
  seed: 4
  max_t_m: 2.0
  max_r_deg: 10.0
  modes: [hybrid, ceres, mlp]
  overlays: 2
  out_dir: out/eval/val04
localizer:
  models: [models/posenet_cpu.ckpt]
  unrefined_passes: 1   # pass 1's flow without the 1/4 level (chosen here: docs/training.md)
network:
  preset: cpu
torch:
  num_threads: 2
