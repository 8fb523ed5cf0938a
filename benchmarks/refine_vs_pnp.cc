// Timing app: lhmap's robust, heat-weighted refinement against OpenCV's solvePnP (iterative, from
// the same start) and solvePnPRansac on the same synthetic 3D-2D correspondences (5000 points,
// 1-3 px noise, 0-50% outliers, starts within +-2 m and +-10 deg). Prints medians as a table.
//
//   refine_vs_pnp [--trials N] [--points N] [--seed S]
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <string>
#include <vector>

#include "lhmap/core/parallel.h"
#include "lhmap/solver/refine.h"
#include "lhmap/solver/synthetic.h"

namespace {

using lhmap::Correspondence;
using lhmap::Rigid3d;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

struct Stats {
  std::vector<double> t_m, r_deg, ms;
  int failures = 0;
};

void ToCv(const Rigid3d& cam_from_map, cv::Mat* rvec, cv::Mat* tvec) {
  const Eigen::AngleAxisd aa(cam_from_map.rotation);
  const Eigen::Vector3d r = aa.axis() * aa.angle();
  *rvec = (cv::Mat_<double>(3, 1) << r.x(), r.y(), r.z());
  *tvec = (cv::Mat_<double>(3, 1) << cam_from_map.translation.x(), cam_from_map.translation.y(),
           cam_from_map.translation.z());
}

Rigid3d FromCv(const cv::Mat& rvec, const cv::Mat& tvec) {
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  const double angle = r.norm();
  const Eigen::Quaterniond q = angle < 1e-15
                                   ? Eigen::Quaterniond::Identity()
                                   : Eigen::Quaterniond(Eigen::AngleAxisd(angle, r / angle));
  return Rigid3d(q, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

template <typename F>
double TimeMs(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void Record(Stats* s, bool ok, const Rigid3d& est, const Rigid3d& gt, double ms) {
  s->ms.push_back(ms);
  if (!ok) {
    ++s->failures;
    s->t_m.push_back(1e9);
    s->r_deg.push_back(1e9);
    return;
  }
  const lhmap::PoseError e = lhmap::ComputePoseError(est, gt);
  s->t_m.push_back(e.translation_m);
  s->r_deg.push_back(e.rotation_deg);
}

}  // namespace

int main(int argc, char** argv) {
  int trials = 30, points = 5000;
  unsigned long seed = 1;
  for (int i = 1; i < argc; ++i) {
    auto next = [&](const char* flag) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "refine_vs_pnp: %s needs a value\n", flag);
        std::exit(2);
      }
      return std::atol(argv[++i]);
    };
    if (!std::strcmp(argv[i], "--trials"))
      trials = static_cast<int>(next("--trials"));
    else if (!std::strcmp(argv[i], "--points"))
      points = static_cast<int>(next("--points"));
    else if (!std::strcmp(argv[i], "--seed"))
      seed = static_cast<unsigned long>(next("--seed"));
    else {
      std::fprintf(stderr, "usage: refine_vs_pnp [--trials N] [--points N] [--seed S]\n");
      return 2;
    }
  }
  // One thread each: OpenCV's, and lhmap's blocks on OpenMP's threads (core/parallel.h), which
  // would otherwise take both cores.
  cv::setNumThreads(1);
  lhmap::SetParallelThreads(1);
  lhmap::RefinerOptions options;      // defaults: Cauchy 3 px, 3 annealing stages, 1 thread
  const double outlier_weight = 0.1;  // what a heat map that recognises outliers might give

  std::printf(
      "lhmap refinement vs OpenCV PnP: %d points, %d trials per row, 1-3 px noise, "
      "starts within +-2 m / +-10 deg, 1 thread\n",
      points, trials);
  std::printf(
      "median translation error [m] / rotation error [deg] / time per solve [ms]; the last column "
      "is solvePnPRansac's median time over lhmap's (uniform, heat-weighted)\n\n");
  std::printf(
      "| outliers | lhmap (uniform) | lhmap (heat-weighted) | solvePnP iterative | "
      "solvePnPRansac | RANSAC time / lhmap time |\n|---|---|---|---|---|---|\n");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> noise(1.0, 3.0);
  for (int warmup = 0; warmup < 2; ++warmup) {  // the first heavy run after boot is slow
    lhmap::SyntheticProblem p = lhmap::MakeSyntheticProblem(rng, points, 2.0, 0.2);
    Rigid3d est = lhmap::PerturbPose(rng, p.gt_cam_from_map, 2.0, 10.0);
    lhmap::RefinePose(options, p.camera, p.correspondences, {}, &est, nullptr);
  }
  for (double rate : {0.0, 0.1, 0.2, 0.3, 0.4, 0.5}) {
    Stats ours, weighted, pnp, ransac;
    for (int t = 0; t < trials; ++t) {
      const lhmap::SyntheticProblem p =
          lhmap::MakeSyntheticProblem(rng, points, noise(rng), rate, outlier_weight);
      const Rigid3d start = lhmap::PerturbPose(rng, p.gt_cam_from_map, 2.0, 10.0);
      std::vector<Correspondence> uniform = p.correspondences;
      for (auto& c : uniform) c.weight = 1.0;

      Rigid3d est = start;
      bool ok = false;
      double ms = TimeMs(
          [&] { ok = lhmap::RefinePose(options, p.camera, uniform, {}, &est, nullptr).success; });
      Record(&ours, ok, est, p.gt_cam_from_map, ms);

      est = start;
      ms = TimeMs([&] {
        ok = lhmap::RefinePose(options, p.camera, p.correspondences, {}, &est, nullptr).success;
      });
      Record(&weighted, ok, est, p.gt_cam_from_map, ms);

      std::vector<cv::Point3d> object;
      std::vector<cv::Point2d> image;
      for (const auto& c : p.correspondences) {
        object.emplace_back(c.point_in_map.x(), c.point_in_map.y(), c.point_in_map.z());
        image.emplace_back(c.target_px.x(), c.target_px.y());
      }
      cv::Mat k;
      cv::eigen2cv(p.camera.K(), k);
      cv::Mat rvec, tvec;
      ToCv(start, &rvec, &tvec);
      ms = TimeMs([&] {
        ok =
            cv::solvePnP(object, image, k, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
      });
      Record(&pnp, ok, FromCv(rvec, tvec), p.gt_cam_from_map, ms);

      cv::Mat rvec_r, tvec_r;
      ms =
          TimeMs([&] { ok = cv::solvePnPRansac(object, image, k, cv::noArray(), rvec_r, tvec_r); });
      Record(&ransac, ok, ok ? FromCv(rvec_r, tvec_r) : Rigid3d(), p.gt_cam_from_map, ms);
    }
    auto cell = [](const Stats& s) {
      char buf[96];
      std::snprintf(buf, sizeof(buf), "%.4f / %.3f / %.1f%s", Median(s.t_m), Median(s.r_deg),
                    Median(s.ms),
                    s.failures ? (" (" + std::to_string(s.failures) + " failed)").c_str() : "");
      return std::string(buf);
    };
    std::printf("| %3.0f%% | %s | %s | %s | %s | %.1fx, %.1fx |\n", 100 * rate, cell(ours).c_str(),
                cell(weighted).c_str(), cell(pnp).c_str(), cell(ransac).c_str(),
                Median(ransac.ms) / Median(ours.ms), Median(ransac.ms) / Median(weighted.ms));
    std::fflush(stdout);
  }
  return 0;
}
