#pragma once
// Conversions between the simulator's plain structs and the IDL messages (airhockey::msgs).
// Headers: only stamp_ns is set here (the Writer fills seq and source). No DDS entities.
#include <string>

#include "dds/message_types.hpp"
#include "sim_runner.hpp"

namespace airhockey::simulator {

msgs::RefereeEvent to_msg(Referee r);
msgs::Pa10Phase to_msg(pa10::Phase p);

void to_msg(const physics::JointStateSample& in, msgs::JointState& out);
void to_msg(const GroundTruthSample& in, msgs::GroundTruth& out);
void to_msg(const Pa10Sample& in, msgs::Pa10State& out);
/// Moves the frame's pixels into the message (no copy); frame_from_msg moves them back.
void frame_to_msg(camera_model::CameraFrame& in, const std::string& camera_id, msgs::CameraFrame& out);
void frame_from_msg(msgs::CameraFrame& in, camera_model::CameraFrame& out);

/// A PA10 command message as the emulator's command (RETRACT is the emulator's abort: it
/// returns to its home outside the table).
pa10::Command from_msg(const msgs::Pa10Command& in);

}  // namespace airhockey::simulator
