#include "lhmap/solver/synthetic.h"

#include <cmath>

namespace lhmap {

SyntheticProblem MakeSyntheticProblem(std::mt19937_64& rng, int num_points, double noise_px,
                                      double outlier_rate, double outlier_weight) {
  SyntheticProblem p;
  p.camera = PinholeCamera(718.856, 718.856, 607.1928, 185.2157, 1241, 376);
  std::uniform_real_distribution<double> uu(0.0, 1240.0), uv(0.0, 375.0), ud(5.0, 60.0),
      u01(0.0, 1.0), angle(-M_PI, M_PI);
  std::normal_distribution<double> noise(0.0, noise_px);
  // A camera somewhere in a map, looking in a random horizontal direction.
  const Rigid3d map_from_cam(
      Eigen::Quaterniond(Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitY())),
      Eigen::Vector3d(100.0 * u01(rng), 2.0 * u01(rng), 100.0 * u01(rng)));
  p.gt_cam_from_map = map_from_cam.Inverse();
  for (int i = 0; i < num_points; ++i) {
    const Eigen::Vector2d px(uu(rng), uv(rng));
    const Eigen::Vector3d point_in_cam = p.camera.BackProject(px, ud(rng));
    Correspondence c;
    c.point_in_map = map_from_cam * point_in_cam;
    const bool outlier = u01(rng) < outlier_rate;
    c.target_px = outlier ? Eigen::Vector2d(uu(rng), uv(rng))
                          : Eigen::Vector2d(px.x() + noise(rng), px.y() + noise(rng));
    c.weight = outlier ? outlier_weight : 1.0;
    p.correspondences.push_back(c);
    p.is_outlier.push_back(outlier);
  }
  return p;
}

Rigid3d PerturbPose(std::mt19937_64& rng, const Rigid3d& gt_cam_from_map, double max_t_m,
                    double max_r_deg) {
  std::uniform_real_distribution<double> t(-max_t_m, max_t_m), r(-max_r_deg, max_r_deg);
  const double k = M_PI / 180.0;
  const Rigid3d delta = Rigid3d::FromEulerXYZ(Eigen::Vector3d(r(rng), r(rng), r(rng)) * k,
                                              Eigen::Vector3d(t(rng), t(rng), t(rng)));
  return delta * gt_cam_from_map;
}

namespace {

constexpr double kRoadY = 1.6;   // camera frame, y down
constexpr double kWallZ = 25.0;  // a wall facing the camera

bool RoadPaint(double x, double z) {
  return std::fmod(x + 30.0, 3.0) < 0.3 || std::fmod(z, 7.0) < 0.5;
}
bool WallPaint(double x, double y) {
  return (std::fmod(x + 30.0, 2.3) < 0.8) != (std::fmod(y + 30.0, 1.7) < 0.6);
}

}  // namespace

SyntheticEdgeScene MakeSyntheticEdgeScene(const PinholeCamera& camera, uint64_t seed) {
  SyntheticEdgeScene s;
  s.camera = camera;
  s.gt_cam_from_map.rotation =
      Eigen::AngleAxisd(0.05, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()) *
      Eigen::Quaterniond::Identity();
  s.gt_cam_from_map.translation = Eigen::Vector3d(1.0, -0.5, 3.0);
  const Rigid3d map_from_cam = s.gt_cam_from_map.Inverse();
  auto add = [&](const Eigen::Vector3d& p_cam, bool paint) {
    s.points.push_back((map_from_cam * p_cam).cast<float>());
    s.intensity.push_back(paint ? 0.5f : 0.1f);
  };
  // Each sample jittered within its 0.1 m cell, as a scan's returns never line up with the
  // paint's borders.
  std::mt19937_64 jitter_rng(seed * 7919 + 1);
  std::uniform_real_distribution<double> jitter(-0.04, 0.04);
  for (double x0 = -12.0; x0 <= 12.0; x0 += 0.1) {
    for (double z0 = 4.0; z0 < kWallZ; z0 += 0.1) {
      const double x = x0 + jitter(jitter_rng), z = z0 + jitter(jitter_rng);
      add({x, kRoadY, z}, RoadPaint(x, z));
    }
  }
  for (double x0 = -15.0; x0 <= 15.0; x0 += 0.1) {
    for (double y0 = -6.0; y0 <= kRoadY; y0 += 0.1) {
      const double x = x0 + jitter(jitter_rng), y = std::min(kRoadY, y0 + jitter(jitter_rng));
      add({x, y, kWallZ}, WallPaint(x, y));
    }
  }
  s.hidden_begin = s.points.size();
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution coin(0.5);
  for (double x = -3.0; x <= 3.0; x += 0.1) {
    for (double y = -3.0; y <= 0.0; y += 0.1) add({x, y, kWallZ + 5.0}, coin(rng));
  }
  constexpr int kRays = 4;
  s.grey.create(camera.height, camera.width, CV_8UC1);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      int painted = 0;
      for (int sv = 0; sv < kRays; ++sv) {
        for (int su = 0; su < kRays; ++su) {
          const double dx = (u - 0.5 + (su + 0.5) / kRays - camera.cx) / camera.fx;
          const double dy = (v - 0.5 + (sv + 0.5) / kRays - camera.cy) / camera.fy;
          if (dy > 0.0 && kRoadY / dy < kWallZ) {
            const double t = kRoadY / dy;
            painted += RoadPaint(dx * t, t);
          } else {
            painted += WallPaint(dx * kWallZ, dy * kWallZ);
          }
        }
      }
      s.grey.at<uint8_t>(v, u) = static_cast<uint8_t>(60 + 140 * painted / (kRays * kRays));
    }
  }
  return s;
}

}  // namespace lhmap
