# An experiment, not the shipped model (docs/training.md): stage 1 of the shipped model (run
# configs/train/cpu.yaml first) trained on at a quarter of the learning rate with a fresh
# optimizer, same data and decoder. Run for 2 epochs it did not beat stage 1, nor did 30 minutes
# on the small range alone
# (--set "samples.noise_levels=[0.3, 1.5]" --set train.learning_rate=2e-4 --set train.max_minutes=30).
train:
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07"]
  train_maps: [data/sim_train/maps/03.lhmap.pcd, data/sim_train/maps/05.lhmap.pcd,
               data/sim_train/maps/06.lhmap.pcd, data/sim_train/maps/07.lhmap.pcd]
  val_sequence: "04"
  val_map: data/sim_train/maps/04.lhmap.pcd
  val_frames: 30
  batch_size: 8
  learning_rate: 5.0e-5
  epochs: 40
  max_minutes: 65
  seed: 3
  out_dir: out/train/cpu_finetune
  init_from: out/train/cpu/model.ckpt
network:
  preset: cpu
  flow_decoder: latent
loss:
  learned_weights: true
  flow_weight: 1.0
samples:
  noise_levels: [2.0, 10.0, 1.0, 2.0, 0.6, 1.0]
torch:
  num_threads: 2
  device: cpu
