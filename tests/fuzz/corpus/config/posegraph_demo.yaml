# lhmap posegraph-demo: a drive with drifting odometry and intermittent lhmap relocalizations.
# Every key is optional; absent keys keep the defaults shown here. Override any with
#   lhmap posegraph-demo --config configs/posegraph_demo.yaml --set posegraph.key=value
posegraph:
  num_poses: 400                   # keyframes along a closed rectangular drive
  step_m: 1.0                      # distance between keyframes
  odometry_sigma_m: 0.02           # per-step translation noise
  odometry_sigma_deg: 0.1          # per-step rotation noise
  odometry_yaw_bias_deg: 0.05      # systematic yaw drift per step
  relocalization_every: 20         # a relocalization factor every N keyframes (0: none)
  relocalization_sigma_m: 0.2      # stated (and simulated) noise of a relocalization
  relocalization_sigma_deg: 1.0
  relocalization_outlier_rate: 0.05  # fraction of relocalizations 5-10 m off
  huber_scale: 3.0                 # robust loss of the factor, in sigmas (0: none)
  max_iterations: 100
  seed: 1
