#include "sim_world.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>

namespace lhmap::sim {
uint64_t Hash64(uint64_t a, uint64_t b, uint64_t c, uint64_t d) {
  // splitmix64 over the combined words.
  uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull ^
               (c + 0x85157AF5ull) * 0x94D049BB133111EBull ^ (d + 0x2545F491ull);
  x ^= x >> 30;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 31;
  return x;
}

double HashGaussian(uint64_t h) {
  const double u1 = std::max(HashUniform(h), 1e-12);
  const double u2 = HashUniform(Hash64(h, 17));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

float ValueNoise(const Eigen::Vector3f& p, uint64_t seed) {
  const Eigen::Vector3f f(std::floor(p.x()), std::floor(p.y()), std::floor(p.z()));
  const Eigen::Vector3f t = p - f;
  const Eigen::Vector3f s = t.array() * t.array() * (3.0f - 2.0f * t.array());
  auto corner = [&](int dx, int dy, int dz) {
    return static_cast<float>(
        HashUniform(Hash64(seed, static_cast<int64_t>(f.x()) + dx, static_cast<int64_t>(f.y()) + dy,
                           static_cast<int64_t>(f.z()) + dz)));
  };
  const float x00 = corner(0, 0, 0) + s.x() * (corner(1, 0, 0) - corner(0, 0, 0));
  const float x10 = corner(0, 1, 0) + s.x() * (corner(1, 1, 0) - corner(0, 1, 0));
  const float x01 = corner(0, 0, 1) + s.x() * (corner(1, 0, 1) - corner(0, 0, 1));
  const float x11 = corner(0, 1, 1) + s.x() * (corner(1, 1, 1) - corner(0, 1, 1));
  const float y0 = x00 + s.y() * (x10 - x00);
  const float y1 = x01 + s.y() * (x11 - x01);
  return y0 + s.z() * (y1 - y0);
}

void Mesh::AddBox(const Eigen::Vector3f& center, const Eigen::Vector3f& size, float yaw,
                  uint32_t object) {
  const int base = static_cast<int>(vertices.size());
  const Eigen::Matrix3f r = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3f corner((i & 1 ? 0.5f : -0.5f) * size.x(),
                                 (i & 2 ? 0.5f : -0.5f) * size.y(),
                                 (i & 4 ? 0.5f : -0.5f) * size.z());
    vertices.push_back(center + r * corner);
  }
  // Faces as quads of corner indices (outward winding is irrelevant: normals are flipped to face
  // the ray when shading).
  const int quads[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                           {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& q : quads) {
    triangles.emplace_back(base + q[0], base + q[1], base + q[2]);
    triangles.emplace_back(base + q[0], base + q[2], base + q[3]);
    triangle_object.push_back(object);
    triangle_object.push_back(object);
  }
}

void Mesh::AddPrism(const Eigen::Vector3f& b, float radius, float height, int sides,
                    uint32_t object) {
  const int base = static_cast<int>(vertices.size());
  for (int i = 0; i < sides; ++i) {
    const float a = 2.0f * kPi * i / sides;
    vertices.emplace_back(b.x() + radius * std::cos(a), b.y() + radius * std::sin(a), b.z());
    vertices.emplace_back(b.x() + radius * std::cos(a), b.y() + radius * std::sin(a),
                          b.z() + height);
  }
  vertices.emplace_back(b.x(), b.y(), b.z() + height);
  const int top = base + 2 * sides;
  for (int i = 0; i < sides; ++i) {
    const int j = (i + 1) % sides;
    triangles.emplace_back(base + 2 * i, base + 2 * j, base + 2 * j + 1);
    triangles.emplace_back(base + 2 * i, base + 2 * j + 1, base + 2 * i + 1);
    triangles.emplace_back(base + 2 * i + 1, base + 2 * j + 1, top);
    for (int k = 0; k < 3; ++k) triangle_object.push_back(object);
  }
}

void Mesh::AddBlob(const Eigen::Vector3f& center, const Eigen::Vector3f& radii, float irregularity,
                   std::mt19937_64& rng, uint32_t object) {
  // Icosahedron subdivided twice (320 faces), each vertex pushed in or out by smooth noise.
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  std::vector<Eigen::Vector3f> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < 2; ++level) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      mid[key] = static_cast<int>(v.size()) - 1;
      return static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : f) {
      const int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]),
                ca = midpoint(tri[2], tri[0]);
      next.emplace_back(tri[0], ab, ca);
      next.emplace_back(tri[1], bc, ab);
      next.emplace_back(tri[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    f = next;
  }
  const uint64_t noise_seed = rng();
  const int base = static_cast<int>(vertices.size());
  for (const auto& p : v) {
    const float n = ValueNoise(p * 2.2f + Eigen::Vector3f(7, 3, 1), noise_seed) - 0.5f;
    const float scale = 1.0f + 2.0f * irregularity * n;
    vertices.push_back(center + (p.array() * radii.array() * scale).matrix());
  }
  for (const auto& tri : f) {
    triangles.emplace_back(base + tri[0], base + tri[1], base + tri[2]);
    triangle_object.push_back(object);
  }
}

void Mesh::Append(const Mesh& other) {
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.triangles) triangles.push_back(t + Eigen::Vector3i::Constant(base));
  triangle_object.insert(triangle_object.end(), other.triangle_object.begin(),
                         other.triangle_object.end());
}

double World::TerrainHeight(double x, double y) const {
  const double a = options.terrain_amplitude_m, l = options.terrain_wavelength_m;
  return a * 0.6 * std::sin(2 * M_PI * x / l + terrain_phase[0]) *
             std::cos(2 * M_PI * y / (1.3 * l) + terrain_phase[1]) +
         a * 0.4 * std::sin(2 * M_PI * (x + y) / (0.7 * l) + terrain_phase[2]);
}

int World::RoadAt(const std::vector<double>& roads, double c) const {
  const auto it = std::lower_bound(roads.begin(), roads.end(), c);
  const double half = 0.5 * options.road_width_m;
  if (it != roads.end() && *it - c <= half) return static_cast<int>(it - roads.begin());
  if (it != roads.begin() && c - *(it - 1) <= half) return static_cast<int>(it - roads.begin()) - 1;
  return -1;
}

Mesh World::MovingCarsMesh(double t) const {
  Mesh mesh;
  for (const MovingCar& car : moving_cars) {
    const double lo = car.along_x ? min_x : min_y, hi = car.along_x ? max_x : max_y;
    double s = car.start + car.speed_mps * t;
    s = lo + std::fmod(std::fmod(s - lo, hi - lo) + (hi - lo), hi - lo);
    const double x = car.along_x ? s : car.road_coordinate + car.lane_offset;
    const double y = car.along_x ? car.road_coordinate + car.lane_offset : s;
    const float z = static_cast<float>(TerrainHeight(x, y));
    const float yaw = (car.along_x ? 0.0f : 0.5f * kPi) + (car.speed_mps < 0 ? kPi : 0.0f);
    const Eigen::Vector3f c(static_cast<float>(x), static_cast<float>(y), z);
    mesh.AddBox(c + Eigen::Vector3f(0, 0, 0.75f), {4.3f, 1.8f, 0.9f}, yaw, car.object);
    mesh.AddBox(c + Eigen::Vector3f(0, 0, 1.45f), {2.3f, 1.6f, 0.55f}, yaw, car.object + 1);
  }
  return mesh;
}

SurfaceSample World::Surface(uint32_t id, const Eigen::Vector3f& p,
                             const Eigen::Vector3f& n) const {
  const Object& o = objects[id];
  const float grain = ValueNoise(p * 4.0f, seed + 1) * 0.5f + ValueNoise(p * 0.7f, seed + 2) * 0.5f;
  SurfaceSample s{o.color * (0.8f + 0.4f * grain), 0.3f, 0.0f, 1.0f, false};
  switch (o.material) {
    case Material::kGround: {
      const double half = 0.5 * options.road_width_m;
      const int rx = RoadAt(road_x, p.x()), ry = RoadAt(road_y, p.y());
      if (rx < 0 && ry < 0) {  // lots and parks: grass with patches of dirt
        const float patch = ValueNoise(p * 0.15f, seed + 3);
        const Eigen::Vector3f grass = Rgb(0.18f, 0.32f, 0.10f), dirt = Rgb(0.35f, 0.28f, 0.2f);
        s.albedo = (patch > 0.62f ? dirt : grass) * (0.7f + 0.6f * grain);
        s.reflectance = patch > 0.62f ? 0.25f : 0.4f;
        break;
      }
      s.albedo = Rgb(0.22f, 0.22f, 0.23f) * (0.8f + 0.4f * grain);
      s.reflectance = 0.12f + 0.08f * grain;
      if (rx >= 0 && ry >= 0) break;  // intersections carry no markings
      const double across = rx >= 0 ? p.x() - road_x[rx] : p.y() - road_y[ry];
      const double along = rx >= 0 ? p.y() : p.x();
      const double a = std::abs(across);
      const bool centre = a < 0.08 && Fract(static_cast<float>(along / 9.0)) < 0.33f;
      const bool lane_edge = std::abs(a - 3.5) < 0.07;  // between lane and parking strip
      const bool near_edge = a > half - 0.4;            // gutter
      if (centre || lane_edge) {
        s.albedo = Rgb(0.85f, 0.85f, 0.8f) * (0.9f + 0.2f * grain);
        s.reflectance = 0.7f;
      } else if (near_edge) {
        s.albedo *= 0.8f;
      }
      break;
    }
    case Material::kSidewalk: {
      const bool seam = Fract(p.x() / 1.5f) < 0.03f || Fract(p.y() / 1.5f) < 0.03f;
      s.albedo = Rgb(0.55f, 0.54f, 0.52f) * (seam ? 0.7f : 0.85f + 0.3f * grain);
      s.reflectance = 0.3f;
      break;
    }
    case Material::kFacade: {
      if (n.z() > 0.7f) {  // roof
        s.albedo = o.roof_color * (0.8f + 0.4f * grain);
        s.reflectance = 0.2f;
        break;
      }
      const float u = std::abs(n.x()) > std::abs(n.y()) ? p.y() : p.x();
      const float v = p.z() - o.base_z;
      const int floor_index = static_cast<int>(std::floor(v / o.floor_height));
      const float fv = v - floor_index * o.floor_height;
      const float fu = Fract(u / o.window_spacing) * o.window_spacing;
      const float margin = 0.5f * (o.window_spacing - o.window_width);
      s.reflectance = 0.25f + 0.1f * grain;
      if (floor_index == 0 && Fract(u / o.door_spacing) * o.door_spacing < 1.2f && fv < 2.2f) {
        s.albedo = Rgb(0.28f, 0.17f, 0.09f) * (0.9f + 0.2f * grain);  // door
      } else if (floor_index >= 0 && fu > margin && fu < margin + o.window_width && fv > 0.9f &&
                 fv < 0.9f + o.window_height) {
        s.albedo = Rgb(0.07f, 0.09f, 0.12f) * (0.8f + 0.4f * grain);  // glass
        s.reflectance = 0.05f;
        s.dropout = 0.75f;
        s.glass = true;
      } else if (floor_index >= 0 && fu > margin - 0.1f && fu < margin + o.window_width + 0.1f &&
                 fv > 0.8f && fv < 1.0f + o.window_height) {
        s.albedo = Rgb(0.8f, 0.8f, 0.78f);  // frame and sill
      }
      break;
    }
    case Material::kTrunk:
      s.albedo = Rgb(0.25f, 0.17f, 0.1f) * (0.7f + 0.6f * grain);
      s.reflectance = 0.3f;
      break;
    case Material::kFoliage: {
      const float leaf = ValueNoise(p * 9.0f, seed + 5);
      s.albedo = o.color * (0.5f + 0.9f * leaf);
      s.reflectance = 0.2f + 0.2f * leaf;
      s.dropout = 0.25f;
      s.range_noise_scale = 4.0f;  // foliage is porous: returns from inside the crown
      break;
    }
    case Material::kPole:
      s.reflectance = 0.45f;
      break;
    case Material::kSign:
      s.reflectance = 0.9f;  // retro-reflective
      break;
    case Material::kCarBody:
      s.albedo = o.color * (0.9f + 0.2f * grain);
      s.reflectance = 0.25f;
      break;
    case Material::kCarGlass:
      if (n.z() > 0.7f) {
        s.albedo = o.color * 0.9f;  // the roof is painted
        s.reflectance = 0.25f;
      } else {
        s.albedo = Rgb(0.05f, 0.06f, 0.08f);
        s.reflectance = 0.05f;
        s.dropout = 0.5f;
        s.glass = true;
      }
      break;
    case Material::kWall: {
      const float row = std::floor(p.z() / 0.25f);
      const float along = std::abs(n.x()) > std::abs(n.y()) ? p.y() : p.x();
      const float brick = Fract((along + 0.25f * row) / 0.5f);
      const bool mortar = brick < 0.06f || Fract(p.z() / 0.25f) < 0.1f;
      s.albedo = mortar ? Rgb(0.6f, 0.58f, 0.55f) : o.color * (0.8f + 0.4f * grain);
      s.reflectance = 0.3f;
      break;
    }
    case Material::kFence: {
      const float along = std::abs(n.x()) > std::abs(n.y()) ? p.y() : p.x();
      s.albedo = o.color * (Fract(along / 0.15f) < 0.2f ? 0.5f : 1.0f);
      s.reflectance = 0.3f;
      break;
    }
  }
  s.albedo = s.albedo.cwiseMax(0.0f).cwiseMin(1.0f);
  return s;
}

}  // namespace lhmap::sim
