#pragma once
// One sample of every message type with every field set to a value other than its default,
// for serialization round trips and DDS exchange tests. `k` varies the values.
#include <cstdint>

#include "dds/message_types.hpp"

namespace airhockey::dds::testing {

inline msgs::MessageHeader header(std::uint64_t k) {
  msgs::MessageHeader h;
  h.stamp_ns(1'700'000'000'000'000'000LL + static_cast<std::int64_t>(k));
  h.seq(k + 1);
  h.source("test_source");
  return h;
}
inline msgs::Vector3 vec(double base) {
  msgs::Vector3 v;
  v.x(base);
  v.y(base + 0.5);
  v.z(base - 0.25);
  return v;
}
inline msgs::PuckKinematics puck(double base) {
  msgs::PuckKinematics p;
  p.x_m(base);
  p.y_m(-base);
  p.yaw_rad(0.3);
  p.vx_m_s(1.5);
  p.vy_m_s(-0.7);
  p.yaw_rate_rad_s(2.0);
  return p;
}
template <typename Array>
void fill(Array& a, double base) {
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = base + 0.125 * static_cast<double>(i);
}

template <typename Msg>
Msg make_sample(std::uint64_t k);

template <>
inline msgs::JointState make_sample(std::uint64_t k) {
  msgs::JointState m;
  m.header(header(k));
  fill(m.position_rad(), 0.1);
  fill(m.velocity_rad_s(), -0.2);
  fill(m.torque_nm(), 3.0);
  return m;
}
template <>
inline msgs::JointVelocityCommand make_sample(std::uint64_t k) {
  msgs::JointVelocityCommand m;
  m.header(header(k));
  m.episode_id(12);
  m.step(static_cast<std::uint32_t>(k));
  fill(m.velocity_rad_s(), 0.4);
  m.period_s(0.02);
  return m;
}
template <>
inline msgs::GroundTruth make_sample(std::uint64_t k) {
  msgs::GroundTruth m;
  m.header(header(k));
  m.puck(puck(0.2));
  fill(m.position_rad(), 0.1);
  fill(m.velocity_rad_s(), 0.3);
  m.mallet_position_m(vec(-0.8));
  m.mallet_velocity_m_s(vec(0.1));
  m.event(msgs::REFEREE_GOAL_OPPONENT);
  m.mallet_puck_contacts(3);
  m.puck_on_table(true);
  return m;
}
template <>
inline msgs::CameraFrame make_sample(std::uint64_t k) {
  msgs::CameraFrame m;
  m.camera_id("overhead");
  m.header(header(k));
  m.exposure_start_ns(1000 + static_cast<std::int64_t>(k));
  m.exposure_duration_ns(2'000'000);
  m.width(640);
  m.height(480);
  m.step_bytes(640 * 3);
  m.encoding("bgr8");
  m.data().resize(640u * 480u * 3u);
  for (std::size_t i = 0; i < m.data().size(); ++i) m.data()[i] = static_cast<std::uint8_t>((i * 7 + k) & 0xff);
  return m;
}
template <>
inline msgs::PuckDetection make_sample(std::uint64_t k) {
  msgs::PuckDetection m;
  m.camera_id("overhead");
  m.header(header(k));
  m.frame_seq(k + 5);
  m.detected(true);
  m.x_m(-0.5);
  m.y_m(0.2);
  m.yaw_rad(1.0);
  m.yaw_valid(true);
  m.pixel_u(320.25);
  m.pixel_v(240.75);
  m.confidence(0.9);
  m.full_frame_search(true);
  m.processing_ns(450'000);
  return m;
}
template <>
inline msgs::PuckState make_sample(std::uint64_t k) {
  msgs::PuckState m;
  m.header(header(k));
  m.puck(puck(-0.4));
  fill(m.covariance(), 1e-6);
  m.status(msgs::TRACK_TRACKING);
  m.last_measurement_ns(99);
  m.rejected_outliers(2);
  return m;
}
template <>
inline msgs::WorldState make_sample(std::uint64_t k) {
  msgs::WorldState m;
  m.header(header(k));
  m.episode_id(4);
  m.step(17);
  m.puck(puck(0.1));
  m.puck_measurement_ns(static_cast<std::int64_t>(k) * 1000 - 500);
  fill(m.position_rad(), 0.2);
  fill(m.velocity_rad_s(), 0.0);
  m.mallet_position_m(vec(-1.0));
  m.mallet_velocity_m_s(vec(0.5));
  fill(m.observation(), -1.0);
  m.puck_stale(true);
  m.puck_lost(false);
  m.joints_stale(true);
  return m;
}
template <>
inline msgs::AgentAction make_sample(std::uint64_t k) {
  msgs::AgentAction m;
  m.header(header(k));
  m.episode_id(4);
  m.step(static_cast<std::uint32_t>(k));
  m.action({0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7});
  return m;
}
template <>
inline msgs::SafetyStatus make_sample(std::uint64_t k) {
  msgs::SafetyStatus m;
  m.header(header(k));
  m.mode(msgs::SAFETY_EPISODE);
  m.fallback(msgs::FALLBACK_ZERO_TANGENT);
  m.episode_id(4);
  m.step(8);
  m.constraint_values(std::vector<double>(21, -0.01));
  m.max_constraint_value(-0.01);
  m.violations_episode(1);
  m.violations_total(9);
  m.guards().late_action(1);
  m.guards().malformed_action(2);
  m.guards().unknown_episode(3);
  m.guards().out_of_order(4);
  m.guards().stale_joint_state(5);
  m.guards().malformed_joint_state(6);
  m.guards().constraint_violation(7);
  m.guards().rank_deficient(8);
  m.compute_ns(12'000);
  m.fault_reason("none");
  m.iiwa_homed(true);
  m.pa10_in_workspace(true);
  m.pa10_interlock_holds(3);
  m.command_latency_s(0.02);
  m.tracking_lag_s(0.001);
  m.timing_identified(true);
  m.timing_contrast(1.5);
  return m;
}
template <>
inline msgs::EpisodeControl make_sample(std::uint64_t k) {
  msgs::EpisodeControl m;
  m.header(header(k));
  m.episode_id(k + 1);
  m.command(msgs::EPISODE_START);
  m.kind(msgs::EPISODE_EVAL);
  m.horizon_steps(500);
  m.puck_start_x_m(-0.5);
  m.puck_start_y_m(0.1);
  m.final_step(0);
  m.termination(msgs::TERMINATION_NONE);
  return m;
}
template <>
inline msgs::EpisodeSummary make_sample(std::uint64_t k) {
  msgs::EpisodeSummary m;
  m.header(header(k));
  m.episode_id(k + 1);
  m.kind(msgs::EPISODE_TRAIN);
  m.steps(321);
  m.episode_return(42.5);
  m.success(true);
  m.termination(msgs::TERMINATION_SUCCESS);
  m.puck_start_x_m(-0.3);
  m.puck_start_y_m(0.2);
  m.max_puck_speed_m_s(1.1);
  m.max_constraint_value(-0.001);
  m.constraint_violations(0);
  m.duration_ns(6'400'000'000);
  m.success_truth_known(true);
  m.success_truth(true);
  m.replay_transitions(15000);
  m.critic_steps(30000);
  return m;
}
template <>
inline msgs::ResetRequest make_sample(std::uint64_t k) {
  msgs::ResetRequest m;
  m.header(header(k));
  m.request_id(k + 1);
  m.episode_id(7);
  m.puck_x_m(-0.45);
  m.puck_y_m(0.15);
  m.tolerance_m(0.02);
  return m;
}
template <>
inline msgs::ResetStatus make_sample(std::uint64_t k) {
  msgs::ResetStatus m;
  m.header(header(k));
  m.request_id(k + 1);
  m.phase(msgs::RESET_VERIFYING);
  m.attempts(2);
  m.puck_x_m(-0.44);
  m.puck_y_m(0.16);
  m.fault_reason("");
  m.waiting_for_operator(true);
  m.operator_reason("puck not seen by the vision");
  m.elapsed_s(4.5);
  m.operator_calls(1);
  m.faults(0);
  m.off_target(false);
  m.puck_vx_m_s(0.01);
  m.puck_vy_m_s(-0.02);
  return m;
}
template <>
inline msgs::Pa10Command make_sample(std::uint64_t k) {
  msgs::Pa10Command m;
  m.header(header(k));
  m.command_id(k + 1);
  m.kind(msgs::PA10_PICK_AND_PLACE);
  m.pick_x_m(-0.8);
  m.pick_y_m(0.3);
  m.place_x_m(-0.45);
  m.place_y_m(0.15);
  return m;
}
template <>
inline msgs::Pa10State make_sample(std::uint64_t k) {
  msgs::Pa10State m;
  m.header(header(k));
  m.command_id(k + 1);
  m.phase(msgs::PA10_CARRYING);
  m.in_shared_workspace(true);
  m.holding_puck(true);
  m.gripper_position_m(vec(-0.6));
  m.failed_picks(1);
  m.fault_reason("");
  return m;
}
template <>
inline msgs::Heartbeat make_sample(std::uint64_t k) {
  msgs::Heartbeat m;
  m.service("safety");
  m.pid(4242);
  m.header(header(k));
  m.host("lab-pc-1");
  m.state(msgs::SERVICE_RUNNING);
  m.uptime_ns(5'000'000'000);
  m.monotonic_ns(123'456'789);
  m.detail("episode 4");
  msgs::TopicCounter c;
  c.topic("airhockey/robot/joint_velocity_command");
  c.is_writer(true);
  c.messages(1000);
  c.rejected(2);
  m.topics().push_back(c);
  return m;
}
template <>
inline msgs::CampaignStatus make_sample(std::uint64_t k) {
  msgs::CampaignStatus m;
  m.header(header(k));
  m.campaign_id("campaign-1");
  m.phase(msgs::CAMPAIGN_FINETUNE);
  m.episodes_done(150);
  m.episodes_total(3000);
  m.current_episode_id(151);
  m.recent_success_rate(0.3);
  m.last_eval_success_rate(0.25);
  m.detail("fine-tuning");
  return m;
}
template <>
inline msgs::LearnerCommand make_sample(std::uint64_t k) {
  msgs::LearnerCommand m;
  m.header(header(k));
  m.command_id(k + 1);
  m.value_batches_target(100);
  m.steps_per_batch(150);
  return m;
}
template <>
inline msgs::LearnerStatus make_sample(std::uint64_t k) {
  msgs::LearnerStatus m;
  m.header(header(k));
  m.state(msgs::LEARNER_UPDATING);
  m.episode_id(k + 7);
  m.last_stored_episode_id(k + 7);
  m.last_updated_episode_id(k + 6);
  m.episodes_stored(107);
  m.transitions_stored(15000);
  m.aborted_episodes(2);
  m.dropped_transitions(88);
  m.value_batches_done(100);
  m.critic_steps(30000);
  m.actor_steps(1000);
  m.alpha(0.05);
  m.target_entropy(-2.5);
  m.critic_loss(1.25);
  m.last_episode_return(120.5);
  m.last_episode_transitions(149);
  m.last_update_wall_ns(180000000);
  m.act_latency_median_us(90.0);
  m.act_latency_p99_us(400.0);
  m.checkpoints_written(7);
  m.detail("updating after episode 7");
  return m;
}

}  // namespace airhockey::dds::testing
