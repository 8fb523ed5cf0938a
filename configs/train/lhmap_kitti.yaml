# The LHMap generation network fine-tuned on real frames (scripts/real_lhmap.sh, docs/training.md,
# "The LHMap network on real frames"): models/lhmap_cpu.ckpt's heat trained on the raw drive's
# frames 0-35 (sequence 91 of data/real_split, with that block's own voxel map, built from its 36
# scans), validated on frames 36-50 (sequence 92) against the whole drive's voxel map. Its
# localization stage is the model fine-tuned on real frames (models/posenet_kitti.ckpt), frozen, so
# the heat learns which points to keep for the localizer that runs on real frames. Eq. LOSS_1 with
# models/lhmap_cpu.ckpt's lambda, alpha, beta, batch, top_n and perturbation range; the learning
# rate a third of that run's, as a fine-tune (set before the run, not tuned).
train:
  model: lhmap
  dataset: data/real_split
  train_sequences: ["91"]
  train_maps: [data/real_split/maps/91.pcd]
  val_sequence: "92"
  val_map: out/real/map.pcd
  val_frames: 8
  val_seed: 7930
  batch_size: 8
  learning_rate: 1.0e-4
  final_learning_rate: 5.0e-6
  epochs: 1000
  max_steps: 1000
  max_minutes: 80        # per run: rerunning the script resumes towards max_steps
  seed: 22
  out_dir: out/train/lhmap_kitti
  init_from: models/lhmap_cpu.ckpt
  init_localization_from: models/posenet_kitti.ckpt
  freeze: [localization]
network:                 # models/posenet_kitti.ckpt's architecture (configs/train/kitti_finetune.yaml)
  preset: cpu
  flow_decoder: match
  match_displacement: 6
  match_channels: 32
  match_refine_displacement: 3
  match_refine_channels: 16
  match_coarse_displacement: 6
  match_coarse_channels: 32
lhmap:
  top_n: 1500
loss:
  lambda: 10
  alpha: 0.6
  beta: 0.4
samples:
  max_t_m: 2.0
  max_r_deg: 10.0
torch:
  num_threads: 2
