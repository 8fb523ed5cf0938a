# Training sequences 03, 05-09 and a test sequence 00, each its own world (layout, textures, sun),
# as KITTI's sequences differ.
sim:
  sequences: ["03", "05", "06", "07", "08", "09", "00"]
  seeds: [3, 5, 6, 7, 8, 9, 100]
  frames: [800, 1000, 1000, 1000, 1000, 1000, 1000]
  world:
    moving_cars: 6
