#include "lhmap/sim/sim_options.h"

#include <stdexcept>

#include "lhmap/core/config.h"
#include "lhmap/sim/simulator.h"

namespace lhmap {

void SimWorldOptions::Check() const {
  CheckInRange("roads_x", roads_x, 2, 50);
  CheckInRange("roads_y", roads_y, 2, 50);
  CheckInRange("block_min_m", block_min_m, 25, 1000);
  CheckInRange("block_max_m", block_max_m, block_min_m, 1000);
  CheckInRange("road_width_m", road_width_m, 9, 40);
  CheckInRange("sidewalk_width_m", sidewalk_width_m, 0.5, 10);
  CheckInRange("curb_height_m", curb_height_m, 0.0, 0.5);
  CheckInRange("terrain_amplitude_m", terrain_amplitude_m, 0.0, 20.0);
  CheckInRange("terrain_wavelength_m", terrain_wavelength_m, 50.0, 1e5);
  CheckInRange("building_probability", building_probability, 0.0, 1.0);
  CheckInRange("building_height_min_m", building_height_min_m, 2.0, 300.0);
  CheckInRange("building_height_max_m", building_height_max_m, building_height_min_m, 300.0);
  CheckInRange("tree_spacing_m", tree_spacing_m, 3.0, 1000.0);
  CheckInRange("parked_car_probability", parked_car_probability, 0.0, 1.0);
  CheckInRange("moving_cars", moving_cars, 0, 1000);
}

void SimCameraOptions::Check() const {
  CheckInRange("width", width, 16, 8192);
  CheckInRange("height", height, 16, 8192);
  CheckPositive("fx", fx);
  CheckPositive("fy", fy);
  CheckInRange("cx", cx, 0, width);
  CheckInRange("cy", cy, 0, height);
  if (cam2_offset_m.size() != 3) throw std::invalid_argument("cam2_offset_m must have 3 numbers");
  if (cam3_offset_m.size() != 3) throw std::invalid_argument("cam3_offset_m must have 3 numbers");
  if (tr.size() != 12) throw std::invalid_argument("tr must have 12 numbers (3x4 row-major)");
  Matrix3x4d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = tr[4 * r + c];
  if (std::abs(m.leftCols<3>().determinant() - 1.0) > 1e-3) {
    throw std::invalid_argument("tr must be a rigid transform (its 3x3 part a rotation)");
  }
  CheckInRange("baseline_m", baseline_m, 0.0, 10.0);
  CheckInRange("velodyne_height_m", velodyne_height_m, 0.5, 5.0);
}

void SimLidarOptions::Check() const {
  CheckInRange("beams", beams, 2, 256);
  CheckInRange("elevation_max_deg", elevation_max_deg, -89, 89);
  CheckInRange("elevation_min_deg", elevation_min_deg, -89, elevation_max_deg);
  CheckInRange("azimuth_steps", azimuth_steps, 8, 20000);
  CheckInRange("max_range_m", max_range_m, 1.0, 1000.0);
  CheckInRange("min_range_m", min_range_m, 0.0, max_range_m);
  CheckInRange("range_noise_m", range_noise_m, 0.0, 1.0);
  CheckInRange("dropout", dropout, 0.0, 1.0);
  CheckInRange("reflectance_noise", reflectance_noise, 0.0, 1.0);
}

void SimRenderOptions::Check() const {
  if (sun_elevation_deg >= 0) CheckInRange("sun_elevation_deg", sun_elevation_deg, 0, 90);
  CheckInRange("sun_intensity", sun_intensity, 0, 100);
  CheckInRange("sky_intensity", sky_intensity, 0, 100);
  CheckPositive("exposure", exposure);
  CheckInRange("noise_sigma", noise_sigma, 0, 100);
  CheckInRange("vignetting", vignetting, 0, 1);
  CheckInRange("blur_sigma_px", blur_sigma_px, 0, 20);
  CheckInRange("threads", threads, 1, 256);
}

void SimTrajectoryOptions::Check() const {
  CheckPositive("speed_min_mps", speed_min_mps);
  CheckInRange("speed_max_mps", speed_max_mps, speed_min_mps, 60);
  CheckPositive("lateral_accel_mps2", lateral_accel_mps2);
  CheckInRange("turn_radius_m", turn_radius_m, 3, 50);
  CheckInRange("frame_rate_hz", frame_rate_hz, 0.1, 1000);
}

void SimOptions::Check() const {
  if (sequences.empty()) throw std::invalid_argument("sequences must name at least one sequence");
  if (seeds.size() != sequences.size() || frames.size() != sequences.size()) {
    throw std::invalid_argument("sequences, seeds and frames must have the same length, got " +
                                std::to_string(sequences.size()) + ", " +
                                std::to_string(seeds.size()) + " and " +
                                std::to_string(frames.size()));
  }
  for (const auto& s : sequences) {
    if (s.empty() || s.find_first_of("/\\. ") != std::string::npos) {
      throw std::invalid_argument("sequences: '" + s + "' is not a valid folder name");
    }
  }
  for (int f : frames) CheckInRange("frames", f, 1, 1e6);
  world.Check();
  camera.Check();
  lidar.Check();
  render.Check();
  trajectory.Check();
}

void LoadSimOptions(Config& config, SimOptions* options) {
  SimOptions o = *options;
  config.Load("sim.world", &o.world);
  config.Load("sim.camera", &o.camera);
  config.Load("sim.lidar", &o.lidar);
  config.Load("sim.render", &o.render);
  config.Load("sim.trajectory", &o.trajectory);
  config.Load("sim", &o);  // checks the whole, sub-sections included
  *options = o;
}

void StoreSimOptions(const SimOptions& options, Config* config) {
  config->Store("sim", options);
  config->Store("sim.world", options.world);
  config->Store("sim.camera", options.camera);
  config->Store("sim.lidar", options.lidar);
  config->Store("sim.render", options.render);
  config->Store("sim.trajectory", options.trajectory);
}

}  // namespace lhmap
