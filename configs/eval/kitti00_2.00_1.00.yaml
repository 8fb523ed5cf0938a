# KITTI-00 from the published fixed perturbations test_RT_seq00_2.00_1.00.csv
# (+-2 deg, +-1 m: the protocol's iteration 2); otherwise as configs/eval/kitti00.yaml (docs/kitti00.md).
eval:
  dataset: data/kitti/dataset
  sequence: "00"
  poses: data/kitti00/kitti-00.csv                          # map_from_velo rows, CMRNet's map frame
  perturbations: data/kitti00/test_RT_seq00_2.00_1.00.csv  # CMRNet's test_RT format, 4541 rows
  map: out/kitti00/map00.lhmap
  full_map: out/kitti00/map00.pcd
  full_map_frame_step: 10
  modes: [hybrid, mlp]
  overlays: 3
  report: markdown
  out_dir: out/kitti00/eval_2.00_1.00
localizer:
  mode: hybrid
  passes: 3
  models: [models/posenet_kitti.ckpt]   # fine-tuned on real frames (docs/training.md)
  resize_scale: 0.5
  hold_low_inlier_passes: true   # the real-frame settings of configs/eval/kitti.yaml
  held_pass_takes_mlp: true
network:
  preset: cpu
torch:
  num_threads: 2
