# The shipped model fine-tuned on real KITTI frames (scripts/real_finetune.sh, docs/training.md):
# the raw drive's frames 0-35 (sequence 91 of data/real_split, its own map's random LHMap) for
# training, its frames 36-50 (sequence 92, the whole drive's LHMap) for validation. Every
# parameter is trained, from models/posenet_cpu.ckpt, at a small learning rate decaying along a
# half cosine, on the protocol's three perturbation ranges.
train:
  dataset: data/real_split
  train_sequences: ["91"]
  train_maps: [data/real_split/maps/91.lhmap.pcd]
  val_sequence: "92"
  val_map: out/real/map.lhmap.pcd
  val_frames: 8
  batch_size: 8
  learning_rate: 5.0e-5
  final_learning_rate: 2.0e-6
  epochs: 2000
  max_steps: 2400        # ~60 minutes at ~1.4 s a step on 2 idle cores
  max_minutes: 70        # per run: rerunning the script resumes
  seed: 11
  val_seed: 7930
  out_dir: out/train/kitti_finetune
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
