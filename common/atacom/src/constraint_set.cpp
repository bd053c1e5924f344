#include "atacom/constraint_set.hpp"

#include <cmath>
#include <stdexcept>

namespace airhockey::atacom {

ConstraintSet::ConstraintSet(int q_dim, int z_dim) : q_dim_(q_dim), z_dim_(z_dim) {
  if (q_dim < 1 || z_dim < 0)
    throw std::invalid_argument("ConstraintSet: need q_dim >= 1 and z_dim >= 0");
}

ConstraintSet& ConstraintSet::add(ConstraintBlock block) {
  const std::string who = "ConstraintSet: block '" + block.name + "': ";
  if (block.rows < 1) throw std::invalid_argument(who + "rows must be >= 1");
  if (!block.function) throw std::invalid_argument(who + "no constraint function");
  if (block.type == ConstraintType::equality && (!block.beta.empty() || block.slack))
    throw std::invalid_argument(who + "equality constraints have no slack (beta/slack set)");
  if (!block.beta.empty() && static_cast<int>(block.beta.size()) != block.rows)
    throw std::invalid_argument(who + "beta has " + std::to_string(block.beta.size()) +
                                " entries, expected 0 or " + std::to_string(block.rows));
  for (double b : block.beta)
    if (!(b > 0.0) || !std::isfinite(b)) throw std::invalid_argument(who + "beta must be positive and finite");
  if (block.type == ConstraintType::inequality) num_ineq_ += block.rows;
  else num_eq_ += block.rows;
  blocks_.push_back(std::move(block));
  update_offsets();
  return *this;
}

ConstraintSet& ConstraintSet::add_inequality(std::string name, int rows, ConstraintFunction f,
                                             std::vector<double> beta) {
  ConstraintBlock b;
  b.name = std::move(name);
  b.type = ConstraintType::inequality;
  b.rows = rows;
  b.function = std::move(f);
  b.beta = std::move(beta);
  return add(std::move(b));
}

ConstraintSet& ConstraintSet::add_equality(std::string name, int rows, ConstraintFunction f) {
  ConstraintBlock b;
  b.name = std::move(name);
  b.type = ConstraintType::equality;
  b.rows = rows;
  b.function = std::move(f);
  return add(std::move(b));
}

void ConstraintSet::update_offsets() {
  // Inequalities first, then equalities, each in the order added.
  row_offset_.assign(blocks_.size(), 0);
  int ineq = 0, eq = num_ineq_;
  for (std::size_t i = 0; i < blocks_.size(); ++i) {
    if (blocks_[i].type == ConstraintType::inequality) {
      row_offset_[i] = ineq;
      ineq += blocks_[i].rows;
    } else {
      row_offset_[i] = eq;
      eq += blocks_[i].rows;
    }
  }
}

std::string ConstraintSet::row_name(int row) const {
  for (std::size_t i = 0; i < blocks_.size(); ++i)
    if (row >= row_offset_[i] && row < row_offset_[i] + blocks_[i].rows)
      return blocks_[i].name + "[" + std::to_string(row - row_offset_[i]) + "]";
  return "row " + std::to_string(row) + " (out of range)";
}

void ConstraintSet::evaluate(const Eigen::Ref<const Eigen::VectorXd>& q,
                             const Eigen::Ref<const Eigen::VectorXd>& z,
                             Eigen::Ref<Eigen::VectorXd> value, Eigen::Ref<Eigen::MatrixXd> jac_q,
                             Eigen::Ref<Eigen::MatrixXd> jac_z) const {
  eigen_assert(value.size() == size() && jac_q.rows() == size() && jac_q.cols() == q_dim_ &&
               jac_z.rows() == size() && jac_z.cols() == z_dim_);
  jac_q.setZero();
  jac_z.setZero();
  for (std::size_t i = 0; i < blocks_.size(); ++i) {
    const int r0 = row_offset_[i], n = blocks_[i].rows;
    blocks_[i].function(q, z, value.segment(r0, n), jac_q.middleRows(r0, n), jac_z.middleRows(r0, n));
  }
}

Eigen::VectorXd ConstraintSet::values(const Eigen::VectorXd& q, const Eigen::VectorXd& z) const {
  if (q.size() != q_dim_ || z.size() != z_dim_)
    throw std::invalid_argument("ConstraintSet::values: q or z has the wrong size");
  Eigen::VectorXd v(size());
  Eigen::MatrixXd jq(size(), q_dim_), jz(size(), z_dim_);
  evaluate(q, z, v, jq, jz);
  return v;
}

}  // namespace airhockey::atacom
