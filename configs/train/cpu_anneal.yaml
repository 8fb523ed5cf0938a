# Stage 4 of the shipped model (models/posenet_cpu.ckpt, docs/training.md): stage 3's weights
# (configs/train/cpu_refine.yaml) trained on with the learning rate decaying along a half cosine
# from stage 3's constant 2e-4 to 1e-5 at max_steps. Same data, ranges, batch, network and loss
# as stage 3; another sample seed, so that the perturbations and augmentations are new draws.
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
  final_learning_rate: 1.0e-5
  epochs: 40
  max_steps: 3600        # where the decay ends (24 epochs)
  max_minutes: 90        # per run: scripts/train_model.sh resumes where the last run stopped
  seed: 4
  out_dir: out/train/cpu_anneal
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
  noise_levels: [2.0, 10.0, 1.0, 2.0, 0.6, 1.0]
torch:
  num_threads: 2
  device: cpu
