# `lhmap localize` on real KITTI frames (docs/real_frames.md): configs/localize.yaml's settings with
# the model fine-tuned on real frames and the localizer settings of configs/eval/kitti.yaml, for a
# start within the protocol's +-2 m / +-10 deg. From a close start (a tracking prior within about
# +-0.3 m / +-1.5 deg) add --set localizer.held_pass_takes_mlp=false (configs/eval/kitti_tracking.yaml).
localizer:
  mode: hybrid
  passes: 3
  models: [models/posenet_kitti.ckpt]
  resize_scale: 0.5
  hold_low_inlier_passes: true   # a pass whose flow solve fails the inlier check ...
  held_pass_takes_mlp: true      # ... takes the network's direct pose
network:
  preset: cpu
torch:
  num_threads: 2
