#include "lhmap/core/simulator.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <thread>

#include "lhmap/core/config.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/progress.h"
#include "sim_world.h"

namespace lhmap {
namespace fs = std::filesystem;
using sim::Hash64;
using sim::HashGaussian;
using sim::HashUniform;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

// ---------------------------------------------------------------------------------------------
// Embree scenes

class EmbreeScene {
 public:
  EmbreeScene(RTCDevice device, const sim::Mesh& mesh) : scene_(rtcNewScene(device)) {
    if (!mesh.triangles.empty()) {
      RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* vertices = static_cast<float*>(
          rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                  3 * sizeof(float), mesh.vertices.size()));
      for (size_t i = 0; i < mesh.vertices.size(); ++i) {
        for (int k = 0; k < 3; ++k) vertices[3 * i + k] = mesh.vertices[i][k];
      }
      auto* indices = static_cast<unsigned*>(
          rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                  3 * sizeof(unsigned), mesh.triangles.size()));
      for (size_t i = 0; i < mesh.triangles.size(); ++i) {
        for (int k = 0; k < 3; ++k)
          indices[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
      }
      rtcCommitGeometry(geometry);
      rtcAttachGeometry(scene_, geometry);
      rtcReleaseGeometry(geometry);
    }
    rtcCommitScene(scene_);
  }
  ~EmbreeScene() { rtcReleaseScene(scene_); }
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;
  RTCScene get() const { return scene_; }

 private:
  RTCScene scene_;
};

struct Hit {
  bool valid = false;
  float t = 0.0f;
  Eigen::Vector3f normal;  // unit, facing the ray
  uint32_t object = 0;
};

// The static world plus the moving cars of one frame.
struct FrameScene {
  const EmbreeScene* static_scene;
  const sim::Mesh* static_mesh;
  std::unique_ptr<EmbreeScene> dynamic_scene;
  sim::Mesh dynamic_mesh;

  Hit Intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tmax) const {
    Hit best;
    auto cast = [&](RTCScene scene, const sim::Mesh& mesh, float far) {
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      RTCRayHit rh;
      rh.ray.org_x = origin.x();
      rh.ray.org_y = origin.y();
      rh.ray.org_z = origin.z();
      rh.ray.dir_x = dir.x();
      rh.ray.dir_y = dir.y();
      rh.ray.dir_z = dir.z();
      rh.ray.tnear = 0.0f;
      rh.ray.tfar = far;
      rh.ray.mask = 0xFFFFFFFF;
      rh.ray.flags = 0;
      rh.ray.time = 0.0f;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &context, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return;
      best.valid = true;
      best.t = rh.ray.tfar;
      Eigen::Vector3f n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
      n.normalize();
      if (n.dot(dir) > 0.0f) n = -n;
      best.normal = n;
      best.object = mesh.triangle_object[rh.hit.primID];
    };
    cast(static_scene->get(), *static_mesh, tmax);
    if (dynamic_scene) cast(dynamic_scene->get(), dynamic_mesh, best.valid ? best.t : tmax);
    return best;
  }

  bool Occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir) const {
    auto occluded = [&](RTCScene scene) {
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      RTCRay ray;
      ray.org_x = origin.x();
      ray.org_y = origin.y();
      ray.org_z = origin.z();
      ray.dir_x = dir.x();
      ray.dir_y = dir.y();
      ray.dir_z = dir.z();
      ray.tnear = 0.0f;
      ray.tfar = 1e4f;
      ray.mask = 0xFFFFFFFF;
      ray.flags = 0;
      ray.time = 0.0f;
      rtcOccluded1(scene, &context, &ray);
      return ray.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
    };
    return occluded(static_scene->get()) || (dynamic_scene && occluded(dynamic_scene->get()));
  }
};

// Runs f(row) for every row on `threads` threads, rows interleaved; results do not depend on the
// thread count.
template <typename F>
void ParallelRows(int rows, int threads, F&& f) {
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      for (int r = t; r < rows; r += threads) f(r);
    });
  }
  for (auto& th : pool) th.join();
}

// ---------------------------------------------------------------------------------------------
// Trajectory: a drive on the road grid, first around one block (a loop), then random turns.

struct Trajectory {
  std::vector<Rigid3d> world_from_vehicle;
};

Trajectory PlanTrajectory(const sim::World& world, const SimTrajectoryOptions& o, int frames,
                          uint64_t seed) {
  std::mt19937_64 rng(Hash64(seed, 7));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Drivable intersections exclude the outermost (virtual) roads.
  const int nx = static_cast<int>(world.road_x.size()) - 2,
            ny = static_cast<int>(world.road_y.size()) - 2;
  auto node = [&](int i, int j) {
    return Eigen::Vector2d(world.road_x[i + 1], world.road_y[j + 1]);
  };
  const int i0 = std::uniform_int_distribution<int>(0, nx - 2)(rng);
  const int j0 = std::uniform_int_distribution<int>(0, ny - 2)(rng);
  std::vector<std::pair<int, int>> route = {
      {i0, j0}, {i0 + 1, j0}, {i0 + 1, j0 + 1}, {i0, j0 + 1}, {i0, j0}};
  const double needed = frames * o.speed_max_mps / o.frame_rate_hz + 200.0;
  double length = 0.0;
  for (size_t k = 1; k < route.size(); ++k) {
    length +=
        (node(route[k].first, route[k].second) - node(route[k - 1].first, route[k - 1].second))
            .norm();
  }
  while (length < needed) {
    const auto [pi, pj] = route[route.size() - 2];
    const auto [ci, cj] = route.back();
    std::vector<std::pair<int, int>> options;
    const int moves[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    for (const auto& m : moves) {
      const int ni = ci + m[0], nj = cj + m[1];
      if (ni < 0 || nj < 0 || ni >= nx || nj >= ny || (ni == pi && nj == pj)) continue;
      options.emplace_back(ni, nj);
    }
    const auto next = options[std::uniform_int_distribution<size_t>(0, options.size() - 1)(rng)];
    length += (node(next.first, next.second) - node(ci, cj)).norm();
    route.push_back(next);
  }
  // Right-hand lane: shift every segment 1.75 m to its right, corners where shifted lines meet.
  constexpr double kLaneOffset = 1.75;
  std::vector<Eigen::Vector2d> corners;
  for (size_t k = 0; k < route.size(); ++k) {
    const Eigen::Vector2d p = node(route[k].first, route[k].second);
    auto right_of = [](const Eigen::Vector2d& d) { return Eigen::Vector2d(d.y(), -d.x()); };
    if (k == 0 || k + 1 == route.size()) {
      const Eigen::Vector2d d = k == 0 ? (node(route[1].first, route[1].second) - p).normalized()
                                       : (p - corners.back()).normalized();
      corners.push_back(p + kLaneOffset * right_of(d));
      continue;
    }
    const Eigen::Vector2d d1 = (p - node(route[k - 1].first, route[k - 1].second)).normalized();
    const Eigen::Vector2d d2 = (node(route[k + 1].first, route[k + 1].second) - p).normalized();
    // A 90-degree turn: the corner where the two shifted lines meet; straight on: the shifted
    // point itself.
    const bool turn = std::abs(d1.x() * d2.y() - d1.y() * d2.x()) > 0.5;
    corners.push_back(p + kLaneOffset * (turn ? right_of(d1) + right_of(d2) : right_of(d1)));
  }
  // Dense path: straight segments, corners rounded by arcs of turn_radius_m.
  std::vector<Eigen::Vector2d> path = {corners.front()};
  std::vector<double> curvature = {0.0};
  const double step = 0.1;
  auto add_line = [&](const Eigen::Vector2d& to) {
    const Eigen::Vector2d from = path.back();
    const int n = static_cast<int>(std::ceil((to - from).norm() / step));
    for (int s = 1; s <= n; ++s) {
      path.push_back(from + (to - from) * (static_cast<double>(s) / n));
      curvature.push_back(0.0);
    }
  };
  for (size_t k = 1; k + 1 < corners.size(); ++k) {
    const Eigen::Vector2d d1 = (corners[k] - corners[k - 1]).normalized();
    const Eigen::Vector2d d2 = (corners[k + 1] - corners[k]).normalized();
    const double cross = d1.x() * d2.y() - d1.y() * d2.x();
    if (std::abs(cross) < 0.5) {
      add_line(corners[k]);
      continue;
    }
    const double r = o.turn_radius_m + (cross > 0 ? kLaneOffset : -kLaneOffset) * 0.5;
    const Eigen::Vector2d a = corners[k] - r * d1;
    add_line(a);
    const Eigen::Vector2d left(-d1.y(), d1.x());
    const Eigen::Vector2d centre = a + (cross > 0 ? r : -r) * left;
    const double a0 = std::atan2(a.y() - centre.y(), a.x() - centre.x());
    const double sweep = (cross > 0 ? 1.0 : -1.0) * 0.5 * M_PI;
    const int n = static_cast<int>(std::ceil(std::abs(sweep) * r / step));
    for (int s = 1; s <= n; ++s) {
      const double angle = a0 + sweep * s / n;
      path.push_back(centre + r * Eigen::Vector2d(std::cos(angle), std::sin(angle)));
      curvature.push_back(1.0 / r);
    }
  }
  add_line(corners.back());

  // Speed: a slowly varying cruise speed, limited by the lateral acceleration in turns, with
  // +-1.5 m/s^2 of acceleration (backward and forward passes).
  std::vector<double> s(path.size(), 0.0), v(path.size());
  for (size_t k = 1; k < path.size(); ++k) s[k] = s[k - 1] + (path[k] - path[k - 1]).norm();
  const uint64_t speed_seed = rng();
  for (size_t k = 0; k < path.size(); ++k) {
    const float noise =
        sim::ValueNoise(Eigen::Vector3f(static_cast<float>(s[k] / 150.0), 0.5f, 0.5f), speed_seed);
    double vk = o.speed_min_mps + (o.speed_max_mps - o.speed_min_mps) * (0.3 + 0.7 * noise);
    if (curvature[k] > 0) vk = std::min(vk, std::sqrt(o.lateral_accel_mps2 / curvature[k]));
    v[k] = std::clamp(vk, o.speed_min_mps, o.speed_max_mps);
  }
  constexpr double kAccel = 1.5;
  for (size_t k = path.size() - 1; k-- > 0;) {
    v[k] = std::min(v[k], std::sqrt(v[k + 1] * v[k + 1] + 2 * kAccel * (s[k + 1] - s[k])));
  }
  for (size_t k = 1; k < path.size(); ++k) {
    v[k] = std::min(v[k], std::sqrt(v[k - 1] * v[k - 1] + 2 * kAccel * (s[k] - s[k - 1])));
  }
  for (double& vk : v) vk = std::max(vk, o.speed_min_mps);

  auto sample = [&](double at, Eigen::Vector2d* p, Eigen::Vector2d* dir, double* speed) {
    const size_t k =
        std::min<size_t>(std::upper_bound(s.begin(), s.end(), at) - s.begin(), path.size() - 1);
    const size_t k0 = k == 0 ? 0 : k - 1;
    const double span = std::max(1e-9, s[k] - s[k0]);
    const double a = std::clamp((at - s[k0]) / span, 0.0, 1.0);
    *p = path[k0] + a * (path[k] - path[k0]);
    // Heading from a 2 m chord: smooth through the sampled arcs.
    const size_t kb = std::max<size_t>(k0, 10) - 10, kf = std::min(path.size() - 1, k + 10);
    *dir = (path[kf] - path[kb]).normalized();
    *speed = v[k0] + a * (v[k] - v[k0]);
  };
  Trajectory traj;
  const double dt = 1.0 / o.frame_rate_hz;
  double at = 0.0;
  for (int f = 0; f < frames; ++f) {
    Eigen::Vector2d p, dir;
    double speed;
    sample(at, &p, &dir, &speed);
    const double yaw = std::atan2(dir.y(), dir.x());
    // Pitch and roll follow the terrain under the vehicle.
    const Eigen::Vector2d left(-dir.y(), dir.x());
    const double slope_fwd = (world.TerrainHeight(p.x() + 1.5 * dir.x(), p.y() + 1.5 * dir.y()) -
                              world.TerrainHeight(p.x() - 1.5 * dir.x(), p.y() - 1.5 * dir.y())) /
                             3.0;
    const double slope_left =
        (world.TerrainHeight(p.x() + 0.8 * left.x(), p.y() + 0.8 * left.y()) -
         world.TerrainHeight(p.x() - 0.8 * left.x(), p.y() - 0.8 * left.y())) /
        1.6;
    const Eigen::Quaterniond q =
        Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(-std::atan(slope_fwd), Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(std::atan(slope_left), Eigen::Vector3d::UnitX());
    traj.world_from_vehicle.emplace_back(
        q, Eigen::Vector3d(p.x(), p.y(), world.TerrainHeight(p.x(), p.y())));
    // Midpoint integration of the speed profile.
    Eigen::Vector2d p_mid, d_mid;
    double v_mid;
    sample(at + 0.5 * speed * dt, &p_mid, &d_mid, &v_mid);
    at += v_mid * dt;
  }
  return traj;
}

std::string FormatMatrix(const char* key, const Matrix3x4d& m) {
  std::string out = key;
  char buf[32];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof(buf), " %.12e", m(r, c));
      out += buf;
    }
  }
  return out + "\n";
}

}  // namespace

// -----------------------------------------------------------------------------------------------

struct SequenceSimulator::Impl {
  SimOptions options;
  std::string name;
  uint64_t seed = 0;
  int frames = 0;
  sim::World world;
  RTCDevice device = nullptr;
  std::unique_ptr<EmbreeScene> static_scene;
  KittiCalibration calibration;
  PinholeCamera camera2;
  Rigid3d vehicle_from_cam0, cam0_from_cam2, vehicle_from_velo;
  std::vector<Rigid3d> world_from_vehicle, map_from_cam0;

  ~Impl() {
    static_scene.reset();
    if (device) rtcReleaseDevice(device);
  }

  double Time(size_t frame) const { return frame / options.trajectory.frame_rate_hz; }

  FrameScene Scene(size_t frame) const {
    FrameScene scene{static_scene.get(), &world.static_mesh, nullptr, {}};
    if (!world.moving_cars.empty()) {
      scene.dynamic_mesh = world.MovingCarsMesh(Time(frame));
      scene.dynamic_scene = std::make_unique<EmbreeScene>(device, scene.dynamic_mesh);
    }
    return scene;
  }

  Rigid3d WorldFromCam2(size_t frame) const {
    return world_from_vehicle[frame] * vehicle_from_cam0 * cam0_from_cam2;
  }

  cv::Mat Render(size_t frame) const {
    const FrameScene scene = Scene(frame);
    const SimRenderOptions& r = options.render;
    const Rigid3d world_from_cam = WorldFromCam2(frame);
    const Eigen::Matrix3f rot = world_from_cam.rotation.toRotationMatrix().cast<float>();
    const Eigen::Vector3f origin = world_from_cam.translation.cast<float>();
    const Eigen::Vector3f sun = world.sun_direction;
    const int w = camera2.width, h = camera2.height;
    cv::Mat linear(h, w, CV_32FC3);
    ParallelRows(h, r.threads, [&](int v) {
      for (int u = 0; u < w; ++u) {
        const Eigen::Vector3f d_cam(static_cast<float>((u - camera2.cx) / camera2.fx),
                                    static_cast<float>((v - camera2.cy) / camera2.fy), 1.0f);
        const Eigen::Vector3f dir = (rot * d_cam).normalized();
        const Hit hit = scene.Intersect(origin, dir, 1e4f);
        Eigen::Vector3f sky;
        {
          const float e = std::clamp(dir.z() * 3.0f, 0.0f, 1.0f);
          sky = (1.0f - e) * Eigen::Vector3f(0.78f, 0.82f, 0.86f) +
                e * Eigen::Vector3f(0.38f, 0.52f, 0.8f);
          sky += Eigen::Vector3f(1.0f, 0.95f, 0.8f) *
                 (2.0f * std::pow(std::max(0.0f, dir.dot(sun)), 300.0f));
        }
        Eigen::Vector3f c;
        if (!hit.valid) {
          c = sky;
        } else {
          const Eigen::Vector3f p = origin + hit.t * dir;
          const sim::SurfaceSample s = world.Surface(hit.object, p, hit.normal);
          const float cos_sun = hit.normal.dot(sun);
          float direct = 0.0f;
          if (cos_sun > 0.0f && !scene.Occluded(p + 0.02f * hit.normal, sun)) {
            direct = static_cast<float>(r.sun_intensity) * cos_sun;
          }
          const float ambient =
              static_cast<float>(r.sky_intensity) * (0.55f + 0.45f * hit.normal.z());
          c = s.albedo * (direct + ambient);
          if (s.glass) c += 0.25f * sky * (1.0f - std::abs(dir.dot(hit.normal)));
        }
        if (r.vignetting > 0.0) {
          const float cos_theta = 1.0f / d_cam.norm();
          c *= static_cast<float>(1.0 - r.vignetting * (1.0 - std::pow(cos_theta, 4.0f)));
        }
        linear.at<cv::Vec3f>(v, u) = cv::Vec3f(c.z(), c.y(), c.x());  // BGR
      }
    });
    if (r.blur_sigma_px > 0.0) cv::GaussianBlur(linear, linear, cv::Size(0, 0), r.blur_sigma_px);
    cv::Mat image(h, w, CV_8UC3);
    ParallelRows(h, r.threads, [&](int v) {
      for (int u = 0; u < w; ++u) {
        const cv::Vec3f c = linear.at<cv::Vec3f>(v, u);
        cv::Vec3b& out = image.at<cv::Vec3b>(v, u);
        for (int k = 0; k < 3; ++k) {
          const double value = 255.0 * std::pow(std::clamp(c[k] * r.exposure, 0.0, 1.0), 1.0 / 2.2);
          const double noise = r.noise_sigma * HashGaussian(Hash64(seed, frame, v * 65536u + u, k));
          out[k] = cv::saturate_cast<uchar>(value + noise);
        }
      }
    });
    return image;
  }

  LidarScan ScanFrame(size_t frame) const {
    const FrameScene scene = Scene(frame);
    const SimLidarOptions& l = options.lidar;
    const Rigid3d world_from_velo = world_from_vehicle[frame] * vehicle_from_velo;
    const Eigen::Matrix3f rot = world_from_velo.rotation.toRotationMatrix().cast<float>();
    const Eigen::Vector3f origin = world_from_velo.translation.cast<float>();
    std::vector<std::vector<std::pair<Eigen::Vector3f, float>>> rows(l.beams);
    ParallelRows(l.beams, options.render.threads, [&](int b) {
      const double elevation =
          (l.elevation_max_deg - b * (l.elevation_max_deg - l.elevation_min_deg) / (l.beams - 1)) *
          kDegToRad;
      for (int k = 0; k < l.azimuth_steps; ++k) {
        const double azimuth =
            M_PI - 2.0 * M_PI * k / l.azimuth_steps;  // starts behind, like KITTI
        const Eigen::Vector3f d_velo(static_cast<float>(std::cos(elevation) * std::cos(azimuth)),
                                     static_cast<float>(std::cos(elevation) * std::sin(azimuth)),
                                     static_cast<float>(std::sin(elevation)));
        const Eigen::Vector3f dir = rot * d_velo;
        const Hit hit = scene.Intersect(origin, dir, static_cast<float>(l.max_range_m));
        if (!hit.valid || hit.t < l.min_range_m) continue;
        const uint64_t key = Hash64(seed, frame, static_cast<uint64_t>(b) * 100000u + k, 3);
        const Eigen::Vector3f p = origin + hit.t * dir;
        const sim::SurfaceSample s = world.Surface(hit.object, p, hit.normal);
        if (HashUniform(key) < l.dropout + s.dropout * (1.0 - l.dropout)) continue;
        const double range =
            hit.t + l.range_noise_m * s.range_noise_scale * HashGaussian(Hash64(key, 1));
        const float incidence = std::abs(hit.normal.dot(dir));
        const float reflectance =
            std::clamp(static_cast<float>(s.reflectance * (0.6f + 0.4f * incidence) +
                                          l.reflectance_noise * HashGaussian(Hash64(key, 2))),
                       0.0f, 1.0f);
        rows[b].emplace_back(d_velo * static_cast<float>(range), reflectance);
      }
    });
    LidarScan scan;
    for (const auto& row : rows) {
      for (const auto& [p, refl] : row) {
        scan.points.push_back(p);
        scan.reflectance.push_back(refl);
      }
    }
    return scan;
  }
};

SequenceSimulator::SequenceSimulator(const SimOptions& options, size_t index)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  if (index >= options.sequences.size()) throw std::invalid_argument("no such sequence index");
  Impl& s = *impl_;
  s.options = options;
  s.name = options.sequences[index];
  s.seed = static_cast<uint64_t>(options.seeds[index]);
  s.frames = options.frames[index];
  s.world = sim::GenerateWorld(options.world, options.render, s.seed);
  s.device = rtcNewDevice(("threads=" + std::to_string(options.render.threads)).c_str());
  if (!s.device) throw std::runtime_error("Embree: cannot create a device");
  s.static_scene = std::make_unique<EmbreeScene>(s.device, s.world.static_mesh);

  // Calibration as KITTI writes it: P_i = K [I | t_i], Tr = cam0_from_velo.
  const SimCameraOptions& c = options.camera;
  Eigen::Matrix3d k;
  k << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1;
  auto projection = [&](const Eigen::Vector3d& t) {
    Matrix3x4d p;
    p.leftCols<3>() = k;
    p.col(3) = k * t;
    return p;
  };
  const Eigen::Vector3d t2(c.cam2_offset_m[0], c.cam2_offset_m[1], c.cam2_offset_m[2]);
  const Eigen::Vector3d t3(c.cam3_offset_m[0], c.cam3_offset_m[1], c.cam3_offset_m[2]);
  s.calibration.p0 = projection(Eigen::Vector3d::Zero());
  s.calibration.p1 = projection(Eigen::Vector3d(-c.baseline_m, 0, 0));
  s.calibration.p2 = projection(t2);
  s.calibration.p3 = projection(t3);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 4; ++col) s.calibration.tr(r, col) = c.tr[4 * r + col];
  s.calibration.cam0_from_velo = Rigid3d::FromMatrix3x4(s.calibration.tr);
  s.camera2 = PinholeCamera(c.fx, c.fy, c.cx, c.cy, c.width, c.height);
  s.cam0_from_cam2 = s.calibration.Cam2FromCam0().Inverse();
  s.vehicle_from_velo =
      Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, c.velodyne_height_m));
  s.vehicle_from_cam0 = s.vehicle_from_velo * s.calibration.cam0_from_velo.Inverse();

  s.world_from_vehicle =
      PlanTrajectory(s.world, options.trajectory, s.frames, s.seed).world_from_vehicle;
  const Rigid3d cam0_first_from_world = (s.world_from_vehicle[0] * s.vehicle_from_cam0).Inverse();
  for (const Rigid3d& world_from_vehicle : s.world_from_vehicle) {
    s.map_from_cam0.push_back(cam0_first_from_world * world_from_vehicle * s.vehicle_from_cam0);
  }
}

SequenceSimulator::~SequenceSimulator() = default;

const std::string& SequenceSimulator::name() const { return impl_->name; }
size_t SequenceSimulator::num_frames() const { return impl_->map_from_cam0.size(); }
const KittiCalibration& SequenceSimulator::calibration() const { return impl_->calibration; }
PinholeCamera SequenceSimulator::camera2() const { return impl_->camera2; }
const std::vector<Rigid3d>& SequenceSimulator::map_from_cam0() const {
  return impl_->map_from_cam0;
}
double SequenceSimulator::time_s(size_t frame) const { return impl_->Time(frame); }
cv::Mat SequenceSimulator::RenderImage(size_t frame) const { return impl_->Render(frame); }
LidarScan SequenceSimulator::Scan(size_t frame) const { return impl_->ScanFrame(frame); }

double SequenceSimulator::DepthAlongPixelRay(size_t frame, const Eigen::Vector2d& pixel) const {
  const Impl& s = *impl_;
  const FrameScene scene = s.Scene(frame);
  const Rigid3d world_from_cam = s.WorldFromCam2(frame);
  const Eigen::Vector3d d_cam((pixel.x() - s.camera2.cx) / s.camera2.fx,
                              (pixel.y() - s.camera2.cy) / s.camera2.fy, 1.0);
  const Eigen::Vector3f dir = (world_from_cam.rotation * d_cam).normalized().cast<float>();
  const Hit hit = scene.Intersect(world_from_cam.translation.cast<float>(), dir, 1e4f);
  return hit.valid ? hit.t : -1.0;
}

void SequenceSimulator::Write(const std::string& root, bool progress) const {
  const Impl& s = *impl_;
  const fs::path seq = fs::path(root) / "sequences" / s.name;
  std::error_code ec;
  fs::create_directories(seq / "image_2", ec);
  fs::create_directories(seq / "velodyne", ec);
  fs::create_directories(fs::path(root) / "poses", ec);
  if (ec)
    throw FileError(seq.string() + ": cannot create the output folders (" + ec.message() + ")");
  WriteTextFileAtomically((seq / "calib.txt").string(), FormatMatrix("P0:", s.calibration.p0) +
                                                            FormatMatrix("P1:", s.calibration.p1) +
                                                            FormatMatrix("P2:", s.calibration.p2) +
                                                            FormatMatrix("P3:", s.calibration.p3) +
                                                            FormatMatrix("Tr:", s.calibration.tr));
  std::string times;
  char buf[32];
  for (size_t f = 0; f < num_frames(); ++f) {
    std::snprintf(buf, sizeof(buf), "%.6e\n", s.Time(f));
    times += buf;
  }
  WriteTextFileAtomically((seq / "times.txt").string(), times);
  ProgressBar bar("simulate " + s.name, num_frames(), progress);
  for (size_t f = 0; f < num_frames(); ++f) {
    std::snprintf(buf, sizeof(buf), "%06zu", f);
    WritePng((seq / "image_2" / (std::string(buf) + ".png")).string(), s.Render(f));
    WriteVelodyneBin((seq / "velodyne" / (std::string(buf) + ".bin")).string(), s.ScanFrame(f));
    bar.Update(f + 1);
  }
  // Poses last: a sequence without its poses file was interrupted.
  WriteKittiPoses((fs::path(root) / "poses" / (s.name + ".txt")).string(), s.map_from_cam0);
  bar.Finish();
}

void SimulateDataset(const SimOptions& options, const std::string& root, bool progress) {
  options.Check();
  for (size_t i = 0; i < options.sequences.size(); ++i) {
    SequenceSimulator(options, i).Write(root, progress);
  }
}

// -----------------------------------------------------------------------------------------------
// Options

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
