// The assembled simulation: configs load, PA10 with the physics, camera timing, profiles.
#include <gtest/gtest.h>

#include <cmath>

#include "physics/simulation.hpp"

namespace ph = airhockey::physics;
namespace pa = airhockey::pa10;

namespace {
ph::SimulationConfig config(const std::string& profile, bool camera) {
  ph::SimulationConfig c = ph::load_default_simulation_config(profile);
  c.camera_enabled = camera;
  return c;
}
pa::Command place(double px, double py, double tx, double ty) {
  pa::Command c;
  c.id = 5;
  c.pick_x = px; c.pick_y = py; c.place_x = tx; c.place_y = ty;
  return c;
}
}  // namespace

TEST(Simulation, BothProfilesLoadAndDiffer) {
  const auto n = config("nominal", false), r = config("real_world", false);
  EXPECT_EQ(n.profile.name, "nominal");
  EXPECT_EQ(r.profile.name, "real_world");
  EXPECT_GT(r.profile.puck.linear_damping, n.profile.puck.linear_damping);
  EXPECT_GT(r.profile.robot.joint_friction_scale, n.profile.robot.joint_friction_scale);
  ph::Simulation sim(r);
  EXPECT_TRUE(sim.iiwa_at_home());
}

TEST(Simulation, Pa10PlacesThePuckWhereCommanded) {
  ph::Simulation sim(config("nominal", false));
  sim.reset(-0.5, 0.1);
  ASSERT_EQ(sim.pa10_command(place(-0.5, 0.1, -0.3, -0.2)), pa::CommandResult::kAccepted);
  bool was_held = false;
  for (int k = 0; k < 10000 && !(k > 10 && sim.pa10_state().phase == pa::Phase::kIdle); ++k) {
    // The iiwa keeps holding its home pose (commands of zero velocity).
    if (k % 20 == 0) sim.set_joint_velocity_command(ph::JointArray{}, sim.time_ns());
    sim.step();
    was_held = was_held || sim.ground_truth().puck_held;
  }
  EXPECT_TRUE(was_held);
  EXPECT_TRUE(sim.pa10_state().last_succeeded) << pa::to_string(sim.pa10_state().fault);
  const ph::PuckState p = sim.ground_truth().puck;
  EXPECT_NEAR(p.x, -0.3, 1e-3);
  EXPECT_NEAR(p.y, -0.2, 1e-3);
  EXPECT_LT(std::hypot(p.vx, p.vy), 1e-3);
}

TEST(Simulation, Pa10RefusesWhileTheIiwaIsNotHome) {
  ph::Simulation sim(config("nominal", false));
  ph::JointArray q = sim.home_pose();
  q[0] += 0.3;
  sim.set_robot_state(q);
  EXPECT_FALSE(sim.iiwa_at_home());
  EXPECT_EQ(sim.pa10_command(place(-0.5, 0.0, -0.3, 0.0)), pa::CommandResult::kRefused);
  EXPECT_EQ(sim.pa10_state().fault, pa::Fault::kIiwaNotHome);
  for (int k = 0; k < 100; ++k) sim.step();
  EXPECT_EQ(sim.pa10_state().phase, pa::Phase::kIdle);
  EXPECT_FALSE(sim.ground_truth().puck_held);
}

TEST(Simulation, CameraFramesCome120TimesASecondWithExposureStampsAndLatency) {
  ph::Simulation sim(config("real_world", true));  // camera latency 12 ms
  airhockey::camera_model::CameraFrame f;
  std::vector<std::int64_t> stamps;
  for (int k = 0; k < 1000; ++k) {
    sim.step();
    while (sim.take_camera_frame(f)) {
      stamps.push_back(f.stamp_ns);
      EXPECT_GE(sim.time_ns(), f.exposure_start_ns + f.exposure_ns + 12000000);
      EXPECT_EQ(f.bgr.size(), 640u * 480u * 3u);
    }
  }
  ASSERT_GE(stamps.size(), 117u);
  ASSERT_LE(stamps.size(), 120u);
  for (std::size_t i = 1; i < stamps.size(); ++i) EXPECT_NEAR(stamps[i] - stamps[i - 1], 8333333, 1);
}

TEST(Simulation, RealWorldDriftMovesARestingPuckMoreOnTheLeft) {
  ph::Simulation sim(config("real_world", false));
  auto drift = [&](double y0) {
    sim.reset(0.0, y0);
    for (int k = 0; k < 3000; ++k) sim.step();
    const auto p = sim.ground_truth().puck;
    return std::hypot(p.x - 0.0, p.y - y0);
  };
  const double left = drift(0.3), right = drift(-0.3);
  EXPECT_GT(left, 0.03);
  EXPECT_GT(left, 3.0 * right);
}

TEST(Simulation, JointStatesArePublishedWithTheProfilesLatency) {
  ph::Simulation sim(config("real_world", false));  // 2 ms latency
  for (int k = 0; k < 10; ++k) sim.step();
  EXPECT_EQ(sim.joint_state().stamp_ns, sim.time_ns() - 2000000);
}

TEST(Simulation, StopsTheArmWhenCommandsStopUnderTheRealWorldLag) {
  ph::Simulation sim(config("real_world", false));
  const ph::JointArray cmd{0.5, 0.3, -0.4, 0.4, 0.5, -0.5, 0.6};
  for (int p = 0; p < 10; ++p) {
    sim.set_joint_velocity_command(cmd, sim.time_ns());
    sim.step_control_period();
  }
  for (int p = 0; p < 15; ++p) sim.step_control_period();  // 0.3 s without commands
  EXPECT_EQ(sim.driver_status().mode, airhockey::robot_driver::DriverMode::kStopped);
  for (double v : sim.ground_truth().robot.qd) EXPECT_LT(std::abs(v), 0.02);
}

// A calibration error e in the profile: the simulator draws the calibration markers at their
// surveyed positions - e (what a pose found from them then puts at +e: vision's calibration test).
TEST(Simulation, ACalibrationErrorDrawsTheMarkersOffTheirSurveyedPlaces) {
  auto c = config("real_world", true);
  const auto surveyed = c.camera.markers;
  ASSERT_EQ(surveyed.size(), 4u);
  c.profile.sensors.camera_calibration_error_m = {0.02, -0.012};
  ph::Simulation sim(c);
  ASSERT_EQ(sim.camera_config().markers.size(), 4u);
  for (std::size_t i = 0; i < surveyed.size(); ++i) {
    EXPECT_DOUBLE_EQ(sim.camera_config().markers[i].center[0], surveyed[i].center[0] - 0.02);
    EXPECT_DOUBLE_EQ(sim.camera_config().markers[i].center[1], surveyed[i].center[1] + 0.012);
  }
  ph::Simulation plain(config("real_world", true));
  EXPECT_DOUBLE_EQ(plain.camera_config().markers[0].center[0], surveyed[0].center[0]);
}
