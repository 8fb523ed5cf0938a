# KITTI-00 from the published fixed perturbations test_RT_seq00_0.50_0.30.csv
# (+-0.5 deg, +-0.3 m: a tracking-level range); otherwise as configs/eval/kitti00.yaml (docs/kitti00.md).
include: kitti00.yaml
eval:
  perturbations: data/kitti00/test_RT_seq00_0.50_0.30.csv  # CMRNet's test_RT format, 4541 rows
  out_dir: out/kitti00/eval_0.50_0.30
localizer:
  # A held pass keeps its start, which at this range is better than the network's pose (~0.35 m,
  # ~1 deg off on real frames). Chosen on the raw drive's validation block at the same ranges
  # (docs/training.md, "A held pass's orientation from the network"): 0.467 -> 0.306 m, 0.89 ->
  # 0.54 deg after pass 3 against taking the network's pose.
  held_pass_takes_mlp: false
  # As configs/localize_kitti_tracking.yaml: a pass that takes its solve keeps its start's position
  # along the forward axis. Chosen on the raw drive's validation block at the same ranges (no
  # ground step, as here; docs/training.md, "A solve's move along the forward axis"): 0.306 ->
  # 0.275 m after pass 3, interval [-0.061, -0.020] m.
  solve_forward_share: 0.0
  # And a held pass moves half of its solve's way across that axis, as there: 0.275 -> 0.207 m, interval [-0.082, -0.051] m
  # after pass 3 on the same block at the same ranges (the share chosen on the tracking prior's).
  held_pass_solve_share_across: 0.5
  # The reported covariance: the solve's times this (configs/localize_kitti.yaml's 5000 is for
  # +-2 m with the ground step). Chosen on the raw drive's validation block at the same ranges
  # without the ground step (docs/training.md, "The covariance's scale"): the flagged runs'
  # median NEES 5.2 (1.4 with 5000, 4.1 with 1300, 6.4 with 800).
  covariance_scale: 1000
forward_search:
  before_pass: 0   # from starts within ~1 m the search gains nothing (configs/localize_kitti.yaml)
