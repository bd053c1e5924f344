#pragma once
// The 21 safety constraints of the air hockey task (the paper's Appendix A), for ATACOM on the
// velocity-controlled iiwa 14 (q' = u, joint velocities in rad/s).
//
// Rows (all k <= 0; units: rad for rows 0-13, m for rows 14-20; positions in the ROBOT BASE
// frame, see iiwa_kinematics.hpp):
//   0-6   q_i - s q_max,i            (upper joint limits, s = joint_limit_scale)
//   7-13  -s q_max,i - q_i           (lower joint limits)
//   14    x_min - x_mallet           (the own table end)
//   15    -y_max - y_mallet, 16  y_mallet - y_max   (the side rims)
//   17    (z_set - z_tol) - z_mallet, 18  z_mallet - (z_set + z_tol)   (mallet height band)
//   19    wrist_z_min - z_wrist, 20  elbow_z_min - z_elbow   (wrist and elbow above the table)
// Every bound, margin and slack rate comes from AirHockeyConstraintConfig (YAML:
// configs/atacom/airhockey_constraints.yaml).

#include <array>
#include <memory>
#include <string>

#include "atacom/config_io.hpp"
#include "atacom/controller.hpp"
#include "config/config.hpp"
#include "iiwa_kinematics/iiwa_kinematics.hpp"

namespace airhockey::kinematics {
/// YAML block `striker` (flange_length, striker_length, mallet_tip_offset [m]); declared here,
/// next to the other config readers, so that iiwa_kinematics itself needs no config library.
void read_config(config::Node& node, StrikerGeometry& c);
}  // namespace airhockey::kinematics

namespace airhockey::airhockey_constraints {

constexpr int kNumConstraints = 21;

/// The striker's geometry: one struct for the kinematics, the constraints and the simulator's
/// model (physics::PhysicsCore sets its universal joint from it). YAML block `striker`.
using StrikerConfig = kinematics::StrikerGeometry;

/// Slack rates beta per group [1/rad for joints, 1/m for the Cartesian rows].
struct SlackRates {
  double joint = 4.0;
  double mallet_x = 10.0;
  double mallet_y = 10.0;
  double mallet_z = 10.0;
  double link_height = 10.0;
};

struct AirHockeyConstraintConfig {
  StrikerConfig striker;
  /// Hard position limits of the iiwa 14 [rad] (lower = -upper).
  std::array<double, 7> joint_position_limit{2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433};
  double joint_limit_scale = 0.95;  ///< constraints at this fraction of the hard limits
  double mallet_x_min = 0.58415;    ///< [m] 1.51 - (0.974 - 0.04815): own table end + mallet radius
  double mallet_y_max = 0.47085;    ///< [m] half width 0.519 - mallet radius 0.04815
  double mallet_z_set = 0.1645;     ///< [m] mallet height set-point
  double mallet_z_tolerance = 0.02; ///< [m] allowed deviation from the set-point
  double wrist_z_min = 0.25;        ///< [m]
  double elbow_z_min = 0.25;        ///< [m]
  int wrist_link = 7;               ///< link frame whose origin is "the wrist"
  int elbow_link = 4;               ///< link frame whose origin is "the elbow"
  SlackRates beta;
  atacom::AtacomConfig atacom;      ///< lambda, slack type, clipping, basis, velocity limits...
};

void read_config(config::Node& node, SlackRates& c);
void read_config(config::Node& node, AirHockeyConstraintConfig& c);

/// Throws std::invalid_argument for inconsistent values (scale outside (0, 1], empty z band...).
void validate(const AirHockeyConstraintConfig& c);

/// The 21 constraints as one block of an ATACOM constraint set on q (7), with per-row beta.
atacom::ConstraintSet make_constraint_set(const AirHockeyConstraintConfig& c);

/// The ATACOM controller of the task: velocity-controlled iiwa, the 21 constraints, c.atacom.
std::unique_ptr<atacom::AtacomController> make_controller(const AirHockeyConstraintConfig& c);

/// Human-readable name of row i (0..20), e.g. "joint_upper[3]" or "mallet_z_max".
std::string row_name(int i);

/// Loads and validates the YAML file (ConfigError naming file and key on bad input).
AirHockeyConstraintConfig load(const std::string& path);

}  // namespace airhockey::airhockey_constraints
