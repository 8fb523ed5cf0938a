# `lhmap localize` on real KITTI frames from a tracking prior (docs/real_frames.md): a start within
# about +-0.3 m / +-1.5 deg, as a SLAM back-end's prediction gives it. configs/eval/kitti_tracking.yaml
# includes these settings and measures them: the model fine-tuned on real frames and again on a
# tracking prior's range (models/posenet_kitti_tracking.ckpt), no forward search; a pass keeps
# its start's position along the camera's forward axis; a pass whose flow solve fails the inlier
# check moves its camera centre only half its solve's way across that axis (the network's direct
# pose is good to ~0.35 m there, worse than such a start) and turns halfway to the network's
# orientation (~1.0 deg off, better than such a start). For the protocol's
# +-2 m / +-10 deg use configs/localize_kitti.yaml.
localizer:
  mode: hybrid
  passes: 3
  # posenet_kitti.ckpt fine-tuned again on +-0.3 m / +-1.5 deg starts alone (docs/training.md, "The
  # real-frame model for a tracking prior"): pass 3 0.209 -> 0.201 m (not measurable), 0.41 ->
  # 0.38 deg, 41 -> 60 of 135 runs flagged successful, none beyond 1 m.
  models: [models/posenet_kitti_tracking.ckpt]
  resize_scale: 0.5
  hold_low_inlier_passes: true
  held_pass_takes_mlp: false
  # Chosen on the raw drive's validation block (9 seeds, 135 runs; docs/training.md, "A held pass's
  # orientation from the network"): pass 3 1.31 -> 0.74 deg, the translation unchanged (0.295 ->
  # 0.301 m, interval of the difference [-0.014, +0.019] m).
  held_pass_mlp_share_t: 0.0
  # The network's orientation is ~1.0 deg off on real frames: for a prior whose orientation is
  # better than that (e.g. within +-0.5 deg per axis, where 0 was measured better), set it to 0.
  held_pass_mlp_share_r: 0.5
  # A pass that takes its flow solve keeps its start's position along the camera's forward axis
  # (and moves across it and turns as the solve does): from such a start the solve's forward move
  # makes the estimate worse on real frames (on the raw drive's validation block its accepted
  # solves ended a median 0.34 m behind the truth, from unbiased starts). Chosen on that block
  # (9 seeds, 135 runs; docs/training.md, "A solve's move along the forward axis"): pass 3 0.273 ->
  # 0.227 m, interval of the difference [-0.061, -0.021] m (0.5: 0.240 m). From +-1 m and beyond
  # the solve's forward is the better one: leave it at 1 there.
  solve_forward_share: 0.0
  # A held pass also moves its camera centre half of its solve's move across the forward axis:
  # a solve that fails the inlier check still places the camera across the road better than
  # such a start. Chosen on the same block (docs/training.md, "A solve's move along the forward
  # axis"): pass 3 0.227 -> 0.200 m, interval [-0.045, -0.013] m (0.25: 0.205 m, 0.75: 0.216 m,
  # 1: 0.212 m).
  held_pass_solve_share_across: 0.5
  # The prior's own bound: +-0.3 m per axis is at most sqrt(3) x 0.3 = 0.52 m from the truth, so an
  # estimate further than that from the prior is one the prior rules out, and is not flagged
  # successful (set from the protocol's bound, not tuned). Set it to your prior's.
  flag_max_distance_from_prior_m: 0.52
  # The solve's covariance times this is what the result reports (along the forward axis, where
  # the pass keeps its start, prior_sigma_t_m stands for the start's spread). Chosen on the raw
  # drive's validation block (9 seeds, 135 runs, the 60 flagged; docs/training.md, "The
  # covariance's scale") so that the flagged frames' median NEES is about the consistent 5.35:
  # 5.37 (5.59 with 1200, 5.49 with 1250, 5.41 with 1300).
  covariance_scale: 1350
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
