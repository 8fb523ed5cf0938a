#include "lhmap/core/perturbation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "lhmap/core/io.h"

namespace lhmap {

Rigid3d SamplePerturbation(std::mt19937_64& rng, double max_t_m, double max_r_deg,
                           double vertical_cap_m) {
  std::uniform_real_distribution<double> t(-max_t_m, max_t_m), r(-max_r_deg, max_r_deg);
  std::uniform_real_distribution<double> t_up(-std::min(max_t_m, vertical_cap_m), max_t_m);
  const double k = M_PI / 180.0;
  const Eigen::Vector3d euler(r(rng) * k, r(rng) * k, r(rng) * k);
  const Eigen::Vector3d translation(t(rng), t_up(rng), t(rng));
  return Rigid3d::FromEulerXYZ(euler, translation);
}

void ParsePerturbation(const std::string& text, double* max_t_m, double* max_r_deg) {
  std::string spaced = text;
  std::replace(spaced.begin(), spaced.end(), ',', ' ');
  std::vector<double> v;
  if (!ParseNumbers(spaced, &v) || v.size() != 2 || !(v[0] >= 0) || !(v[1] >= 0) ||
      !std::isfinite(v[0]) || !std::isfinite(v[1])) {
    throw std::invalid_argument(
        "--perturb '" + text + "': expected T_M,R_DEG with two non-negative numbers, e.g. 0.3,1.5");
  }
  *max_t_m = v[0];
  *max_r_deg = v[1];
}

}  // namespace lhmap
