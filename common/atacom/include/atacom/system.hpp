#pragma once
// Control-affine models of the directly controllable state q:  q' = f(q) + G(q) u.
// Units follow the caller: q in its units, u in its units, f in q-units per second.

#include <functional>
#include <memory>

#include <Eigen/Core>

namespace airhockey::atacom {

class ControlAffineSystem {
 public:
  virtual ~ControlAffineSystem() = default;
  virtual int state_dim() const = 0;
  virtual int control_dim() const = 0;
  /// f(q) into drift (state_dim). Must not allocate.
  virtual void drift(const Eigen::Ref<const Eigen::VectorXd>& q,
                     Eigen::Ref<Eigen::VectorXd> drift) const = 0;
  /// G(q) into g (state_dim x control_dim). Must not allocate.
  virtual void input_matrix(const Eigen::Ref<const Eigen::VectorXd>& q,
                            Eigen::Ref<Eigen::MatrixXd> g) const = 0;
  /// True when f = 0 and G = I for every q (lets the controller skip the products).
  virtual bool is_velocity_controlled() const { return false; }
};

/// q' = u: f = 0, G = I (a velocity-controlled robot; q in rad, u in rad/s, or m and m/s).
class VelocityControlledSystem final : public ControlAffineSystem {
 public:
  explicit VelocityControlledSystem(int dim);
  int state_dim() const override { return dim_; }
  int control_dim() const override { return dim_; }
  void drift(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> f) const override {
    f.setZero();
  }
  void input_matrix(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::MatrixXd> g) const override {
    g.setIdentity();
  }
  bool is_velocity_controlled() const override { return true; }

 private:
  int dim_;
};

/// q = [p; v], p'' = u: f = [v; 0], G = [0; I]. Use with second_order_constraints().
class AccelerationControlledSystem final : public ControlAffineSystem {
 public:
  explicit AccelerationControlledSystem(int position_dim);
  int state_dim() const override { return 2 * n_; }
  int control_dim() const override { return n_; }
  void drift(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> f) const override;
  void input_matrix(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::MatrixXd> g) const override;

 private:
  int n_;
};

/// Any control-affine model from two functions.
class FunctionSystem final : public ControlAffineSystem {
 public:
  using DriftFn = std::function<void(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd>)>;
  using InputFn = std::function<void(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::MatrixXd>)>;
  /// Throws std::invalid_argument for non-positive dimensions or empty functions.
  FunctionSystem(int state_dim, int control_dim, DriftFn f, InputFn g);
  int state_dim() const override { return n_; }
  int control_dim() const override { return m_; }
  void drift(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> f) const override { f_(q, f); }
  void input_matrix(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::MatrixXd> g) const override { g_(q, g); }

 private:
  int n_, m_;
  DriftFn f_;
  InputFn g_;
};

}  // namespace airhockey::atacom
