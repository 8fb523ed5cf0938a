# The localizer (docs/localizer.md): 3 passes of crop + project the LHMap at the estimate, PoseNet
# (MLP pose, per-pixel flow and heat), Ceres on the flow correspondences with the MLP pose as prior;
# then the last estimate aligned to the image's edges.
localizer:
  mode: hybrid            # mlp | ceres | hybrid
  passes: 3
  first_solver_pass: 1    # every pass solves (2: pass 1 takes the MLP pose alone)
  models: [models/posenet_cpu.ckpt]   # one shared by all passes, or one per pass
  match_displacement: []  # the 1/8 level's reach per pass (empty: the network's, 6 cells)
  coarse_passes: 1        # pass 1 starts its flow at the 1/16 level (reach 96 + 48 + 12 px)
  unrefined_passes: 1     # pass 1's flow without the 1/4 level (less work; chosen on val04 for
                          # this model: docs/training.md; 0 on real frames, configs/localize_kitti.yaml)
  two_hypotheses: true    # pass 2 also runs from pass 1's MLP pose; the larger inlier ratio wins
  two_hypotheses_min_distance_m: 1.5   # ... when pass 1's solve lies further than this from it
  resize_scale: 0.5       # as in training (cpu preset)
  prior_sigma_t_m: 0.3    # the MLP pose as prior, per axis
  prior_sigma_r_deg: 1.0
  covariance_scale: 20.0  # the reported covariance: the solve's times this (its flow errors are
                          # correlated; chosen on val04: docs/training.md, "The covariance's scale")
  use_heat: true
  max_flow_px: 200
  max_correspondences: 4000   # evenly thinned beyond this (0: all)
  min_projected_points: 100
  max_pass_step_m: 5.0
  min_inlier_ratio: 0.05   # inliers within refiner.loss_scale_px (docs/localizer.md)
# After the last pass's solve: the estimate aligned to the camera image's edges (docs/solver.md,
# "Edge alignment"; every key: lhmap localize --print-config).
edge_alignment:
  enabled: true
  canny_low: 15.0         # the image's edges: Canny's hysteresis thresholds
  canny_high: 45.0
  truncate_px: 5.0        # the edge distance field's cap: the basin
  blur_sigmas_px: [1.0]   # one solve per entry
  pixel_sigma_px: 5.0     # against the solve's pose as a prior, shaped by the solve's covariance
  prior_from_covariance: true   # (scaled to 0.3 m per axis; false: 0.3 m, 1 deg per axis)
  intensity_step: 0.15    # LiDAR intensity step across which a pair of neighbours gives an
  pair_reach_u_px: 3      # edge point (their midpoint), the partner searched up to 3 px across
  pair_reach_v_px: 6      # and 6 px up and down (KITTI's beams lie ~5 px apart)
  max_points: 2000
  min_contrast: 0.1       # the gate: keeps the start unless the image's edges single out the
                          # aligned pose over the same pose turned by 3 px each way
network:
  preset: cpu             # flow_decoder: match with match_refine_displacement: 3 and
                          # match_coarse_displacement: 6 (the shipped model's)
torch:
  num_threads: 2
  device: cpu
