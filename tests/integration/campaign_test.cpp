// A fine-tuning campaign over DDS, every service a process (issue 13): `airhockey-campaign run`
// starts the simulator (lock-step, camera on, nominal profile), vision, estimator, safety, reset,
// learner and coordinator under the launcher, on this test's own domain.
//  - ASmallCampaignCompletesEveryEpisodeOnce: every phase (collection, value pre-training,
//    evaluations, fine-tuning); episodes.csv holds every plan index exactly once; the replay file
//    holds exactly the transitions of the completed training episodes (episode by episode, as the
//    learner reported them); the report is written.
//  - FaultsDuringTheCampaignLoseNothing: SIGKILL of the learner mid-episode, of the coordinator
//    mid-reset, of the reset sequencer mid-pick and of the estimator mid-episode. Each time the
//    launcher restarts the process; the arm is held or stopped (after the two kills outside an
//    episode no action moves it before the next episode starts; never one while the PA10 is in
//    the shared workspace, by the simulator's PA10 state; for the two mid-episode kills the
//    safety service's late-action fallback follows the last action within its guard time, measured
//    in plant time), an interrupted episode is aborted and repeated, the campaign completes, and
//    nothing completed is lost or counted twice.
#include <gtest/gtest.h>

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>

#include "campaign/campaign.hpp"
#include "dds/participant.hpp"
#include "sac/replay_buffer.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

std::string source_dir() {
  const char* s = std::getenv("AIRHOCKEY_SOURCE_DIR");
  return s ? s : ".";
}

// Pids of running processes whose command line has `exe` and `--domain <domain>`.
std::vector<pid_t> find_pids(const std::string& exe, int domain) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmd = testing::read_file(e.path().string() + "/cmdline");
    std::replace(cmd.begin(), cmd.end(), '\0', ' ');
    if (cmd.find("/" + exe + " ") != std::string::npos && cmd.find("--domain " + std::to_string(domain) + " ") != std::string::npos)
      out.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return out;
}

bool kill_service(const std::string& exe, int domain) {
  const auto pids = find_pids(exe, domain);
  for (pid_t p : pids) ::kill(p, SIGKILL);
  std::printf("SIGKILL %s (%zu process)\n", exe.c_str(), pids.size());
  std::fflush(stdout);
  return !pids.empty();
}

std::string write_campaign(const std::string& dir, const std::string& name, int collect, int finetune, int eval_every,
                           int eval_episodes) {
  const std::string path = dir + "/" + name + ".yaml";
  std::ofstream(path) << "name: " << name << "\nprofile: nominal\nhorizon_steps: 150\ncollect_episodes: " << collect
                      << "\nvalue_batches: 2\nvalue_steps_per_batch: 40\nfinetune_episodes: " << finetune
                      << "\neval_every: " << eval_every << "\neval_episodes: " << eval_episodes
                      << "\neval_before_finetune: true\nreset_tolerance_m: 0.03\n"
                      // The simulated lab's operator clears a reset fault (a restarted sequencer that
                      // finds the PA10 inside with no safety status yet retracts it and faults).
                      << "operator_clear_after_s: 2.0\n";
  return path;
}

// The folder's records, checked against the plan and the learner's replay file.
void check_folder(const std::string& run, const std::string& campaign_file) {
  const auto cfg = campaign::load_campaign_config(campaign_file);
  const int planned = campaign::plan_episodes(campaign::make_plan(cfg));
  const auto rows = campaign::RunFolder(run).read_episodes();
  ASSERT_EQ(static_cast<int>(rows.size()), planned);
  std::vector<int> seen(static_cast<std::size_t>(planned), 0);
  std::set<std::uint64_t> ids;
  for (const auto& r : rows) {
    ASSERT_GE(r.index, 0);
    ASSERT_LT(r.index, planned);
    ++seen[static_cast<std::size_t>(r.index)];
    EXPECT_TRUE(ids.insert(r.episode_id).second) << "episode id " << r.episode_id << " twice";
  }
  for (int i = 0; i < planned; ++i) EXPECT_EQ(seen[static_cast<std::size_t>(i)], 1) << "plan index " << i;
  // The replay file: one record per completed training (collection, fine-tuning) episode, of the
  // size the learner reported, in order; nothing else (no aborted, no evaluation episode).
  std::vector<std::uint64_t> expected;
  std::uint64_t before = 0;
  for (const auto& r : rows) {
    if (r.phase == campaign::Phase::kEvaluate) continue;
    expected.push_back(r.replay_transitions - before);
    before = r.replay_transitions;
  }
  std::vector<std::uint64_t> records;
  const auto report = sac::ReplayBuffer::read_file(run + "/learner/replay.bin",
                                                   [&](const sac::Episode& e) { records.push_back(e.size()); });
  EXPECT_FALSE(report.torn_tail()) << report.tail_problem;
  EXPECT_EQ(records, expected);
  EXPECT_EQ(report.transitions, before);
  for (auto n : records) EXPECT_GT(n, 10u) << "an episode's transitions";
  std::printf("campaign folder: %zu episodes (%zu training ones, %llu transitions in the replay file)\n", rows.size(),
              records.size(), static_cast<unsigned long long>(report.transitions));
  EXPECT_TRUE(fs::exists(run + "/report/report.md"));
  EXPECT_TRUE(fs::exists(run + "/report/learning_curve.png"));
  EXPECT_TRUE(fs::exists(run + "/report/success_by_region.png"));
  EXPECT_TRUE(fs::exists(run + "/evaluations.csv"));
}

// The test's folder (campaign file, run folder, logs: about 2 MB) is removed when the test passed
// and kept, its path printed, for inspection when it failed.
void remove_unless_failed(const std::string& dir) {
  if (::testing::Test::HasFailure()) {
    std::printf("test folder kept for inspection: %s\n", dir.c_str());
    return;
  }
  std::filesystem::remove_all(dir);
}

TEST(CampaignIntegration, ASmallCampaignCompletesEveryEpisodeOnce) {
  const std::string dir = testing::make_temp_dir();
  const int domain = testing::unique_domain();
  const std::string file = write_campaign(dir, "small", 2, 2, 2, 1);
  const std::string run = dir + "/run";
  auto p = testing::start_logged({testing::bin("airhockey-campaign"), "run", file, "--run-dir", run, "--domain",
                                  std::to_string(domain), "--timeout-s", "600"},
                                 dir, "campaign");
  const auto exit = p.process.wait_for(std::chrono::milliseconds(700000));
  ASSERT_TRUE(exit.has_value()) << p.output();
  EXPECT_TRUE(exit->success()) << p.output() << testing::read_file(run + "/logs/coordinator.log");
  EXPECT_NE(p.output().find("campaign done"), std::string::npos) << p.output();
  check_folder(run, file);
  for (const auto& r : campaign::RunFolder(run).read_episodes()) EXPECT_EQ(r.attempt, 1) << "no fault, no repeat";
  std::printf("%s", p.output().c_str());
  remove_unless_failed(dir);
}

struct Watch {
  std::mutex mutex;
  std::vector<msgs::EpisodeControl> controls;
  msgs::ResetStatus reset;
  bool have_reset = false;
  std::uint64_t picking_request = 0;  // the newest request seen in RESET_PICKING (however briefly)
  std::int64_t last_action_stamp = -1;
  std::uint64_t last_action_episode = 0;
  // After a kill mid-episode: the first safety status of the episode that is not the learner's
  // action (a fallback), its stamp, and statuses that still mapped an action.
  std::uint64_t watched_episode = 0;
  std::int64_t fallback_stamp = -1;
  std::int64_t action_stamp_at_kill = -1;
  std::int64_t last_used_stamp = -1;  // the last status that used an action (one in flight at the kill)
  std::uint64_t moved_while_down = 0;
  // After a kill outside an episode, until the next episode has started (the coordinator's
  // reliable episode control): statuses of an episode begun before the kill with an action used.
  bool watching_hold = false;
  std::uint64_t hold_episode = 0;  // the newest episode begun before the kill
  bool started_after_kill = false;
  std::uint64_t moved_in_hold = 0;
  // The simulator's PA10 (ground truth, never killed): in the shared workspace by its newest
  // state, the states seen there, and statuses with an action used while it was there.
  bool pa10_in_workspace = false;
  std::uint64_t pa10_states_in_workspace = 0;
  std::uint64_t moved_with_pa10_in_workspace = 0;
};

TEST(CampaignIntegration, FaultsDuringTheCampaignLoseNothing) {
  const std::string dir = testing::make_temp_dir();
  const int domain = testing::unique_domain();
  const std::string file = write_campaign(dir, "faults", 3, 4, 4, 1);
  const std::string run = dir + "/run";
  dds::ParticipantOptions opts;
  opts.domain_id = domain;
  opts.profiles_file = source_dir() + "/configs/dds/profiles.xml";
  opts.service_name = "campaign_test";
  dds::Participant participant(opts);
  Watch w;
  auto control = participant.create_reader(dds::topics::kEpisodeControl, [&](const msgs::EpisodeControl& m) {
    std::lock_guard<std::mutex> lock(w.mutex);
    w.controls.push_back(m);
    if (w.watching_hold && m.command() == msgs::EPISODE_START && m.episode_id() > w.hold_episode) w.started_after_kill = true;
  });
  auto pa10 = participant.create_reader(dds::topics::kPa10State, [&](const msgs::Pa10State& m) {
    std::lock_guard<std::mutex> lock(w.mutex);
    w.pa10_in_workspace = m.in_shared_workspace();
    if (m.in_shared_workspace()) ++w.pa10_states_in_workspace;
  });
  auto reset = participant.create_reader(dds::topics::kResetStatus, [&](const msgs::ResetStatus& m) {
    std::lock_guard<std::mutex> lock(w.mutex);
    w.reset = m;
    w.have_reset = true;
    if (m.phase() == msgs::RESET_PICKING) w.picking_request = std::max(w.picking_request, m.request_id());
  });
  auto actions = participant.create_reader(dds::topics::kAgentAction, [&](const msgs::AgentAction& m) {
    std::lock_guard<std::mutex> lock(w.mutex);
    w.last_action_stamp = m.header().stamp_ns();
    w.last_action_episode = m.episode_id();
  });
  auto safety = participant.create_reader(dds::topics::kSafetyStatus, [&](const msgs::SafetyStatus& m) {
    std::lock_guard<std::mutex> lock(w.mutex);
    if (w.watched_episode != 0 && m.mode() == msgs::SAFETY_EPISODE && m.episode_id() == w.watched_episode &&
        m.header().stamp_ns() > w.action_stamp_at_kill) {
      if (m.fallback() != msgs::FALLBACK_NONE) {
        if (w.fallback_stamp < 0) w.fallback_stamp = m.header().stamp_ns();
      } else if (w.fallback_stamp < 0) {
        ++w.moved_while_down;  // an action still used after the kill (in flight at the kill)
        w.last_used_stamp = m.header().stamp_ns();
      }
    }
    const bool moved = m.mode() == msgs::SAFETY_EPISODE && m.fallback() == msgs::FALLBACK_NONE;
    if (w.watching_hold && moved && m.episode_id() <= w.hold_episode) ++w.moved_in_hold;
    if (w.pa10_in_workspace && moved) ++w.moved_with_pa10_in_workspace;
  });

  auto p = testing::start_logged({testing::bin("airhockey-campaign"), "run", file, "--run-dir", run, "--domain",
                                  std::to_string(domain), "--timeout-s", "900"},
                                 dir, "campaign");
  const auto logs = [&] {
    std::string s = p.output();
    for (const char* n : {"coordinator", "learner", "reset", "estimator", "safety"})
      s += std::string("---- ") + n + "\n" + testing::read_file(run + "/logs/" + n + ".log");
    return s;
  };
  // Waits until pred() holds (under the watch's lock).
  const auto wait = [&](auto pred, std::chrono::seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      {
        std::lock_guard<std::mutex> lock(w.mutex);
        if (pred()) return true;
      }
      std::this_thread::sleep_for(5ms);
    }
    return false;
  };
  const auto started_after = [&](std::size_t n, msgs::EpisodeKind kind) -> std::uint64_t {
    for (std::size_t i = n; i < w.controls.size(); ++i)
      if (w.controls[i].command() == msgs::EPISODE_START && w.controls[i].kind() == kind) return w.controls[i].episode_id();
    return 0;
  };
  const auto aborted = [&](std::uint64_t id) {
    for (const auto& c : w.controls)
      if (c.command() == msgs::EPISODE_ABORT && c.episode_id() == id) return true;
    return false;
  };
  // Kills `exe` `periods` actions into the next episode of `kind`; returns the guard time [plant ns].
  const auto kill_mid_episode = [&](const std::string& exe, msgs::EpisodeKind kind, int periods) -> std::int64_t {
    std::size_t n = 0;
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      n = w.controls.size();
    }
    std::uint64_t id = 0;
    EXPECT_TRUE(wait([&] { return (id = started_after(n, kind)) != 0; }, 300s)) << logs();
    std::int64_t first_stamp = -1;
    EXPECT_TRUE(wait([&] {
      if (w.last_action_episode != id) return false;
      if (first_stamp < 0) first_stamp = w.last_action_stamp;
      return w.last_action_stamp - first_stamp >= periods * 20'000'000LL;
    }, 60s)) << logs();
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.watched_episode = id;
      w.fallback_stamp = -1;
      w.moved_while_down = 0;
      w.action_stamp_at_kill = w.last_action_stamp;
      w.last_used_stamp = w.last_action_stamp;
    }
    EXPECT_TRUE(kill_service(exe, domain));
    EXPECT_TRUE(wait([&] { return aborted(id); }, 60s)) << exe << ": episode " << id << " not aborted\n" << logs();
    std::lock_guard<std::mutex> lock(w.mutex);
    // From the last action the safety service used (the newest the test saw, or one in flight).
    const std::int64_t guard = w.fallback_stamp - std::max(w.action_stamp_at_kill, w.last_used_stamp);
    std::printf("%s killed in episode %llu: the safety service's fallback %.1f ms (plant time) after the last action used; "
                "%llu statuses with an action in flight at the kill; the episode aborted\n",
                exe.c_str(), static_cast<unsigned long long>(id), static_cast<double>(guard) * 1e-6,
                static_cast<unsigned long long>(w.moved_while_down));
    w.watched_episode = 0;
    return w.fallback_stamp < 0 ? -1 : guard;
  };
  // Kills `exe` while the reset sequencer is picking (the PA10 in the shared workspace).
  const auto kill_mid_pick = [&](const std::string& exe) {
    std::uint64_t request = 0;
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      request = w.have_reset ? w.reset.request_id() : 0;
    }
    // A PICKING status of a newer request, kept by the reader (a latest-status poll can miss a
    // short pick between two polls).
    EXPECT_TRUE(wait([&] { return w.picking_request > request; }, 300s)) << logs();
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.watching_hold = true;
      w.moved_in_hold = 0;
      w.started_after_kill = false;
      w.hold_episode = 0;
      for (const auto& c : w.controls)
        if (c.command() == msgs::EPISODE_START) w.hold_episode = std::max(w.hold_episode, c.episode_id());
    }
    EXPECT_TRUE(kill_service(exe, domain));
    // Back (restarted by the launcher), a reset requested after the kill, and the next episode
    // started (the coordinator's reliable episode control). Not a DONE of the reset status: it is
    // latched with a history of one, so a reader that matches the restarted sequencer late gets
    // only its newest status and may never see that DONE. Whether the new episode began with the
    // PA10 out of the way is the ground-truth check at the end.
    EXPECT_TRUE(wait([&] { return w.have_reset && w.reset.request_id() > request; }, 300s))
        << exe << ": no reset requested after the kill\n" << logs();
    EXPECT_TRUE(wait([&] { return w.started_after_kill; }, 300s)) << exe << ": no episode started after the kill\n" << logs();
    std::lock_guard<std::mutex> lock(w.mutex);
    w.watching_hold = false;
    EXPECT_EQ(w.moved_in_hold, 0u) << exe << " killed mid-pick: no action may move the arm until the next episode";
  };

  // The safety service's guard: a late action falls back after action_timeout_s of plant time.
  const double action_timeout_s = 0.03;  // configs/safety/safety.yaml guards.action_timeout_s
  const std::int64_t guard_limit = static_cast<std::int64_t>((action_timeout_s + 0.02) * 1e9);  // + one period

  // The learner 15 actions in: the coordinator aborts 5 world states without its action later,
  // well before the pre-trained policy's goal (about 50 steps; at 40 a goal sometimes ended the
  // episode first, and it was stopped, not aborted).
  const std::int64_t learner_guard = kill_mid_episode("airhockey-learner", msgs::EPISODE_COLLECT, 15);
  EXPECT_GT(learner_guard, 0);
  EXPECT_LE(learner_guard, guard_limit);
  kill_mid_pick("airhockey-coordinator");
  kill_mid_pick("airhockey-reset");
  const std::int64_t estimator_guard = kill_mid_episode("airhockey-estimator", msgs::EPISODE_TRAIN, 15);
  EXPECT_GT(estimator_guard, 0);
  EXPECT_LE(estimator_guard, guard_limit);

  const auto exit = p.process.wait_for(std::chrono::milliseconds(900000));
  ASSERT_TRUE(exit.has_value()) << logs();
  {
    // Never an action used while the PA10 was in the shared workspace, kills or not (the PA10 was
    // seen there: the check is not empty).
    std::lock_guard<std::mutex> lock(w.mutex);
    std::printf("PA10 states in the shared workspace: %llu; safety statuses with an action used meanwhile: %llu\n",
                static_cast<unsigned long long>(w.pa10_states_in_workspace),
                static_cast<unsigned long long>(w.moved_with_pa10_in_workspace));
    EXPECT_GT(w.pa10_states_in_workspace, 0u);
    EXPECT_EQ(w.moved_with_pa10_in_workspace, 0u) << "the arm moved while the PA10 was in the shared workspace";
  }
  EXPECT_TRUE(exit->success()) << logs();
  check_folder(run, file);
  int repeated = 0;
  for (const auto& r : campaign::RunFolder(run).read_episodes()) repeated += r.attempt > 1 ? 1 : 0;
  EXPECT_GE(repeated, 2) << "the two episodes interrupted mid-episode were repeated";
  // The learner's ledger: the aborted episodes are not in it (only stored ones are).
  std::printf("%s", p.output().c_str());
  remove_unless_failed(dir);
}

}  // namespace
}  // namespace airhockey
