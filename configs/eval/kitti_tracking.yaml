# The localizer on real KITTI frames from a tracking prior (docs/real_frames.md): a start within
# about +-0.3 m / +-1.5 deg, as a SLAM back-end's prediction gives it. As configs/eval/kitti.yaml,
# except that a pass whose flow solve fails the inlier check does not take the network's direct
# pose whole (the network's is ~0.35 m off from such a start, worse than the start): it moves its
# start's camera centre half its solve's way across the forward axis and turns halfway to the
# network's orientation (~1.0 deg off, better than the start's 1.5 deg); every pass keeps its
# start's position along the forward axis. No forward search (it makes a close start worse).
# scripts/real_drive.sh runs it on the raw drive's validation block. The localizer's settings and
# their reasons are configs/localize_kitti_tracking.yaml's.
include: ../localize_kitti_tracking.yaml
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
