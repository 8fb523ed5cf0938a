# An experiment toward one network per pass (docs/training.md, "Per-pass networks"): the shipped
# model's stage 3 fine-tuned on the ranges that passes 2 and 3 meet (after pass 1 the validation
# sequence's median error is ~1.5 m but only ~1.7 deg: the mixed ranges of stages 1 to 3 pair
# +-2 m with +-10 deg), started from stage 3's weights. Same data, batch and loss as stage 3.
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
  max_minutes: 45
  out_dir: out/train/cpu_late
  init_from: out/train/cpu_refine/model.ckpt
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
  noise_levels: [2.0, 3.0, 1.0, 1.5]
torch:
  num_threads: 2
  device: cpu
