# The README's main job: the paper's protocol on the simulated demo test sequence
# (configs/sim/demo.yaml, never trained on) with the shipped model. Paths as scripts/demo.sh
# writes them. The localizer's settings are configs/localize.yaml's, what `lhmap localize` runs.
include: ../localize.yaml
eval:
  dataset: out/demo/dataset
  sequence: "00"
  map: out/demo/demo.lhmap            # random LHMap, 1500 points per frame
  full_map: out/demo/map.pcd          # hybrid on the full voxel map too, every 4th frame
  full_map_frame_step: 4
  # The shipped initial poses (seed 1, +-2 m / +-10 deg, iteration 1 of the protocol), so that the
  # README's table is reproduced to its digits; remove this key to draw from seed/max_t_m/max_r_deg.
  perturbations: configs/eval/demo_perturbations.csv
  seed: 1
  max_t_m: 2.0
  max_r_deg: 10.0
  modes: [hybrid, mlp]
  overlays: 3
  report: markdown
  out_dir: out/demo/eval
