# The localizer on real KITTI frames (docs/real_frames.md): the paper's protocol on a KITTI-format
# sequence with the model fine-tuned on real frames (models/posenet_kitti.ckpt, docs/training.md).
# scripts/real_drive.sh runs it on the raw drive in ../shared/data/kitti-raw-0009 (sequence 90,
# poses refined by `lhmap refine-poses`), on its validation block (frames 36-50; frames 0-35
# trained the model); for KITTI-00 set eval.dataset, eval.sequence, eval.map, eval.first_frame=0
# (and eval.poses for other ground truth). From a tracking prior: configs/eval/kitti_tracking.yaml.
# The localizer's settings, the forward search and the ground step with their reasons are
# configs/localize_kitti.yaml's, what `lhmap localize` runs on real frames.
include: ../localize_kitti.yaml
eval:
  dataset: ../shared/data/kitti-raw-0009
  sequence: "90"
  poses: out/real/poses_refined.txt   # the refined poses ("": the dataset's poses/XX.txt)
  map: out/real/map.lhmap             # random LHMap of the map built from those poses
  first_frame: 36                     # the validation block
  seed: 1
  max_t_m: 2.0                        # iteration 1 of the protocol
  max_r_deg: 10.0
  modes: [hybrid, mlp]
  overlays: 3
  report: markdown
  out_dir: out/real/eval
