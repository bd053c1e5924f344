#pragma once
// Constraints for ATACOM: value plus Jacobian functions, composed into one set.
//
// The state is split as s = [q; z]: q (dimension q_dim) is directly controllable, z (z_dim, may be
// 0) is not (moving obstacles, Section VI-A). Each block evaluates its rows of the constraint
// value and the Jacobians d/dq and d/dz. Inequality blocks mean k(q, z) <= 0, equality blocks
// l(q, z) = 0 (Section VI-C). The set stacks every inequality row first (in the order added),
// then every equality row. Units are whatever the block's author chose; the slack rate beta of
// a row is in 1/(unit of that row).

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace airhockey::atacom {

enum class ConstraintType { inequality, equality };
enum class SlackType { linear, exponential };

/// Fills value (rows), jac_q (rows x q_dim) and jac_z (rows x z_dim). The Jacobians arrive zeroed.
/// Must not allocate if the set is used on a real-time path.
using ConstraintFunction = std::function<void(
    const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& z,
    Eigen::Ref<Eigen::VectorXd> value, Eigen::Ref<Eigen::MatrixXd> jac_q,
    Eigen::Ref<Eigen::MatrixXd> jac_z)>;

struct ConstraintBlock {
  std::string name;
  ConstraintType type = ConstraintType::inequality;
  int rows = 0;
  ConstraintFunction function;
  /// Per-row slack rate beta [1/unit]; empty = the controller's default. Inequalities only.
  std::vector<double> beta;
  /// Slack dynamics of this block's rows; unset = the controller's default.
  std::optional<SlackType> slack;
};

class ConstraintSet {
 public:
  /// Throws std::invalid_argument for q_dim < 1 or z_dim < 0.
  explicit ConstraintSet(int q_dim, int z_dim = 0);

  /// Adds a block; throws std::invalid_argument for rows < 1, a missing function, a beta list
  /// whose size is neither 0 nor rows, non-positive or non-finite beta, or beta on an equality.
  ConstraintSet& add(ConstraintBlock block);
  ConstraintSet& add_inequality(std::string name, int rows, ConstraintFunction f,
                                std::vector<double> beta = {});
  ConstraintSet& add_equality(std::string name, int rows, ConstraintFunction f);

  int q_dim() const { return q_dim_; }
  int z_dim() const { return z_dim_; }
  int num_inequality() const { return num_ineq_; }
  int num_equality() const { return num_eq_; }
  int size() const { return num_ineq_ + num_eq_; }
  const std::vector<ConstraintBlock>& blocks() const { return blocks_; }
  /// Row -> (block name, row within block), for messages and logs.
  std::string row_name(int row) const;

  /// Evaluates every block into value (size()), jac_q (size() x q_dim), jac_z (size() x z_dim).
  /// The outputs must have those sizes (checked with assertions only: real-time path).
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& q,
                const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::Ref<Eigen::VectorXd> value,
                Eigen::Ref<Eigen::MatrixXd> jac_q, Eigen::Ref<Eigen::MatrixXd> jac_z) const;

  /// Convenience that allocates: the values alone.
  Eigen::VectorXd values(const Eigen::VectorXd& q, const Eigen::VectorXd& z = {}) const;

 private:
  int q_dim_, z_dim_;
  int num_ineq_ = 0, num_eq_ = 0;
  std::vector<ConstraintBlock> blocks_;
  std::vector<int> row_offset_;  // first row of each block in the stacked set
  void update_offsets();
};

}  // namespace airhockey::atacom
