# The offline LHMap generation network (paper Sec. III-B; docs/training.md, "The LHMap network"):
# Eq. LOSS_1 with lambda 10, alpha 0.6, beta 0.4, batch 8, on the simulated training sequences'
# full voxel maps (built in memory), validated on sequence 04 (data/sim_train/maps/04.pcd).
# Its localization stage is the shipped simulated model (models/posenet_cpu.ckpt), frozen: the
# heat learns which points to keep for the localizer it serves, and the validation median is that
# localizer's MLP pose on the kept points alone. top_n is the random LHMaps' 1500 points per frame.
train:
  model: lhmap
  dataset: data/sim_train
  train_sequences: ["03", "05", "06", "07"]
  val_sequence: "04"
  val_map: data/sim_train/maps/04.pcd
  val_frames: 20
  val_seed: 7930
  batch_size: 8
  learning_rate: 3.0e-4
  final_learning_rate: 1.0e-5
  epochs: 100
  max_steps: 2000
  max_minutes: 80        # per run: rerunning with train.resume=true goes on to max_steps
  seed: 21
  out_dir: out/train/lhmap_cpu
  init_localization_from: models/posenet_cpu.ckpt
  freeze: [localization]
network:                 # models/posenet_cpu.ckpt's architecture (configs/train/cpu_coarse.yaml)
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
