# An experiment for issue #27 (docs/lhmap.md, "The localizer fine-tuned on learned LHMaps"): the
# shipped simulated model (models/posenet_cpu.ckpt) fine-tuned on LHMaps chosen by the shipped
# LHMap network (models/lhmap_cpu.ckpt) at 90% fewer points than each voxel map, so that the
# localizer learns the input the learned selection gives it (the paper trains the two stages
# together). Made by scripts/localizer_on_learned.sh; every parameter trained, at a small learning
# rate decaying along a half cosine, on the same data, ranges and loss as stages 2-6.
train:
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07"]
  train_maps: [out/on_learned/03.lhmap.pcd, out/on_learned/05.lhmap.pcd,
               out/on_learned/06.lhmap.pcd, out/on_learned/07.lhmap.pcd]
  val_sequence: "04"
  val_map: out/on_learned/04.lhmap.pcd
  val_frames: 30
  batch_size: 8
  learning_rate: 5.0e-5
  final_learning_rate: 2.0e-6
  epochs: 40
  max_steps: 2400
  max_minutes: 60        # per run: rerunning the script resumes
  seed: 13
  out_dir: out/train/cpu_on_learned
  init_from: models/posenet_cpu.ckpt
network:
  preset: cpu
  flow_decoder: match
  match_displacement: 6
  match_channels: 32
  match_refine_displacement: 3
  match_refine_channels: 16
  match_coarse_displacement: 6
  match_coarse_channels: 32
loss:
  learned_weights: true
  flow_weight: 0.2
  match_weight: 1.0
samples:
  noise_levels: [2.0, 10.0, 1.0, 2.0, 0.6, 1.0]
torch:
  num_threads: 2
  device: cpu
