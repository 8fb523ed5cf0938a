# Train the cpu preset on the simulated training sequences (configs/sim/train.yaml) for
# iteration 1 of the protocol (+-2 m, +-10 deg). Iterations 2 and 3: copy this file and set
# samples.max_t_m / samples.max_r_deg to 1 / 2 and 0.6 / 1.
train:
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07", "08", "09"]
  val_sequence: "00"
  val_frames: 50
  batch_size: 8
  learning_rate: 1.0e-4
  epochs: 10
  out_dir: out/train/cpu_iter1
network:
  preset: cpu
loss:
  learned_weights: true
  flow_weight: 0.1
samples:
  max_t_m: 2.0
  max_r_deg: 10.0
torch:
  num_threads: 2
  device: cpu
