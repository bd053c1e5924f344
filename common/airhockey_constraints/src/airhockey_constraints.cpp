#include "airhockey_constraints/airhockey_constraints.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace airhockey::kinematics {
void read_config(config::Node& node, StrikerGeometry& c) {
  const config::Range length{0.0, 2.0};
  node.optional("flange_length", c.flange_length, length)
      .optional("striker_length", c.striker_length, length)
      .optional("mallet_tip_offset", c.mallet_tip_offset, length);
  if (!(c.striker_length > 0.0)) node.fail("striker_length", "must be positive");
}
}  // namespace airhockey::kinematics

namespace airhockey::airhockey_constraints {

namespace kin = airhockey::kinematics;

void read_config(config::Node& node, SlackRates& c) {
  const config::Range rate{1e-6, 1e6};
  node.optional("joint", c.joint, rate)
      .optional("mallet_x", c.mallet_x, rate)
      .optional("mallet_y", c.mallet_y, rate)
      .optional("mallet_z", c.mallet_z, rate)
      .optional("link_height", c.link_height, rate);
}

void read_config(config::Node& node, AirHockeyConstraintConfig& c) {
  node.optional("striker", c.striker)
      .optional("joint_position_limit", c.joint_position_limit, config::Range{0.0, 3.2})
      .optional("joint_limit_scale", c.joint_limit_scale, config::Range{1e-3, 1.0})
      .optional("mallet_x_min", c.mallet_x_min, config::Range{-2.0, 2.0})
      .optional("mallet_y_max", c.mallet_y_max, config::Range{0.0, 2.0})
      .optional("mallet_z_set", c.mallet_z_set, config::Range{-1.0, 2.0})
      .optional("mallet_z_tolerance", c.mallet_z_tolerance, config::Range{1e-4, 1.0})
      .optional("wrist_z_min", c.wrist_z_min, config::Range{-1.0, 2.0})
      .optional("elbow_z_min", c.elbow_z_min, config::Range{-1.0, 2.0})
      .optional("wrist_link", c.wrist_link, config::Range{1, 7})
      .optional("elbow_link", c.elbow_link, config::Range{1, 7})
      .optional("beta", c.beta)
      .optional("atacom", c.atacom);
}

void validate(const AirHockeyConstraintConfig& c) {
  if (!(c.joint_limit_scale > 0.0 && c.joint_limit_scale <= 1.0))
    throw std::invalid_argument("airhockey constraints: joint_limit_scale must be in (0, 1]");
  for (double l : c.joint_position_limit)
    if (!(l > 0.0) || !std::isfinite(l)) throw std::invalid_argument("airhockey constraints: joint limits must be positive");
  if (!(c.mallet_z_tolerance > 0.0) || !(c.mallet_y_max > 0.0))
    throw std::invalid_argument("airhockey constraints: empty mallet band (z tolerance or y_max <= 0)");
  if (c.wrist_link < 1 || c.wrist_link > 7 || c.elbow_link < 1 || c.elbow_link > 7)
    throw std::invalid_argument("airhockey constraints: wrist/elbow link must be 1..7");
}

std::string row_name(int i) {
  if (i >= 0 && i < 7) return "joint_upper[" + std::to_string(i) + "]";
  if (i >= 7 && i < 14) return "joint_lower[" + std::to_string(i - 7) + "]";
  static const char* names[] = {"mallet_x_min", "mallet_y_min", "mallet_y_max", "mallet_z_min",
                                "mallet_z_max", "wrist_z_min", "elbow_z_min"};
  if (i >= 14 && i < kNumConstraints) return names[i - 14];
  return "out_of_range";
}

atacom::ConstraintSet make_constraint_set(const AirHockeyConstraintConfig& c) {
  validate(c);
  auto kinematics = std::make_shared<kin::IiwaKinematics>(c.striker);
  auto points = std::make_shared<kin::IiwaKinematics::Points>();
  kin::JointVector upper;
  for (int i = 0; i < 7; ++i) upper[i] = c.joint_limit_scale * c.joint_position_limit[static_cast<std::size_t>(i)];
  const double x_min = c.mallet_x_min, y_max = c.mallet_y_max;
  const double z_lo = c.mallet_z_set - c.mallet_z_tolerance, z_hi = c.mallet_z_set + c.mallet_z_tolerance;
  const double wrist_min = c.wrist_z_min, elbow_min = c.elbow_z_min;
  const int wrist = c.wrist_link, elbow = c.elbow_link;

  auto f = [kinematics, points, upper, x_min, y_max, z_lo, z_hi, wrist_min, elbow_min, wrist, elbow](
               const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>&,
               Eigen::Ref<Eigen::VectorXd> v, Eigen::Ref<Eigen::MatrixXd> j, Eigen::Ref<Eigen::MatrixXd>) {
    const kin::JointVector qq = q;
    // Joint limits: +-I in the Jacobian.
    v.head<7>() = qq - upper;
    v.segment<7>(7) = -upper - qq;
    for (int i = 0; i < 7; ++i) {
      j(i, i) = 1.0;
      j(7 + i, i) = -1.0;
    }
    // Cartesian rows from one forward-kinematics pass.
    kinematics->constraint_points(qq, *points, wrist, elbow);
    const auto& p = *points;
    v[14] = x_min - p.mallet.x();
    j.row(14) = -p.mallet_jacobian.row(0);
    v[15] = -y_max - p.mallet.y();
    j.row(15) = -p.mallet_jacobian.row(1);
    v[16] = p.mallet.y() - y_max;
    j.row(16) = p.mallet_jacobian.row(1);
    v[17] = z_lo - p.mallet.z();
    j.row(17) = -p.mallet_jacobian.row(2);
    v[18] = p.mallet.z() - z_hi;
    j.row(18) = p.mallet_jacobian.row(2);
    v[19] = wrist_min - p.wrist.z();
    j.row(19) = -p.wrist_jacobian.row(2);
    v[20] = elbow_min - p.elbow.z();
    j.row(20) = -p.elbow_jacobian.row(2);
  };
  std::vector<double> beta(kNumConstraints, c.beta.joint);
  beta[14] = c.beta.mallet_x;
  beta[15] = beta[16] = c.beta.mallet_y;
  beta[17] = beta[18] = c.beta.mallet_z;
  beta[19] = beta[20] = c.beta.link_height;
  atacom::ConstraintSet set(7, 0);
  set.add_inequality("airhockey", kNumConstraints, f, beta);
  return set;
}

std::unique_ptr<atacom::AtacomController> make_controller(const AirHockeyConstraintConfig& c) {
  return std::make_unique<atacom::AtacomController>(std::make_shared<atacom::VelocityControlledSystem>(7),
                                                    make_constraint_set(c), c.atacom);
}

AirHockeyConstraintConfig load(const std::string& path) {
  auto c = config::load_config_file<AirHockeyConstraintConfig>(path);
  try {
    validate(c);
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError(path, "", e.what());
  }
  return c;
}

}  // namespace airhockey::airhockey_constraints
