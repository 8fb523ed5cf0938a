crop: {x_min_m: -5, x_max_m: 50}
projection:
  occlusion_filter: false
