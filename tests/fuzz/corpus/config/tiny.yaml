# Tiny simulated sequence for the tests: a few frames, half-size images, a small city.
sim:
  sequences: ["00"]
  seeds: [1]
  frames: [5]
  world:
    roads_x: 3
    roads_y: 3
    block_min_m: 60
    block_max_m: 80
  camera:
    width: 620
    height: 188
    fx: 359.428
    fy: 359.428
    cx: 303.3464
    cy: 92.35785
