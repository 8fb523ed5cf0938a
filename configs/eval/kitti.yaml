# The localizer on real KITTI frames (docs/real_frames.md): the paper's protocol on a KITTI-format
# sequence with the shipped model. scripts/real_drive.sh runs it on the raw drive in
# ../shared/data/kitti-raw-0009 (sequence 90, poses refined by `lhmap refine-poses`); for
# KITTI-00 set eval.dataset, eval.sequence, eval.map (and eval.poses for other ground truth).
eval:
  dataset: ../shared/data/kitti-raw-0009
  sequence: "90"
  poses: out/real/poses_refined.txt   # the refined poses ("": the dataset's poses/XX.txt)
  map: out/real/map.lhmap             # random LHMap of the map built from those poses
  seed: 1
  max_t_m: 2.0                        # iteration 1 of the protocol
  max_r_deg: 10.0
  modes: [hybrid, mlp]
  overlays: 3
  report: markdown
  out_dir: out/real/eval
localizer:
  mode: hybrid
  passes: 3
  models: [models/posenet_cpu.ckpt]
  resize_scale: 0.5
  # A pass whose solve fails the inlier check keeps its start: on the real drive (its 51 frames,
  # the validation data for real frames) every final solve fails it, and without this the hybrid
  # ends 2.79 m off from a 1.58 m start; with it 1.47 m (docs/real_frames.md). min_inlier_ratio
  # 0.1 and 0.2 gave the same there; 0.05 is kept.
  hold_low_inlier_passes: true
network:
  preset: cpu
torch:
  num_threads: 2
