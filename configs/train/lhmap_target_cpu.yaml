# The LHMap generation network trained by the heat's per-point target (ours; docs/lhmap.md,
# docs/training.md, "The LHMap network"): instead of Eq. LOSS_1 (alpha = beta = 0 here), the heat is
# trained against where the frozen localizer's flow is right. Each step runs the localizer on the
# whole perturbed depth, takes each point's flow end-point error e and asks the heat to spread over
# the points in proportion to exp(-e / heat_target_scale_px) (HeatFlowTargetLoss). Everything else
# as configs/train/lhmap_cpu.yaml: the simulated training sequences' full voxel maps, validated on
# sequence 04, the shipped simulated localizer (models/posenet_cpu.ckpt) frozen as stage 2.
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
  max_steps: 1000
  max_minutes: 70        # per run: rerunning with train.resume=true goes on to max_steps
  seed: 21
  out_dir: out/train/lhmap_target_cpu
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
  alpha: 0.0
  beta: 0.0
  heat_target_weight: 1.0
  heat_target_scale_px: 1.0   # one pixel at the network's input scale; set a priori, not tuned
samples:
  max_t_m: 2.0
  max_r_deg: 10.0
torch:
  num_threads: 2
