# The localizer (docs/localizer.md): 3 passes of crop + project the LHMap at the estimate, PoseNet
# (MLP pose, per-pixel flow and heat), Ceres on the flow correspondences with the MLP pose as prior.
localizer:
  mode: hybrid            # mlp | ceres | hybrid
  passes: 3
  first_solver_pass: 2    # pass 1 takes the MLP pose alone (its flow's reach is 48 px)
  models: [models/posenet_cpu.ckpt]   # one shared by all passes, or one per pass
  resize_scale: 0.5       # as in training (cpu preset)
  prior_sigma_t_m: 0.3    # the MLP pose as prior, per axis
  prior_sigma_r_deg: 1.0
  use_heat: true
  max_flow_px: 80
  max_correspondences: 4000   # evenly thinned beyond this (0: all)
  min_projected_points: 100
  max_pass_step_m: 5.0
  min_inlier_ratio: 0.05   # inliers within refiner.loss_scale_px (docs/localizer.md)
network:
  preset: cpu             # flow_decoder: match with match_refine_displacement: 3 (the shipped model's)
torch:
  num_threads: 2
  device: cpu
