# The README's main job: one KITTI-00-like test sequence (full 1241x376 camera 2, HDL-64E).
sim:
  sequences: ["00"]
  seeds: [100]
  frames: [200]
  world:
    moving_cars: 6
