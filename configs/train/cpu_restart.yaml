# Stage 5 of the shipped model (models/posenet_cpu.ckpt, docs/training.md): stage 4's weights
# (configs/train/cpu_anneal.yaml) trained on from a warm restart: the learning rate jumps back to
# 1.5e-4 and decays along a half cosine to 5e-6 at max_steps. Same data, ranges, batch, network and
# loss as stages 3 and 4; another sample seed (new perturbations and augmentations) and stage 4's
# validation perturbations (val_seed = 4 + 7919), so that the two validation.csv files compare.
train:
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07"]
  train_maps: [data/sim_train/maps/03.lhmap.pcd, data/sim_train/maps/05.lhmap.pcd,
               data/sim_train/maps/06.lhmap.pcd, data/sim_train/maps/07.lhmap.pcd]
  val_sequence: "04"
  val_map: data/sim_train/maps/04.lhmap.pcd
  val_frames: 30
  batch_size: 8
  learning_rate: 1.5e-4
  final_learning_rate: 5.0e-6
  epochs: 40
  max_steps: 3400        # where the decay ends (~23 epochs)
  max_minutes: 90        # per run: scripts/train_model.sh resumes where the last run stopped
  seed: 5
  val_seed: 7923
  out_dir: out/train/cpu_restart
  init_from: out/train/cpu_anneal/model.ckpt
network:
  preset: cpu
  flow_decoder: match
  match_displacement: 6
  match_channels: 32
  match_refine_displacement: 3
  match_coarse_displacement: 0   # no coarse level (stage 6 adds it)
  match_refine_channels: 16
loss:
  learned_weights: true
  flow_weight: 0.2
  match_weight: 1.0
samples:
  noise_levels: [2.0, 10.0, 1.0, 2.0, 0.6, 1.0]
torch:
  num_threads: 2
  device: cpu
