# KITTI-00 from the published fixed perturbations test_RT_seq00_2.00_1.00.csv
# (+-2 deg, +-1 m: the protocol's iteration 2); otherwise as configs/eval/kitti00.yaml (docs/kitti00.md).
include: kitti00.yaml
eval:
  perturbations: data/kitti00/test_RT_seq00_2.00_1.00.csv  # CMRNet's test_RT format, 4541 rows
  out_dir: out/kitti00/eval_2.00_1.00
forward_search:
  before_pass: 0   # from starts within ~1 m the search gains nothing (configs/localize_kitti.yaml)
localizer:
  # These settings (no forward search, no ground step) on the raw drive's validation block from
  # +-1 m / +-2 deg (seeds 1-9, 32 flagged): median NEES 5.42 with 2100, 8.14 with 1400
  # (docs/training.md, "The covariance's scale").
  covariance_scale: 2100
