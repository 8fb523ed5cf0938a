# The real-frame model (models/posenet_kitti.ckpt) fine-tuned again on the small perturbation range
# of a tracking prior alone (+-0.3 m / +-1.5 deg per axis), for the localizer from such a prior
# (docs/training.md, "The real-frame model for a tracking prior"). The same data as
# configs/train/kitti_finetune.yaml (scripts/real_finetune.sh, TRAIN_CONFIG=this file).
train:
  dataset: data/real_split
  train_sequences: ["91"]
  train_maps: [data/real_split/maps/91.lhmap.pcd]
  val_sequence: "92"
  val_map: out/real/map.lhmap.pcd
  val_frames: 8
  batch_size: 8
  learning_rate: 2.0e-5
  final_learning_rate: 1.0e-6
  epochs: 2000
  max_steps: 1200        # ~30 minutes at ~1.4 s a step on 2 idle cores
  max_minutes: 45        # per run: rerunning the script resumes
  seed: 14
  val_seed: 7930
  out_dir: out/train/kitti_tracking_finetune
  init_from: models/posenet_kitti.ckpt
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
  noise_levels: [0.3, 1.5]
torch:
  num_threads: 2
  device: cpu
