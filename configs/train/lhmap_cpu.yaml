# The offline LHMap generation network around a cpu-preset PoseNet (paper Sec. III-B):
# Eq. LOSS_1 with lambda 10, alpha 0.6, beta 0.4, batch 8.
train:
  model: lhmap
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07"]
  val_sequence: "04"
  batch_size: 8
  learning_rate: 1.0e-4
  epochs: 10
  out_dir: out/train/lhmap_cpu
network:
  preset: cpu
  flow_decoder: latent    # the LHMap network's loss supervises its pose only
lhmap:
  top_n: 5000
loss:
  lambda: 10
  alpha: 0.6
  beta: 0.4
samples:
  max_t_m: 2.0
  max_r_deg: 10.0
torch:
  num_threads: 2
