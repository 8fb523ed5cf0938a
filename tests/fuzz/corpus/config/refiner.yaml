# Options of the heat-weighted 3D-2D refinement (lhmap::RefinerOptions, docs/solver.md).
# Used by the localizer's config under the same section name; every key is optional.
refiner:
  loss: cauchy                 # none | huber | cauchy | soft_l1 | tukey
  loss_scale_px: 3.0           # robust loss scale and inlier threshold, pixels
  annealing_stages: 3          # robust scale shrinks from the median residual to loss_scale_px
  annealing_max_points: 1000   # correspondences used by the stages before the last
  weighting: normalized        # raw | normalized (mean 1) | top_k (k largest, weight 1)
  top_k: 2000
  prior_weight: 1.0            # multiplies the prior's information (0: no prior)
  pixel_sigma_px: 1.0          # pixel noise that whitens the reprojection residuals
  scale_covariance_by_residuals: false
  max_iterations: 50           # per annealing stage
  min_correspondences: 6
  num_threads: 1
  compute_covariance: true
