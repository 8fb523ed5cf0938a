# `lhmap localize` on real KITTI frames (docs/real_frames.md): configs/localize.yaml's settings with
# the model fine-tuned on real frames and the localizer settings of configs/eval/kitti.yaml, for a
# start within the protocol's +-2 m / +-10 deg. From a close start (a tracking prior within about
# +-0.3 m / +-1.5 deg) use configs/localize_kitti_tracking.yaml instead.
localizer:
  mode: hybrid
  passes: 3
  models: [models/posenet_kitti.ckpt]
  resize_scale: 0.5
  hold_low_inlier_passes: true   # a pass whose flow solve fails the inlier check ...
  held_pass_takes_mlp: true      # ... takes the network's direct pose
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
