#include "atacom/tangent_space.hpp"

#include <cmath>
#include <algorithm>
#include <stdexcept>

namespace airhockey::atacom {

TangentSpaceSolver::TangentSpaceSolver(int m, int n, int basis_dim)
    // The eigen solver is constructed in place: Eigen leaves its status uninitialised until the
    // first compute(), and assigning a fresh one copied that indeterminate value (UBSan: "load of
    // value ... not a valid value for type 'ComputationInfo'", deploy/sanitize.sh, 2026-12-22).
    : m_(m), n_(n), p_(basis_dim), eig_(std::max(basis_dim, 1)) {
  if (m < 0 || basis_dim < 1 || m + basis_dim > n)
    throw std::invalid_argument("TangentSpaceSolver: need m >= 0, basis_dim >= 1 and m + basis_dim <= n");
  jt_.resize(n, m);
  qr_ = Eigen::ColPivHouseholderQR<Eigen::MatrixXd>(n, m);
  kernel_.resize(n, n);
  basis_.resize(n, p_);
  procrustes_.resize(n, p_);
  rotation_.resize(n, p_);
  svd_small_ = Eigen::JacobiSVD<Eigen::MatrixXd>(n - m, p_, Eigen::ComputeThinU | Eigen::ComputeThinV);
  work_n_.resize(n);
  work_m_.resize(m);
  y_.resize(n);
  gram_.resize(p_, p_);
  inv_sqrt_.resize(p_, p_);
  // One compute on the identity gives the solver a defined status, so that copies of this solver
  // (AtacomController is copyable) never read an indeterminate one.
  eig_.compute(Eigen::MatrixXd::Identity(p_, p_));
}

void TangentSpaceSolver::set_rank_threshold(double threshold) {
  if (!(threshold > 0.0) || !std::isfinite(threshold))
    throw std::invalid_argument("TangentSpaceSolver: rank threshold must be positive and finite");
  threshold_ = threshold;
}

int TangentSpaceSolver::compute(const Eigen::Ref<const Eigen::MatrixXd>& j, BasisMethod method) {
  method_ = method;
  jt_ = j.transpose();
  if (m_ == 0) {
    rank_ = 0;
    kernel_.setIdentity();
    return 0;
  }
  // J^T P = Q R: the first rank columns of Q span the row space of J, the rest its kernel.
  qr_.setThreshold(threshold_);
  qr_.compute(jt_);
  rank_ = static_cast<int>(qr_.rank());
  if (method == BasisMethod::qr) {
    // Only the kernel block of Q is formed: Q [0; I].
    const int k = n_ - rank_;
    auto ker = kernel_.leftCols(k);
    ker.setZero();
    ker.bottomRows(k).setIdentity();
    qr_.householderQ().applyThisOnTheLeft(ker, work_n_);
  } else {
    // Right singular vectors of the zero singular values span the kernel.
    if (svd_full_.rows() != m_ || svd_full_.cols() != n_)
      svd_full_ = Eigen::JacobiSVD<Eigen::MatrixXd>(m_, n_, Eigen::ComputeFullV);
    svd_full_.compute(j, Eigen::ComputeFullV);
    kernel_.leftCols(n_ - rank_) = svd_full_.matrixV().rightCols(n_ - rank_);
  }
  return rank_;
}

double TangentSpaceSolver::solve(const Eigen::Ref<const Eigen::VectorXd>& b,
                                 Eigen::Ref<Eigen::VectorXd> x) {
  if (m_ == 0) {
    x.setZero();
    return 0.0;
  }
  // J = P R^T Q^T; the minimum-norm solution lies in span(Q_1): x = Q_1 y, P R_1^T y = b.
  const auto& r = qr_.matrixQR();
  work_m_ = qr_.colsPermutation().transpose() * b;
  y_.setZero();
  if (rank_ == m_) {
    y_.head(m_) = r.topLeftCorner(m_, m_).triangularView<Eigen::Upper>().transpose().solve(work_m_);
  } else if (rank_ > 0) {
    // Rank lost: least squares on the rank x m upper-trapezoidal part (allocates; rare path).
    const Eigen::MatrixXd rt = r.topRows(rank_).triangularView<Eigen::Upper>().toDenseMatrix().transpose();
    y_.head(rank_) = rt.householderQr().solve(work_m_);
  }
  qr_.householderQ().applyThisOnTheLeft(y_, work_n_);
  x = y_;
  work_m_.noalias() = jt_.transpose() * x;
  work_m_ -= b;
  return work_m_.norm();
}

const Eigen::MatrixXd& TangentSpaceSolver::plain_basis() {
  basis_ = kernel_.leftCols(p_);
  return basis_;
}

const Eigen::MatrixXd& TangentSpaceSolver::smooth_basis(const Eigen::Ref<const Eigen::MatrixXd>& t) {
  const int k = n_ - rank_;
  // U0 = B^T T, SVD U0 = A S V^T, Q = A V^T, B' = B Q.
  auto u0 = procrustes_.topRows(k);
  u0.noalias() = kernel_.leftCols(k).transpose() * t;
  auto q = rotation_.topRows(k);
  // A V^T is the orthogonal polar factor of U0 = A S V^T. For square, well-conditioned U0 it is
  // computed faster as U0 (U0^T U0)^(-1/2) from a symmetric eigen-decomposition.
  bool done = false;
  if (k == p_) {
    gram_.noalias() = u0.transpose() * u0;
    eig_.compute(gram_);
    const auto& d = eig_.eigenvalues();
    if (eig_.info() == Eigen::Success && d.minCoeff() > 1e-10 * std::max(1.0, d.maxCoeff())) {
      inv_sqrt_.noalias() = eig_.eigenvectors() * d.cwiseSqrt().cwiseInverse().asDiagonal() *
                            eig_.eigenvectors().transpose();
      q.noalias() = u0 * inv_sqrt_;
      done = true;
    }
  }
  if (!done) {
    if (svd_small_.rows() != k)
      svd_small_ = Eigen::JacobiSVD<Eigen::MatrixXd>(k, p_, Eigen::ComputeThinU | Eigen::ComputeThinV);
    svd_small_.compute(u0, Eigen::ComputeThinU | Eigen::ComputeThinV);
    q.noalias() = svd_small_.matrixU() * svd_small_.matrixV().transpose();
  }
  basis_.noalias() = kernel_.leftCols(k) * q;
  return basis_;
}

}  // namespace airhockey::atacom
