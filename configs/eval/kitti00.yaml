# KITTI-00 the way the published tables were made (docs/kitti00.md): CMRNet's LiDAR-SLAM poses for
# the map and the ground truth, the published fixed perturbations of iteration 1 (+-10 deg, +-2 m;
# data/kitti00), 3 passes, hybrid and MLP-only, the LHMap and the full map. Paths as docs/kitti00.md
# makes them; KITTI odometry under data/kitti/dataset (sequences/00, poses/00.txt unused here).
# The other published ranges: kitti00_2.00_1.00.yaml, kitti00_1.00_0.60.yaml,
# kitti00_0.50_0.30.yaml. With weights trained at the paper's size set localizer.models and
# network.preset=paper (and torch.device=cuda on a GPU build).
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
  mode: hybrid
  passes: 3
  models: [models/posenet_kitti.ckpt]   # fine-tuned on real frames (docs/training.md)
  resize_scale: 0.5
  hold_low_inlier_passes: true   # the real-frame settings of configs/eval/kitti.yaml
  held_pass_takes_mlp: true
forward_search:
  # Before pass 3 the estimate moves along the camera's forward axis to where the network's flow
  # is shortest (docs/localizer.md, "The forward search"): the fine-tuned network hardly corrects
  # that axis on real frames. Chosen on the raw drive's validation block from +-2 m: pass 3
  # 0.762 -> 0.512 m (0.625 m with OpenBLAS's AVX2 kernels; docs/real_frames.md); from starts
  # within ~1 m it gains nothing (turn it off: before_pass 0), and it costs 17 network runs
  # (~210-280 ms a frame on 2 cores).
  before_pass: 3
  range_m: 2.0
  step_m: 0.25
  smoothing: 2
network:
  preset: cpu
torch:
  num_threads: 2
