# The shipped model's stage 2 (docs/training.md; models/posenet_cpu.ckpt is stage 3): the `match`
# flow decoder (docs/network.md: the per-pixel flow read off a matching volume of learned 1/8
# descriptors, trained with the matching loss), started from stage 1's weights
# (configs/train/cpu.yaml, the latent decoder; the descriptor heads start from their
# initialisation). Same data, ranges and batch as stage 1.
train:
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07"]
  train_maps: [data/sim_train/maps/03.lhmap.pcd, data/sim_train/maps/05.lhmap.pcd,
               data/sim_train/maps/06.lhmap.pcd, data/sim_train/maps/07.lhmap.pcd]
  val_sequence: "04"
  val_map: data/sim_train/maps/04.lhmap.pcd
  val_frames: 30
  batch_size: 8
  learning_rate: 2.0e-4
  epochs: 40
  max_minutes: 70
  out_dir: out/train/cpu_match
  init_from: out/train/cpu/model.ckpt
network:
  preset: cpu
  flow_decoder: match
  match_displacement: 6
  match_channels: 32
  match_refine_displacement: 0   # no fine level (stage 3 adds it)
  match_coarse_displacement: 0   # no coarse level (stage 6 adds it)
loss:
  learned_weights: true
  flow_weight: 0.2
  match_weight: 1.0
samples:
  noise_levels: [2.0, 10.0, 1.0, 2.0, 0.6, 1.0]
torch:
  num_threads: 2
  device: cpu
