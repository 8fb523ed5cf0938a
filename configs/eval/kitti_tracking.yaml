# The localizer on real KITTI frames from a tracking prior (docs/real_frames.md): a start within
# about +-0.3 m / +-1.5 deg, as a SLAM back-end's prediction gives it. As configs/eval/kitti.yaml,
# except that a pass whose flow solve fails the inlier check keeps its start instead of taking the
# network's direct pose: that pose is good to about 1 m on real frames, worse than such a start.
# scripts/real_drive.sh runs it on the raw drive's validation block.
eval:
  dataset: ../shared/data/kitti-raw-0009
  sequence: "90"
  poses: out/real/poses_refined.txt
  map: out/real/map.lhmap
  first_frame: 36                     # the validation block (frames 0-35 trained the model)
  seed: 1
  max_t_m: 0.3
  max_r_deg: 1.5
  modes: [hybrid]
  overlays: 3
  report: markdown
  out_dir: out/real/eval_tracking
localizer:
  mode: hybrid
  passes: 3
  models: [models/posenet_kitti.ckpt]
  resize_scale: 0.5
  hold_low_inlier_passes: true
  held_pass_takes_mlp: false
  # The prior's own bound: +-0.3 m per axis is at most sqrt(3) x 0.3 = 0.52 m from the truth, so an
  # estimate further than that from the prior is one the prior rules out, and is not flagged
  # successful (set from the protocol's bound, not tuned).
  flag_max_distance_from_prior_m: 0.52
network:
  preset: cpu
torch:
  num_threads: 2
