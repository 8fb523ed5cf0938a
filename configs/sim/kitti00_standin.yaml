# The simulated stand-in of docs/kitti00.md: KITTI odometry's sequence names (00 to test on, 03 and
# 05-09 to train on), each its own world, with CMRNet-format pose files (poses/kitti-XX.csv) beside
# the KITTI ones, so that every command of the KITTI-00 recipe runs on it unchanged. Sequence 00
# has 600 frames (the shipped fixed perturbations' first 600 rows apply; KITTI-00 has 4541), the
# others 20 each. Seeds unlike every other config's.
sim:
  sequences: ["00", "03", "05", "06", "07", "08", "09"]
  seeds: [200, 203, 205, 206, 207, 208, 209]
  frames: [600, 20, 20, 20, 20, 20, 20]
  cmrnet_poses: true
  world:
    moving_cars: 6
