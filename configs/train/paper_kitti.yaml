# The paper preset on real KITTI (docs/kitti00.md): LHMap-loc's training sequences 03 and 05-09
# with CMRNet's LiDAR-SLAM poses (data/kitti00), iteration 1's range (+-2 m, +-10 deg), 384x1280
# input at full resolution. Needs a CUDA build of LibTorch (docs/kitti00.md, "A GPU build"):
# torch.device auto picks the GPU when there is one. Each training sequence's map is built in
# memory from its scans and these poses. No validation sequence (the paper has none; 00 is the
# test): set train.val_sequence to a held-out sequence to choose stages on.
train:
  dataset: data/kitti/dataset
  train_sequences: ["03", "05", "06", "07", "08", "09"]
  train_poses: [data/kitti00/kitti-03.csv, data/kitti00/kitti-05.csv, data/kitti00/kitti-06.csv,
                data/kitti00/kitti-07.csv, data/kitti00/kitti-08.csv, data/kitti00/kitti-09.csv]
  val_sequence: ""
  batch_size: 12
  learning_rate: 1.0e-4
  epochs: 150
  out_dir: out/train/paper_kitti_iter1
network:
  preset: paper
loss:
  learned_weights: true
  flow_weight: 0.1
samples:
  resize_scale: 1.0
  max_t_m: 2.0
  max_r_deg: 10.0
torch:
  num_threads: 2
  device: auto
