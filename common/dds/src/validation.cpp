#include "dds/validation.hpp"

#include <cmath>

namespace airhockey::dds {
namespace {

bool fail(std::string& why, std::string reason) {
  why = std::move(reason);
  return false;
}

bool check_header(const msgs::MessageHeader& h, std::string& why) {
  if (h.stamp_ns() < 0) return fail(why, "header.stamp_ns is negative");
  if (h.source().size() == 0) return fail(why, "header.source is empty");
  if (h.seq() == 0) return fail(why, "header.seq is 0 (sequence numbers start at 1)");
  return true;
}

bool finite(double v, const char* field, std::string& why) {
  if (std::isfinite(v)) return true;
  return fail(why, std::string(field) + " is not finite");
}

template <typename Container>
bool all_finite(const Container& values, const char* field, std::string& why) {
  for (double v : values)
    if (!std::isfinite(v)) return fail(why, std::string(field) + " has a non-finite element");
  return true;
}

bool finite(const msgs::Vector3& v, const char* field, std::string& why) {
  if (std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z())) return true;
  return fail(why, std::string(field) + " is not finite");
}

bool finite(const msgs::PuckKinematics& p, std::string& why) {
  return finite(p.x_m(), "puck.x_m", why) && finite(p.y_m(), "puck.y_m", why) &&
         finite(p.yaw_rad(), "puck.yaw_rad", why) && finite(p.vx_m_s(), "puck.vx_m_s", why) &&
         finite(p.vy_m_s(), "puck.vy_m_s", why) && finite(p.yaw_rate_rad_s(), "puck.yaw_rate_rad_s", why);
}

template <typename Enum>
bool enum_in_range(Enum value, Enum last, const char* field, std::string& why) {
  if (static_cast<std::uint32_t>(value) <= static_cast<std::uint32_t>(last)) return true;
  return fail(why, std::string(field) + " has an unknown value " + std::to_string(static_cast<std::uint32_t>(value)));
}

}  // namespace

bool validate(const msgs::JointState& m, std::string& why) {
  return check_header(m.header(), why) && all_finite(m.position_rad(), "position_rad", why) &&
         all_finite(m.velocity_rad_s(), "velocity_rad_s", why) && all_finite(m.torque_nm(), "torque_nm", why);
}

bool validate(const msgs::JointVelocityCommand& m, std::string& why) {
  if (!check_header(m.header(), why) || !all_finite(m.velocity_rad_s(), "velocity_rad_s", why)) return false;
  if (!(m.period_s() > 0.0 && m.period_s() < 1.0)) return fail(why, "period_s outside (0, 1) s");
  return true;
}

bool validate(const msgs::GroundTruth& m, std::string& why) {
  return check_header(m.header(), why) && finite(m.puck(), why) &&
         all_finite(m.position_rad(), "position_rad", why) && all_finite(m.velocity_rad_s(), "velocity_rad_s", why) &&
         finite(m.mallet_position_m(), "mallet_position_m", why) &&
         finite(m.mallet_velocity_m_s(), "mallet_velocity_m_s", why) &&
         enum_in_range(m.event(), msgs::REFEREE_PUCK_RETURNED, "event", why);
}

bool validate(const msgs::CameraFrame& m, std::string& why) {
  if (!check_header(m.header(), why)) return false;
  if (m.camera_id().size() == 0) return fail(why, "camera_id is empty");
  std::uint32_t channels = 0;
  if (m.encoding() == "bgr8") channels = 3;
  else if (m.encoding() == "mono8") channels = 1;
  else return fail(why, "encoding '" + m.encoding().to_string() + "' is not bgr8 or mono8");
  if (m.width() == 0 || m.height() == 0 || m.width() > 8192 || m.height() > 8192)
    return fail(why, "image size outside 1..8192");
  if (m.step_bytes() < m.width() * channels) return fail(why, "step_bytes smaller than width x channels");
  if (m.data().size() != static_cast<std::size_t>(m.step_bytes()) * m.height())
    return fail(why, "data size " + std::to_string(m.data().size()) + " != step_bytes x height");
  if (m.exposure_duration_ns() < 0 || m.exposure_start_ns() < 0) return fail(why, "negative exposure time");
  return true;
}

bool validate(const msgs::PuckDetection& m, std::string& why) {
  if (!check_header(m.header(), why)) return false;
  if (!m.detected()) return true;  // positions of a non-detection are not used
  if (!(finite(m.x_m(), "x_m", why) && finite(m.y_m(), "y_m", why) && finite(m.yaw_rad(), "yaw_rad", why) &&
        finite(m.pixel_u(), "pixel_u", why) && finite(m.pixel_v(), "pixel_v", why)))
    return false;
  if (!(m.confidence() >= 0.0 && m.confidence() <= 1.0)) return fail(why, "confidence outside [0, 1]");
  return true;
}

bool validate(const msgs::PuckState& m, std::string& why) {
  return check_header(m.header(), why) && finite(m.puck(), why) && all_finite(m.covariance(), "covariance", why) &&
         enum_in_range(m.status(), msgs::TRACK_LOST, "status", why);
}

bool validate(const msgs::WorldState& m, std::string& why) {
  return check_header(m.header(), why) && finite(m.puck(), why) &&
         all_finite(m.position_rad(), "position_rad", why) && all_finite(m.velocity_rad_s(), "velocity_rad_s", why) &&
         finite(m.mallet_position_m(), "mallet_position_m", why) &&
         finite(m.mallet_velocity_m_s(), "mallet_velocity_m_s", why) &&
         all_finite(m.observation(), "observation", why);
}

bool validate(const msgs::AgentAction& m, std::string& why) {
  if (!check_header(m.header(), why)) return false;
  if (m.action().empty()) return fail(why, "action is empty");
  return all_finite(m.action(), "action", why);
}

bool validate(const msgs::SafetyStatus& m, std::string& why) {
  return check_header(m.header(), why) && enum_in_range(m.mode(), msgs::SAFETY_FAULT, "mode", why) &&
         enum_in_range(m.fallback(), msgs::FALLBACK_STOP, "fallback", why) &&
         all_finite(m.constraint_values(), "constraint_values", why) &&
         finite(m.max_constraint_value(), "max_constraint_value", why) &&
         finite(m.command_latency_s(), "command_latency_s", why) && finite(m.tracking_lag_s(), "tracking_lag_s", why) &&
         finite(m.timing_contrast(), "timing_contrast", why) &&
         (m.command_latency_s() >= 0.0 && m.command_latency_s() < 1.0 ? true
                                                                       : fail(why, "command_latency_s outside [0, 1) s")) &&
         (m.tracking_lag_s() >= 0.0 && m.tracking_lag_s() < 1.0 ? true : fail(why, "tracking_lag_s outside [0, 1) s"));
}

bool validate(const msgs::EpisodeControl& m, std::string& why) {
  if (!check_header(m.header(), why) || !enum_in_range(m.command(), msgs::EPISODE_CLEAR_FAULT, "command", why) ||
      !enum_in_range(m.kind(), msgs::EPISODE_EVAL, "kind", why))
    return false;
  if (!enum_in_range(m.termination(), msgs::TERMINATION_PUCK_STOPPED, "termination", why)) return false;
  return finite(m.puck_start_x_m(), "puck_start_x_m", why) && finite(m.puck_start_y_m(), "puck_start_y_m", why);
}

bool validate(const msgs::EpisodeSummary& m, std::string& why) {
  return check_header(m.header(), why) && enum_in_range(m.kind(), msgs::EPISODE_EVAL, "kind", why) &&
         enum_in_range(m.termination(), msgs::TERMINATION_PUCK_STOPPED, "termination", why) &&
         finite(m.episode_return(), "episode_return", why) && finite(m.puck_start_x_m(), "puck_start_x_m", why) &&
         finite(m.puck_start_y_m(), "puck_start_y_m", why) &&
         finite(m.max_puck_speed_m_s(), "max_puck_speed_m_s", why) &&
         finite(m.max_constraint_value(), "max_constraint_value", why);
}

bool validate(const msgs::ResetRequest& m, std::string& why) {
  if (!check_header(m.header(), why)) return false;
  if (!(finite(m.puck_x_m(), "puck_x_m", why) && finite(m.puck_y_m(), "puck_y_m", why))) return false;
  if (!(m.tolerance_m() > 0.0 && m.tolerance_m() < 0.5)) return fail(why, "tolerance_m outside (0, 0.5) m");
  return true;
}

bool validate(const msgs::ResetStatus& m, std::string& why) {
  return check_header(m.header(), why) && enum_in_range(m.phase(), msgs::RESET_FAULT, "phase", why) &&
         finite(m.puck_x_m(), "puck_x_m", why) && finite(m.puck_y_m(), "puck_y_m", why) &&
         finite(m.puck_vx_m_s(), "puck_vx_m_s", why) && finite(m.puck_vy_m_s(), "puck_vy_m_s", why) &&
         finite(m.elapsed_s(), "elapsed_s", why) &&
         (m.elapsed_s() >= 0.0 || fail(why, "elapsed_s " + std::to_string(m.elapsed_s()) + " is negative"));
}

bool validate(const msgs::Pa10Command& m, std::string& why) {
  return check_header(m.header(), why) && enum_in_range(m.kind(), msgs::PA10_CLEAR_FAULT, "kind", why) &&
         finite(m.pick_x_m(), "pick_x_m", why) && finite(m.pick_y_m(), "pick_y_m", why) &&
         finite(m.place_x_m(), "place_x_m", why) && finite(m.place_y_m(), "place_y_m", why);
}

bool validate(const msgs::Pa10State& m, std::string& why) {
  return check_header(m.header(), why) && enum_in_range(m.phase(), msgs::PA10_FAULT, "phase", why) &&
         finite(m.gripper_position_m(), "gripper_position_m", why);
}

bool validate(const msgs::Heartbeat& m, std::string& why) {
  if (!check_header(m.header(), why)) return false;
  if (m.service().size() == 0) return fail(why, "service is empty");
  if (m.uptime_ns() < 0) return fail(why, "uptime_ns is negative");
  return enum_in_range(m.state(), msgs::SERVICE_STOPPING, "state", why);
}

bool validate(const msgs::CampaignStatus& m, std::string& why) {
  if (!check_header(m.header(), why) || !enum_in_range(m.phase(), msgs::CAMPAIGN_FAULT, "phase", why)) return false;
  if (m.episodes_done() > m.episodes_total() && m.episodes_total() != 0)
    return fail(why, "episodes_done exceeds episodes_total");
  return finite(m.recent_success_rate(), "recent_success_rate", why) &&
         finite(m.last_eval_success_rate(), "last_eval_success_rate", why);
}

bool validate(const msgs::LearnerCommand& m, std::string& why) {
  if (!check_header(m.header(), why)) return false;
  if (m.steps_per_batch() == 0 || m.steps_per_batch() > 100000) return fail(why, "steps_per_batch outside [1, 100000]");
  if (m.value_batches_target() > 1000000) return fail(why, "value_batches_target above 1000000");
  return true;
}

bool validate(const msgs::LearnerStatus& m, std::string& why) {
  return check_header(m.header(), why) && enum_in_range(m.state(), msgs::LEARNER_FAULT, "state", why) &&
         finite(m.alpha(), "alpha", why) && finite(m.target_entropy(), "target_entropy", why) &&
         finite(m.critic_loss(), "critic_loss", why) && finite(m.last_episode_return(), "last_episode_return", why) &&
         finite(m.act_latency_median_us(), "act_latency_median_us", why) &&
         finite(m.act_latency_p99_us(), "act_latency_p99_us", why);
}

}  // namespace airhockey::dds
