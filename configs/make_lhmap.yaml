# make-lhmap with the shipped LHMap network (models/lhmap_cpu.ckpt, configs/train/lhmap_cpu.yaml):
# the architecture its checkpoint was trained with.
#   lhmap make-lhmap --config configs/make_lhmap.yaml --model models/lhmap_cpu.ckpt ...
network:
  preset: cpu
  flow_decoder: match
  match_displacement: 6
  match_channels: 32
  match_refine_displacement: 3
  match_refine_channels: 16
  match_coarse_displacement: 6
  match_coarse_channels: 32
