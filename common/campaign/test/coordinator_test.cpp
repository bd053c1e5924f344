// campaign::Coordinator against recorded outputs: the episode protocol, the referee's STOP, every
// abort, pauses, value pre-training, evaluation rows, and restarts from the folder.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "campaign/coordinator.hpp"

namespace airhockey::campaign {
namespace {

namespace fs = std::filesystem;
using hitting_task::Termination;
constexpr std::int64_t kMs = 1'000'000;

std::string temp_dir() {
  std::string t = (fs::temp_directory_path() / "coordinator_test_XXXXXX").string();
  if (!mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
  return t;
}

struct FakeIo : CoordinatorIo {
  std::vector<ControlOut> controls;
  std::vector<ResetOut> resets;
  std::vector<LearnerCommandOut> learner;
  std::vector<EpisodeRecord> episodes;
  std::vector<EvaluationRecord> evaluations;
  std::vector<std::string> logs;
  void send_control(const ControlOut& c) override { controls.push_back(c); }
  void send_reset(const ResetOut& r) override { resets.push_back(r); }
  void send_learner_command(const LearnerCommandOut& c) override { learner.push_back(c); }
  void episode_recorded(const EpisodeRecord& r) override { episodes.push_back(r); }
  void evaluation_recorded(const EvaluationRecord& e) override { evaluations.push_back(e); }
  void log(const std::string& l) override { logs.push_back(l); }
  const ControlOut* last(ControlCommand c) const {
    for (auto it = controls.rbegin(); it != controls.rend(); ++it)
      if (it->command == c) return &*it;
    return nullptr;
  }
  int count(ControlCommand c) const {
    int n = 0;
    for (const auto& x : controls) n += x.command == c ? 1 : 0;
    return n;
  }
};

CampaignConfig tiny() {
  CampaignConfig c;
  c.name = "tiny";
  c.collect_episodes = 2;
  c.value_batches = 2;
  c.finetune_episodes = 2;
  c.eval_every = 2;
  c.eval_episodes = 2;
  c.horizon_steps = 20;
  return c;
}

// The other services, as the coordinator sees them: a learner that stores and updates what the
// coordinator ends, a reset sequencer that finishes every request, the safety service idle.
struct World {
  World(Coordinator& coordinator, FakeIo& fake) : c(coordinator), io(fake) {}
  Coordinator& c;
  FakeIo& io;
  std::int64_t now = 1000 * kMs;
  LearnerIn learner;
  void ready() {
    learner.state = LearnerIn::State::kReady;
    c.on_learner(learner, now);
    SafetyIn s;
    s.homed = true;
    c.on_safety(s, now);
  }
  void tick(std::int64_t ms = 10) {
    now += ms * kMs;
    c.on_learner(learner, now);  // its 1 Hz status, more often here
    c.tick(now);
  }
  void finish_reset() {
    ASSERT_FALSE(io.resets.empty());
    ResetIn r;
    r.phase = ResetIn::Phase::kDone;
    r.request_id = io.resets.back().request_id;
    c.on_reset(r, now);
  }
  // Plays world states 1..steps of the started episode with the learner acting; the puck crosses
  // the goal line at step `goal_at` (0: never).
  void play(int steps, int goal_at, bool act = true) {
    const ControlOut* start = io.last(ControlCommand::kStart);
    ASSERT_NE(start, nullptr);
    const std::uint64_t id = start->episode_id;
    for (int k = 1; k <= steps; ++k) {
      WorldStateIn w;
      w.episode_id = id;
      w.step = static_cast<std::uint32_t>(k);
      w.stamp_ns = (100 + k) * 20 * kMs;
      w.referee.puck_x = goal_at > 0 && k >= goal_at ? 1.0 : -0.4;
      w.referee.puck_vx = goal_at > 0 && k >= goal_at ? 2.0 : 0.0;
      w.referee.mallet_x = -0.9;
      c.on_world_state(w, now);
      if (act) c.on_action(id, w.step);
      tick(1);
    }
  }
  // The learner stores (and updates) the episode that just ended.
  void learner_takes(std::uint64_t id, bool eval) {
    if (!eval) {
      learner.last_stored = id;
      learner.last_updated = id;
      learner.transitions += 19;
    }
    learner.episode_id = id;
    learner.last_return = 42.0;
  }
  // One whole episode: reset, learner, start, play, stop, record.
  std::uint64_t episode(int goal_at) {
    tick();
    finish_reset();
    tick();
    const ControlOut* start = io.last(ControlCommand::kStart);
    EXPECT_NE(start, nullptr);
    const std::uint64_t id = start->episode_id;
    const bool eval = start->phase == Phase::kEvaluate;
    play(30, goal_at);
    learner_takes(id, eval);
    tick();
    tick();
    return id;
  }
};

TEST(Coordinator, ASmallCampaignEveryPhaseInOrderEveryEpisodeOnce) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.tick();
  EXPECT_TRUE(io.resets.empty()) << "nothing before the learner and the safety service are seen";
  w.ready();
  w.tick();
  // Collection: HOME + reset request, then START once the reset is done and the learner ready.
  ASSERT_EQ(io.resets.size(), 1u);
  EXPECT_EQ(io.count(ControlCommand::kHome), 1);
  EXPECT_EQ(io.resets[0].episode_id, 1u);
  EXPECT_NEAR(io.resets[0].puck_x, c.plan()[0].puck_x, 0);
  w.tick();
  EXPECT_EQ(io.count(ControlCommand::kStart), 0) << "not before the reset is done";
  w.finish_reset();
  w.tick();
  ASSERT_EQ(io.count(ControlCommand::kStart), 1);
  EXPECT_EQ(io.last(ControlCommand::kStart)->phase, Phase::kCollect);
  EXPECT_EQ(io.last(ControlCommand::kStart)->horizon_steps, 20);
  w.play(30, 0);
  // The horizon: STOP at step 20, later world states ignored.
  ASSERT_EQ(io.count(ControlCommand::kStop), 1);
  EXPECT_EQ(io.last(ControlCommand::kStop)->final_step, 20u);
  EXPECT_EQ(io.last(ControlCommand::kStop)->termination, Termination::kHorizon);
  w.tick();
  EXPECT_TRUE(io.episodes.empty()) << "recorded only once the learner has stored it";
  w.learner_takes(1, false);
  w.tick();
  ASSERT_EQ(io.episodes.size(), 1u);
  EXPECT_EQ(io.episodes[0].termination, "horizon");
  EXPECT_EQ(io.episodes[0].steps, 20);
  EXPECT_EQ(io.episodes[0].episode_return, 42.0);
  // Second collection episode: across the goal line at step 8, confirmed goal_confirm_steps later
  // (the puck not seen back); the episode ends at the crossing.
  w.episode(8);
  ASSERT_EQ(io.episodes.size(), 2u);
  EXPECT_TRUE(io.episodes[1].success);
  EXPECT_EQ(io.episodes[1].steps, 8);
  EXPECT_EQ(io.last(ControlCommand::kStop)->final_step, 8u);
  EXPECT_EQ(io.last(ControlCommand::kStop)->termination, Termination::kSuccess);
  // Value pre-training: the command repeats each second until the learner reports the target.
  w.tick(1000);
  w.tick(1000);
  ASSERT_GE(io.learner.size(), 2u);
  EXPECT_EQ(io.learner.back().value_batches_target, 2);
  EXPECT_EQ(io.learner.back().steps_per_batch, 150);
  EXPECT_EQ(c.progress().phase, ProgressPhase::kValuePretrain);
  const std::size_t resets = io.resets.size();
  w.learner.value_batches_done = 2;
  w.tick();
  w.tick();
  EXPECT_EQ(io.resets.size(), resets + 1) << "evaluation 0 begins";
  // Evaluation 0 (2 episodes), fine-tuning (2), evaluation 1 (2).
  w.episode(5);
  w.episode(0);
  ASSERT_EQ(io.evaluations.size(), 1u);
  EXPECT_EQ(io.evaluations[0].evaluation, 0);
  EXPECT_DOUBLE_EQ(io.evaluations[0].success_rate, 0.5);
  EXPECT_EQ(io.evaluations[0].finetune_episodes, 0);
  w.episode(6);
  EXPECT_EQ(io.controls[io.controls.size() - 2].phase, Phase::kFinetune);
  w.episode(0);
  w.episode(7);
  w.episode(7);
  ASSERT_EQ(io.evaluations.size(), 2u);
  EXPECT_DOUBLE_EQ(io.evaluations[1].success_rate, 1.0);
  EXPECT_EQ(io.evaluations[1].finetune_episodes, 2);
  EXPECT_TRUE(c.done());
  EXPECT_EQ(c.progress().phase, ProgressPhase::kDone);
  EXPECT_DOUBLE_EQ(c.progress().recent_success, 0.5);
  // episodes.csv: every plan index exactly once, in order, with unique episode ids.
  const auto rows = RunFolder(dir).read_episodes();
  ASSERT_EQ(rows.size(), 8u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].index, static_cast<int>(i));
    EXPECT_EQ(rows[i].attempt, 1);
    if (i > 0) {
      EXPECT_GT(rows[i].episode_id, rows[i - 1].episode_id);
    }
  }
  std::ifstream ev(dir + "/evaluations.csv");
  std::string line;
  int n = 0;
  while (std::getline(ev, line)) ++n;
  EXPECT_EQ(n, 3) << "header + 2 evaluations";
}

TEST(Coordinator, EveryAbortRepeatsTheIndexWithANewEpisode) {
  const std::string dir = temp_dir();
  FakeIo io;
  CampaignConfig cfg = tiny();
  cfg.max_attempts = 10;
  Coordinator c(cfg, RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  w.finish_reset();
  w.tick();
  // 1. The learner stops acting: world states without actions.
  w.play(10, 0, false);
  ASSERT_EQ(io.count(ControlCommand::kAbort), 1);
  EXPECT_EQ(io.last(ControlCommand::kAbort)->episode_id, 1u);
  EXPECT_EQ(io.resets.back().episode_id, 2u) << "a new episode id, the same plan index";
  EXPECT_EQ(io.resets.back().puck_x, c.plan()[0].puck_x);
  EXPECT_EQ(c.state().attempt, 2);
  // 2. World states stop.
  w.finish_reset();
  w.tick();
  w.play(3, 0);
  w.tick(3100);
  EXPECT_EQ(io.count(ControlCommand::kAbort), 2);
  // 3. The safety service faults.
  w.finish_reset();
  w.tick();
  SafetyIn fault;
  fault.mode = SafetyIn::Mode::kFault;
  fault.fault_reason = "constraint violation";
  c.on_safety(fault, w.now);
  EXPECT_EQ(io.count(ControlCommand::kAbort), 3);
  c.on_safety(SafetyIn{}, w.now);
  // 4. The learner's status goes stale (the learner process died).
  w.finish_reset();
  w.tick();
  ASSERT_EQ(io.count(ControlCommand::kStart), 4);
  w.now += 3500 * kMs;
  c.tick(w.now);
  EXPECT_EQ(io.count(ControlCommand::kAbort), 4);
  EXPECT_NE(io.logs.back().find("learner status"), std::string::npos) << io.logs.back();
  // Then it completes, as attempt 5, and the row says so.
  w.episode(0);
  const auto rows = RunFolder(dir).read_episodes();
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].index, 0);
  EXPECT_EQ(rows[0].attempt, 5);
  EXPECT_EQ(rows[0].episode_id, 5u);
  EXPECT_EQ(c.progress().aborted, 4u);
}

TEST(Coordinator, TooManyAbortsPauseTheCampaignWithItsReason) {
  const std::string dir = temp_dir();
  FakeIo io;
  CampaignConfig cfg = tiny();
  cfg.max_attempts = 2;
  Coordinator c(cfg, RunFolder(dir), io);
  World w(c, io);
  w.ready();
  for (int i = 0; i < 2; ++i) {
    w.tick();
    w.finish_reset();
    w.tick();
    w.play(10, 0, false);
  }
  EXPECT_TRUE(c.paused());
  EXPECT_EQ(c.progress().phase, ProgressPhase::kPaused);
  EXPECT_NE(c.progress().detail.find("aborted 2 times"), std::string::npos) << c.progress().detail;
  // The reset still runs; its end does not end the pause: no START for 200 s, a person decides.
  const int starts = io.count(ControlCommand::kStart);
  w.tick();
  w.finish_reset();
  for (int i = 0; i < 2000; ++i) w.tick(100);
  EXPECT_TRUE(c.paused()) << "a reset done is no clear";
  EXPECT_EQ(io.count(ControlCommand::kStart), starts);
  c.on_operator_clear(w.now);
  EXPECT_FALSE(c.paused());
  w.tick();
  ASSERT_EQ(io.count(ControlCommand::kStart), starts + 1);
  const std::uint64_t id = io.last(ControlCommand::kStart)->episode_id;
  w.play(30, 0);
  w.learner_takes(id, false);
  w.tick();
  w.tick();
  ASSERT_FALSE(io.episodes.empty());
  EXPECT_EQ(io.episodes.back().episode_id, id);
  EXPECT_EQ(io.episodes.back().attempt, 3) << "the row counts the attempts before the pause";
}

// Against the simulator the coordinator clears a pause for aborts as the lab's operator would,
// after operator_clear_after_s, at most operator_max_clears times before an episode completes.
TEST(Coordinator, TheSimulatedOperatorClearsAPauseForAbortsAFewTimesInARow) {
  const std::string dir = temp_dir();
  FakeIo io;
  CampaignConfig cfg = tiny();
  cfg.max_attempts = 2;
  cfg.operator_clear_after_s = 5.0;
  cfg.operator_max_clears = 2;
  Coordinator c(cfg, RunFolder(dir), io);
  World w(c, io);
  w.ready();
  int starts = 0;
  // A reset, its START, and the episode aborted (the learner does not act).
  const auto start_and_abort = [&] {
    w.tick();
    w.finish_reset();
    w.tick();
    ASSERT_EQ(io.count(ControlCommand::kStart), ++starts);
    w.play(10, 0, false);
  };
  start_and_abort();
  start_and_abort();
  ASSERT_TRUE(c.paused());
  for (int clear = 1; clear <= 3; ++clear) {
    w.tick();
    w.finish_reset();
    for (int i = 0; i < 45; ++i) w.tick(100);
    EXPECT_TRUE(c.paused()) << "clear " << clear << ": not before operator_clear_after_s";
    for (int i = 0; i < 10; ++i) w.tick(100);
    if (clear > 2) {
      EXPECT_TRUE(c.paused()) << "at most operator_max_clears in a row, then a person decides";
      EXPECT_EQ(io.count(ControlCommand::kStart), starts);
      break;
    }
    ASSERT_FALSE(c.paused()) << "clear " << clear;
    ASSERT_EQ(io.count(ControlCommand::kStart), ++starts) << "the START right after the clear";
    w.play(10, 0, false);
    start_and_abort();
    ASSERT_TRUE(c.paused()) << "2 more aborts, the next pause";
  }
  EXPECT_EQ(c.progress().operator_clears, 2);
  c.on_operator_clear(w.now);
  w.tick();
  ASSERT_EQ(io.count(ControlCommand::kStart), ++starts);
  const std::uint64_t id = io.last(ControlCommand::kStart)->episode_id;
  w.play(30, 0);
  w.learner_takes(id, false);
  w.tick();
  w.tick();
  ASSERT_FALSE(io.episodes.empty());
  EXPECT_EQ(io.episodes.back().attempt, 7) << "six aborted attempts before it";
}

TEST(Coordinator, AResetFaultPausesUntilTheOperatorClearsIt) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  ResetIn r;
  r.phase = ResetIn::Phase::kFault;
  r.request_id = io.resets.back().request_id;
  r.fault_reason = "pick_failed: 3 picks failed (puck_not_found)";
  c.on_reset(r, w.now);
  w.tick();
  EXPECT_TRUE(c.paused());
  EXPECT_NE(c.progress().detail.find("pick_failed"), std::string::npos);
  const std::size_t resets = io.resets.size();
  w.tick(200000);
  EXPECT_EQ(io.resets.size(), resets) << "a paused campaign sends nothing";
  EXPECT_EQ(io.count(ControlCommand::kStart), 0);
  c.on_operator_clear(w.now);
  EXPECT_FALSE(c.paused());
  // The sequencer restarts the same request after the clear and finishes it.
  w.finish_reset();
  w.tick();
  EXPECT_EQ(io.count(ControlCommand::kStart), 1);
}

TEST(Coordinator, AgainstTheSimulatorTheCoordinatorClearsAResetFaultAsTheOperator) {
  const std::string dir = temp_dir();
  FakeIo io;
  CampaignConfig cfg = tiny();
  cfg.operator_clear_after_s = 5.0;
  cfg.operator_max_clears = 2;
  Coordinator c(cfg, RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  ResetIn r;
  r.phase = ResetIn::Phase::kFault;
  r.request_id = io.resets.back().request_id;
  r.fault_reason = "verify_timeout";
  for (int k = 1; k <= 3; ++k) {
    if (k > 1) w.tick(2100);  // the next fault, after the restarted request ran a while
    c.on_reset(r, w.now);
    w.tick();
    EXPECT_TRUE(c.paused());
    w.tick(4000);
    EXPECT_EQ(io.count(ControlCommand::kClearFault), std::min(k - 1, 2)) << "not before 5 s";
    w.tick(1100);
    EXPECT_EQ(io.count(ControlCommand::kClearFault), std::min(k, 2));
    EXPECT_EQ(c.paused(), k > 2) << "at most operator_max_clears in a row, then a person decides";
  }
  EXPECT_EQ(c.progress().operator_clears, 2u);
  // A done reset starts the count again.
  c.on_operator_clear(w.now);
  w.finish_reset();
  w.tick();
  EXPECT_EQ(io.count(ControlCommand::kStart), 1);
}

TEST(Coordinator, AnIiwaIdleAwayFromHomeDuringTheResetIsSentHomeAgain) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  EXPECT_EQ(io.count(ControlCommand::kHome), 1);
  // Its homing faulted and the fault was cleared: idle, not at home.
  SafetyIn away;
  away.homed = false;
  c.on_safety(away, w.now);
  w.tick(3000);
  EXPECT_EQ(io.count(ControlCommand::kHome), 1) << "not at once";
  w.tick(2500);
  EXPECT_EQ(io.count(ControlCommand::kHome), 2);
  SafetyIn home;
  home.homed = true;
  c.on_safety(home, w.now);
  w.tick(10000);
  EXPECT_EQ(io.count(ControlCommand::kHome), 2) << "homed: nothing more";
}

TEST(Coordinator, ALostResetRequestIsSentAgain) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  ASSERT_EQ(io.resets.size(), 1u);
  // The sequencer restarted: its latched status is IDLE with no request of ours.
  ResetIn idle;
  idle.phase = ResetIn::Phase::kIdle;
  idle.request_id = 0;
  c.on_reset(idle, w.now);
  w.tick(1000);
  EXPECT_EQ(io.resets.size(), 1u) << "not at once";
  w.tick(2500);
  ASSERT_EQ(io.resets.size(), 2u);
  EXPECT_GT(io.resets[1].request_id, io.resets[0].request_id);
  EXPECT_EQ(io.resets[1].episode_id, io.resets[0].episode_id);
}

// The sequencer latched a fault on the request before a resend (seen on 2026-12-15: a homing
// timeout on request 16 while the coordinator had resent as 17): it refuses every request until
// cleared, so the campaign pauses with its reason rather than resending forever, and the
// operator's clear lets it go on.
TEST(Coordinator, AFaultOfAnEarlierRequestPausesTheCampaign) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  ResetIn idle;
  idle.phase = ResetIn::Phase::kIdle;
  c.on_reset(idle, w.now);
  w.tick(3500);
  ASSERT_EQ(io.resets.size(), 2u) << "resent";
  ResetIn r;
  r.phase = ResetIn::Phase::kFault;
  r.request_id = io.resets[0].request_id;  // the earlier one
  r.fault_reason = "homing_timeout: the safety service did not report the iiwa homed and holding within 30.0 s";
  c.on_reset(r, w.now);
  w.tick();
  EXPECT_TRUE(c.paused());
  EXPECT_NE(c.progress().detail.find("homing_timeout"), std::string::npos) << c.progress().detail;
  const std::size_t resets = io.resets.size();
  w.tick(300000);
  EXPECT_EQ(io.resets.size(), resets) << "paused: no resend loop";
  c.on_operator_clear(w.now);
  EXPECT_FALSE(c.paused());
  c.on_reset(r, w.now + 500 * kMs);  // the cleared fault's last status, just after the clear
  EXPECT_FALSE(c.paused()) << "a status within 2 s of the clear is still the cleared fault's";
  w.tick(3500);
  ResetIn done_old;
  done_old.phase = ResetIn::Phase::kDone;
  done_old.request_id = io.resets[0].request_id;
  c.on_reset(done_old, w.now);
  w.tick(3500);
  EXPECT_GT(io.resets.size(), resets) << "the sequencer finished the old request: ours is sent again";
  w.finish_reset();
  w.tick();
  EXPECT_EQ(io.count(ControlCommand::kStart), 1);
}

// The row's reset columns: the DONE status's figures of the reset before the episode, with the
// operator calls by their reason, the attempts before a clear, the campaign's own pauses, and,
// for a request sent again, the earlier request's figures summed in.
TEST(Coordinator, TheRowRecordsTheResetBeforeTheEpisode) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  ASSERT_EQ(io.resets.size(), 1u);
  const auto status = [&](ResetIn::Phase phase, std::uint32_t attempts, double elapsed_s, std::uint32_t calls,
                          std::uint32_t faults, const std::string& waiting_for) {
    ResetIn r;
    r.phase = phase;
    r.request_id = io.resets.back().request_id;
    r.attempts = attempts;
    r.elapsed_s = elapsed_s;
    r.operator_calls = calls;
    r.faults = faults;
    r.waiting_for_operator = !waiting_for.empty();
    r.operator_reason = waiting_for;
    if (phase == ResetIn::Phase::kFault) r.fault_reason = "pick_failed: no attempts left";
    return r;
  };
  const std::string not_seen = "puck not seen by the vision (off the table or in a goal)";
  const std::string out_of_reach = "puck at (1.020, 0.100), outside the PA10's reach";
  // 1. Waits for the operator (the puck in a goal), two picks, waits again (out of reach), a
  //    fault (the campaign pauses; the operator clears it), the restarted request's one pick.
  c.on_reset(status(ResetIn::Phase::kBusy, 0, 2.0, 1, 0, not_seen), w.now);
  c.on_reset(status(ResetIn::Phase::kBusy, 0, 2.5, 1, 0, not_seen), w.now);  // the same call again
  c.on_reset(status(ResetIn::Phase::kBusy, 2, 9.0, 1, 0, ""), w.now);
  c.on_reset(status(ResetIn::Phase::kBusy, 2, 12.0, 2, 0, out_of_reach), w.now);
  c.on_reset(status(ResetIn::Phase::kFault, 2, 14.0, 2, 1, ""), w.now);
  w.tick();
  ASSERT_TRUE(c.paused());
  w.tick(1000);
  c.on_operator_clear(w.now);
  c.on_reset(status(ResetIn::Phase::kBusy, 0, 20.0, 2, 1, ""), w.now);
  ResetIn done = status(ResetIn::Phase::kDone, 1, 30.5, 2, 1, "");
  done.have_puck = true;
  done.puck_x = -0.41;
  done.puck_y = 0.12;
  done.puck_vx = 0.03;
  done.puck_vy = -0.04;
  done.off_target = true;
  c.on_reset(done, w.now);
  w.tick();
  ASSERT_EQ(io.count(ControlCommand::kStart), 1);
  w.play(25, 0);
  w.learner_takes(io.last(ControlCommand::kStart)->episode_id, false);
  w.tick();
  ASSERT_EQ(io.episodes.size(), 1u);
  const EpisodeRecord r = io.episodes[0];  // a copy: io.episodes grows
  EXPECT_DOUBLE_EQ(r.plan_x, c.plan()[0].puck_x);
  EXPECT_DOUBLE_EQ(r.plan_y, c.plan()[0].puck_y);
  EXPECT_DOUBLE_EQ(r.puck_start_x, -0.41) << "where RESET_DONE saw the puck";
  EXPECT_DOUBLE_EQ(r.puck_start_y, 0.12);
  EXPECT_NEAR(r.puck_start_speed, 0.05, 1e-12);
  EXPECT_DOUBLE_EQ(r.reset_sim_s, 30.5);
  EXPECT_EQ(r.reset_attempts, 3) << "2 before the clear, 1 after";
  EXPECT_EQ(r.reset_operator_calls, 2);
  EXPECT_EQ(r.reset_operator_calls_not_seen, 1);
  EXPECT_EQ(r.reset_operator_calls_out_of_reach, 1);
  EXPECT_EQ(r.reset_faults, 1);
  EXPECT_EQ(r.reset_fault_pauses, 1);
  EXPECT_EQ(r.reset_off_target, 1);

  // 2. The request times out and is sent again; the first one's figures count with the second's.
  //    The previous episode's DONE (latched) counts for nothing.
  ASSERT_EQ(io.resets.size(), 2u);
  c.on_reset(done, w.now);
  c.on_reset(status(ResetIn::Phase::kBusy, 2, 100.0, 1, 0, not_seen), w.now);
  w.tick(121000);
  ASSERT_EQ(io.resets.size(), 3u) << "sent again";
  c.on_reset(status(ResetIn::Phase::kDone, 1, 3.0, 0, 0, ""), w.now);
  w.tick();
  ASSERT_EQ(io.count(ControlCommand::kStart), 2);
  w.play(25, 0);
  w.learner_takes(io.last(ControlCommand::kStart)->episode_id, false);
  w.tick();
  ASSERT_EQ(io.episodes.size(), 2u);
  const EpisodeRecord r2 = io.episodes[1];
  EXPECT_DOUBLE_EQ(r2.reset_sim_s, 103.0);
  EXPECT_EQ(r2.reset_attempts, 3);
  EXPECT_EQ(r2.reset_operator_calls, 1);
  EXPECT_EQ(r2.reset_operator_calls_not_seen, 1);
  EXPECT_EQ(r2.reset_operator_calls_out_of_reach, 0);
  EXPECT_EQ(r2.reset_faults, 0);
  EXPECT_EQ(r2.reset_fault_pauses, 0);
  EXPECT_EQ(r2.reset_off_target, 0);
  EXPECT_DOUBLE_EQ(r2.plan_x, c.plan()[1].puck_x);
  EXPECT_DOUBLE_EQ(r2.puck_start_x, c.plan()[1].puck_x) << "no puck in the DONE: the planned start";
  EXPECT_TRUE(std::isnan(r2.puck_start_speed)) << "not recorded without the puck";

  // episodes.csv holds the same.
  const auto rows = RunFolder(dir).read_episodes();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(to_csv(rows[0]), to_csv(r));
  EXPECT_EQ(to_csv(rows[1]), to_csv(r2));
}

TEST(Coordinator, ARestartAbortsTheRunningEpisodeAndRecordsAStoppedOneOnce) {
  const std::string dir = temp_dir();
  std::uint64_t running_id = 0;
  {
    FakeIo io;
    Coordinator c(tiny(), RunFolder(dir), io);
    World w(c, io);
    w.ready();
    w.episode(0);
    w.tick();
    w.finish_reset();
    w.tick();
    w.play(5, 0);
    running_id = io.last(ControlCommand::kStart)->episode_id;
    // The coordinator is killed here, mid-episode.
  }
  {
    FakeIo io;
    Coordinator c(tiny(), RunFolder(dir), io);
    World w(c, io);
    w.learner.last_stored = w.learner.last_updated = 1;
    w.ready();
    w.tick();
    ASSERT_EQ(io.count(ControlCommand::kAbort), 1);
    EXPECT_EQ(io.last(ControlCommand::kAbort)->episode_id, running_id);
    EXPECT_EQ(io.resets.back().puck_x, c.plan()[1].puck_x) << "the same index again";
    EXPECT_GT(io.resets.back().episode_id, running_id);
    // Stopped, and killed before the learner confirmed.
    w.finish_reset();
    w.tick();
    w.play(25, 0);
    EXPECT_EQ(io.count(ControlCommand::kStop), 1);
    running_id = io.last(ControlCommand::kStop)->episode_id;
  }
  {
    FakeIo io;
    Coordinator c(tiny(), RunFolder(dir), io);
    World w(c, io);
    w.learner.last_stored = w.learner.last_updated = 1;
    w.ready();
    w.tick();
    EXPECT_TRUE(io.episodes.empty());
    EXPECT_EQ(io.count(ControlCommand::kAbort), 0) << "a stopped episode is not aborted";
    EXPECT_EQ(c.progress().aborted, 1u) << "the second process's abort, counted across the restart";
    w.learner_takes(running_id, false);
    w.tick();
    ASSERT_EQ(io.episodes.size(), 1u);
    EXPECT_EQ(io.episodes[0].episode_id, running_id);
    EXPECT_EQ(io.episodes[0].index, 1);
    EXPECT_EQ(io.episodes[0].steps, 20);
  }
  // A crash after the row but before the state: the row is not written again.
  CampaignState s = load_state(RunFolder(dir).state_file());
  s.stage = "stopped";
  s.next_index = 1;
  s.stopped.index = 1;
  save_state(RunFolder(dir).state_file(), s);
  {
    FakeIo io;
    Coordinator c(tiny(), RunFolder(dir), io);
    World w(c, io);
    w.learner.last_stored = w.learner.last_updated = running_id;
    w.ready();
    w.tick();
    w.tick();
    EXPECT_TRUE(io.episodes.empty());
    EXPECT_EQ(c.state().next_index, 2);
  }
  const auto rows = RunFolder(dir).read_episodes();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].index, 0);
  EXPECT_EQ(rows[1].index, 1);
  // A folder of another campaign is refused.
  FakeIo io;
  CampaignConfig other = tiny();
  other.name = "other";
  EXPECT_THROW(Coordinator(other, RunFolder(dir), io), std::runtime_error);
}

TEST(Coordinator, WaitsForTheLearnersUpdateBeforeTheNextStart) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.episode(0);
  // The learner has stored episode 2's predecessor but is still updating: no START.
  w.learner.state = LearnerIn::State::kUpdating;
  w.tick();
  w.finish_reset();
  w.tick();
  const int starts = io.count(ControlCommand::kStart);
  w.tick(500);
  EXPECT_EQ(io.count(ControlCommand::kStart), starts);
  w.learner.state = LearnerIn::State::kReady;
  w.tick();
  EXPECT_EQ(io.count(ControlCommand::kStart), starts + 1);
}

// A learner that died while ready leaves its last status behind: no START on it once it is older
// than half the episode's staleness limit (the running stage would abort the episode at once);
// the restarted learner's fresh status starts it.
TEST(Coordinator, NoStartOnAStaleLearnerStatus) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.episode(0);
  const int starts = io.count(ControlCommand::kStart);
  // The learner's last status, then silence (killed): the reset finishes 2 s later.
  w.now += 2000 * kMs;
  c.tick(w.now);
  w.finish_reset();
  for (int i = 0; i < 50; ++i) {
    w.now += 10 * kMs;
    c.tick(w.now);
  }
  EXPECT_EQ(io.count(ControlCommand::kStart), starts) << "started on a learner status 2.5 s old";
  EXPECT_EQ(io.count(ControlCommand::kAbort), 0);
  // The restarted learner reports, ready, with what it had stored: the episode starts.
  w.tick();
  EXPECT_EQ(io.count(ControlCommand::kStart), starts + 1);
}

TEST(Coordinator, ConstraintFiguresFromTheSafetyStatus) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  w.finish_reset();
  w.tick();
  const std::uint64_t id = io.last(ControlCommand::kStart)->episode_id;
  SafetyIn s;
  s.mode = SafetyIn::Mode::kEpisode;
  s.episode_id = id;
  s.values.assign(21, -0.1);
  s.values[18] = 3e-4;  // mallet_z_max
  s.values[3] = -0.02;  // joint_upper[3]
  s.values[20] = -0.05;
  s.max_constraint = 4e-4;
  c.on_safety(s, w.now);
  s.values[18] = -1e-3;
  s.values[15] = 5e-5;
  c.on_safety(s, w.now);
  SafetyIn other = s;
  other.episode_id = id + 100;
  other.values.assign(21, 1.0);
  c.on_safety(other, w.now);  // another episode's status counts for nothing
  w.play(25, 0);
  w.learner_takes(id, false);
  w.tick();
  ASSERT_EQ(io.episodes.size(), 1u);
  const EpisodeRecord& r = io.episodes[0];
  EXPECT_DOUBLE_EQ(r.max_constraint, 4e-4);
  EXPECT_EQ(r.max_constraint_row, 18);
  EXPECT_EQ(r.violation_steps, 1);
  EXPECT_DOUBLE_EQ(r.max_mallet_z, 3e-4);
  EXPECT_DOUBLE_EQ(r.max_mallet_xy, 5e-5);
  EXPECT_DOUBLE_EQ(r.max_joint_limits, -0.02);
  EXPECT_DOUBLE_EQ(r.max_links, -0.05);
}

TEST(Coordinator, GroundTruthSuccessIsRecordedBesideTheRefereesVerdict) {
  const std::string dir = temp_dir();
  FakeIo io;
  Coordinator c(tiny(), RunFolder(dir), io);
  World w(c, io);
  w.ready();
  w.tick();
  w.finish_reset();
  w.tick();
  const std::uint64_t id = io.last(ControlCommand::kStart)->episode_id;
  c.on_truth({2000 * kMs, false});
  w.play(25, 0);  // the referee says horizon
  c.on_truth({(121 - 10) * 20 * kMs, false});  // this episode's puck on the table ...
  c.on_truth({(121 - 3) * 20 * kMs, true});    // ... then the simulator saw it go in, before the horizon
  w.learner_takes(id, false);
  w.tick();
  EXPECT_TRUE(io.episodes.empty()) << "waits for truth_grace_s of plant time";
  c.on_truth({(121 + 40) * 20 * kMs, true});
  w.tick();
  ASSERT_EQ(io.episodes.size(), 1u);
  EXPECT_FALSE(io.episodes[0].success);
  EXPECT_EQ(io.episodes[0].success_truth, 1);

  // The disagreement leaves the episode's referee trace: a row per world state the referee judged
  // (the estimate beside the simulator's puck) and ground-truth rows after the STOP.
  EXPECT_EQ(c.referee_disagreements(), 1);
  std::ifstream trace(dir + "/referee/episode_" + std::to_string(id) + ".csv");
  ASSERT_TRUE(trace) << "no trace file";
  std::string line;
  std::getline(trace, line);
  EXPECT_EQ(line.rfind("kind,step,stamp_ns,puck_x,puck_y", 0), 0u) << line;
  int world_rows = 0, truth_rows = 0;
  std::string last_world;
  while (std::getline(trace, line)) {
    if (line.rfind("world,", 0) == 0) {
      ++world_rows;
      last_world = line;
    } else if (line.rfind("truth,", 0) == 0) {
      ++truth_rows;
      EXPECT_NE(line.find(",horizon,"), std::string::npos) << "truth rows carry the verdict: " << line;
    }
  }
  EXPECT_EQ(world_rows, tiny().horizon_steps);
  EXPECT_EQ(truth_rows, 3) << "the three ground-truth samples after the STOP, 20 ms apart or more";
  EXPECT_NE(last_world.find(",horizon,"), std::string::npos) << last_world;

  // The next episode: the previous one's latched goal arrives after the START, before the first
  // world state, and is not this episode's (it was counted until 2026-12-15); one stamped before
  // the first world state neither. Its verdict agrees with the ground truth: no trace.
  w.tick(1000);
  w.finish_reset();
  w.tick();
  const std::uint64_t id2 = io.last(ControlCommand::kStart)->episode_id;
  ASSERT_NE(id2, id);
  c.on_truth({5000 * kMs, true});
  w.play(1, 0);
  c.on_truth({2000 * kMs, true});
  w.play(25, 0);
  c.on_truth({(121 + 40) * 20 * kMs + 10000 * kMs, false});
  w.learner_takes(id2, false);
  w.tick();
  w.tick(3000);
  ASSERT_EQ(io.episodes.size(), 2u);
  EXPECT_EQ(io.episodes[1].success_truth, 0);
  EXPECT_EQ(c.referee_disagreements(), 1);
  EXPECT_FALSE(std::filesystem::exists(dir + "/referee/episode_" + std::to_string(id2) + ".csv"));
}

}  // namespace
}  // namespace airhockey::campaign
