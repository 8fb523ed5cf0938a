# Stage 6 of the shipped model (models/posenet_cpu.ckpt, docs/training.md): stage 5's weights
# (configs/train/cpu_restart.yaml) with a coarse matching level added at 1/16
# (network.match_coarse_displacement 6: 96 px each way), whose two descriptor heads alone are
# trained (train.train_only), with the matching loss, on the large range alone (+-2 m, +-10 deg:
# what the localizer's first pass meets). Everything else keeps stage 5's values, so passes that
# do not use the coarse level give stage 5's numbers.
train:
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07"]
  train_maps: [data/sim_train/maps/03.lhmap.pcd, data/sim_train/maps/05.lhmap.pcd,
               data/sim_train/maps/06.lhmap.pcd, data/sim_train/maps/07.lhmap.pcd]
  val_sequence: "04"
  val_map: data/sim_train/maps/04.lhmap.pcd
  val_frames: 30
  batch_size: 8
  learning_rate: 5.0e-4
  final_learning_rate: 1.0e-5
  epochs: 40
  max_steps: 6000       # ~55 minutes at ~0.55 s a step (the rest of the network is frozen)
  max_minutes: 80
  seed: 6
  val_seed: 7923
  out_dir: out/train/cpu_coarse
  init_from: out/train/cpu_restart/model.ckpt
  train_only: [match_rgb16, match_depth16]
network:
  preset: cpu
  flow_decoder: match
  match_displacement: 6
  match_channels: 32
  match_refine_displacement: 3
  match_refine_channels: 16
  match_coarse_displacement: 6
  match_coarse_channels: 32
loss:
  learned_weights: true
  flow_weight: 0.2
  match_weight: 1.0
samples:
  noise_levels: [2.0, 10.0]
torch:
  num_threads: 2
  device: cpu
