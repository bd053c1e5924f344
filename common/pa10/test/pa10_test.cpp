// The emulated PA10: timing of the sequence, the place effect, the iiwa interlock, pick failures.
#include <gtest/gtest.h>

#include <cmath>

#include "config/config.hpp"
#include "pa10/pa10.hpp"

namespace pa = airhockey::pa10;

namespace {
constexpr std::int64_t kMs = 1000000;

pa::Command pick_and_place(double px, double py, double tx, double ty, std::uint64_t id = 1) {
  pa::Command c;
  c.type = pa::Command::Type::kPickAndPlace;
  c.id = id;
  c.pick_x = px; c.pick_y = py; c.place_x = tx; c.place_y = ty;
  return c;
}

// Runs the emulator at 1 kHz until idle or fault, applying its effects to a toy puck.
struct World {
  pa::Environment env;
  bool held = false;
  std::int64_t now = 0, grabbed_at = -1, placed_at = -1;
  void run(pa::Pa10Emulator& arm, std::int64_t max_ns) {
    const std::int64_t end = now + max_ns;
    while (now < end) {
      now += kMs;
      const pa::Effects fx = arm.update(now, env);
      if (fx.grab_puck) { held = true; grabbed_at = now; }
      if (fx.place_puck) { held = false; env.puck_x = fx.place_x; env.puck_y = fx.place_y; placed_at = now; }
      if (arm.state().phase == pa::Phase::kIdle || arm.state().phase == pa::Phase::kFault) return;
    }
  }
};
}  // namespace

TEST(Pa10, PlacesThePuckWhereCommandedWithTheConfiguredTiming) {
  pa::Pa10Config cfg;
  pa::Pa10Emulator arm(cfg);
  World w;
  w.env.puck_x = 0.3; w.env.puck_y = -0.2;
  ASSERT_EQ(arm.command(pick_and_place(0.31, -0.2, -0.5, 0.1, 42), 0, w.env), pa::CommandResult::kAccepted);
  EXPECT_TRUE(arm.state().in_table_workspace);
  w.run(arm, 20000 * kMs);
  EXPECT_EQ(arm.state().phase, pa::Phase::kIdle);
  EXPECT_TRUE(arm.state().last_succeeded);
  EXPECT_EQ(arm.state().command_id, 42u);
  EXPECT_FALSE(arm.state().in_table_workspace);
  EXPECT_DOUBLE_EQ(w.env.puck_x, -0.5);
  EXPECT_DOUBLE_EQ(w.env.puck_y, 0.1);
  EXPECT_NEAR(w.grabbed_at * 1e-9, cfg.move_to_pick_s + cfg.pick_s, 2e-3);
  EXPECT_NEAR(w.placed_at * 1e-9, cfg.move_to_pick_s + cfg.pick_s + cfg.transport_s + cfg.place_s, 4e-3);
  EXPECT_NEAR(w.now * 1e-9, cfg.move_to_pick_s + cfg.pick_s + cfg.transport_s + cfg.place_s + cfg.retract_s, 6e-3);
}

TEST(Pa10, RefusesToEnterWhileTheIiwaIsNotHome) {
  pa::Pa10Emulator arm;
  pa::Environment env;
  env.iiwa_at_home = false;
  EXPECT_EQ(arm.command(pick_and_place(0, 0, 0.1, 0.1), 0, env), pa::CommandResult::kRefused);
  EXPECT_EQ(arm.state().fault, pa::Fault::kIiwaNotHome);
  EXPECT_EQ(arm.state().phase, pa::Phase::kIdle);
  EXPECT_FALSE(arm.state().in_table_workspace);
  EXPECT_EQ(arm.state().commands_refused, 1u);
}

TEST(Pa10, AbortsAndFaultsWhenTheIiwaLeavesHomeDuringASequence) {
  pa::Pa10Emulator arm;
  World w;
  ASSERT_EQ(arm.command(pick_and_place(0, 0, 0.2, 0.0), 0, w.env), pa::CommandResult::kAccepted);
  w.run(arm, 1000 * kMs);
  w.env.iiwa_at_home = false;
  w.run(arm, 10000 * kMs);
  EXPECT_EQ(arm.state().phase, pa::Phase::kFault);
  EXPECT_EQ(arm.state().fault, pa::Fault::kIiwaLeftHome);
  EXPECT_FALSE(arm.state().in_table_workspace);
  EXPECT_EQ(w.placed_at, -1);
  // Faulted: refuses until cleared.
  w.env.iiwa_at_home = true;
  EXPECT_EQ(arm.command(pick_and_place(0, 0, 0.2, 0.0), w.now, w.env), pa::CommandResult::kRefused);
  pa::Command clear;
  clear.type = pa::Command::Type::kClearFault;
  arm.command(clear, w.now, w.env);
  EXPECT_EQ(arm.command(pick_and_place(0, 0, 0.2, 0.0), w.now, w.env), pa::CommandResult::kAccepted);
}

TEST(Pa10, PickFailsWithTheConfiguredProbability) {
  pa::Pa10Config cfg;
  cfg.pick_failure_probability = 0.3;
  cfg.move_to_pick_s = cfg.pick_s = cfg.transport_s = cfg.place_s = cfg.retract_s = 0.002;
  pa::Pa10Emulator arm(cfg);
  World w;
  int failed = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    w.env.puck_x = 0.0; w.env.puck_y = 0.0;
    ASSERT_EQ(arm.command(pick_and_place(0, 0, 0.1, 0.1), w.now, w.env), pa::CommandResult::kAccepted);
    w.run(arm, 100 * kMs);
    if (arm.state().fault == pa::Fault::kPickFailed) ++failed;
  }
  EXPECT_NEAR(static_cast<double>(failed) / n, 0.3, 0.04);
  EXPECT_EQ(arm.state().sequences_failed + arm.state().sequences_ok, static_cast<std::uint64_t>(n));
}

TEST(Pa10, DoesNotPickAPuckThatIsNotThere) {
  pa::Pa10Emulator arm;
  World w;
  w.env.puck_x = 0.5;
  arm.command(pick_and_place(0.0, 0.0, 0.1, 0.1), 0, w.env);
  w.run(arm, 20000 * kMs);
  EXPECT_EQ(arm.state().fault, pa::Fault::kPuckNotFound);
  EXPECT_EQ(arm.state().phase, pa::Phase::kIdle);
  EXPECT_EQ(w.grabbed_at, -1);
}

TEST(Pa10, RejectsTargetsOutsideTheTableAndBusyCommands) {
  pa::Pa10Emulator arm;
  pa::Environment env;
  EXPECT_EQ(arm.command(pick_and_place(0, 0, 1.5, 0.0), 0, env), pa::CommandResult::kRefused);
  EXPECT_EQ(arm.state().fault, pa::Fault::kInvalidTarget);
  EXPECT_EQ(arm.command(pick_and_place(0, 0, std::nan(""), 0.0), 0, env), pa::CommandResult::kRefused);
  EXPECT_EQ(arm.command(pick_and_place(0, 0, 0.1, 0.0), 0, env), pa::CommandResult::kAccepted);
  EXPECT_EQ(arm.command(pick_and_place(0, 0, 0.1, 0.0), 0, env), pa::CommandResult::kRefused);
  EXPECT_EQ(arm.state().fault, pa::Fault::kBusy);
  EXPECT_THROW(airhockey::config::load_config_string<pa::Pa10Config>("pick_failure_probability: 2\n", "pa10.yaml"),
               airhockey::config::ConfigError);
}
