# The paper preset (384x1280, the authors' widths) at full image resolution. Far too slow to train
# on a 2-core CPU; for a CUDA build of LibTorch (torch.device: cuda).
train:
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07"]
  val_sequence: "04"
  batch_size: 12
  learning_rate: 1.0e-4
  epochs: 150
  out_dir: out/train/paper_iter1
network:
  preset: paper
loss:
  learned_weights: true
  flow_weight: 0.1
samples:
  resize_scale: 1.0
  max_t_m: 2.0
  max_r_deg: 10.0
torch:
  num_threads: 2
  device: auto
