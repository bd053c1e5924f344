#pragma once
// The MuJoCo physics of the air hockey cell: iiwa 14 with striker and mallet, table, puck.
// No I/O after construction, no DDS, no threads; one PhysicsCore per environment.
//
// Time: one tick = the model's timestep (1 ms); a 50 Hz control period = 20 ticks.
// Frames and units: see physics/types.hpp (table frame, SI units, int64 ns stamps).
//
// The state is always "prepared": after construction, reset(), any set_*() and every tick, the
// positions, velocities, contacts, mass matrix and bias forces of the current state are computed
// (MuJoCo's mj_step1), so every accessor and inverse_dynamics() refer to the same instant, and
// a controller can compute the torque for the next tick from them before calling tick().

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "iiwa_kinematics/iiwa_kinematics.hpp"
#include "physics/profile.hpp"
#include "physics/types.hpp"

struct mjModel_;
struct mjData_;

namespace airhockey::physics {

/// Absolute path of the MJCF model in the source tree (compile-time default).
std::string default_model_path();

class PhysicsCore {
 public:
  /// Loads the MJCF model at `model_path`, places its striker from `striker` and applies
  /// `profile`. The striker: the universal joint body (`striker_joint_link`) at
  /// striker.universal_joint_distance() along link 7's z axis and the rod capsule up to it; the
  /// mallet tip site must lie striker.mallet_tip_offset below the joint (checked, not moved: the
  /// mallet's shape is the model's). Throws std::runtime_error when the model does not load, lacks
  /// a body, joint or pair this class needs, or its mallet disagrees with `striker`;
  /// std::invalid_argument for a non-positive striker length.
  explicit PhysicsCore(const std::string& model_path = default_model_path(),
                       const Profile& profile = {},
                       const kinematics::StrikerGeometry& striker = {});
  ~PhysicsCore();
  PhysicsCore(const PhysicsCore&) = delete;
  PhysicsCore& operator=(const PhysicsCore&) = delete;

  /// Writes the profile's puck, contact and joint numbers into the model (takes effect at once).
  void apply_profile(const Profile& profile);
  const Profile& profile() const { return profile_; }

  /// Clock and state back to zero: time 0, robot at q = 0 (arm up), puck at rest at the centre,
  /// referee events cleared.
  void reset();

  /// Puts the puck at `puck` (table frame) and clears its contacts' history. Throws
  /// std::invalid_argument for non-finite values.
  void set_puck_state(const PuckState& puck);
  /// Sets the iiwa's joints; the passive universal joint is set so that the mallet hangs
  /// vertically, at rest. Throws std::invalid_argument for non-finite values or q outside the
  /// joint limits.
  void set_robot_state(const JointArray& q, const JointArray& qd);

  /// Advances one tick with motor torques `tau` [N m] (clamped to the torque limits by the model).
  void tick(const JointArray& tau);

  /// Inverse dynamics of the arm at the current state: tau = M(q) qdd + c(q, qd) + g(q) for the
  /// 7 actuated joints, with the passive universal joint accelerating as it must under zero
  /// motor torque (exact for the model). The arm's joint damping and friction are not included
  /// (the controller does not know them). No allocation.
  JointArray inverse_dynamics(const JointArray& qdd) const;

  RobotState robot_state() const;
  MalletPose mallet_pose() const;
  PuckState puck_state() const;
  /// Puck contacts active during the last tick, with their solved normal forces.
  void contacts(std::vector<Contact>& out) const;
  const RefereeEvents& events() const { return events_; }
  void clear_events();

  std::int64_t time_ns() const { return tick_count_ * tick_ns_; }
  std::int64_t tick_count() const { return tick_count_; }
  std::int64_t tick_ns() const { return tick_ns_; }
  double timestep() const;
  const TableGeometry& table() const { return table_; }

  /// Hard joint limits read from the model: position [rad] (symmetric), torque [N m].
  JointArray position_upper_limits() const;
  JointArray torque_limits() const;

  /// Damped least-squares IK of the mallet position (universal joint centre, table frame) from
  /// `seed`; pulled towards `seed` in the null space. Uses a scratch copy of the state, so the
  /// simulation is unchanged. Returns true when converged within `tolerance` [m].
  bool solve_mallet_ik(const Vec3& target, const JointArray& seed, JointArray& q,
                       double tolerance = 1e-4, int max_iterations = 300) const;

  /// Parks the puck outside the table, at rest, with no contacts (while the PA10 holds it).
  void park_puck();
  bool puck_parked() const { return puck_parked_; }

  /// The MuJoCo model and data, for tools and tests (const: do not modify through them).
  const mjModel_* model() const { return model_; }
  const mjData_* data() const { return data_; }

 private:
  void place_striker(const std::string& model_path, const kinematics::StrikerGeometry& striker);
  void prepare();
  void update_referee();
  void apply_drift();
  void capture_contacts();

  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  mjData_* scratch_ = nullptr;  // for IK
  Profile profile_;
  TableGeometry table_;
  std::int64_t tick_count_ = 0;
  std::int64_t tick_ns_ = 1000000;
  RefereeEvents events_;
  std::vector<Contact> last_contacts_;
  bool puck_parked_ = false;
  bool rim_contact_prev_ = false;
  bool mallet_contact_prev_ = false;

  // Indices into the model, resolved once.
  int puck_body_ = -1, puck_qpos_ = -1, puck_dof_ = -1;
  int arm_qpos_[kNumJoints]{}, arm_dof_[kNumJoints]{};
  int uj_qpos_[2]{}, uj_dof_[2]{};
  int link4_body_ = -1, link7_body_ = -1, uj_body_ = -1, mallet_body_ = -1, tip_site_ = -1;
  int puck_geom_ = -1, mallet_geom_ = -1;
  std::vector<int> rim_pairs_;
  int mallet_pair_ = -1;
  double nominal_damping_[kNumJoints]{};
  double nominal_friction_[kNumJoints]{};
  mutable std::vector<double> dense_m_;
};

}  // namespace airhockey::physics

#include "robot_driver/robot_driver.hpp"

namespace airhockey::physics {

/// The robot driver's view of the plant's inverse dynamics, backed by a PhysicsCore's current
/// state (robot_driver::JointArray and physics::JointArray are the same type).
class CoreDynamics final : public robot_driver::DynamicsModel {
 public:
  explicit CoreDynamics(const PhysicsCore& core) : core_(&core) {}
  robot_driver::JointArray inverse_dynamics(const robot_driver::JointArray& qdd) override {
    return core_->inverse_dynamics(qdd);
  }

 private:
  const PhysicsCore* core_;
};

}  // namespace airhockey::physics
