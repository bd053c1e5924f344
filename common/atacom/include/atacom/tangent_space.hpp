#pragma once
// Linear algebra of one ATACOM step: the minimum-norm (pseudo-inverse) solution of J x = b and an
// orthonormal basis of ker J, plain (QR or SVD) or smooth (Algorithm 3: orthogonal Procrustes
// against a reference frame T).
//
// J is m x n with m <= n (constraints x augmented controls). The solver is sized once; compute()
// with a matrix of that size does not allocate in the full-rank case.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

namespace airhockey::atacom {

enum class BasisMethod { qr, svd };

class TangentSpaceSolver {
 public:
  /// m rows (constraints), n columns (augmented controls), basis_dim = wanted basis columns
  /// (n - m when J has full row rank). Throws std::invalid_argument for m < 0, basis_dim < 1,
  /// or m + basis_dim > n.
  TangentSpaceSolver(int m, int n, int basis_dim);

  /// Relative rank threshold: singular directions below threshold * (largest pivot) are dropped.
  void set_rank_threshold(double threshold);

  /// Factorises J (m x n). Returns the numerical rank.
  int compute(const Eigen::Ref<const Eigen::MatrixXd>& j, BasisMethod method);

  int rank() const { return rank_; }
  bool full_rank() const { return rank_ == m_; }

  /// x = J^+ b (minimum-norm least-squares solution). Returns the residual |J x - b|.
  double solve(const Eigen::Ref<const Eigen::VectorXd>& b, Eigen::Ref<Eigen::VectorXd> x);

  /// An orthonormal n x basis_dim matrix whose columns lie in ker J. When J has lost rank the
  /// kernel is larger than basis_dim: the plain basis takes its first basis_dim directions, the
  /// smooth basis the ones closest to T.
  const Eigen::MatrixXd& plain_basis();
  /// Algorithm 3: B' = B Q with Q = A V^T from the SVD A S V^T of B^T T (T is n x basis_dim with
  /// orthonormal columns). Continuous in J wherever B^T T keeps full rank.
  const Eigen::MatrixXd& smooth_basis(const Eigen::Ref<const Eigen::MatrixXd>& t);

  /// The whole kernel (n x (n - rank)) from the last compute().
  Eigen::Ref<const Eigen::MatrixXd> kernel() const {
    return kernel_.leftCols(n_ - rank_);
  }

 private:
  int m_, n_, p_;
  int rank_ = 0;
  BasisMethod method_ = BasisMethod::qr;
  double threshold_ = 1e-10;
  Eigen::MatrixXd jt_;                          // J^T, n x m
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr_;  // of J^T
  Eigen::JacobiSVD<Eigen::MatrixXd> svd_full_;  // of J, for BasisMethod::svd
  Eigen::MatrixXd kernel_;                      // n x n, first n - rank columns used
  Eigen::MatrixXd basis_;                       // n x p
  Eigen::MatrixXd procrustes_;                  // (n - rank) x p
  Eigen::JacobiSVD<Eigen::MatrixXd> svd_small_; // of B^T T
  Eigen::MatrixXd rotation_;                    // (n - rank) x p
  Eigen::VectorXd work_n_, work_m_, y_;
  Eigen::MatrixXd gram_, inv_sqrt_;             // U0^T U0 and its inverse square root
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig_;
};

}  // namespace airhockey::atacom
