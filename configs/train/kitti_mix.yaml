# An experiment (docs/training.md, "The real-frame model with simulated frames mixed in"):
# configs/train/kitti_finetune.yaml's fine-tune with simulated frames beside the real ones, so that
# the network keeps what it learnt on the simulator's many streets while it learns real images.
# data/real_mix (scripts/real_mix.sh makes it and trains): sequence 91 (the raw drive's frames 0-35,
# links to data/real_split), 92 (frames 36-50, for validation) and 93 (every 8th frame of the
# simulated training sequence 03, 38 frames, links to data/sim_train; its random LHMap of 1500
# points a frame), so that about half of each epoch is real. Everything else as kitti_finetune.yaml.
train:
  dataset: data/real_mix
  train_sequences: ["91", "93"]
  train_maps: [data/real_split/maps/91.lhmap.pcd, data/real_mix/maps/93.lhmap.pcd]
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
  out_dir: out/train/kitti_mix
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
