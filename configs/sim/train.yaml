# The shipped model's training data (docs/training.md): four training sequences and a small
# validation sequence, each its own world (layout, textures, sun), as KITTI's sequences differ.
# The test sequence is the demo's (configs/sim/demo.yaml, sequence 00, seed 100): never trained on.
sim:
  sequences: ["03", "05", "06", "07", "04"]
  seeds: [3, 5, 6, 7, 4]
  frames: [300, 300, 300, 300, 60]
  world:
    moving_cars: 6
