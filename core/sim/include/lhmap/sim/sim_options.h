// Options of the KITTI-format driving simulator (`lhmap simulate`, docs/simulator.md). Config
// sections: sim, sim.world, sim.camera, sim.lidar, sim.render, sim.trajectory.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace lhmap {

/// Procedural city: a grid of roads with varied block sizes, buildings, parks and street furniture.
struct SimWorldOptions {
  int roads_x = 5;            // north-south roads
  int roads_y = 5;            // east-west roads
  double block_min_m = 70.0;  // block size range (between road edges)
  double block_max_m = 120.0;
  double road_width_m = 13.0;  // 2 lanes of 3.5 m plus 2 parking strips of 3 m
  double sidewalk_width_m = 3.0;
  double curb_height_m = 0.15;
  double terrain_amplitude_m = 2.0;  // gentle hills: the vehicle's pitch follows them
  double terrain_wavelength_m = 350.0;
  double building_probability = 0.75;  // a block is built up (else a park)
  double building_height_min_m = 6.0;
  double building_height_max_m = 35.0;
  double tree_spacing_m = 14.0;          // street trees along sidewalks (on average)
  double parked_car_probability = 0.35;  // per 7 m of curb
  int moving_cars = 0;                   // cars driving other roads, present in their frame only

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("roads_x", roads_x);
    v("roads_y", roads_y);
    v("block_min_m", block_min_m);
    v("block_max_m", block_max_m);
    v("road_width_m", road_width_m);
    v("sidewalk_width_m", sidewalk_width_m);
    v("curb_height_m", curb_height_m);
    v("terrain_amplitude_m", terrain_amplitude_m);
    v("terrain_wavelength_m", terrain_wavelength_m);
    v("building_probability", building_probability);
    v("building_height_min_m", building_height_min_m);
    v("building_height_max_m", building_height_max_m);
    v("tree_spacing_m", tree_spacing_m);
    v("parked_car_probability", parked_car_probability);
    v("moving_cars", moving_cars);
  }
  void Check() const;
};

/// Camera 2 and the stereo rig as in KITTI's calib.txt; defaults are sequence 00's.
struct SimCameraOptions {
  int width = 1241;
  int height = 376;
  double fx = 718.856, fy = 718.856, cx = 607.1928, cy = 185.2157;
  // cam2_from_cam0 and cam3_from_cam0 offsets (metres), sequence 00's K^-1 P[:, 3].
  std::vector<double> cam2_offset_m = {0.059938577872451784, -0.0011311859112919694, 0.003779761};
  std::vector<double> cam3_offset_m = {-0.47335235868999076, 0.0020291713682914245, 0.004915215};
  double baseline_m = 0.5371657188644179;  // camera 1 (P1[0,3] = -fx * baseline)
  // Tr = cam0_from_velo, 3x4 row-major, sequence 00's.
  std::vector<double> tr = {4.276802385584e-04,  -9.999672484946e-01, -8.084491683471e-03,
                            -1.198459927713e-02, -7.210626507497e-03, 8.081198471645e-03,
                            -9.999413164504e-01, -5.403984729748e-02, 9.999738645903e-01,
                            4.859485810390e-04,  -7.206933692422e-03, -2.921968648686e-01};
  double velodyne_height_m = 1.73;  // above the ground under the vehicle

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("width", width);
    v("height", height);
    v("fx", fx);
    v("fy", fy);
    v("cx", cx);
    v("cy", cy);
    v("cam2_offset_m", cam2_offset_m);
    v("cam3_offset_m", cam3_offset_m);
    v("baseline_m", baseline_m);
    v("tr", tr);
    v("velodyne_height_m", velodyne_height_m);
  }
  void Check() const;
};

/// A Velodyne HDL-64E-like scanner.
struct SimLidarOptions {
  int beams = 64;
  double elevation_max_deg = 2.0;
  double elevation_min_deg = -24.8;
  int azimuth_steps = 1900;  // per revolution: 64 x 1900 rays, ~120k returns in a city
  double max_range_m = 120.0;
  double min_range_m = 2.5;
  double range_noise_m = 0.02;  // Gaussian, per return
  double dropout = 0.03;        // random loss of returns (materials add their own)
  double reflectance_noise = 0.03;
  // Each ray cast from where the sensor is at its own time in the sweep (clockwise from behind,
  // facing forward at the frame's time, as KITTI's raw scans: lhmap/mapping/deskew.h) instead of
  // the whole scan at one instant; such scans need map.deskew.
  bool sweep_motion = false;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("beams", beams);
    v("elevation_max_deg", elevation_max_deg);
    v("elevation_min_deg", elevation_min_deg);
    v("azimuth_steps", azimuth_steps);
    v("max_range_m", max_range_m);
    v("min_range_m", min_range_m);
    v("range_noise_m", range_noise_m);
    v("dropout", dropout);
    v("reflectance_noise", reflectance_noise);
    v("sweep_motion", sweep_motion);
  }
  void Check() const;
};

/// How the image is made from the world: materials, sun, sky, exposure, sensor.
struct SimRenderOptions {
  double sun_elevation_deg = -1.0;  // < 0: drawn per sequence from [25, 65]
  double sun_azimuth_deg = -1.0;    // < 0: drawn per sequence
  double sun_intensity = 1.0;
  double sky_intensity = 0.35;  // ambient light from the sky hemisphere
  double exposure = 1.0;
  double noise_sigma = 2.0;    // sensor noise, 8-bit levels
  double vignetting = 0.0;     // 0: none, 1: strong cos^4 falloff
  double blur_sigma_px = 0.0;  // optional Gaussian blur
  int threads = 2;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("sun_elevation_deg", sun_elevation_deg);
    v("sun_azimuth_deg", sun_azimuth_deg);
    v("sun_intensity", sun_intensity);
    v("sky_intensity", sky_intensity);
    v("exposure", exposure);
    v("noise_sigma", noise_sigma);
    v("vignetting", vignetting);
    v("blur_sigma_px", blur_sigma_px);
    v("threads", threads);
  }
  void Check() const;
};

struct SimTrajectoryOptions {
  double speed_min_mps = 5.0;
  double speed_max_mps = 15.0;
  double lateral_accel_mps2 = 2.5;  // slows the vehicle down in turns
  double turn_radius_m = 9.0;
  double frame_rate_hz = 10.0;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("speed_min_mps", speed_min_mps);
    v("speed_max_mps", speed_max_mps);
    v("lateral_accel_mps2", lateral_accel_mps2);
    v("turn_radius_m", turn_radius_m);
    v("frame_rate_hz", frame_rate_hz);
  }
  void Check() const;
};

/// Which sequences to write: parallel lists, one entry per sequence. Each seed gives its own world
/// (layout, textures, sun).
struct SimOptions {
  std::vector<std::string> sequences = {"00"};
  std::vector<int> seeds = {1};
  std::vector<int> frames = {100};
  // Also write poses/kitti-XX.csv, the ground truth as CMRNet's LiDAR-SLAM CSV (map_from_velo
  // rows): a stand-in for data/kitti00's files (docs/kitti00.md).
  bool cmrnet_poses = false;
  SimWorldOptions world;
  SimCameraOptions camera;
  SimLidarOptions lidar;
  SimRenderOptions render;
  SimTrajectoryOptions trajectory;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("sequences", sequences);
    v("seeds", seeds);
    v("frames", frames);
    v("cmrnet_poses", cmrnet_poses);
  }
  void Check() const;
};

class Config;
/// Loads every sim section of `config` into `options` (throws ConfigError).
void LoadSimOptions(Config& config, SimOptions* options);
/// Stores every sim section (for --print-config and reproducibility files).
void StoreSimOptions(const SimOptions& options, Config* config);

}  // namespace lhmap
