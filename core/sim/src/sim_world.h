// The simulator's procedural world (private to lhmap::sim): triangle meshes with a material per
// object, the road grid, terrain, moving cars, and the surface model shared by camera and LiDAR.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "lhmap/sim/sim_options.h"

namespace lhmap::sim {

constexpr float kPi = 3.14159265358979f;
inline Eigen::Vector3f Rgb(float r, float g, float b) { return {r, g, b}; }
inline float Fract(float x) { return x - std::floor(x); }

enum class Material : uint8_t {
  kGround,  // asphalt with lane markings on roads, grass and dirt elsewhere (decided by position)
  kSidewalk,
  kFacade,
  kTrunk,
  kFoliage,
  kPole,
  kSign,
  kCarBody,
  kCarGlass,
  kWall,
  kFence,
};

/// One object of the world; triangles point to it.
struct Object {
  Material material = Material::kGround;
  Eigen::Vector3f color{0.5f, 0.5f, 0.5f};  // base albedo
  // Facades: window grid and the ground level the floors count from.
  float base_z = 0.0f;
  float floor_height = 3.2f;
  float window_width = 1.4f;
  float window_height = 1.5f;
  float window_spacing = 3.5f;
  float door_spacing = 12.0f;
  Eigen::Vector3f roof_color{0.3f, 0.3f, 0.3f};
};

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<uint32_t> triangle_object;

  /// Axis-aligned box rotated by `yaw` about its vertical axis through `center`.
  void AddBox(const Eigen::Vector3f& center, const Eigen::Vector3f& size, float yaw,
              uint32_t object);
  /// Vertical prism with `sides` faces (poles, trunks).
  void AddPrism(const Eigen::Vector3f& base, float radius, float height, int sides,
                uint32_t object);
  /// Irregular blob (tree crown, bush): a subdivided icosahedron with noisy radius.
  void AddBlob(const Eigen::Vector3f& center, const Eigen::Vector3f& radii, float irregularity,
               std::mt19937_64& rng, uint32_t object);
  void Append(const Mesh& other);
};

struct MovingCar {
  bool along_x = true;     // drives along a road parallel to the x axis
  double road_coordinate;  // the road's y (or x) centre line
  double lane_offset;      // from the centre line
  double start;            // position along the road at t = 0
  double speed_mps;        // signed
  uint32_t object;
};

struct SurfaceSample {
  Eigen::Vector3f albedo;
  float reflectance;  // LiDAR intensity in [0, 1]
  float dropout;      // probability that a LiDAR return is lost
  float range_noise_scale;
  bool glass;
};

struct World {
  SimWorldOptions options;
  uint64_t seed = 0;
  Mesh static_mesh;
  std::vector<Object> objects;
  std::vector<double> road_x, road_y;  // road centre lines; the outermost ones bound the world
  double min_x = 0, max_x = 0, min_y = 0, max_y = 0;
  double terrain_phase[4] = {0, 0, 0, 0};
  Eigen::Vector3f sun_direction{0, 0, 1};  // towards the sun
  std::vector<MovingCar> moving_cars;

  double TerrainHeight(double x, double y) const;
  /// Index of the road whose asphalt contains coordinate c, or -1.
  int RoadAt(const std::vector<double>& roads, double c) const;
  /// The moving cars' mesh at time t.
  Mesh MovingCarsMesh(double t) const;
  /// What the surface of `object` is at world point p with normal n.
  SurfaceSample Surface(uint32_t object, const Eigen::Vector3f& p, const Eigen::Vector3f& n) const;
};

/// Builds the world of `seed`. Deterministic: the same options and seed give the same world.
World GenerateWorld(const SimWorldOptions& options, const SimRenderOptions& render, uint64_t seed);

/// Counter-based random numbers for per-pixel and per-ray noise (deterministic under threading).
uint64_t Hash64(uint64_t a, uint64_t b = 0, uint64_t c = 0, uint64_t d = 0);
inline double HashUniform(uint64_t h) { return (h >> 11) * (1.0 / 9007199254740992.0); }
double HashGaussian(uint64_t h);
/// Smooth value noise in [0, 1].
float ValueNoise(const Eigen::Vector3f& p, uint64_t seed);

}  // namespace lhmap::sim
