#include "lhmap/solver/residuals.h"

#include <Eigen/Cholesky>
#include <stdexcept>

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

}  // namespace lhmap
