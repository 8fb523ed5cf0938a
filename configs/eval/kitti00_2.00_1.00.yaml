# KITTI-00 from the published fixed perturbations test_RT_seq00_2.00_1.00.csv
# (+-2 deg, +-1 m: the protocol's iteration 2); otherwise as configs/eval/kitti00.yaml (docs/kitti00.md).
include: kitti00.yaml
eval:
  perturbations: data/kitti00/test_RT_seq00_2.00_1.00.csv  # CMRNet's test_RT format, 4541 rows
  out_dir: out/kitti00/eval_2.00_1.00
forward_search:
  before_pass: 0   # from starts within ~1 m the search gains nothing (configs/localize_kitti.yaml)
