# KITTI-00 from the published fixed perturbations test_RT_seq00_1.00_0.60.csv
# (+-1 deg, +-0.6 m: the protocol's iteration 3); otherwise as configs/eval/kitti00.yaml (docs/kitti00.md).
eval:
  dataset: data/kitti/dataset
  sequence: "00"
  poses: data/kitti00/kitti-00.csv                          # map_from_velo rows, CMRNet's map frame
  perturbations: data/kitti00/test_RT_seq00_1.00_0.60.csv  # CMRNet's test_RT format, 4541 rows
  map: out/kitti00/map00.lhmap
  full_map: out/kitti00/map00.pcd
  full_map_frame_step: 10
  modes: [hybrid, mlp]
  overlays: 3
  report: markdown
  out_dir: out/kitti00/eval_1.00_0.60
localizer:
  mode: hybrid
  passes: 3
  models: [models/posenet_kitti.ckpt]   # fine-tuned on real frames (docs/training.md)
  resize_scale: 0.5
  hold_low_inlier_passes: true   # the real-frame settings of configs/eval/kitti.yaml, except:
  # a held pass keeps its start's camera centre and turns halfway to the network's orientation,
  # as configs/eval/kitti_tracking.yaml. Chosen on the raw drive's validation block at the same
  # ranges (docs/training.md, "A held pass's orientation from the network"): 0.93 -> 0.74 deg after
  # pass 3 against taking the network's pose, the translation not measurably different (0.528 ->
  # 0.551 m, interval [-0.028, +0.062] m).
  held_pass_takes_mlp: false
  held_pass_mlp_share_r: 0.5
network:
  preset: cpu
torch:
  num_threads: 2
