#include "atacom/second_order.hpp"

#include <cmath>
#include <memory>
#include <stdexcept>

namespace airhockey::atacom {

ConstraintSet second_order_constraints(const ConstraintSet& position_set, double zeta_gain,
                                       double fd_step) {
  if (!(zeta_gain > 0.0) || !std::isfinite(zeta_gain) || !(fd_step > 0.0))
    throw std::invalid_argument("second_order_constraints: zeta_gain and fd_step must be positive");
  if (position_set.z_dim() != 0)
    throw std::invalid_argument("second_order_constraints: sets with uncontrollable state are not supported");
  const int n = position_set.q_dim();
  ConstraintSet out(2 * n, 0);
  for (const auto& block : position_set.blocks()) {
    // Workspace shared by the copies of this function (allocated once, here).
    struct Work {
      Eigen::VectorXd p, k, kp, km;
      Eigen::MatrixXd jk, jp, jm, jz;
    };
    auto w = std::make_shared<Work>();
    const int rows = block.rows;
    w->p.resize(n);
    w->k.resize(rows);
    w->kp.resize(rows);
    w->km.resize(rows);
    w->jk.resize(rows, n);
    w->jp.resize(rows, n);
    w->jm.resize(rows, n);
    w->jz.resize(rows, 0);
    const ConstraintFunction inner = block.function;
    const double h = fd_step;
    ConstraintBlock b = block;
    b.function = [w, inner, n, zeta_gain, h](const Eigen::Ref<const Eigen::VectorXd>& x,
                                             const Eigen::Ref<const Eigen::VectorXd>& z,
                                             Eigen::Ref<Eigen::VectorXd> value,
                                             Eigen::Ref<Eigen::MatrixXd> jac_x,
                                             Eigen::Ref<Eigen::MatrixXd>) {
      const auto p = x.head(n);
      const auto v = x.tail(n);
      w->jk.setZero();
      inner(p, z, w->k, w->jk, w->jz);
      value.noalias() = zeta_gain * w->k + w->jk * v;
      // d/dp (zeta k + J_k v) = zeta J_k + grad_p(J_k v);  d/dv = J_k.
      jac_x.leftCols(n) = zeta_gain * w->jk;
      for (int j = 0; j < n; ++j) {
        w->p = p;
        w->p[j] += h;
        w->jp.setZero();
        inner(w->p, z, w->kp, w->jp, w->jz);
        w->p[j] -= 2 * h;
        w->jm.setZero();
        inner(w->p, z, w->km, w->jm, w->jz);
        jac_x.col(j).noalias() += (w->jp - w->jm) * v / (2 * h);
      }
      jac_x.rightCols(n) = w->jk;
    };
    out.add(std::move(b));
  }
  return out;
}

}  // namespace airhockey::atacom
