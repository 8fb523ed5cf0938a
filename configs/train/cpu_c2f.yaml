# An experiment, not the shipped model (docs/training.md, "Why it falls short"): the cpu preset with
# PWC-Net's coarse-to-fine flow decoder (network.flow_decoder), its 1/64 and 1/32 flows supervised,
# fine-tuned from stage 1 of the shipped model (run configs/train/cpu.yaml first) on the same data
# and perturbations. Stopped after 20 minutes (900 steps) it did not beat stage 1.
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
  max_minutes: 105
  seed: 2
  out_dir: out/train/cpu_c2f
  init_from: out/train/cpu/model.ckpt
  init_zero: [predict_flow6, predict_flow5, flow_out]   # heads whose meaning changes
network:
  preset: cpu
  flow_decoder: coarse_to_fine
loss:
  learned_weights: true
  flow_weight: 1.0
  coarse_flow_weight: 0.5
samples:
  noise_levels: [2.0, 10.0, 1.0, 2.0, 0.6, 1.0]
torch:
  num_threads: 2
  device: cpu
