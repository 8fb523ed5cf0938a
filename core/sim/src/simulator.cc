#include "lhmap/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>
#include <thread>

#include "lhmap/core/config.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/progress.h"
#include "lhmap/core/sequence_motion.h"
#include "ray_scene.h"
#include "sim_world.h"
#include "trajectory.h"

namespace lhmap {
namespace fs = std::filesystem;
using sim::Hash64;
using sim::HashGaussian;
using sim::HashUniform;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

using sim::EmbreeScene;
using sim::FrameScene;
using sim::Hit;
using sim::ParallelRows;
using sim::PlanTrajectory;
using sim::Trajectory;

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
  std::optional<SequenceMotion> velo_motion;  // sweep_motion with two frames or more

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

  // The LiDAR's pose `offset_s` after the frame's time (SequenceMotion::MapFromVeloAt).
  Rigid3d WorldFromVeloAt(size_t frame, double offset_s) const {
    if (!velo_motion) return world_from_vehicle[frame] * vehicle_from_velo;
    return velo_motion->MapFromVeloAt(frame, offset_s);
  }

  LidarScan ScanFrame(size_t frame) const {
    const FrameScene scene = Scene(frame);
    const SimLidarOptions& l = options.lidar;
    // The sensor's pose per azimuth step: one for the whole scan, or (sweep_motion) its own.
    std::vector<Eigen::Matrix3f> rots(l.sweep_motion ? l.azimuth_steps : 1);
    std::vector<Eigen::Vector3f> origins(rots.size());
    for (size_t k = 0; k < rots.size(); ++k) {
      // Azimuth pi - 2 pi k / steps runs clockwise from behind; forward (k = steps / 2) is the
      // frame's time, one turn is one frame interval.
      const double offset_s = l.sweep_motion ? (static_cast<double>(k) / l.azimuth_steps - 0.5) /
                                                   options.trajectory.frame_rate_hz
                                             : 0.0;
      const Rigid3d world_from_velo = WorldFromVeloAt(frame, offset_s);
      rots[k] = world_from_velo.rotation.toRotationMatrix().cast<float>();
      origins[k] = world_from_velo.translation.cast<float>();
    }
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
        const size_t pose = l.sweep_motion ? static_cast<size_t>(k) : 0;
        const Eigen::Vector3f& origin = origins[pose];
        const Eigen::Vector3f dir = rots[pose] * d_velo;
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
  if (options.lidar.sweep_motion && s.world_from_vehicle.size() >= 2) {
    std::vector<Rigid3d> world_from_velo;
    std::vector<double> times_s;
    for (size_t f = 0; f < s.world_from_vehicle.size(); ++f) {
      world_from_velo.push_back(s.world_from_vehicle[f] * s.vehicle_from_velo);
      times_s.push_back(s.Time(f));
    }
    s.velo_motion.emplace(std::move(world_from_velo), std::move(times_s));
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
  if (s.options.cmrnet_poses) {
    std::vector<Rigid3d> map_from_velo;
    for (const Rigid3d& p : s.map_from_cam0) {
      map_from_velo.push_back(p * s.calibration.cam0_from_velo);
    }
    WriteCmrnetPoses((fs::path(root) / "poses" / ("kitti-" + s.name + ".csv")).string(),
                     map_from_velo);
  }
  WriteKittiPoses((fs::path(root) / "poses" / (s.name + ".txt")).string(), s.map_from_cam0);
  bar.Finish();
}

void SimulateDataset(const SimOptions& options, const std::string& root, bool progress) {
  options.Check();
  for (size_t i = 0; i < options.sequences.size(); ++i) {
    SequenceSimulator(options, i).Write(root, progress);
  }
}

}  // namespace lhmap
