#include "sim_messages.hpp"

#include <algorithm>

namespace airhockey::simulator {

msgs::RefereeEvent to_msg(Referee r) {
  switch (r) {
    case Referee::kNone: return msgs::REFEREE_NONE;
    case Referee::kGoalOpponent: return msgs::REFEREE_GOAL_OPPONENT;
    case Referee::kGoalOwn: return msgs::REFEREE_GOAL_OWN;
    case Referee::kOffTable: return msgs::REFEREE_PUCK_OFF_TABLE;
    case Referee::kReturned: return msgs::REFEREE_PUCK_RETURNED;
  }
  return msgs::REFEREE_NONE;
}

msgs::Pa10Phase to_msg(pa10::Phase p) {
  switch (p) {
    case pa10::Phase::kIdle: return msgs::PA10_IDLE;
    case pa10::Phase::kMovingToPick: return msgs::PA10_MOVING_TO_PICK;
    case pa10::Phase::kPicking: return msgs::PA10_PICKING;
    case pa10::Phase::kTransporting: return msgs::PA10_CARRYING;
    case pa10::Phase::kPlacing: return msgs::PA10_PLACING;
    case pa10::Phase::kRetracting: return msgs::PA10_RETRACTING;
    case pa10::Phase::kFault: return msgs::PA10_FAULT;
  }
  return msgs::PA10_FAULT;
}

void to_msg(const physics::JointStateSample& in, msgs::JointState& out) {
  out.header().stamp_ns(in.stamp_ns);
  out.position_rad(in.q);
  out.velocity_rad_s(in.qd);
  out.torque_nm(in.tau);
}

namespace {
msgs::Vector3 vec(const physics::Vec3& v) {
  msgs::Vector3 out;
  out.x(v[0]);
  out.y(v[1]);
  out.z(v[2]);
  return out;
}
}  // namespace

void to_msg(const GroundTruthSample& in, msgs::GroundTruth& out) {
  const physics::GroundTruth& g = in.truth;
  out.header().stamp_ns(g.stamp_ns);
  msgs::PuckKinematics puck;
  puck.x_m(g.puck.x);
  puck.y_m(g.puck.y);
  puck.yaw_rad(g.puck.yaw);
  puck.vx_m_s(g.puck.vx);
  puck.vy_m_s(g.puck.vy);
  puck.yaw_rate_rad_s(g.puck.yaw_rate);
  out.puck(puck);
  out.position_rad(g.robot.q);
  out.velocity_rad_s(g.robot.qd);
  out.mallet_position_m(vec(g.mallet.position));
  out.mallet_velocity_m_s(vec(g.mallet.velocity));
  out.event(to_msg(in.event));
  out.mallet_puck_contacts(static_cast<std::uint32_t>(std::max(g.events.mallet_hits, 0)));
  out.puck_on_table(in.puck_on_table);
}

void to_msg(const Pa10Sample& in, msgs::Pa10State& out) {
  const pa10::State& s = in.state;
  out.header().stamp_ns(in.stamp_ns);
  out.command_id(s.command_id);
  out.phase(to_msg(s.phase));
  out.in_shared_workspace(s.in_table_workspace);
  out.holding_puck(s.holding_puck);
  out.gripper_position_m(vec(in.gripper));
  out.failed_picks(static_cast<std::uint32_t>(s.sequences_failed));
  out.fault_reason(s.fault == pa10::Fault::kNone ? std::string() : std::string(pa10::to_string(s.fault)));
}

void frame_to_msg(camera_model::CameraFrame& in, const std::string& camera_id, msgs::CameraFrame& out) {
  out.camera_id(camera_id);
  out.header().stamp_ns(in.stamp_ns);
  out.exposure_start_ns(in.exposure_start_ns);
  out.exposure_duration_ns(in.exposure_ns);
  out.width(static_cast<std::uint32_t>(in.width));
  out.height(static_cast<std::uint32_t>(in.height));
  out.step_bytes(static_cast<std::uint32_t>(3 * in.width));
  out.encoding("bgr8");
  out.data(std::move(in.bgr));
}

void frame_from_msg(msgs::CameraFrame& in, camera_model::CameraFrame& out) { out.bgr = std::move(in.data()); }

pa10::Command from_msg(const msgs::Pa10Command& in) {
  pa10::Command c;
  switch (in.kind()) {
    case msgs::PA10_PICK_AND_PLACE: c.type = pa10::Command::Type::kPickAndPlace; break;
    case msgs::PA10_RETRACT: c.type = pa10::Command::Type::kAbort; break;
    case msgs::PA10_CLEAR_FAULT: c.type = pa10::Command::Type::kClearFault; break;
  }
  c.id = in.command_id();
  c.pick_x = in.pick_x_m();
  c.pick_y = in.pick_y_m();
  c.place_x = in.place_x_m();
  c.place_y = in.place_y_m();
  return c;
}

}  // namespace airhockey::simulator
