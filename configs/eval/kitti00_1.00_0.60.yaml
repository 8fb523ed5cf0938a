# KITTI-00 from the published fixed perturbations test_RT_seq00_1.00_0.60.csv
# (+-1 deg, +-0.6 m: the protocol's iteration 3); otherwise as configs/eval/kitti00.yaml (docs/kitti00.md).
include: kitti00.yaml
eval:
  perturbations: data/kitti00/test_RT_seq00_1.00_0.60.csv  # CMRNet's test_RT format, 4541 rows
  out_dir: out/kitti00/eval_1.00_0.60
localizer:
  # A held pass keeps its start's camera centre and turns halfway to the network's orientation, as
  # configs/eval/kitti_tracking.yaml. Chosen on the raw drive's validation block at the same
  # ranges (docs/training.md, "A held pass's orientation from the network"): 0.93 -> 0.74 deg after
  # pass 3 against taking the network's pose, the translation not measurably different (0.528 ->
  # 0.551 m, interval [-0.028, +0.062] m).
  held_pass_takes_mlp: false
  held_pass_mlp_share_r: 0.5
  # As configs/localize_kitti_tracking.yaml: a pass that takes its solve keeps its start's position
  # along the forward axis. Chosen on the raw drive's validation block at the same ranges (no
  # ground step, as here; docs/training.md, "A solve's move along the forward axis"): 0.551 ->
  # 0.503 m after pass 3, interval [-0.076, -0.002] m.
  solve_forward_share: 0.0
  # And a held pass moves half of its solve's way across that axis, as there: 0.503 -> 0.350 m, interval [-0.198, -0.105] m
  # after pass 3 on the same block at the same ranges (the share chosen on the tracking prior's).
  held_pass_solve_share_across: 0.5
  # The reported covariance: the solve's times this (configs/localize_kitti.yaml's 5000 is for
  # +-2 m with the ground step). Chosen on the raw drive's validation block at the same ranges
  # without the ground step (docs/training.md, "The covariance's scale"): the flagged runs'
  # median NEES 5.1 (2.5 with 5000, 4.0 with 2500).
  covariance_scale: 1500
forward_search:
  before_pass: 0   # from starts within ~1 m the search gains nothing (configs/localize_kitti.yaml)
