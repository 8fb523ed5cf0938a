#include "lhmap/solver/costs.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "lhmap/core/parallel.h"

namespace lhmap {

Matrix6d SqrtInformation(const Matrix6d& covariance) {
  if (!covariance.allFinite() || !covariance.isApprox(covariance.transpose(), 1e-9)) {
    throw std::invalid_argument("covariance must be finite and symmetric");
  }
  const Matrix6d information = covariance.inverse();
  Eigen::LLT<Matrix6d> llt(information);
  if (llt.info() != Eigen::Success || !information.allFinite()) {
    throw std::invalid_argument("covariance must be positive definite");
  }
  // information = L L^T, so S = L^T gives S^T S = information.
  return llt.matrixL().transpose();
}

void RobustResidualScale(double s, double w, const double rho[3], double* g, double* dg_ds) {
  if (s > 1e-16) {
    *g = std::sqrt(w * rho[0] / s);
    *dg_ds = *g > 0.0 ? w * (rho[1] * s - rho[0]) / (2.0 * *g * s * s) : 0.0;
  } else {  // rho(s) = s + O(s^2) for Ceres' losses
    *g = std::sqrt(w * rho[1]);
    *dg_ds = 0.0;
  }
}

void WriteReducedResidual(const Matrix6d& h, const Vector6d& b, double cost2,
                          const double* pose_block, double* residuals, double* jacobian) {
  Eigen::Map<Eigen::Matrix<double, 7, 1>> e(residuals);
  if (jacobian == nullptr) {
    e.setZero();
    e[6] = std::sqrt(cost2);
    return;
  }
  // H = V D V^T = R^T R with R = D^1/2 V^T (also for a rank-deficient H), and R^T y = b.
  Eigen::SelfAdjointEigenSolver<Matrix6d> eig(h);
  const Vector6d d = eig.eigenvalues().cwiseMax(0.0);
  const Matrix6d& vecs = eig.eigenvectors();
  const double tiny = 1e-12 * std::max(1.0, d.maxCoeff());
  Matrix6d r_factor;
  Vector6d y;
  const Vector6d vt_b = vecs.transpose() * b;
  for (int k = 0; k < 6; ++k) {
    const double sqrt_d = std::sqrt(d[k]);
    r_factor.row(k) = sqrt_d * vecs.col(k).transpose();
    y[k] = d[k] > tiny ? vt_b[k] / sqrt_d : 0.0;
  }
  e.head<6>() = y;
  e[6] = std::sqrt(std::max(0.0, cost2 - y.squaredNorm()));
  // Ceres multiplies the ambient Jacobian by the manifold's PlusJacobian P (7x6); returning
  // [R; 0] * M with M = MinusJacobian (6x7, M * P = I) hands it exactly [R; 0].
  static const PoseManifold manifold;
  Eigen::Matrix<double, 6, 7, Eigen::RowMajor> minus_jacobian;
  manifold.MinusJacobian(pose_block, minus_jacobian.data());
  Eigen::Map<Eigen::Matrix<double, 7, 7, Eigen::RowMajor>> jac(jacobian);
  jac.topRows<6>() = r_factor * minus_jacobian;
  jac.row(6).setZero();
}

namespace {

// A number no other ReprojectionNormalCost of this process has: what its evaluation cache is
// keyed by (an address could be reused by a later cost).
uint64_t NextReprojectionCostId() {
  static std::atomic<uint64_t> next{1};
  return next++;
}

}  // namespace

ReprojectionNormalCost::ReprojectionNormalCost(const PinholeCamera& camera, double sigma_px,
                                               std::vector<Eigen::Vector3d> points_in_map,
                                               std::vector<Eigen::Vector2d> targets_px,
                                               std::vector<double> weights)
    : camera_(camera),
      inv_sigma_(1.0 / sigma_px),
      num_points_(points_in_map.size()),
      id_(NextReprojectionCostId()) {
  if (targets_px.size() != num_points_ || weights.size() != num_points_) {
    throw std::invalid_argument("ReprojectionNormalCost: " + std::to_string(num_points_) +
                                " points but " + std::to_string(targets_px.size()) +
                                " targets and " + std::to_string(weights.size()) + " weights");
  }
  const size_t padded = (num_points_ + kLanes - 1) / kLanes * kLanes;
  for (std::vector<double>* v : {&x_, &y_, &z_, &target_u_, &target_v_, &weights_}) {
    v->resize(padded);
  }
  for (size_t i = 0; i < padded; ++i) {
    const size_t k = std::min(i, num_points_ - 1);  // the padding repeats the last point...
    x_[i] = points_in_map[k].x();
    y_[i] = points_in_map[k].y();
    z_[i] = points_in_map[k].z();
    target_u_[i] = targets_px[k].x() * inv_sigma_;
    target_v_[i] = targets_px[k].y() * inv_sigma_;
    weights_[i] = i < num_points_ ? weights[k] : 0.0;  // ...at weight 0: it adds nothing
  }
}

namespace {

// The per-point values of a cost's last evaluation on this thread, in its padded
// structure-of-arrays layout, with what they were computed from. Levenberg-Marquardt evaluates
// the cost at each candidate pose and then, when it takes the step, the Jacobian at the same pose:
// that evaluation finds the projection and the loss here and only adds up the normal equations.
struct ReprojectionCache {
  uint64_t owner = 0;  // the cost's id; 0: nothing cached
  std::array<double, 7> pose_block{};
  bool in_front = false;  // every point in front of the camera
  double cost2 = 0.0;
  std::vector<double> u, v, inv_z, r0, r1, s, rho0, rho1;

  bool Holds(uint64_t id, const double* block) const {
    return owner == id && std::equal(pose_block.begin(), pose_block.end(), block);
  }
  void Resize(size_t n) {
    for (std::vector<double>* x : {&u, &v, &inv_z, &r0, &r1, &s, &rho0, &rho1}) x->resize(n);
  }
};

// The function attribute that compiles a kernel twice, for AVX2 and for the baseline x86-64
// (SSE2), the loader picking the one the CPU runs; elsewhere the one baseline build.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define LHMAP_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define LHMAP_VECTOR_CLONES
#endif

constexpr int kLanes = ReprojectionNormalCost::kLanes;
// ReprojectionNormalCost's points per block of work (ForEachBlock): whole lanes.
constexpr int64_t kReprojectionPointsPerBlock = 512;
static_assert(kReprojectionPointsPerBlock % kLanes == 0, "a block holds whole lanes");

// H's upper triangle (21 values) and b, each summed in kLanes lanes.
struct LaneSums {
  double h[21][kLanes] = {};
  double b[6][kLanes] = {};
};

// Step 1: each point's normalized image coordinates (u, v), 1/z and whitened residual r with
// s = |r|^2. Returns false if a point lies behind the camera (closer than kMinPointDepthM).
LHMAP_VECTOR_CLONES
bool ProjectPoints(const double* rotation_row_major, const double* translation, double fx,
                   double fy, double cx, double cy, const double* __restrict x,
                   const double* __restrict y, const double* __restrict z,
                   const double* __restrict target_u, const double* __restrict target_v,
                   size_t begin, size_t end, ReprojectionCache* out) {
  const double m0 = rotation_row_major[0], m1 = rotation_row_major[1], m2 = rotation_row_major[2];
  const double m3 = rotation_row_major[3], m4 = rotation_row_major[4], m5 = rotation_row_major[5];
  const double m6 = rotation_row_major[6], m7 = rotation_row_major[7], m8 = rotation_row_major[8];
  const double t0 = translation[0], t1 = translation[1], t2 = translation[2];
  double* __restrict u_out = out->u.data();
  double* __restrict v_out = out->v.data();
  double* __restrict inv_z_out = out->inv_z.data();
  double* __restrict r0_out = out->r0.data();
  double* __restrict r1_out = out->r1.data();
  double* __restrict s_out = out->s.data();
  int behind = 0;
  for (size_t k = begin; k < end; ++k) {
    const double px = m0 * x[k] + m1 * y[k] + m2 * z[k] + t0;
    const double py = m3 * x[k] + m4 * y[k] + m5 * z[k] + t1;
    const double pz = m6 * x[k] + m7 * y[k] + m8 * z[k] + t2;
    behind |= pz < kMinPointDepthM;
    const double inv_z = 1.0 / pz;
    const double u = px * inv_z, v = py * inv_z;
    const double r0 = fx * u + cx - target_u[k], r1 = fy * v + cy - target_v[k];
    u_out[k] = u;
    v_out[k] = v;
    inv_z_out[k] = inv_z;
    r0_out[k] = r0;
    r1_out[k] = r1;
    s_out[k] = r0 * r0 + r1 * r1;
  }
  return behind == 0;
}

// Step 2 (scalar: the loss is Ceres' virtual LossFunction): each point's rho(s) and rho'(s), and
// the cost sum w_i rho(s_i) of points [begin, end), summed in their order.
double ApplyLoss(const ceres::LossFunction* loss, const double* weights, size_t begin, size_t end,
                 ReprojectionCache* io) {
  double cost2 = 0.0;
  for (size_t i = begin; i < end; ++i) {
    double rho[3] = {io->s[i], 1.0, 0.0};
    if (loss != nullptr) loss->Evaluate(io->s[i], rho);
    io->rho0[i] = rho[0];
    io->rho1[i] = rho[1];
    cost2 += weights[i] * rho[0];
  }
  return cost2;
}

// Step 3: adds J_i^T J_i to H and J_i^T rt_i to b for the points' robust residuals
// rt_i = g(s_i) r_i, each of kLanes lanes summing its own points.
LHMAP_VECTOR_CLONES
void AccumulateNormalEquations(const ReprojectionCache& in, const double* __restrict weights,
                               size_t begin, size_t end, double fx, double fy, LaneSums* sums) {
  const double* __restrict u_in = in.u.data();
  const double* __restrict v_in = in.v.data();
  const double* __restrict inv_z_in = in.inv_z.data();
  const double* __restrict r0_in = in.r0.data();
  const double* __restrict r1_in = in.r1.data();
  const double* __restrict s_in = in.s.data();
  const double* __restrict rho0_in = in.rho0.data();
  const double* __restrict rho1_in = in.rho1.data();
  double(&h_lanes)[21][kLanes] = sums->h;
  double(&b_lanes)[6][kLanes] = sums->b;
  for (size_t i = begin; i < end; i += kLanes) {
    // Each step below is one loop over the lanes, the form the compiler vectorizes.
    // g and dg/ds as RobustResidualScale computes them, with selects in place of its branches.
    double g[kLanes], two_dg_ds[kLanes], r0[kLanes], r1[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const size_t k = i + l;
      const double s = s_in[k], w = weights[k], rho0 = rho0_in[k], rho1 = rho1_in[k];
      const bool tiny = !(s > 1e-16);
      const double s_safe = tiny ? 1.0 : s;
      const double gl = std::sqrt(tiny ? w * rho1 : w * rho0 / s_safe);
      const double g_safe = gl > 0.0 ? gl : 1.0;
      const double dg = w * (rho1 * s_safe - rho0) / (g_safe * s_safe * s_safe);
      g[l] = gl;
      two_dg_ds[l] = tiny || !(gl > 0.0) ? 0.0 : dg;
      r0[l] = r0_in[k];
      r1[l] = r1_in[k];
    }
    // d r / d delta for Plus(x, delta) = [Exp(dtheta) | dt] x, where dp = -[p]x dtheta + dt.
    double d0[6][kLanes], d1[6][kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const size_t k = i + l;
      const double u = u_in[k], v = v_in[k], a = fx * inv_z_in[k], c = fy * inv_z_in[k];
      d0[0][l] = -fx * u * v;
      d0[1][l] = fx * (1.0 + u * u);
      d0[2][l] = -fx * v;
      d0[3][l] = a;
      d0[4][l] = 0.0;
      d0[5][l] = -a * u;
      d1[0][l] = -fy * (1.0 + v * v);
      d1[1][l] = fy * u * v;
      d1[2][l] = fy * u;
      d1[3][l] = 0.0;
      d1[4][l] = c;
      d1[5][l] = -c * v;
    }
    // d rt = (g I + 2 g'(s) r r^T) d r, and rt = g r.
    double j0[6][kLanes], j1[6][kLanes], e0[kLanes], e1[kLanes];
    for (int j = 0; j < 6; ++j) {
      for (int l = 0; l < kLanes; ++l) {
        const double rdr = r0[l] * d0[j][l] + r1[l] * d1[j][l];
        j0[j][l] = g[l] * d0[j][l] + two_dg_ds[l] * r0[l] * rdr;
        j1[j][l] = g[l] * d1[j][l] + two_dg_ds[l] * r1[l] * rdr;
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      e0[l] = g[l] * r0[l];
      e1[l] = g[l] * r1[l];
    }
    for (int row = 0, k = 0; row < 6; ++row) {
      for (int l = 0; l < kLanes; ++l) b_lanes[row][l] += j0[row][l] * e0[l] + j1[row][l] * e1[l];
      for (int col = row; col < 6; ++col, ++k) {
        for (int l = 0; l < kLanes; ++l) {
          h_lanes[k][l] += j0[row][l] * j0[col][l] + j1[row][l] * j1[col][l];
        }
      }
    }
  }
}

}  // namespace

void ReprojectionNormalCost::set_loss(const ceres::LossFunction* loss) {
  loss_ = loss;
  id_ = NextReprojectionCostId();  // what the cache holds was computed with the former loss
}

bool ReprojectionNormalCost::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  const Rigid3d cam_from_map = FromPoseBlock(parameters[0]);
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> rotation =
      cam_from_map.rotation.toRotationMatrix();
  const bool want_jacobian = jacobians != nullptr && jacobians[0] != nullptr;
  const double fx = camera_.fx * inv_sigma_, fy = camera_.fy * inv_sigma_;
  // The cache by reference: in the blocks' lambdas on other threads the name `cache` would be
  // their own thread's.
  thread_local ReprojectionCache this_threads_cache;
  ReprojectionCache& cache = this_threads_cache;
  // The points in blocks on OpenMP's threads (core/parallel.h), each block's sums added in block
  // order: the same numbers on any number of threads.
  const int64_t padded = static_cast<int64_t>(x_.size());
  const int64_t blocks = NumBlocks(padded, kReprojectionPointsPerBlock);
  auto block_end = [&](int64_t end) {  // a block's last point, the padding left out of the loss
    return std::min(static_cast<size_t>(end), num_points_);
  };
  if (!cache.Holds(id_, parameters[0])) {
    cache.owner = 0;  // invalid until it is filled
    cache.Resize(x_.size());
    std::vector<char> in_front(static_cast<size_t>(blocks), 1);
    std::vector<double> cost2(static_cast<size_t>(blocks), 0.0);
    ForEachBlock(
        padded, kReprojectionPointsPerBlock, [&](int64_t block, int64_t begin, int64_t end) {
          in_front[block] = ProjectPoints(
              rotation.data(), cam_from_map.translation.data(), fx, fy, camera_.cx * inv_sigma_,
              camera_.cy * inv_sigma_, x_.data(), y_.data(), z_.data(), target_u_.data(),
              target_v_.data(), static_cast<size_t>(begin), static_cast<size_t>(end), &cache);
          if (!in_front[block]) return;
          const size_t last = block_end(end);
          if (static_cast<size_t>(begin) < last) {
            cost2[block] =
                ApplyLoss(loss_, weights_.data(), static_cast<size_t>(begin), last, &cache);
          }
          // The padding (weight 0) adds nothing to the normal equations.
          for (int64_t k = std::max<int64_t>(begin, static_cast<int64_t>(last)); k < end; ++k) {
            cache.rho0[k] = cache.rho1[k] = 0.0;
          }
        });
    cache.in_front = std::all_of(in_front.begin(), in_front.end(), [](char f) { return f != 0; });
    cache.cost2 = 0.0;
    for (double c : cost2) cache.cost2 += c;
    std::copy(parameters[0], parameters[0] + 7, cache.pose_block.begin());
    cache.owner = id_;
  }
  if (!cache.in_front) return false;
  std::vector<LaneSums> sums(want_jacobian ? static_cast<size_t>(blocks) : 0);
  if (want_jacobian) {
    ForEachBlock(padded, kReprojectionPointsPerBlock,
                 [&](int64_t block, int64_t begin, int64_t end) {
                   AccumulateNormalEquations(cache, weights_.data(), static_cast<size_t>(begin),
                                             static_cast<size_t>(end), fx, fy, &sums[block]);
                 });
  }
  Matrix6d h = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  for (const LaneSums& block : sums) {
    for (int row = 0, k = 0; row < 6; ++row) {
      for (int l = 0; l < kLanes; ++l) b[row] += block.b[row][l];
      for (int col = row; col < 6; ++col, ++k) {
        for (int l = 0; l < kLanes; ++l) h(row, col) += block.h[k][l];
      }
    }
  }
  for (int row = 0; row < 6; ++row) {
    for (int col = row + 1; col < 6; ++col) h(col, row) = h(row, col);
  }
  WriteReducedResidual(h, b, cache.cost2, parameters[0], residuals,
                       want_jacobian ? jacobians[0] : nullptr);
  return true;
}

ceres::CostFunction* EdgeDistanceError::Create(const Interpolator* field,
                                               const Eigen::Vector3d& point_in_map,
                                               const PinholeCamera& camera, double sigma_px) {
  return new ceres::AutoDiffCostFunction<EdgeDistanceError, 1, 7>(
      new EdgeDistanceError(field, point_in_map, camera, sigma_px));
}

EdgeNormalCost::EdgeNormalCost(const EdgeDistanceError::Interpolator* field,
                               const PinholeCamera& camera, double sigma_px,
                               std::vector<Eigen::Vector3d> points_in_map,
                               const ceres::LossFunction* loss)
    : field_(field),
      camera_(camera),
      inv_sigma_(1.0 / sigma_px),
      points_(std::move(points_in_map)),
      loss_(loss) {}

bool EdgeNormalCost::Evaluate(double const* const* parameters, double* residuals,
                              double** jacobians) const {
  const Rigid3d cam_from_map = FromPoseBlock(parameters[0]);
  const Eigen::Matrix3d rotation = cam_from_map.rotation.toRotationMatrix();
  const Eigen::Vector3d translation = cam_from_map.translation;
  const bool want_jacobian = jacobians != nullptr && jacobians[0] != nullptr;
  // The points in blocks on OpenMP's threads (core/parallel.h), each block's sums added in block
  // order: the same numbers on any number of threads.
  struct Sums {
    Matrix6d h = Matrix6d::Zero();
    Vector6d b = Vector6d::Zero();
    double cost2 = 0.0;
    bool in_front = true;
  };
  constexpr int64_t kPointsPerBlock = 256;
  const int64_t n = static_cast<int64_t>(points_.size());
  std::vector<Sums> sums(static_cast<size_t>(NumBlocks(n, kPointsPerBlock)));
  ForEachBlock(n, kPointsPerBlock, [&](int64_t block, int64_t begin, int64_t end) {
    Sums& out = sums[static_cast<size_t>(block)];
    const double fx = camera_.fx, fy = camera_.fy, cx = camera_.cx, cy = camera_.cy;
    const double inv_sigma = inv_sigma_;
    for (int64_t k = begin; k < end; ++k) {
      const Eigen::Vector3d p = rotation * points_[k] + translation;
      if (p.z() < kMinPointDepthM) {
        out.in_front = false;
        return;
      }
      const double inv_z = 1.0 / p.z();
      const double un = p.x() * inv_z, vn = p.y() * inv_z;
      double d, dd_dv, dd_du;
      field_->Evaluate(fy * vn + cy, fx * un + cx, &d, &dd_dv, &dd_du);
      const double r = d * inv_sigma;
      const double s = r * r;
      double rho[3] = {s, 1.0, 0.0};
      if (loss_ != nullptr) loss_->Evaluate(s, rho);
      out.cost2 += rho[0];
      if (!want_jacobian) continue;
      double g, dg_ds;
      RobustResidualScale(s, 1.0, rho, &g, &dg_ds);
      // d(u, v) / d delta for Plus(x, delta) = [Exp(dtheta) | dt] x (dp = -[p]x dtheta + dt),
      // as in ReprojectionNormalCost; then the chain through the field's gradient.
      const double a = fx * inv_z, c = fy * inv_z;
      Eigen::Matrix<double, 2, 6> duv;
      duv << -fx * un * vn, fx * (1.0 + un * un), -fx * vn, a, 0.0, -a * un,  //
          -fy * (1.0 + vn * vn), fy * un * vn, fy * un, 0.0, c, -c * vn;
      const Eigen::Matrix<double, 1, 6> dr = inv_sigma * (dd_du * duv.row(0) + dd_dv * duv.row(1));
      const Eigen::Matrix<double, 1, 6> jt = (g + 2.0 * dg_ds * s) * dr;
      out.h.noalias() += jt.transpose() * jt;
      out.b.noalias() += jt.transpose() * (g * r);
    }
  });
  Matrix6d h = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  double cost2 = 0.0;
  for (const Sums& block : sums) {
    if (!block.in_front) return false;
    h += block.h;
    b += block.b;
    cost2 += block.cost2;
  }
  WriteReducedResidual(h, b, cost2, parameters[0], residuals,
                       want_jacobian ? jacobians[0] : nullptr);
  return true;
}

}  // namespace lhmap
