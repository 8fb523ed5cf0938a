#include "lhmap/solver/synthetic.h"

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

}  // namespace lhmap
