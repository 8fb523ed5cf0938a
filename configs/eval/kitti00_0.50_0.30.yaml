# KITTI-00 from the published fixed perturbations test_RT_seq00_0.50_0.30.csv
# (+-0.5 deg, +-0.3 m: a tracking-level range); otherwise as configs/eval/kitti00.yaml (docs/kitti00.md).
eval:
  dataset: data/kitti/dataset
  sequence: "00"
  poses: data/kitti00/kitti-00.csv                          # map_from_velo rows, CMRNet's map frame
  perturbations: data/kitti00/test_RT_seq00_0.50_0.30.csv  # CMRNet's test_RT format, 4541 rows
  map: out/kitti00/map00.lhmap
  full_map: out/kitti00/map00.pcd
  full_map_frame_step: 10
  modes: [hybrid, mlp]
  overlays: 3
  report: markdown
  out_dir: out/kitti00/eval_0.50_0.30
localizer:
  mode: hybrid
  passes: 3
  models: [models/posenet_kitti.ckpt]   # fine-tuned on real frames (docs/training.md)
  resize_scale: 0.5
  hold_low_inlier_passes: true   # the real-frame settings of configs/eval/kitti.yaml, except:
  # a held pass keeps its start, which at this range is better than the network's pose (~0.35 m,
  # ~1 deg off on real frames). Chosen on the raw drive's validation block at the same ranges
  # (docs/training.md, "A held pass's orientation from the network"): 0.467 -> 0.306 m, 0.89 ->
  # 0.54 deg after pass 3 against taking the network's pose.
  held_pass_takes_mlp: false
network:
  preset: cpu
torch:
  num_threads: 2
