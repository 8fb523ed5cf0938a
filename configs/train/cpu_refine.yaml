# The shipped model's stage 3 (models/posenet_cpu.ckpt, docs/training.md): the `match` decoder
# with its fine 1/4 level (match_refine_displacement 3: the image descriptors warped by the 1/8
# flow and matched again within +-3 cells of 4 px, trained with a second matching loss), started
# from stage 2's weights (configs/train/cpu_match.yaml; the fine level's descriptor heads start
# from their initialisation). Same data, ranges and batch as stages 1 and 2. On 2 cores it takes
# two runs (the second resumes the first's checkpoint).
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
  max_steps: 3900        # what the shipped model ran (26 epochs), over two runs of 80 and 50 min
  max_minutes: 80        # per run: scripts/train_model.sh resumes where the last run stopped
  out_dir: out/train/cpu_refine
  init_from: out/train/cpu_match/model.ckpt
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
