#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>

#include "lhmap/core/random.h"
#include "sim_world.h"

namespace lhmap::sim {

namespace {

// Builds the world into `w`, drawing every random choice from one seeded generator in a fixed
// order, so that the same seed gives the same world.
class Builder {
 public:
  Builder(World* w, uint64_t seed) : w_(*w), rng_(seed) {}

  uint32_t NewObject(Material m, const Eigen::Vector3f& color) {
    Object o;
    o.material = m;
    o.color = color;
    w_.objects.push_back(o);
    return static_cast<uint32_t>(w_.objects.size() - 1);
  }
  // Every draw goes through U (or UniformIndex), one per statement (lhmap/core/random.h): where
  // several used to be the arguments of one call, they are drawn in the order g++ evaluated them
  // (right to left), so worlds generated before keep their geometry.
  double U(double a, double b) { return UniformReal(rng_, a, b); }
  bool Chance(double p) { return U(0, 1) < p; }
  float Z(double x, double y) { return static_cast<float>(w_.TerrainHeight(x, y)); }

  void Build() {
    const SimWorldOptions& o = w_.options;
    for (double& ph : w_.terrain_phase) ph = U(0, 2 * M_PI);
    // Road grid with one extra road on each side: the outer blocks fill the LiDAR's view beyond
    // the drivable area.
    auto roads = [&](int n) {
      std::vector<double> r = {0.0};
      for (int i = 0; i < n + 1; ++i) {
        r.push_back(r.back() + o.road_width_m + U(o.block_min_m, o.block_max_m));
      }
      const double shift = 0.5 * r.back();
      for (double& v : r) v -= shift;
      return r;
    };
    w_.road_x = roads(o.roads_x);
    w_.road_y = roads(o.roads_y);
    const double margin = 0.5 * o.road_width_m;
    w_.min_x = w_.road_x.front() - margin;
    w_.max_x = w_.road_x.back() + margin;
    w_.min_y = w_.road_y.front() - margin;
    w_.max_y = w_.road_y.back() + margin;
    BuildGround();
    for (size_t i = 0; i + 1 < w_.road_x.size(); ++i) {
      for (size_t j = 0; j + 1 < w_.road_y.size(); ++j) BuildBlock(i, j);
    }
    BuildParkedCars();
    BuildMovingCars();
  }

 private:
  void BuildGround() {
    const uint32_t ground = NewObject(Material::kGround, Rgb(0.3f, 0.3f, 0.3f));
    const double cell = 2.5;
    const int nx = static_cast<int>(std::ceil((w_.max_x - w_.min_x) / cell));
    const int ny = static_cast<int>(std::ceil((w_.max_y - w_.min_y) / cell));
    Mesh& m = w_.static_mesh;
    const int base = static_cast<int>(m.vertices.size());
    for (int j = 0; j <= ny; ++j) {
      for (int i = 0; i <= nx; ++i) {
        const double x = w_.min_x + i * cell, y = w_.min_y + j * cell;
        m.vertices.emplace_back(static_cast<float>(x), static_cast<float>(y), Z(x, y));
      }
    }
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const int a = base + j * (nx + 1) + i;
        m.triangles.emplace_back(a, a + 1, a + nx + 2);
        m.triangles.emplace_back(a, a + nx + 2, a + nx + 1);
        m.triangle_object.push_back(ground);
        m.triangle_object.push_back(ground);
      }
    }
  }

  // A strip of boxes following the terrain, from (x0, y0) to (x1, y1), width and height given.
  void AddStrip(double x0, double y0, double x1, double y1, double width, double height,
                double piece_m, uint32_t object) {
    const double length = std::hypot(x1 - x0, y1 - y0);
    const int pieces = std::max(1, static_cast<int>(std::ceil(length / piece_m)));
    const float yaw = static_cast<float>(std::atan2(y1 - y0, x1 - x0));
    for (int k = 0; k < pieces; ++k) {
      const double a = (k + 0.5) / pieces;
      const double x = x0 + a * (x1 - x0), y = y0 + a * (y1 - y0);
      const float z = Z(x, y);
      const float sink = 0.4f;
      w_.static_mesh.AddBox(
          Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y),
                          z + 0.5f * static_cast<float>(height) - 0.5f * sink),
          Eigen::Vector3f(static_cast<float>(length / pieces + 0.02), static_cast<float>(width),
                          static_cast<float>(height) + sink),
          yaw, object);
    }
  }

  void AddTree(double x, double y, double scale) {
    const float z = Z(x, y);
    const float trunk_h = static_cast<float>(U(2.0, 3.5) * scale);
    const uint32_t trunk = NewObject(Material::kTrunk, Rgb(0.25f, 0.17f, 0.1f));
    w_.static_mesh.AddPrism({static_cast<float>(x), static_cast<float>(y), z - 0.3f},
                            static_cast<float>(U(0.15, 0.3)), trunk_h + 0.8f, 6, trunk);
    const float blue = static_cast<float>(U(0.05, 0.12));
    const float green = static_cast<float>(U(0.25, 0.4));
    const float red = static_cast<float>(U(0.1, 0.2));
    const uint32_t crown = NewObject(Material::kFoliage, Rgb(red, green, blue));
    const float r = static_cast<float>(U(1.6, 3.2) * scale);
    const float ry = r * static_cast<float>(U(0.8, 1.2));
    const float rz = r * static_cast<float>(U(0.8, 1.1));
    const float cx = static_cast<float>(x + U(-0.3, 0.3));
    const float cy = static_cast<float>(y + U(-0.3, 0.3));
    w_.static_mesh.AddBlob({cx, cy, z + trunk_h + 0.8f * r}, {r, ry, rz}, 0.35f, rng_, crown);
  }

  void AddBush(double x, double y) {
    const uint32_t bush = NewObject(Material::kFoliage, Rgb(0.12f, 0.28f, 0.08f));
    const float r = static_cast<float>(U(0.5, 1.1));
    w_.static_mesh.AddBlob({static_cast<float>(x), static_cast<float>(y), Z(x, y) + 0.4f * r},
                           {r * 1.3f, r, r * 0.7f}, 0.3f, rng_, bush);
  }

  void AddBuilding(double x0, double y0, double x1, double y1) {
    const double h = U(w_.options.building_height_min_m, w_.options.building_height_max_m);
    Object o;
    o.material = Material::kFacade;
    const float tint = static_cast<float>(U(0.0, 1.0));
    o.color =
        Rgb(0.45f + 0.35f * tint, 0.4f + 0.25f * tint, 0.35f + 0.15f * static_cast<float>(U(0, 1)));
    if (Chance(0.3)) o.color = Rgb(0.6f, 0.6f, 0.62f) * static_cast<float>(U(0.7, 1.1));
    o.roof_color = Rgb(0.25f, 0.25f, 0.27f) * static_cast<float>(U(0.7, 1.3));
    o.floor_height = static_cast<float>(U(2.9, 3.6));
    o.window_width = static_cast<float>(U(1.0, 1.8));
    o.window_height = static_cast<float>(U(1.2, 1.8));
    o.window_spacing = o.window_width + static_cast<float>(U(1.2, 2.5));
    o.door_spacing = static_cast<float>(U(9.0, 20.0));
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    const float ground = std::min({Z(x0, y0), Z(x1, y0), Z(x0, y1), Z(x1, y1)});
    o.base_z = ground;
    w_.objects.push_back(o);
    const uint32_t id = static_cast<uint32_t>(w_.objects.size() - 1);
    const float sink = 1.5f;
    w_.static_mesh.AddBox(
        {static_cast<float>(cx), static_cast<float>(cy),
         ground + 0.5f * static_cast<float>(h) - 0.5f * sink},
        {static_cast<float>(x1 - x0), static_cast<float>(y1 - y0), static_cast<float>(h) + sink},
        0.0f, id);
    if (Chance(0.4) && x1 - x0 > 10 && y1 - y0 > 10) {  // a set-back upper tier
      const double inset = U(2.0, 4.0), extra = U(4.0, 12.0);
      w_.static_mesh.AddBox({static_cast<float>(cx), static_cast<float>(cy),
                             ground + static_cast<float>(h + 0.5 * extra)},
                            {static_cast<float>(x1 - x0 - 2 * inset),
                             static_cast<float>(y1 - y0 - 2 * inset), static_cast<float>(extra)},
                            0.0f, id);
    }
  }

  // Buildings along one side of a lot: the side runs along axis `along_x` from a to b at the lot
  // edge `edge`, the buildings extend `inward` (+1 or -1) into the lot by at most `max_depth`.
  void BuildFrontage(bool along_x, double a, double b, double edge, int inward, double max_depth) {
    double s = a + U(0.0, 4.0);
    while (s < b - 8.0) {
      const double len = std::min(U(12.0, 32.0), b - s);
      if (len < 8.0) break;
      const double setback = U(0.5, 5.0);
      const double depth = std::max(6.0, U(0.5, 1.0) * (max_depth - setback));
      const double n0 = edge + inward * setback, n1 = edge + inward * (setback + depth);
      if (along_x) {
        AddBuilding(s, std::min(n0, n1), s + len, std::max(n0, n1));
      } else {
        AddBuilding(std::min(n0, n1), s, std::max(n0, n1), s + len);
      }
      const double gap = U(0.0, 7.0);
      if (gap > 3.0 && Chance(0.5)) {  // a wall or fence closes the gap along the sidewalk
        const bool wall = Chance(0.5);
        const uint32_t id = NewObject(wall ? Material::kWall : Material::kFence,
                                      wall ? Rgb(0.55f, 0.3f, 0.2f) : Rgb(0.45f, 0.32f, 0.2f));
        const double e = edge + inward * 0.3;
        const double h = wall ? U(1.5, 2.4) : U(1.0, 1.6), t = wall ? 0.3 : 0.06;
        if (along_x)
          AddStrip(s + len, e, s + len + gap, e, t, h, 6.0, id);
        else
          AddStrip(e, s + len, e, s + len + gap, t, h, 6.0, id);
      }
      s += len + gap;
    }
  }

  void BuildBlock(size_t i, size_t j) {
    const SimWorldOptions& o = w_.options;
    const double half = 0.5 * o.road_width_m, sw = o.sidewalk_width_m;
    // Block between road edges, lot inside the sidewalk ring.
    const double bx0 = w_.road_x[i] + half, bx1 = w_.road_x[i + 1] - half;
    const double by0 = w_.road_y[j] + half, by1 = w_.road_y[j + 1] - half;
    const double lx0 = bx0 + sw, lx1 = bx1 - sw, ly0 = by0 + sw, ly1 = by1 - sw;
    // Sidewalk ring with curbs.
    const uint32_t sidewalk = NewObject(Material::kSidewalk, Rgb(0.55f, 0.54f, 0.52f));
    AddStrip(bx0, by0 + 0.5 * sw, bx1, by0 + 0.5 * sw, sw, o.curb_height_m, 4.0, sidewalk);
    AddStrip(bx0, by1 - 0.5 * sw, bx1, by1 - 0.5 * sw, sw, o.curb_height_m, 4.0, sidewalk);
    AddStrip(bx0 + 0.5 * sw, ly0, bx0 + 0.5 * sw, ly1, sw, o.curb_height_m, 4.0, sidewalk);
    AddStrip(bx1 - 0.5 * sw, ly0, bx1 - 0.5 * sw, ly1, sw, o.curb_height_m, 4.0, sidewalk);
    // Street trees, lamp poles and signs on the sidewalk, near the curb.
    struct Side {
      double x0, y0, x1, y1;
    };
    const double k = 0.7;  // distance from the curb
    const Side sides[4] = {{bx0, by0 + k, bx1, by0 + k},
                           {bx0, by1 - k, bx1, by1 - k},
                           {bx0 + k, by0, bx0 + k, by1},
                           {bx1 - k, by0, bx1 - k, by1}};
    for (const Side& sd : sides) {
      const double len = std::hypot(sd.x1 - sd.x0, sd.y1 - sd.y0);
      for (double s = U(4.0, 10.0); s < len - 4.0; s += o.tree_spacing_m * U(0.7, 1.3)) {
        if (!Chance(0.6)) continue;
        const double a = s / len;
        AddTree(sd.x0 + a * (sd.x1 - sd.x0), sd.y0 + a * (sd.y1 - sd.y0), U(0.8, 1.2));
      }
      const uint32_t pole = NewObject(Material::kPole, Rgb(0.45f, 0.46f, 0.48f));
      for (double s = U(8.0, 20.0); s < len - 6.0; s += U(25.0, 35.0)) {
        const double a = s / len;
        const double x = sd.x0 + a * (sd.x1 - sd.x0), y = sd.y0 + a * (sd.y1 - sd.y0);
        w_.static_mesh.AddPrism({static_cast<float>(x), static_cast<float>(y), Z(x, y) - 0.2f},
                                0.1f, static_cast<float>(U(6.0, 8.0)), 6, pole);
      }
      if (Chance(0.5)) {  // a sign near the block corner
        const double x = sd.x0 + 2.0 * (sd.x1 - sd.x0) / len,
                     y = sd.y0 + 2.0 * (sd.y1 - sd.y0) / len;
        const float z = Z(x, y);
        w_.static_mesh.AddPrism({static_cast<float>(x), static_cast<float>(y), z - 0.2f}, 0.05f,
                                2.6f, 6, pole);
        const uint32_t sign = NewObject(
            Material::kSign, Chance(0.5) ? Rgb(0.75f, 0.1f, 0.1f) : Rgb(0.1f, 0.25f, 0.7f));
        const float yaw = std::abs(sd.x1 - sd.x0) > 1.0 ? 0.0f : 0.5f * kPi;
        w_.static_mesh.AddBox({static_cast<float>(x), static_cast<float>(y), z + 2.6f},
                              {0.7f, 0.05f, 0.7f}, yaw, sign);
      }
    }
    // The lot: buildings along its four sides, or a park.
    const double lot_w = lx1 - lx0, lot_h = ly1 - ly0;
    if (lot_w < 20 || lot_h < 20) return;
    if (Chance(o.building_probability)) {
      const double depth = std::min(24.0, 0.5 * std::min(lot_w, lot_h) - 1.0);
      BuildFrontage(true, lx0, lx1, ly0, +1, depth);
      BuildFrontage(true, lx0, lx1, ly1, -1, depth);
      BuildFrontage(false, ly0 + depth, ly1 - depth, lx0, +1, depth);
      BuildFrontage(false, ly0 + depth, ly1 - depth, lx1, -1, depth);
      for (int t = 0; t < 4; ++t) {  // courtyard trees
        const double y = U(ly0 + depth + 2, ly1 - depth - 2);
        const double x = U(lx0 + depth + 2, lx1 - depth - 2);
        AddTree(x, y, 1.0);
      }
      return;
    }
    // Park: trees and bushes, often fenced or walled.
    const int trees = static_cast<int>(lot_w * lot_h / U(150.0, 400.0));
    for (int t = 0; t < trees; ++t) {
      const double scale = U(0.8, 1.4);
      const double y = U(ly0 + 2, ly1 - 2);
      const double x = U(lx0 + 2, lx1 - 2);
      AddTree(x, y, scale);
    }
    const int bushes = static_cast<int>(lot_w * lot_h / U(150.0, 300.0));
    for (int b = 0; b < bushes; ++b) {
      const double y = U(ly0 + 1, ly1 - 1);
      const double x = U(lx0 + 1, lx1 - 1);
      AddBush(x, y);
    }
    if (Chance(0.6)) {
      const bool wall = Chance(0.4);
      const uint32_t id = NewObject(wall ? Material::kWall : Material::kFence,
                                    wall ? Rgb(0.6f, 0.55f, 0.5f) : Rgb(0.3f, 0.3f, 0.32f));
      const double h = wall ? U(1.2, 2.0) : U(1.0, 1.8), t = wall ? 0.3 : 0.06;
      const double e = 0.3, gap = 4.0;  // entrances in the middle of two sides
      const double mx = 0.5 * (lx0 + lx1);
      AddStrip(lx0 + e, ly0 + e, mx - gap, ly0 + e, t, h, 6.0, id);
      AddStrip(mx + gap, ly0 + e, lx1 - e, ly0 + e, t, h, 6.0, id);
      AddStrip(lx0 + e, ly1 - e, lx1 - e, ly1 - e, t, h, 6.0, id);
      AddStrip(lx0 + e, ly0 + e, lx0 + e, ly1 - e, t, h, 6.0, id);
      const double my = 0.5 * (ly0 + ly1);
      AddStrip(lx1 - e, ly0 + e, lx1 - e, my - gap, t, h, 6.0, id);
      AddStrip(lx1 - e, my + gap, lx1 - e, ly1 - e, t, h, 6.0, id);
    }
  }

  Eigen::Vector3f CarColor() {
    static const Eigen::Vector3f palette[] = {
        {0.8f, 0.8f, 0.82f},  {0.1f, 0.1f, 0.12f}, {0.55f, 0.05f, 0.05f}, {0.1f, 0.2f, 0.5f},
        {0.5f, 0.52f, 0.55f}, {0.9f, 0.9f, 0.88f}, {0.2f, 0.35f, 0.2f}};
    return palette[UniformIndex(rng_, 7)];
  }

  uint32_t NewCar() {
    const Eigen::Vector3f color = CarColor();
    const uint32_t body = NewObject(Material::kCarBody, color);
    NewObject(Material::kCarGlass, color);  // body + 1: the cabin
    return body;
  }

  void BuildParkedCars() {
    const SimWorldOptions& o = w_.options;
    const double half = 0.5 * o.road_width_m, lateral = half - 1.4;
    auto park_along = [&](bool along_x, double centre, double from, double to) {
      for (double s = from + 6.0; s < to - 6.0; s += 7.0) {
        for (int side : {-1, 1}) {
          if (!Chance(o.parked_car_probability)) continue;
          const uint32_t car = NewCar();
          const double x = along_x ? s : centre + side * lateral;
          const double y = along_x ? centre + side * lateral : s;
          const float z = Z(x, y);
          const float yaw = (along_x ? 0.0f : 0.5f * kPi) + static_cast<float>(U(-0.04, 0.04));
          const Eigen::Vector3f c(static_cast<float>(x), static_cast<float>(y), z);
          w_.static_mesh.AddBox(c + Eigen::Vector3f(0, 0, 0.75f), {4.3f, 1.8f, 0.9f}, yaw, car);
          w_.static_mesh.AddBox(c + Eigen::Vector3f(0, 0, 1.45f), {2.3f, 1.6f, 0.55f}, yaw,
                                car + 1);
        }
      }
    };
    for (size_t j = 0; j < w_.road_y.size(); ++j) {
      for (size_t i = 0; i + 1 < w_.road_x.size(); ++i) {
        park_along(true, w_.road_y[j], w_.road_x[i] + half, w_.road_x[i + 1] - half);
      }
    }
    for (size_t i = 0; i < w_.road_x.size(); ++i) {
      for (size_t j = 0; j + 1 < w_.road_y.size(); ++j) {
        park_along(false, w_.road_x[i], w_.road_y[j] + half, w_.road_y[j + 1] - half);
      }
    }
  }

  void BuildMovingCars() {
    for (int k = 0; k < w_.options.moving_cars; ++k) {
      MovingCar car;
      car.along_x = Chance(0.5);
      const auto& roads = car.along_x ? w_.road_y : w_.road_x;
      car.road_coordinate = roads[1 + UniformIndex(rng_, roads.size() - 2)];
      const double speed = U(5.0, 12.0);
      car.speed_mps = Chance(0.5) ? speed : -speed;
      // Right-hand traffic: the lane to the right of the direction of travel.
      car.lane_offset = (car.along_x ? -1.75 : 1.75) * (car.speed_mps > 0 ? 1 : -1);
      car.start = car.along_x ? U(w_.min_x, w_.max_x) : U(w_.min_y, w_.max_y);
      car.object = NewCar();
      w_.moving_cars.push_back(car);
    }
  }

  World& w_;
  std::mt19937_64 rng_;
};

}  // namespace

World GenerateWorld(const SimWorldOptions& options, const SimRenderOptions& render, uint64_t seed) {
  World w;
  w.options = options;
  w.seed = seed;
  Builder(&w, seed).Build();
  std::mt19937_64 sun_rng(Hash64(seed, 99));
  const double elevation =
      (render.sun_elevation_deg >= 0 ? render.sun_elevation_deg
                                     : 25.0 + 40.0 * UniformReal(sun_rng, 0.0, 1.0)) *
      M_PI / 180.0;
  const double azimuth = (render.sun_azimuth_deg >= 0 ? render.sun_azimuth_deg
                                                      : 360.0 * UniformReal(sun_rng, 0.0, 1.0)) *
                         M_PI / 180.0;
  w.sun_direction = Eigen::Vector3f(static_cast<float>(std::cos(elevation) * std::cos(azimuth)),
                                    static_cast<float>(std::cos(elevation) * std::sin(azimuth)),
                                    static_cast<float>(std::sin(elevation)));
  return w;
}

}  // namespace lhmap::sim
