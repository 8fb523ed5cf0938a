# The shipped model (models/posenet_cpu.ckpt, docs/training.md): the cpu preset trained on the
# simulated training sequences of configs/sim/train.yaml, on their random LHMaps (the same map
# density the localizer sees), with weights shared by the three passes of the protocol: every
# sample draws one of the three perturbation ranges (paper Table II's shared-weight variant).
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
  max_minutes: 75
  out_dir: out/train/cpu
network:
  preset: cpu
  flow_decoder: latent    # stage 1; configs/train/cpu_match.yaml adds the match decoder
loss:
  learned_weights: true
  flow_weight: 1.0
samples:
  noise_levels: [2.0, 10.0, 1.0, 2.0, 0.6, 1.0]
torch:
  num_threads: 2
  device: cpu
