#include "physics/physics_core.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

#include "config/data_root.hpp"


namespace airhockey::physics {

const char* to_string(Outcome outcome) {
  switch (outcome) {
    case Outcome::kNone: return "none";
    case Outcome::kGoalAway: return "goal_away";
    case Outcome::kGoalHome: return "goal_home";
    case Outcome::kOffTable: return "off_table";
  }
  return "unknown";
}

std::string default_model_path() {
  return config::data_path("common/physics/models/iiwa_airhockey.xml");
}

namespace {

int require_id(const mjModel* m, int type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::runtime_error("physics model lacks '" + name + "'");
  return id;
}

bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// Soft-contact reference (direct form: -stiffness, -damping) giving normal restitution e for a
// mass-spring-damper of natural frequency w [rad/s] with constant impedance d.
void contact_solref(double e, double w, double d, double* solref) {
  const double log_e = std::log(e);
  const double zeta = -log_e / std::sqrt(M_PI * M_PI + log_e * log_e);
  solref[0] = -(w * w) / d;
  solref[1] = -(2.0 * zeta * w) / d;
}

constexpr double kImpedance = 0.95;  // solimp dmin = dmax in the model
constexpr double kParkY = 3.0;       // where a held puck waits, far outside the rims [m]

}  // namespace

PhysicsCore::PhysicsCore(const std::string& model_path, const Profile& profile,
                         const kinematics::StrikerGeometry& striker) {
  const double uj_distance = striker.universal_joint_distance();
  if (!(uj_distance > 0.0) || !std::isfinite(uj_distance) || !std::isfinite(striker.mallet_tip_offset))
    throw std::invalid_argument("physics: the striker's universal joint distance must be positive and finite");
  char error[1024] = "";
  model_ = mj_loadXML(model_path.c_str(), nullptr, error, sizeof(error));
  if (!model_) throw std::runtime_error("cannot load MJCF model '" + model_path + "': " + error);
  try {
    place_striker(model_path, striker);
  } catch (...) {
    mj_deleteModel(model_);
    throw;
  }
  data_ = mj_makeData(model_);
  mj_setConst(model_, data_);  // the constants that depend on the (moved) body positions
  scratch_ = mj_makeData(model_);
  tick_ns_ = static_cast<std::int64_t>(std::llround(model_->opt.timestep * 1e9));

  // Resolve every name once; a model without them is unusable.
  puck_body_ = require_id(model_, mjOBJ_BODY, "puck");
  const int puck_x = require_id(model_, mjOBJ_JOINT, "puck_x");
  puck_qpos_ = model_->jnt_qposadr[puck_x];
  puck_dof_ = model_->jnt_dofadr[puck_x];
  for (int i = 0; i < kNumJoints; ++i) {
    const int j = require_id(model_, mjOBJ_JOINT, "iiwa_joint_" + std::to_string(i + 1));
    arm_qpos_[i] = model_->jnt_qposadr[j];
    arm_dof_[i] = model_->jnt_dofadr[j];
    nominal_damping_[i] = model_->dof_damping[arm_dof_[i]];
    nominal_friction_[i] = model_->dof_frictionloss[arm_dof_[i]];
    const int act = require_id(model_, mjOBJ_ACTUATOR, "iiwa_motor_" + std::to_string(i + 1));
    if (act != i) throw std::runtime_error("physics model: actuator order must follow the joints");
  }
  for (int i = 0; i < 2; ++i) {
    const int j = require_id(model_, mjOBJ_JOINT, "striker_joint_" + std::to_string(i + 1));
    uj_qpos_[i] = model_->jnt_qposadr[j];
    uj_dof_[i] = model_->jnt_dofadr[j];
  }
  link4_body_ = require_id(model_, mjOBJ_BODY, "iiwa_link_4");
  link7_body_ = require_id(model_, mjOBJ_BODY, "iiwa_link_7");
  uj_body_ = require_id(model_, mjOBJ_BODY, "striker_joint_link");
  mallet_body_ = require_id(model_, mjOBJ_BODY, "striker_mallet");
  tip_site_ = require_id(model_, mjOBJ_SITE, "mallet_tip");
  puck_geom_ = require_id(model_, mjOBJ_GEOM, "puck_collision");
  mallet_geom_ = require_id(model_, mjOBJ_GEOM, "mallet_collision");
  for (const char* name : {"puck_rim_left", "puck_rim_right", "puck_rim_home_left",
                           "puck_rim_home_right", "puck_rim_away_left", "puck_rim_away_right"})
    rim_pairs_.push_back(require_id(model_, mjOBJ_PAIR, name));
  mallet_pair_ = require_id(model_, mjOBJ_PAIR, "puck_mallet");

  dense_m_.assign(static_cast<std::size_t>(model_->nv * model_->nv), 0.0);
  last_contacts_.reserve(16);
  apply_profile(profile);
  reset();
}

void PhysicsCore::place_striker(const std::string& model_path, const kinematics::StrikerGeometry& striker) {
  // The striker geometry has one source (the constraints config): the universal joint body and
  // the rod that reaches it are placed from it, whatever numbers the MJCF file holds.
  const double length = striker.universal_joint_distance();
  const int uj = require_id(model_, mjOBJ_BODY, "striker_joint_link");
  const int rod = require_id(model_, mjOBJ_GEOM, "striker_rod");
  const int link7 = require_id(model_, mjOBJ_BODY, "iiwa_link_7");
  if (model_->body_parentid[uj] != link7 || model_->geom_bodyid[rod] != link7 ||
      model_->geom_type[rod] != mjGEOM_CAPSULE)
    throw std::runtime_error("physics model '" + model_path +
                             "': striker_joint_link and the capsule striker_rod must hang from iiwa_link_7");
  model_->body_pos[3 * uj + 0] = 0.0;
  model_->body_pos[3 * uj + 1] = 0.0;
  model_->body_pos[3 * uj + 2] = length;
  // A capsule along z7 from the joint 7 frame's origin to the universal joint (size[1]: half length).
  model_->geom_pos[3 * rod + 0] = 0.0;
  model_->geom_pos[3 * rod + 1] = 0.0;
  model_->geom_pos[3 * rod + 2] = 0.5 * length;
  model_->geom_size[3 * rod + 1] = 0.5 * length;
  model_->geom_rbound[rod] = 0.5 * length + model_->geom_size[3 * rod + 0];
  // The mallet's own shape stays the model's; its tip must be where the kinematics puts it.
  const int mallet = require_id(model_, mjOBJ_BODY, "striker_mallet");
  const int tip = require_id(model_, mjOBJ_SITE, "mallet_tip");
  const double* mp = model_->body_pos + 3 * mallet;
  const double* sp = model_->site_pos + 3 * tip;
  const double tip_offset = mp[2] + sp[2];
  if (model_->site_bodyid[tip] != mallet || std::abs(mp[0] + sp[0]) > 1e-9 || std::abs(mp[1] + sp[1]) > 1e-9 ||
      std::abs(tip_offset - striker.mallet_tip_offset) > 1e-9)
    throw std::runtime_error("physics model '" + model_path + "': the mallet tip lies " + std::to_string(tip_offset) +
                             " m from the universal joint, the striker config says " +
                             std::to_string(striker.mallet_tip_offset) + " m");
}

PhysicsCore::~PhysicsCore() {
  if (scratch_) mj_deleteData(scratch_);
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

double PhysicsCore::timestep() const { return model_->opt.timestep; }

void PhysicsCore::apply_profile(const Profile& profile) {
  profile_ = profile;
  const PuckProfile& p = profile.puck;
  // Puck free sliding: viscous damping and Coulomb friction on the slide joints, yaw damping.
  for (int k = 0; k < 2; ++k) {
    model_->dof_damping[puck_dof_ + k] = p.linear_damping;
    model_->dof_frictionloss[puck_dof_ + k] = p.sliding_friction;
  }
  model_->dof_damping[puck_dof_ + 2] = p.yaw_damping;
  // Contacts: restitution through the damping of the soft contact, friction per pair.
  for (int pair : rim_pairs_) {
    contact_solref(p.rim_restitution, p.contact_frequency, kImpedance,
                   model_->pair_solref + pair * mjNREF);
    model_->pair_friction[pair * 5 + 0] = p.rim_friction;
    model_->pair_friction[pair * 5 + 1] = p.rim_friction;
  }
  contact_solref(p.mallet_restitution, p.contact_frequency, kImpedance,
                 model_->pair_solref + mallet_pair_ * mjNREF);
  model_->pair_friction[mallet_pair_ * 5 + 0] = p.mallet_friction;
  model_->pair_friction[mallet_pair_ * 5 + 1] = p.mallet_friction;
  // Robot joints: scaled damping and friction.
  for (int i = 0; i < kNumJoints; ++i) {
    model_->dof_damping[arm_dof_[i]] = nominal_damping_[i] * profile.robot.joint_damping_scale;
    model_->dof_frictionloss[arm_dof_[i]] = nominal_friction_[i] * profile.robot.joint_friction_scale;
  }
}

void PhysicsCore::reset() {
  mj_resetData(model_, data_);
  tick_count_ = 0;
  puck_parked_ = false;
  clear_events();
  prepare();
}

void PhysicsCore::clear_events() {
  events_ = RefereeEvents{};
  rim_contact_prev_ = false;
  mallet_contact_prev_ = false;
}

void PhysicsCore::set_puck_state(const PuckState& s) {
  const double v[6] = {s.x, s.y, s.yaw, s.vx, s.vy, s.yaw_rate};
  if (!all_finite(v, 6)) throw std::invalid_argument("set_puck_state: non-finite puck state");
  data_->qpos[puck_qpos_ + 0] = s.x;
  data_->qpos[puck_qpos_ + 1] = s.y;
  data_->qpos[puck_qpos_ + 2] = s.yaw;
  data_->qvel[puck_dof_ + 0] = s.vx;
  data_->qvel[puck_dof_ + 1] = s.vy;
  data_->qvel[puck_dof_ + 2] = s.yaw_rate;
  puck_parked_ = false;
  rim_contact_prev_ = false;
  mallet_contact_prev_ = false;
  prepare();
}

void PhysicsCore::park_puck() {
  set_puck_state(PuckState{0.0, kParkY, 0.0, 0.0, 0.0, 0.0});
  puck_parked_ = true;
}

void PhysicsCore::set_robot_state(const JointArray& q, const JointArray& qd) {
  if (!all_finite(q.data(), kNumJoints) || !all_finite(qd.data(), kNumJoints))
    throw std::invalid_argument("set_robot_state: non-finite joint state");
  const JointArray upper = position_upper_limits();
  for (int i = 0; i < kNumJoints; ++i) {
    if (std::abs(q[static_cast<std::size_t>(i)]) > upper[static_cast<std::size_t>(i)])
      throw std::invalid_argument("set_robot_state: joint " + std::to_string(i + 1) +
                                  " outside its limits");
    data_->qpos[arm_qpos_[i]] = q[static_cast<std::size_t>(i)];
    data_->qvel[arm_dof_[i]] = qd[static_cast<std::size_t>(i)];
  }
  // Mallet hanging vertically: its +z axis (joint to tip) along world -z. With the universal
  // joint Rx(a) Ry(b), the mallet z axis in the striker frame is (sin b, -sin a cos b, cos a cos b).
  data_->qpos[uj_qpos_[0]] = 0.0;
  data_->qpos[uj_qpos_[1]] = 0.0;
  mj_kinematics(model_, data_);
  const double* R = data_->xmat + 9 * uj_body_;  // striker frame in world, row-major
  // u = R^T (0, 0, -1): the downward direction in the striker frame.
  const double u[3] = {-R[6], -R[7], -R[8]};
  const double b = std::asin(std::clamp(u[0], -1.0, 1.0));
  const double a = std::atan2(-u[1], u[2]);
  data_->qpos[uj_qpos_[0]] = std::clamp(a, -M_PI / 2, M_PI / 2);
  data_->qpos[uj_qpos_[1]] = std::clamp(b, -M_PI / 2, M_PI / 2);
  data_->qvel[uj_dof_[0]] = 0.0;
  data_->qvel[uj_dof_[1]] = 0.0;
  prepare();
}

void PhysicsCore::prepare() {
  for (int i = 0; i < model_->nu; ++i) data_->ctrl[i] = 0.0;
  apply_drift();
  mj_step1(model_, data_);
}

void PhysicsCore::apply_drift() {
  // Air-flow drift as a generalised force on the puck's slide joints (none while parked).
  const double m = model_->body_mass[puck_body_];
  if (puck_parked_) {
    data_->qfrc_applied[puck_dof_ + 0] = 0.0;
    data_->qfrc_applied[puck_dof_ + 1] = 0.0;
    return;
  }
  const auto a = drift_acceleration(profile_.drift, data_->qpos[puck_qpos_], data_->qpos[puck_qpos_ + 1]);
  data_->qfrc_applied[puck_dof_ + 0] = m * a[0];
  data_->qfrc_applied[puck_dof_ + 1] = m * a[1];
}

void PhysicsCore::tick(const JointArray& tau) {
  for (int i = 0; i < kNumJoints; ++i) {
    const double t = tau[static_cast<std::size_t>(i)];
    data_->ctrl[i] = std::isfinite(t) ? t : 0.0;
  }
  mj_step2(model_, data_);
  ++tick_count_;
  // Contacts of this tick and their forces are valid until the next mj_step1.
  capture_contacts();
  update_referee();
  apply_drift();
  mj_step1(model_, data_);
}

void PhysicsCore::capture_contacts() {
  last_contacts_.clear();
  for (int i = 0; i < data_->ncon; ++i) {
    const mjContact& c = data_->contact[i];
    const bool puck1 = c.geom1 == puck_geom_;
    const bool puck2 = c.geom2 == puck_geom_;
    if (!puck1 && !puck2) continue;
    const int other = puck1 ? c.geom2 : c.geom1;
    Contact out;
    out.kind = other == mallet_geom_ ? Contact::Kind::kPuckMallet : Contact::Kind::kPuckRim;
    // MuJoCo's normal points from geom1 to geom2; report it pointing towards the puck.
    const double sign = puck2 ? 1.0 : -1.0;
    for (int k = 0; k < 3; ++k) {
      out.position[static_cast<std::size_t>(k)] = c.pos[k];
      out.normal[static_cast<std::size_t>(k)] = sign * c.frame[k];
    }
    out.penetration = std::max(0.0, -c.dist);
    if (c.efc_address >= 0) {
      mjtNum f[6];
      mj_contactForce(model_, data_, i, f);
      out.normal_force = f[0];
    }
    if (last_contacts_.size() < last_contacts_.capacity()) last_contacts_.push_back(out);
  }
}

void PhysicsCore::update_referee() {
  bool rim = false, mallet = false;
  for (const Contact& c : last_contacts_) {
    if (c.kind == Contact::Kind::kPuckRim) rim = true;
    else mallet = true;
  }
  if (rim && !rim_contact_prev_) ++events_.rim_hits;
  if (mallet && !mallet_contact_prev_) {
    ++events_.mallet_hits;
    events_.last_mallet_hit_ns = time_ns();
  }
  rim_contact_prev_ = rim;
  mallet_contact_prev_ = mallet;

  if (puck_parked_ || events_.outcome != Outcome::kNone) return;
  const double x = data_->qpos[puck_qpos_];
  const double y = data_->qpos[puck_qpos_ + 1];
  const TableGeometry& t = table_;
  Outcome outcome = Outcome::kNone;
  // Goal: the centre crosses the goal line inside the mouth. Off table: beyond a rim's inner
  // face by more than a radius anywhere else (through or over a rim).
  if (std::abs(x) > t.half_length && std::abs(y) < t.goal_half_width)
    outcome = x > 0 ? Outcome::kGoalAway : Outcome::kGoalHome;
  else if (std::abs(x) > t.half_length + t.puck_radius || std::abs(y) > t.half_width + t.puck_radius)
    outcome = Outcome::kOffTable;
  if (outcome != Outcome::kNone) {
    events_.outcome = outcome;
    events_.outcome_stamp_ns = time_ns();
  }
}

JointArray PhysicsCore::inverse_dynamics(const JointArray& qdd) const {
  // With M and the bias of the prepared (current) state, split into the actuated arm joints (a)
  // and the passive universal joint (p), whose generalised force is only its passive damping:
  //   M_pa qdd_a + M_pp qdd_p + bias_p = passive_p   ->  qdd_p
  //   tau_a = M_aa qdd_a + M_ap qdd_p + bias_a
  // (the puck is a separate tree: no coupling).
  const int nv = model_->nv;
  mj_fullM(model_, dense_m_.data(), data_->qM);
  auto M = [&](int r, int c) { return dense_m_[static_cast<std::size_t>(r * nv + c)]; };
  double rhs[2];
  for (int r = 0; r < 2; ++r) {
    const int pr = uj_dof_[r];
    rhs[r] = data_->qfrc_passive[pr] - data_->qfrc_bias[pr];
    for (int i = 0; i < kNumJoints; ++i) rhs[r] -= M(pr, arm_dof_[i]) * qdd[static_cast<std::size_t>(i)];
  }
  const double m00 = M(uj_dof_[0], uj_dof_[0]), m01 = M(uj_dof_[0], uj_dof_[1]);
  const double m10 = M(uj_dof_[1], uj_dof_[0]), m11 = M(uj_dof_[1], uj_dof_[1]);
  const double det = m00 * m11 - m01 * m10;
  double qdd_p[2] = {0.0, 0.0};
  if (std::abs(det) > 1e-12) {
    qdd_p[0] = (m11 * rhs[0] - m01 * rhs[1]) / det;
    qdd_p[1] = (m00 * rhs[1] - m10 * rhs[0]) / det;
  }
  JointArray tau{};
  for (int i = 0; i < kNumJoints; ++i) {
    const int r = arm_dof_[i];
    double t = data_->qfrc_bias[r] + M(r, uj_dof_[0]) * qdd_p[0] + M(r, uj_dof_[1]) * qdd_p[1];
    for (int j = 0; j < kNumJoints; ++j) t += M(r, arm_dof_[j]) * qdd[static_cast<std::size_t>(j)];
    tau[static_cast<std::size_t>(i)] = t;
  }
  return tau;
}

RobotState PhysicsCore::robot_state() const {
  RobotState s;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    s.q[k] = data_->qpos[arm_qpos_[i]];
    s.qd[k] = data_->qvel[arm_dof_[i]];
    s.tau[k] = data_->actuator_force[i];
  }
  for (int i = 0; i < 2; ++i) {
    s.universal_q[static_cast<std::size_t>(i)] = data_->qpos[uj_qpos_[i]];
    s.universal_qd[static_cast<std::size_t>(i)] = data_->qvel[uj_dof_[i]];
  }
  return s;
}

namespace {
// Linear velocity of a point of body `body` at world position `p`.
Vec3 point_velocity(const mjModel* m, const mjData* d, int body, const double* p) {
  // cvel is (angular, linear) at the subtree centre of mass of the body's root.
  const double* v = d->cvel + 6 * body;
  const double* c = d->subtree_com + 3 * m->body_rootid[body];
  const double r[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
  return {v[3] + v[1] * r[2] - v[2] * r[1], v[4] + v[2] * r[0] - v[0] * r[2],
          v[5] + v[0] * r[1] - v[1] * r[0]};
}
}  // namespace

MalletPose PhysicsCore::mallet_pose() const {
  MalletPose p;
  const double* uj = data_->xpos + 3 * uj_body_;
  const double* tip = data_->site_xpos + 3 * tip_site_;
  for (std::size_t k = 0; k < 3; ++k) {
    p.position[k] = uj[k];
    p.tip[k] = tip[k];
    p.wrist[k] = data_->xpos[3 * link7_body_ + static_cast<int>(k)];
    p.elbow[k] = data_->xpos[3 * link4_body_ + static_cast<int>(k)];
  }
  for (std::size_t k = 0; k < 4; ++k) p.quat[k] = data_->xquat[4 * mallet_body_ + static_cast<int>(k)];
  p.velocity = point_velocity(model_, data_, uj_body_, uj);
  p.tip_velocity = point_velocity(model_, data_, mallet_body_, tip);
  return p;
}

PuckState PhysicsCore::puck_state() const {
  PuckState s;
  s.x = data_->qpos[puck_qpos_];
  s.y = data_->qpos[puck_qpos_ + 1];
  s.yaw = data_->qpos[puck_qpos_ + 2];
  s.vx = data_->qvel[puck_dof_];
  s.vy = data_->qvel[puck_dof_ + 1];
  s.yaw_rate = data_->qvel[puck_dof_ + 2];
  return s;
}

void PhysicsCore::contacts(std::vector<Contact>& out) const { out = last_contacts_; }

JointArray PhysicsCore::position_upper_limits() const {
  JointArray u{};
  for (int i = 0; i < kNumJoints; ++i) {
    const int j = model_->dof_jntid[arm_dof_[i]];
    u[static_cast<std::size_t>(i)] = model_->jnt_range[2 * j + 1];
  }
  return u;
}

JointArray PhysicsCore::torque_limits() const {
  JointArray u{};
  for (int i = 0; i < kNumJoints; ++i) u[static_cast<std::size_t>(i)] = model_->actuator_ctrlrange[2 * i + 1];
  return u;
}

bool PhysicsCore::solve_mallet_ik(const Vec3& target, const JointArray& seed, JointArray& q,
                                  double tolerance, int max_iterations) const {
  using Mat37 = Eigen::Matrix<double, 3, kNumJoints>;
  using Vec7 = Eigen::Matrix<double, kNumJoints, 1>;
  mj_copyData(scratch_, model_, data_);
  Vec7 qv, q0;
  for (int i = 0; i < kNumJoints; ++i) q0[i] = qv[i] = seed[static_cast<std::size_t>(i)];
  const JointArray upper = position_upper_limits();
  std::vector<double> jacp(static_cast<std::size_t>(3 * model_->nv));
  const Eigen::Vector3d goal(target[0], target[1], target[2]);
  bool converged = false;
  for (int it = 0; it < max_iterations; ++it) {
    for (int i = 0; i < kNumJoints; ++i) scratch_->qpos[arm_qpos_[i]] = qv[i];
    mj_kinematics(model_, scratch_);
    mj_comPos(model_, scratch_);
    const double* p = scratch_->xpos + 3 * uj_body_;
    const Eigen::Vector3d err = goal - Eigen::Vector3d(p[0], p[1], p[2]);
    if (err.norm() < tolerance) {
      converged = true;
      break;
    }
    mj_jacBody(model_, scratch_, jacp.data(), nullptr, uj_body_);
    Mat37 J;
    for (int r = 0; r < 3; ++r)
      for (int i = 0; i < kNumJoints; ++i) J(r, i) = jacp[static_cast<std::size_t>(r * model_->nv + arm_dof_[i])];
    // Damped least squares step plus a null-space pull towards the seed.
    const Eigen::Matrix3d JJt = J * J.transpose() + 1e-4 * Eigen::Matrix3d::Identity();
    const Eigen::Matrix<double, kNumJoints, 3> Jpinv = J.transpose() * JJt.inverse();
    const Eigen::Matrix<double, kNumJoints, kNumJoints> N =
        Eigen::Matrix<double, kNumJoints, kNumJoints>::Identity() - Jpinv * J;
    qv += Jpinv * err + 0.1 * N * (q0 - qv);
    for (int i = 0; i < kNumJoints; ++i)
      qv[i] = std::clamp(qv[i], -upper[static_cast<std::size_t>(i)], upper[static_cast<std::size_t>(i)]);
  }
  for (int i = 0; i < kNumJoints; ++i) q[static_cast<std::size_t>(i)] = qv[i];
  return converged;
}

}  // namespace airhockey::physics
