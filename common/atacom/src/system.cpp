#include "atacom/system.hpp"

#include <stdexcept>

namespace airhockey::atacom {

VelocityControlledSystem::VelocityControlledSystem(int dim) : dim_(dim) {
  if (dim < 1) throw std::invalid_argument("VelocityControlledSystem: dim must be >= 1");
}

AccelerationControlledSystem::AccelerationControlledSystem(int position_dim) : n_(position_dim) {
  if (position_dim < 1) throw std::invalid_argument("AccelerationControlledSystem: dim must be >= 1");
}

void AccelerationControlledSystem::drift(const Eigen::Ref<const Eigen::VectorXd>& q,
                                         Eigen::Ref<Eigen::VectorXd> f) const {
  f.head(n_) = q.tail(n_);
  f.tail(n_).setZero();
}

void AccelerationControlledSystem::input_matrix(const Eigen::Ref<const Eigen::VectorXd>&,
                                                Eigen::Ref<Eigen::MatrixXd> g) const {
  g.topRows(n_).setZero();
  g.bottomRows(n_).setIdentity();
}

FunctionSystem::FunctionSystem(int state_dim, int control_dim, DriftFn f, InputFn g)
    : n_(state_dim), m_(control_dim), f_(std::move(f)), g_(std::move(g)) {
  if (state_dim < 1 || control_dim < 1 || !f_ || !g_)
    throw std::invalid_argument("FunctionSystem: positive dimensions and both functions required");
}

}  // namespace airhockey::atacom
