#include "trajectory.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "lhmap/core/random.h"

namespace lhmap::sim {

Trajectory PlanTrajectory(const World& world, const SimTrajectoryOptions& o, int frames,
                          uint64_t seed) {
  std::mt19937_64 rng(Hash64(seed, 7));
  // Drivable intersections exclude the outermost (virtual) roads.
  const int nx = static_cast<int>(world.road_x.size()) - 2,
            ny = static_cast<int>(world.road_y.size()) - 2;
  auto node = [&](int i, int j) {
    return Eigen::Vector2d(world.road_x[i + 1], world.road_y[j + 1]);
  };
  const int i0 = static_cast<int>(UniformIndex(rng, nx - 1));
  const int j0 = static_cast<int>(UniformIndex(rng, ny - 1));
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
    const auto next = options[UniformIndex(rng, options.size())];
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
        ValueNoise(Eigen::Vector3f(static_cast<float>(s[k] / 150.0), 0.5f, 0.5f), speed_seed);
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

}  // namespace lhmap::sim
