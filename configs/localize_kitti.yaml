# `lhmap localize` on real KITTI frames (docs/real_frames.md): configs/localize.yaml's settings with
# the model fine-tuned on real frames, for a start within the protocol's +-2 m / +-10 deg
# (configs/eval/kitti.yaml and the KITTI-00 configs include these settings and measure them). From
# a close start (a tracking prior within about +-0.3 m / +-1.5 deg) use
# configs/localize_kitti_tracking.yaml instead.
localizer:
  mode: hybrid
  passes: 3
  models: [models/posenet_kitti.ckpt]
  resize_scale: 0.5
  # A pass whose flow solve fails the inlier check takes the network's direct pose instead of the
  # solve's: on real frames the fine-tuned network's pose is good to about 1 m and 1 deg, its flow
  # agrees with a pose on a quarter of the frames (docs/real_frames.md; chosen on the raw drive's
  # validation block: 0.81 m against 1.81 m keeping the start and 1.08 m with min_inlier_ratio 0.1).
  hold_low_inlier_passes: true
  held_pass_takes_mlp: true
  # The solve's covariance times this is what the result reports: on real frames the flow's errors
  # are correlated across the image far more than in simulation. Chosen on the raw drive's
  # validation block (seeds 1-9, 135 runs, the 30 flagged; docs/training.md, "The covariance's
  # scale") so that the flagged frames' median NEES is about the consistent 5.35: 5.32 (with the
  # ground step's tilt tolerance below; 4.54 with 2800, 4.89 with 2300, 5.49 with 1900).
  covariance_scale: 2000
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
  # A run whose scan finds the shortest flow at -2 or +2 m is not flagged successful (status
  # forward_search_at_end; its estimate is kept): the minimum may lie beyond the range. On the
  # validation block from +-2 m the flagged runs beyond 1 m went from 2 of 35 to 1 of 30 (seeds
  # 1-9, where it was chosen) and from 3 of 68 to 1 of 57 (seeds 10-27; docs/training.md, "The
  # forward search's range end and the flag").
  unflag_at_range_end: true
# The road below the camera (docs/localizer.md, "The ground step"): after the last pass the
# estimate's height, pitch and roll are set from the road plane in the map below it. The rig's
# values are the raw drive's camera 2 (2011_09_26), measured by `lhmap calibrate-ground` on frames
# 0-35 (the training block) of its refined poses and LHMap; after the last pass only, as chosen on
# the validation block (docs/training.md, "The ground step"). For another rig or calibration day
# run calibrate-ground on a sequence of it with known poses (for KITTI-00: sequence 01 or 02, same
# day) and use its values.
ground:
  enabled: true
  after_every_pass: false
  camera_up: [-0.019683, -0.999806, -0.001145]
  height_m: 1.6803
  sigma_height_m: 0.0043
  sigma_tilt_deg: 0.192
  tilt_tolerance_deg: 0.192       # the tilt spread as well: a solve's tilt within it is kept
network:
  preset: cpu
torch:
  num_threads: 2
