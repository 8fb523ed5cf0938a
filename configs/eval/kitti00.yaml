# KITTI-00 the way the published tables were made (docs/kitti00.md): CMRNet's LiDAR-SLAM poses for
# the map and the ground truth, the published fixed perturbations of iteration 1 (+-10 deg, +-2 m;
# data/kitti00), 3 passes, hybrid and MLP-only, the LHMap and the full map. Paths as docs/kitti00.md
# makes them; KITTI odometry under data/kitti/dataset (sequences/00, poses/00.txt unused here).
# The other published ranges: kitti00_2.00_1.00.yaml, kitti00_1.00_0.60.yaml,
# kitti00_0.50_0.30.yaml. With weights trained at the paper's size set localizer.models and
# network.preset=paper (and torch.device=cuda on a GPU build). The localizer's settings are
# configs/localize_kitti.yaml's (the real-frame model, held passes take the network's pose, the
# forward search before pass 3), without its ground step: its rig values are the raw drive's, and
# KITTI-00's rig needs its own `lhmap calibrate-ground` run first (docs/kitti00.md).
include: ../localize_kitti.yaml
eval:
  dataset: data/kitti/dataset
  sequence: "00"
  poses: data/kitti00/kitti-00.csv                          # map_from_velo rows, CMRNet's map frame
  perturbations: data/kitti00/test_RT_seq00_10.00_2.00.csv  # CMRNet's test_RT format, 4541 rows
  map: out/kitti00/map00.lhmap
  full_map: out/kitti00/map00.pcd
  full_map_frame_step: 10
  modes: [hybrid, mlp]
  overlays: 3
  report: markdown
  out_dir: out/kitti00/eval_10.00_2.00
localizer:
  # Without the ground step the solve's covariance needs a smaller scale than
  # configs/localize_kitti.yaml's: these settings on the raw drive's validation block from +-2 m
  # (seeds 1-9, 30 flagged) give a median NEES of 5.26 with 1400 (2.63 with 2800, 1.47 with 5000;
  # docs/training.md, "The covariance's scale").
  covariance_scale: 1400
ground:               # off, and the rig values back to the defaults: they are not KITTI-00's
  enabled: false
  camera_up: [0.0, -1.0, 0.0]
  height_m: 1.65
  sigma_height_m: 0.01
  sigma_tilt_deg: 0.15
