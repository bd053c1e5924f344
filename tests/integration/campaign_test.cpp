// A fine-tuning campaign over DDS, every service a process: `airhockey-campaign run`
// starts the simulator (lock-step, camera on, nominal profile), vision, estimator, safety, reset,
// learner and coordinator under the launcher, on this test's own domain.
//  - ASmallCampaignCompletesEveryEpisodeOnce: every phase (collection, value pre-training,
//    evaluations, fine-tuning); episodes.csv holds every plan index exactly once; the replay file
//    holds exactly the transitions of the completed training episodes (episode by episode, as the
//    learner reported them); the report is written.
//  - FaultsDuringTheCampaignLoseNothing: SIGKILL of the learner mid-episode, of the coordinator
//    mid-reset, of the reset sequencer mid-pick and of the estimator mid-episode. Each time the
//    launcher restarts the process; the arm is held or stopped (after the two kills outside an
//    episode no action moves it before the next episode starts, which starts with the PA10 out of
//    the shared workspace; never one while the PA10 is in the shared workspace, by the
//    simulator's PA10 state; for the two mid-episode kills the safety service's late-action
//    fallback follows the last action within its guard time, measured in plant time), an
//    interrupted episode is aborted and repeated, the campaign completes, and nothing completed is
//    lost or counted twice.
//  - LearnerKilledInAnUpdateAndBetweenEpisodesLosesNothing: the faults where they hurt
//    the learner's records. Its learner starts update batches at 64 stored transitions (the shipped
//    4096 are never reached by a campaign this small, whose update batches would do no gradient
//    step). 1 collection episode, 5 fine-tuning ones, 2 evaluation ones: about 40 s. SIGKILL of
//    the learner in the update batch of the first fine-tuning episode (fired from the test's
//    status reader on the status UPDATING "update batch" with the episode stored and not yet
//    updated; the restarted learner must find exactly that batch to redo, the killed one must not
//    have finished it, and the restarted one redoes it); again between episodes once at least two
//    further fine-tuning episodes were stored and updated (the learner ready, the reset before
//    the next episode still running; the restarted learner finds nothing to redo and as many
//    stored episodes as episodes.csv records); and of the reset sequencer mid-place (the PA10,
//    holding the puck, in the shared workspace; no action moves the arm until the next episode,
//    which starts with the PA10 out of the shared workspace). The campaign completes; the
//    gradient steps are exactly those of one update batch per stored fine-tuning episode and the
//    value batches (none lost, none done twice). At most one episode is started and aborted after
//    the kill between episodes (the coordinator starts only on a fresh learner status), printed
//    with the coordinator's reasons.
// Every case checks its folder against ground truth (check_folder): episodes.csv holds every plan
// index exactly once with distinct episode ids; each record of the learner's replay file is told
// apart by its observations, matched against the world states the test received from the
// estimator: the records are the completed training and collection episodes of episodes.csv, each
// exactly once and in order, with steps - 1 transitions each (every world state up to the
// referee's final step) less those the learner's ledger counts lost (a best-effort world state it
// never received: at most 1 in 50, none bridged), no aborted episode among them; the learner's ledger names the same
// episodes with the same sizes; the learner's counters as episodes.csv recorded them (transitions,
// gradient steps at every evaluation episode) agree with the replay file's.
#include <gtest/gtest.h>

#include <signal.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>

#include "campaign/campaign.hpp"
#include "config/config.hpp"
#include "dds/participant.hpp"
#include "sac/config.hpp"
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

std::string replaced(std::string text, const std::string& from, const std::string& to, const std::string& file) {
  const auto at = text.find(from);
  if (at == std::string::npos) {
    ADD_FAILURE() << file << ": no '" << from << "' to replace";
    return text;
  }
  return text.replace(at, from.size(), to);
}

// The shipped launch manifest with a learner whose update batches start at `replay_start`
// transitions (the shipped SAC file's initial_replay_size and warmup_transitions, 4096, are never
// reached by a test campaign: its update batches would be empty). Writes DIR/sac.yaml,
// DIR/learner.yaml, DIR/launch.yaml; returns the manifest's path.
std::string write_launch_with_early_updates(const std::string& dir, int replay_start) {
  const std::string src = source_dir();
  const std::string n = std::to_string(replay_start);
  std::string sac = testing::read_file(src + "/configs/sac/finetune.yaml");
  sac = replaced(sac, "initial_replay_size: 4096", "initial_replay_size: " + n, "configs/sac/finetune.yaml");
  sac = replaced(sac, "warmup_transitions: 4096", "warmup_transitions: " + n, "configs/sac/finetune.yaml");
  std::ofstream(dir + "/sac.yaml") << sac;
  std::string learner = testing::read_file(src + "/configs/learner/learner.yaml");
  learner = replaced(learner, "../hitting_task/", src + "/configs/hitting_task/", "configs/learner/learner.yaml");
  learner = replaced(learner, "../sac/finetune.yaml", dir + "/sac.yaml", "configs/learner/learner.yaml");
  learner = replaced(learner, "../policy/", src + "/configs/policy/", "configs/learner/learner.yaml");
  std::ofstream(dir + "/learner.yaml") << learner;
  std::string launch = testing::read_file(src + "/configs/launch/campaign.yaml");
  launch = replaced(launch, "config: configs/learner/learner.yaml", "config: " + dir + "/learner.yaml",
                    "configs/launch/campaign.yaml");
  std::ofstream(dir + "/launch.yaml") << launch;
  return dir + "/launch.yaml";
}

// A world state's observation as the learner stores it (33 floats): whose transitions a replay
// record holds, told without the learner's word for it.
using ObsKey = std::array<float, 33>;
struct StateId {
  std::uint64_t episode_id = 0;  // 0: the same observation seen in two world states (not used)
  std::uint32_t step = 0;
};
template <typename T>
ObsKey key_of(const T* o) {
  ObsKey k{};
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<float>(o[i]);
  return k;
}

// What the test saw of the campaign over DDS that the folder's check needs.
struct Seen {
  std::map<ObsKey, StateId> states;    // every world state received
  std::uint64_t world_states = 0;
  std::set<std::uint64_t> aborted;     // EPISODE_ABORT
  std::string sac_file;                // the learner's SAC settings (when its updates start)
};

// The folder's records, checked against the plan, the world states the test saw, the learner's
// replay file and its ledger.
void check_folder(const std::string& run, const std::string& campaign_file, const Seen& seen_dds) {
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
  std::vector<const campaign::EpisodeRecord*> training;
  std::uint64_t before = 0;
  for (const auto& r : rows) {
    if (r.phase == campaign::Phase::kEvaluate) continue;
    training.push_back(&r);
    expected.push_back(r.replay_transitions - before);
    before = r.replay_transitions;
  }
  // Each record told apart by its observations (its transitions' s and the last s'): the world
  // states of one episode, in step order.
  struct Record {
    std::uint64_t episode_id = 0;  // 0: not told
    std::size_t size = 0, states = 0, matched = 0;
    std::uint32_t last_step = 0;   // the step of its last s' (0: that world state not seen)
    bool one_episode = true, in_order = true;
    std::size_t bridged = 0;       // transitions whose s' (both seen) is not the step after s's
  };
  std::vector<Record> told;
  std::vector<std::uint64_t> records;
  const auto report = sac::ReplayBuffer::read_file(run + "/learner/replay.bin", [&](const sac::Episode& e) {
    records.push_back(e.size());
    Record rec;
    rec.size = e.size();
    rec.states = e.size() + 1;
    std::uint32_t prev_step = 0;
    for (std::size_t j = 0; j <= e.size() && e.size() > 0; ++j) {
      const float* o = j < e.size() ? &e.obs[j * e.obs_dim] : &e.next_obs[(e.size() - 1) * e.obs_dim];
      const auto it = seen_dds.states.find(key_of(o));
      if (it == seen_dds.states.end() || it->second.episode_id == 0) continue;
      ++rec.matched;
      if (rec.episode_id == 0) rec.episode_id = it->second.episode_id;
      if (it->second.episode_id != rec.episode_id) rec.one_episode = false;
      if (it->second.step <= prev_step) rec.in_order = false;
      prev_step = it->second.step;
      if (j == e.size()) rec.last_step = it->second.step;
    }
    for (std::size_t j = 0; j < e.size(); ++j) {
      const auto a = seen_dds.states.find(key_of(&e.obs[j * e.obs_dim]));
      const auto b = seen_dds.states.find(key_of(&e.next_obs[j * e.obs_dim]));
      if (a == seen_dds.states.end() || b == seen_dds.states.end() || a->second.episode_id == 0 ||
          b->second.episode_id == 0)
        continue;
      if (b->second.step != a->second.step + 1) ++rec.bridged;
    }
    told.push_back(rec);
  });
  EXPECT_FALSE(report.torn_tail()) << report.tail_problem;
  EXPECT_EQ(records, expected);
  EXPECT_EQ(report.transitions, before);
  for (auto n : records) EXPECT_GT(n, 10u) << "an episode's transitions";
  // The learner's ledger: one stored entry per record, the same episodes and sizes.
  std::vector<std::pair<std::uint64_t, std::size_t>> ledger_stored, from_records;
  std::size_t ledger_dropped = 0;
  // Per stored episode: the transitions it lost (a best-effort world state the learner never got).
  std::map<std::uint64_t, std::size_t> lost_of;
  {
    std::istringstream in(testing::read_file(run + "/learner/ledger.txt"));
    std::map<std::int64_t, std::pair<std::uint64_t, std::size_t>> pending;
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::string what, kind;
      std::int64_t seq = 0;
      ls >> what >> seq;
      if (what == "pending") {
        std::uint64_t id = 0, total_before = 0;
        std::size_t n = 0, lost = 0;
        ls >> id >> kind >> n >> total_before >> lost;
        EXPECT_TRUE(ls) << "ledger.txt: malformed pending line '" << line << "'";
        pending[seq] = {id, n};
        lost_of[id] = lost;
      } else if (what == "stored") {
        ledger_stored.push_back(pending[seq]);
      } else if (what == "dropped") {
        ++ledger_dropped;
      } else {
        ADD_FAILURE() << "ledger.txt: unknown line '" << line << "'";
      }
    }
  }
  // Ground truth: whose records they are.
  std::map<std::uint64_t, const campaign::EpisodeRecord*> row_of;
  for (const auto& r : rows) row_of[r.episode_id] = &r;
  std::vector<std::uint64_t> record_ids, training_ids;
  for (const auto* r : training) training_ids.push_back(r->episode_id);
  std::size_t matched = 0, states = 0, exact = 0, lost_total = 0;
  std::map<std::uint64_t, int> times;
  for (std::size_t i = 0; i < told.size(); ++i) {
    const Record& rec = told[i];
    matched += rec.matched;
    states += rec.states;
    record_ids.push_back(rec.episode_id);
    EXPECT_NE(rec.episode_id, 0u) << "replay record " << i << " (" << rec.size << " transitions): none of its "
                                  << rec.states << " observations is a world state the test saw";
    EXPECT_TRUE(rec.one_episode) << "replay record " << i << " holds world states of more than one episode";
    EXPECT_TRUE(rec.in_order) << "replay record " << i << " (episode " << rec.episode_id << "): world states out of step order";
    EXPECT_EQ(++times[rec.episode_id], 1) << "episode " << rec.episode_id << " stored twice in the replay file";
    EXPECT_EQ(seen_dds.aborted.count(rec.episode_id), 0u) << "the aborted episode " << rec.episode_id << " is in the replay file";
    const auto row = row_of.find(rec.episode_id);
    if (row == row_of.end()) {
      ADD_FAILURE() << "replay record " << i << " is episode " << rec.episode_id << ", which episodes.csv does not record";
      continue;
    }
    EXPECT_NE(row->second->phase, campaign::Phase::kEvaluate) << "evaluation episode " << rec.episode_id << " stored";
    // Every world state of the episode up to the referee's final step: steps - 1 transitions, less
    // those the learner counted lost (a world state it never received); none bridges a lost one.
    const std::size_t lost = lost_of.count(rec.episode_id) ? lost_of[rec.episode_id] : 0;
    lost_total += lost;
    EXPECT_EQ(rec.size + 1 + lost, static_cast<std::size_t>(row->second->steps))
        << "episode " << rec.episode_id << " (plan index " << row->second->index << "): " << rec.size
        << " transitions stored, " << lost << " lost, episodes.csv records " << row->second->steps << " steps";
    EXPECT_EQ(rec.bridged, 0u) << "episode " << rec.episode_id << ": transitions across a world state not received";
    if (rec.last_step != 0 && lost == 0) {
      EXPECT_EQ(rec.last_step, static_cast<std::uint32_t>(row->second->steps))
          << "episode " << rec.episode_id << ": its record ends at another world state than the referee's final step";
    }
    exact += rec.size + 1 == static_cast<std::size_t>(row->second->steps) ? 1 : 0;
  }
  EXPECT_EQ(record_ids, training_ids) << "the replay file's episodes (told by their observations) are not the completed "
                                         "training and collection episodes of episodes.csv, each once, in order";
  for (const auto& rec : told) from_records.emplace_back(rec.episode_id, rec.size);
  EXPECT_EQ(ledger_stored, from_records) << "the ledger's stored episodes differ from the replay file's";
  // The gradient steps: one update batch per stored fine-tuning episode (as many steps as its
  // transitions) and the value batches, each once, once the replay holds initial_replay_size
  // transitions (the actor's once it holds more than warmup_transitions); at every evaluation
  // episode (the coordinator starts one only with every update batch done) episodes.csv records
  // the learner's counters.
  if (!seen_dds.sac_file.empty()) {
    const auto sac_cfg = config::load_config_file<sac::SacConfig>(seen_dds.sac_file);
    std::uint64_t stored = 0, critic = 0, actor = 0;
    bool value_done = false;
    std::size_t next_record = 0, evaluations_checked = 0;
    for (const auto& r : rows) {
      if (r.phase == campaign::Phase::kEvaluate) {
        if (!value_done && cfg.value_batches > 0) {
          if (static_cast<std::int64_t>(stored) >= sac_cfg.initial_replay_size)
            critic += static_cast<std::uint64_t>(cfg.value_batches) * static_cast<std::uint64_t>(cfg.value_steps_per_batch);
          value_done = true;
        }
        EXPECT_EQ(r.critic_steps, critic) << "evaluation episode " << r.episode_id << " (plan index " << r.index
                                          << "): the learner's gradient steps (critic)";
        EXPECT_EQ(r.actor_steps, actor) << "evaluation episode " << r.episode_id << " (plan index " << r.index
                                        << "): the learner's gradient steps (actor)";
        ++evaluations_checked;
        continue;
      }
      if (next_record >= told.size()) break;
      const std::size_t n = told[next_record++].size;
      stored += n;
      if (r.phase != campaign::Phase::kFinetune) continue;
      if (static_cast<std::int64_t>(stored) >= sac_cfg.initial_replay_size) critic += n;
      if (static_cast<std::int64_t>(stored) >= sac_cfg.initial_replay_size &&
          static_cast<std::int64_t>(stored) > sac_cfg.warmup_transitions)
        actor += n;
    }
    std::printf("gradient steps at the last evaluation: %llu critic, %llu actor (as expected from the replay file; %zu "
                "evaluation episodes checked)\n",
                static_cast<unsigned long long>(critic), static_cast<unsigned long long>(actor), evaluations_checked);
  }
  std::printf("campaign folder: %zu episodes (%zu training ones, %llu transitions in the replay file)\n", rows.size(),
              records.size(), static_cast<unsigned long long>(report.transitions));
  std::printf("replay file against the world states seen: %zu records told by %zu of their %zu observations (of %llu "
              "world states received); %zu with steps - 1 transitions, %zu transitions lost (world states the "
              "learner never received), none bridged; ledger: %zu stored, %zu dropped; %zu aborted episodes, none "
              "stored\n",
              told.size(), matched, states, static_cast<unsigned long long>(seen_dds.world_states), exact, lost_total,
              ledger_stored.size(), ledger_dropped, seen_dds.aborted.size());
  // Best-effort world states on one host: a rare loss, never a systematic one (at most 1 in 50).
  EXPECT_LE(lost_total * 50, static_cast<std::size_t>(report.transitions))
      << lost_total << " transitions lost of " << report.transitions;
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

struct Watch {
  std::mutex mutex;
  std::vector<msgs::EpisodeControl> controls;
  msgs::ResetStatus reset;
  bool have_reset = false;
  std::uint64_t picking_request = 0;  // the newest request seen in RESET_PICKING (however briefly)
  std::uint64_t placing_request = 0;  // the newest request seen in RESET_PLACING
  std::map<std::uint64_t, std::uint64_t> request_at_start;  // episode id: the newest reset request at its START
  std::int64_t last_action_stamp = -1;
  std::uint64_t last_action_episode = 0;
  // After a kill mid-episode: the first safety status of the episode that is not the learner's
  // action (a fallback), its stamp, and statuses that still mapped an action.
  std::uint64_t watched_episode = 0;
  std::int64_t fallback_stamp = -1;
  std::int64_t action_stamp_at_kill = -1;
  std::int64_t last_used_stamp = -1;  // the last status that used an action (one in flight at the kill)
  std::uint64_t moved_while_down = 0;
  // The same at the plant: the commands as they reach the simulator's host, in the plant's time
  // (the newest joint state's stamp). A command with a step above the episode's last came from an
  // action; one that repeats it is a fallback.
  std::int64_t plant_ns = -1;
  std::uint64_t command_episode = 0;
  std::uint32_t command_step = 0;
  std::int64_t last_action_command_plant_ns = -1;
  std::int64_t plant_fallback_ns = -1;    // the first fallback command of the watched episode
  std::int64_t plant_last_used_ns = -1;   // the last action's command before it
  // After a kill outside an episode, until the next episode has started (the coordinator's
  // reliable episode control): statuses of an episode begun before the kill with an action used.
  bool watching_hold = false;
  std::uint64_t hold_episode = 0;  // the newest episode begun before the kill
  bool started_after_kill = false;
  bool pa10_in_workspace_at_start = false;  // at that START, by the simulator's newest PA10 state
  std::uint64_t moved_in_hold = 0;
  // The simulator's PA10 (ground truth, never killed): in the shared workspace by its newest
  // state, the states seen there, and statuses with an action used while it was there.
  bool pa10_in_workspace = false;
  std::uint64_t pa10_states_in_workspace = 0;
  std::uint64_t moved_with_pa10_in_workspace = 0;
  // The learner's newest status, and a kill armed for the update batch of one episode: fired from
  // the status reader the moment the learner says it runs that batch.
  msgs::LearnerStatus learner;
  bool have_learner = false;
  std::uint64_t kill_in_update_of = 0;
  std::vector<pid_t> kill_pids;
  bool killed_in_update = false;
  // The world states (observation: episode and step).
  std::map<ObsKey, StateId> states;
  std::uint64_t world_states = 0;
};

// A campaign under `airhockey-campaign run` on the test's own domain, and what the test sees of
// it over DDS (the Watch), with the waits and kills of the fault cases. Every wait has a timeout
// and fails naming what it waited for.
class WatchedCampaign {
 public:
  WatchedCampaign(const std::string& test_dir, const std::string& campaign_file, int timeout_s,
                  const std::string& launch = "")
      : dir(test_dir), file(campaign_file), run(test_dir + "/run"), domain(testing::unique_domain()),
        participant_(options(domain)) {
    control_ = participant_.create_reader(dds::topics::kEpisodeControl, [this](const msgs::EpisodeControl& m) {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.controls.push_back(m);
      if (m.command() == msgs::EPISODE_START) w.request_at_start[m.episode_id()] = w.have_reset ? w.reset.request_id() : 0;
      if (w.watching_hold && m.command() == msgs::EPISODE_START && m.episode_id() > w.hold_episode && !w.started_after_kill) {
        w.started_after_kill = true;
        w.pa10_in_workspace_at_start = w.pa10_in_workspace;
      }
    });
    pa10_ = participant_.create_reader(dds::topics::kPa10State, [this](const msgs::Pa10State& m) {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.pa10_in_workspace = m.in_shared_workspace();
      if (m.in_shared_workspace()) ++w.pa10_states_in_workspace;
    });
    reset_ = participant_.create_reader(dds::topics::kResetStatus, [this](const msgs::ResetStatus& m) {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.reset = m;
      w.have_reset = true;
      if (m.phase() == msgs::RESET_PICKING) w.picking_request = std::max(w.picking_request, m.request_id());
      if (m.phase() == msgs::RESET_PLACING) w.placing_request = std::max(w.placing_request, m.request_id());
    });
    actions_ = participant_.create_reader(dds::topics::kAgentAction, [this](const msgs::AgentAction& m) {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.last_action_stamp = m.header().stamp_ns();
      w.last_action_episode = m.episode_id();
    });
    safety_ = participant_.create_reader(dds::topics::kSafetyStatus, [this](const msgs::SafetyStatus& m) {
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
    learner_ = participant_.create_reader(dds::topics::kLearnerStatus, [this](const msgs::LearnerStatus& m) {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.learner = m;
      w.have_learner = true;
      if (w.kill_in_update_of != 0 && m.state() == msgs::LEARNER_UPDATING &&
          m.detail().to_string().rfind("update batch", 0) == 0 && m.last_stored_episode_id() == w.kill_in_update_of &&
          m.last_updated_episode_id() < w.kill_in_update_of) {
        for (pid_t pid : w.kill_pids) ::kill(pid, SIGKILL);
        w.kill_in_update_of = 0;
        w.killed_in_update = true;
      }
    });
    joints_ = participant_.create_reader(dds::topics::kJointState, [this](const msgs::JointState& m) {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.plant_ns = m.header().stamp_ns();
    });
    commands_ = participant_.create_reader(dds::topics::kJointVelocityCommand, [this](const msgs::JointVelocityCommand& m) {
      std::lock_guard<std::mutex> lock(w.mutex);
      if (m.episode_id() != w.command_episode) {
        w.command_episode = m.episode_id();
        w.command_step = 0;
        w.last_action_command_plant_ns = -1;
      }
      if (m.step() == 0) return;  // before the episode's first action
      if (m.step() > w.command_step) {
        w.command_step = m.step();
        w.last_action_command_plant_ns = w.plant_ns;
      } else if (m.episode_id() == w.watched_episode && w.plant_fallback_ns < 0 && w.last_action_command_plant_ns >= 0) {
        w.plant_fallback_ns = w.plant_ns;
        w.plant_last_used_ns = w.last_action_command_plant_ns;
      }
    });
    world_ = participant_.create_reader(dds::topics::kWorldState, [this](const msgs::WorldState& m) {
      const ObsKey k = key_of(m.observation().data());
      std::lock_guard<std::mutex> lock(w.mutex);
      ++w.world_states;
      const auto [it, inserted] = w.states.emplace(k, StateId{m.episode_id(), m.step()});
      if (!inserted && (it->second.episode_id != m.episode_id() || it->second.step != m.step())) it->second = StateId{};
    });
    std::vector<std::string> argv = {testing::bin("airhockey-campaign"), "run", file, "--run-dir", run, "--domain",
                                     std::to_string(domain), "--timeout-s", std::to_string(timeout_s)};
    if (!launch.empty()) argv.insert(argv.end(), {"--launch", launch});
    proc = testing::start_logged(argv, dir, "campaign");
  }

  std::string logs() {
    std::string s = proc.output();
    for (const char* n : {"coordinator", "learner", "reset", "estimator", "safety"})
      s += std::string("---- ") + n + "\n" + testing::read_file(run + "/logs/" + n + ".log");
    return s;
  }
  std::string learner_log() const { return testing::read_file(run + "/logs/learner.log"); }

  // Waits until pred() holds (under the watch's lock).
  template <typename Pred>
  bool wait(Pred pred, std::chrono::seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      {
        std::lock_guard<std::mutex> lock(w.mutex);
        if (pred()) return true;
      }
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }
  // Polls pred() without the watch's lock (files), every 50 ms.
  template <typename Pred>
  static bool poll(Pred pred, std::chrono::seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      if (pred()) return true;
      std::this_thread::sleep_for(50ms);
    }
    return false;
  }
  // Under the lock: the first START of `kind` from control n on (0: none).
  std::uint64_t started_after(std::size_t n, msgs::EpisodeKind kind) const {
    for (std::size_t i = n; i < w.controls.size(); ++i)
      if (w.controls[i].command() == msgs::EPISODE_START && w.controls[i].kind() == kind) return w.controls[i].episode_id();
    return 0;
  }
  bool has_control(std::uint64_t id, msgs::EpisodeCommand command) const {
    for (const auto& c : w.controls)
      if (c.command() == command && c.episode_id() == id) return true;
    return false;
  }
  bool aborted(std::uint64_t id) const { return has_control(id, msgs::EPISODE_ABORT); }
  std::size_t controls() {
    std::lock_guard<std::mutex> lock(w.mutex);
    return w.controls.size();
  }

  // What the folder's check needs; learner_sac_file: the learner's SAC settings.
  Seen seen(const std::string& learner_sac_file) {
    std::lock_guard<std::mutex> lock(w.mutex);
    Seen s;
    s.states = w.states;
    s.world_states = w.world_states;
    for (const auto& c : w.controls)
      if (c.command() == msgs::EPISODE_ABORT) s.aborted.insert(c.episode_id());
    s.sac_file = learner_sac_file;
    return s;
  }

  // The guard time after a kill [plant ns]: in the safety service's status, and at the plant (the
  // commands as they reached the simulator's host); -1 where no fallback was seen.
  struct GuardTimes {
    std::int64_t status_ns = -1;
    std::int64_t plant_ns = -1;
  };

  // Kills `exe` `periods` actions into the next episode of `kind`; returns the guard times.
  GuardTimes kill_mid_episode(const std::string& exe, msgs::EpisodeKind kind, int periods) {
    const std::size_t n = controls();
    std::uint64_t id = 0;
    EXPECT_TRUE(wait([&] { return (id = started_after(n, kind)) != 0; }, 300s))
        << exe << ": no episode of kind " << kind << " started within 300 s\n" << logs();
    std::int64_t first_stamp = -1;
    EXPECT_TRUE(wait([&] {
      if (w.last_action_episode != id) return false;
      if (first_stamp < 0) first_stamp = w.last_action_stamp;
      return w.last_action_stamp - first_stamp >= periods * 20'000'000LL;
    }, 60s)) << exe << ": not " << periods << " actions into episode " << id << " within 60 s\n" << logs();
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.watched_episode = id;
      w.fallback_stamp = -1;
      w.moved_while_down = 0;
      w.action_stamp_at_kill = w.last_action_stamp;
      w.last_used_stamp = w.last_action_stamp;
      w.plant_fallback_ns = -1;
      w.plant_last_used_ns = -1;
    }
    EXPECT_TRUE(kill_service(exe, domain));
    EXPECT_TRUE(wait([&] { return aborted(id); }, 60s)) << exe << ": episode " << id << " not aborted\n" << logs();
    std::lock_guard<std::mutex> lock(w.mutex);
    // From the last action the safety service used (the newest the test saw, or one in flight).
    const std::int64_t guard = w.fallback_stamp - std::max(w.action_stamp_at_kill, w.last_used_stamp);
    const std::int64_t plant_guard = w.plant_fallback_ns - w.plant_last_used_ns;
    std::printf("%s killed in episode %llu: the safety service's fallback %.1f ms (plant time) after the last action used; "
                "at the plant the first fallback command %.1f ms after the last action's; "
                "%llu statuses with an action in flight at the kill; the episode aborted\n",
                exe.c_str(), static_cast<unsigned long long>(id), static_cast<double>(guard) * 1e-6,
                static_cast<double>(plant_guard) * 1e-6, static_cast<unsigned long long>(w.moved_while_down));
    w.watched_episode = 0;
    GuardTimes g;
    if (w.fallback_stamp >= 0) g.status_ns = guard;
    if (w.plant_fallback_ns >= 0) g.plant_ns = plant_guard;
    return g;
  }

  // Kills `exe` while the reset sequencer is in `phase` (RESET_PICKING or RESET_PLACING: the PA10
  // on its way into, or in, the shared workspace) of a request newer than the newest now.
  void kill_mid_reset(const std::string& exe, msgs::ResetPhase phase) {
    const char* what = phase == msgs::RESET_PLACING ? "mid-place" : "mid-pick";
    std::uint64_t request = 0;
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      request = w.have_reset ? w.reset.request_id() : 0;
    }
    // A PICKING / PLACING status of a newer request, kept by the reader (a latest-status poll can
    // miss a short phase between two polls).
    EXPECT_TRUE(wait([&] { return (phase == msgs::RESET_PLACING ? w.placing_request : w.picking_request) > request; }, 300s))
        << exe << ": no reset request newer than " << request << " seen " << what << " within 300 s\n" << logs();
    bool pa10_inside = false;
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.watching_hold = true;
      w.moved_in_hold = 0;
      w.started_after_kill = false;
      w.hold_episode = 0;
      for (const auto& c : w.controls)
        if (c.command() == msgs::EPISODE_START) w.hold_episode = std::max(w.hold_episode, c.episode_id());
      pa10_inside = w.pa10_in_workspace;
      request = w.reset.request_id();
    }
    EXPECT_TRUE(kill_service(exe, domain));
    std::printf("%s killed %s (reset request %llu), the PA10 %s the shared workspace\n", exe.c_str(), what,
                static_cast<unsigned long long>(request), pa10_inside ? "in" : "outside");
    if (phase == msgs::RESET_PLACING) {
      EXPECT_TRUE(pa10_inside) << exe << " killed mid-place: the PA10 should have been in the shared workspace";
    }
    // Back (restarted by the launcher), a reset requested after the kill, and the next episode
    // started (the coordinator's reliable episode control). Not a DONE of the reset status: it is
    // latched with a history of one, so a reader that matches the restarted sequencer late gets
    // only its newest status and may never see that DONE. Whether the new episode began with the
    // PA10 out of the way: the simulator's PA10 state at its START, and the ground-truth check at
    // the end.
    EXPECT_TRUE(wait([&] { return w.have_reset && w.reset.request_id() > request; }, 300s))
        << exe << ": no reset requested after the kill within 300 s\n" << logs();
    EXPECT_TRUE(wait([&] { return w.started_after_kill; }, 300s))
        << exe << ": no episode started within 300 s of the kill\n" << logs();
    std::lock_guard<std::mutex> lock(w.mutex);
    w.watching_hold = false;
    EXPECT_EQ(w.moved_in_hold, 0u) << exe << " killed " << what << ": no action may move the arm until the next episode";
    EXPECT_FALSE(w.pa10_in_workspace_at_start)
        << exe << " killed " << what << ": the next episode started with the PA10 in the shared workspace";
  }

  // The restarted learner's start-up line after log offset `from` ("state DIR: N episodes / M
  // transitions in the replay, V value batches done, K update batches to redo"): N and K.
  std::pair<long, long> learner_restart_line(std::size_t from) {
    std::smatch m;
    const std::regex re("state [^\\n]*: ([0-9]+) episodes / [0-9]+ transitions in the replay, [0-9]+ value batches "
                        "done, ([0-9]+) update batches to redo");
    std::string text;
    const bool found = poll([&] {
      text = learner_log();
      text = text.size() > from ? text.substr(from) : std::string();
      return std::regex_search(text, m, re);
    }, 120s);
    EXPECT_TRUE(found) << "the restarted learner's start-up line within 120 s of the kill\n" << logs();
    if (!found) return {-1, -1};
    return {std::stol(m[1].str()), std::stol(m[2].str())};
  }

  // SIGKILLs the learner in the update batch of the next fine-tuning episode (from the status
  // reader, the moment the learner's status says it runs that batch: UPDATING "update batch", the
  // episode stored and not updated). The restarted learner must find that batch, and only it, to
  // redo, redo it and be ready. Returns the episode's id.
  std::uint64_t kill_learner_mid_update() {
    const std::size_t n = controls();
    std::uint64_t id = 0;
    EXPECT_TRUE(wait([&] { return (id = started_after(n, msgs::EPISODE_TRAIN)) != 0; }, 300s))
        << "no fine-tuning episode started within 300 s\n" << logs();
    const auto pids = find_pids("airhockey-learner", domain);
    EXPECT_FALSE(pids.empty()) << "no airhockey-learner process";
    const std::size_t offset = learner_log().size();
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.kill_pids = pids;
      w.killed_in_update = false;
      w.kill_in_update_of = id;
    }
    const bool killed = wait([&] { return w.killed_in_update; }, 120s);
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      w.kill_in_update_of = 0;
    }
    EXPECT_TRUE(killed) << "no status of the learner's update batch after episode " << id << " within 120 s\n" << logs();
    if (!killed) return id;
    std::printf("SIGKILL airhockey-learner (%zu process) in the update batch after episode %llu\n", pids.size(),
                static_cast<unsigned long long>(id));
    std::fflush(stdout);
    const auto [episodes, redo] = learner_restart_line(offset);
    // Ground truth that the kill landed in the batch: the checkpoint the restarted learner loads
    // does not have it, and the killed learner did not finish it.
    EXPECT_EQ(redo, 1) << "the restarted learner's update batches to redo (the one the kill interrupted)\n" << learner_log();
    const std::string finished = "update batch after episode " + std::to_string(id) + ":";
    std::string after;
    EXPECT_TRUE(poll([&] {
      after = learner_log().substr(offset);
      return after.find(finished) != std::string::npos;
    }, 120s)) << "the restarted learner did not redo the update batch of episode " << id << " within 120 s\n" << logs();
    const auto restarted_at = after.find("update batches to redo");
    EXPECT_GT(after.find(finished), restarted_at) << "the killed learner finished the batch before the kill\n" << after;
    EXPECT_TRUE(wait([&] {
      return w.have_learner && w.learner.state() == msgs::LEARNER_READY && w.learner.last_updated_episode_id() >= id;
    }, 120s)) << "the restarted learner not ready with episode " << id << " updated within 120 s\n" << logs();
    std::printf("the restarted learner: %ld episodes in its replay, %ld update batch to redo, redone\n", episodes, redo);
    return id;
  }

  // SIGKILLs the learner between episodes once `n` more training episodes than those before the
  // call stopped: the newest of them stored and updated (the learner ready), the reset before the
  // next one still running (so the kill cannot meet that episode's START). If the next episode
  // starts first, the moment after the following training episode is taken. The restarted learner
  // must find nothing to redo, and as many stored episodes as episodes.csv records. Returns the
  // episode after which it killed.
  std::uint64_t kill_learner_between_episodes(int n) {
    const std::size_t from = controls();
    const auto pids = find_pids("airhockey-learner", domain);
    EXPECT_FALSE(pids.empty()) << "no airhockey-learner process";
    const std::size_t offset = learner_log().size();
    std::uint64_t after_id = 0, request = 0;
    int phase = -1, stopped = 0;
    const bool killed = wait([&] {
      // The training episodes started since the call that stopped, the newest of them.
      std::set<std::uint64_t> train;
      stopped = 0;
      std::uint64_t newest = 0, newest_start = 0;
      for (std::size_t i = from; i < w.controls.size(); ++i) {
        const auto& c = w.controls[i];
        if (c.command() == msgs::EPISODE_START) {
          newest_start = std::max(newest_start, c.episode_id());
          if (c.kind() == msgs::EPISODE_TRAIN) train.insert(c.episode_id());
        }
        if (c.command() == msgs::EPISODE_STOP && train.count(c.episode_id())) {
          ++stopped;
          newest = c.episode_id();
        }
      }
      if (stopped < n || newest != newest_start) return false;
      if (!w.have_learner || w.learner.state() != msgs::LEARNER_READY || w.learner.last_stored_episode_id() < newest ||
          w.learner.last_updated_episode_id() < newest)
        return false;
      const auto ph = w.reset.phase();
      if (!w.have_reset || w.reset.request_id() <= w.request_at_start[newest] ||
          !(ph == msgs::RESET_HOMING_ROBOT || ph == msgs::RESET_WAITING_PUCK_REST || ph == msgs::RESET_PICKING ||
            ph == msgs::RESET_PLACING))
        return false;
      for (pid_t pid : pids) ::kill(pid, SIGKILL);
      after_id = newest;
      request = w.reset.request_id();
      phase = static_cast<int>(ph);
      return true;
    }, 600s);
    EXPECT_TRUE(killed) << "no moment between two training episodes, " << n << " after the call, with the learner ready "
                        << "and the reset running, within 600 s (" << stopped << " stopped)\n" << logs();
    if (!killed) return 0;
    // What episodes.csv records now (no row can be added before the next episode ends).
    std::size_t recorded = 0;
    for (const auto& r : campaign::RunFolder(run).read_episodes()) recorded += r.phase != campaign::Phase::kEvaluate ? 1 : 0;
    std::printf("SIGKILL airhockey-learner (%zu process) between episodes: after episode %llu (training episode %d since "
                "the call) stored and updated, the reset (request %llu) in phase %d; %zu training episodes in "
                "episodes.csv\n",
                pids.size(), static_cast<unsigned long long>(after_id), stopped, static_cast<unsigned long long>(request),
                phase, recorded);
    std::fflush(stdout);
    const auto [episodes, redo] = learner_restart_line(offset);
    EXPECT_EQ(redo, 0) << "the restarted learner's update batches to redo (all were done before the kill)";
    EXPECT_EQ(episodes, static_cast<long>(recorded)) << "the restarted learner's stored episodes vs episodes.csv";
    std::printf("the restarted learner: %ld episodes in its replay, %ld update batches to redo\n", episodes, redo);
    return after_id;
  }

  const std::string dir, file, run;
  const int domain;
  Watch w;
  testing::ProcessLog proc;

 private:
  static dds::ParticipantOptions options(int domain) {
    dds::ParticipantOptions opts;
    opts.domain_id = domain;
    opts.profiles_file = source_dir() + "/configs/dds/profiles.xml";
    opts.service_name = "campaign_test";
    return opts;
  }
  dds::Participant participant_;
  std::unique_ptr<dds::Reader<msgs::EpisodeControl>> control_;
  std::unique_ptr<dds::Reader<msgs::Pa10State>> pa10_;
  std::unique_ptr<dds::Reader<msgs::ResetStatus>> reset_;
  std::unique_ptr<dds::Reader<msgs::AgentAction>> actions_;
  std::unique_ptr<dds::Reader<msgs::SafetyStatus>> safety_;
  std::unique_ptr<dds::Reader<msgs::LearnerStatus>> learner_;
  std::unique_ptr<dds::Reader<msgs::WorldState>> world_;
  std::unique_ptr<dds::Reader<msgs::JointState>> joints_;
  std::unique_ptr<dds::Reader<msgs::JointVelocityCommand>> commands_;
};

// Never an action used while the PA10 was in the shared workspace, kills or not (the PA10 was
// seen there: the check is not empty).
void check_pa10_never_met_the_arm(WatchedCampaign& c) {
  std::lock_guard<std::mutex> lock(c.w.mutex);
  std::printf("PA10 states in the shared workspace: %llu; safety statuses with an action used meanwhile: %llu\n",
              static_cast<unsigned long long>(c.w.pa10_states_in_workspace),
              static_cast<unsigned long long>(c.w.moved_with_pa10_in_workspace));
  EXPECT_GT(c.w.pa10_states_in_workspace, 0u);
  EXPECT_EQ(c.w.moved_with_pa10_in_workspace, 0u) << "the arm moved while the PA10 was in the shared workspace";
}

const std::string kShippedSac = source_dir() + "/configs/sac/finetune.yaml";

TEST(CampaignIntegration, ASmallCampaignCompletesEveryEpisodeOnce) {
  const std::string dir = testing::make_temp_dir();
  const std::string file = write_campaign(dir, "small", 2, 2, 2, 1);
  WatchedCampaign c(dir, file, 600);
  const auto exit = c.proc.process.wait_for(std::chrono::milliseconds(700000));
  ASSERT_TRUE(exit.has_value()) << "the campaign did not end within 700 s\n" << c.logs();
  EXPECT_TRUE(exit->success()) << c.proc.output() << testing::read_file(c.run + "/logs/coordinator.log");
  EXPECT_NE(c.proc.output().find("campaign done"), std::string::npos) << c.proc.output();
  check_folder(c.run, file, c.seen(kShippedSac));
  for (const auto& r : campaign::RunFolder(c.run).read_episodes()) EXPECT_EQ(r.attempt, 1) << "no fault, no repeat";
  std::printf("%s", c.proc.output().c_str());
  remove_unless_failed(dir);
}

TEST(CampaignIntegration, FaultsDuringTheCampaignLoseNothing) {
  const std::string dir = testing::make_temp_dir();
  const std::string file = write_campaign(dir, "faults", 3, 4, 4, 1);
  WatchedCampaign c(dir, file, 900);

  // The safety service's guard: a late action falls back after action_timeout_s of plant time.
  const double action_timeout_s = 0.03;  // configs/safety/safety.yaml guards.action_timeout_s
  const std::int64_t guard_limit = static_cast<std::int64_t>((action_timeout_s + 0.02) * 1e9);  // + one period

  // The learner 15 actions in: the coordinator aborts 5 world states without its action later,
  // well before the pre-trained policy's goal (about 50 steps; at 40 a goal sometimes ended the
  // episode first, and it was stopped, not aborted).
  // Each in the safety service's status and at the plant.
  const auto learner_guard = c.kill_mid_episode("airhockey-learner", msgs::EPISODE_COLLECT, 15);
  EXPECT_GT(learner_guard.status_ns, 0);
  EXPECT_LE(learner_guard.status_ns, guard_limit);
  EXPECT_GT(learner_guard.plant_ns, 0);
  EXPECT_LE(learner_guard.plant_ns, guard_limit);
  c.kill_mid_reset("airhockey-coordinator", msgs::RESET_PICKING);
  c.kill_mid_reset("airhockey-reset", msgs::RESET_PICKING);
  const auto estimator_guard = c.kill_mid_episode("airhockey-estimator", msgs::EPISODE_TRAIN, 15);
  EXPECT_GT(estimator_guard.status_ns, 0);
  EXPECT_LE(estimator_guard.status_ns, guard_limit);
  EXPECT_GT(estimator_guard.plant_ns, 0);
  EXPECT_LE(estimator_guard.plant_ns, guard_limit);

  const auto exit = c.proc.process.wait_for(std::chrono::milliseconds(900000));
  ASSERT_TRUE(exit.has_value()) << "the campaign did not end within 900 s\n" << c.logs();
  check_pa10_never_met_the_arm(c);
  EXPECT_TRUE(exit->success()) << c.logs();
  // The aborted episodes are not in the replay file (check_folder, by their observations).
  check_folder(c.run, file, c.seen(kShippedSac));
  int repeated = 0;
  for (const auto& r : campaign::RunFolder(c.run).read_episodes()) repeated += r.attempt > 1 ? 1 : 0;
  EXPECT_GE(repeated, 2) << "the two episodes interrupted mid-episode were repeated";
  std::printf("%s", c.proc.output().c_str());
  remove_unless_failed(dir);
}

TEST(CampaignIntegration, LearnerKilledInAnUpdateAndBetweenEpisodesLosesNothing) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string dir = testing::make_temp_dir();
  // 1 collection episode, the value batches, evaluation 0, 5 fine-tuning episodes, evaluation 1.
  const std::string file = write_campaign(dir, "learner_faults", 1, 5, 5, 1);
  const std::string launch = write_launch_with_early_updates(dir, 64);
  WatchedCampaign c(dir, file, 900, launch);

  const std::uint64_t updated = c.kill_learner_mid_update();
  const std::uint64_t between = c.kill_learner_between_episodes(2);
  c.kill_mid_reset("airhockey-reset", msgs::RESET_PLACING);

  const auto exit = c.proc.process.wait_for(std::chrono::milliseconds(900000));
  ASSERT_TRUE(exit.has_value()) << "the campaign did not end within 900 s\n" << c.logs();
  check_pa10_never_met_the_arm(c);
  EXPECT_TRUE(exit->success()) << c.logs();
  EXPECT_NE(c.proc.output().find("campaign done"), std::string::npos) << c.proc.output();
  check_folder(c.run, file, c.seen(dir + "/sac.yaml"));
  // Both learner kills came after completed episodes: episodes.csv records them (and check_folder
  // found them in the replay file once).
  int kept = 0;
  for (const auto& r : campaign::RunFolder(c.run).read_episodes())
    kept += r.episode_id == updated || r.episode_id == between ? 1 : 0;
  EXPECT_EQ(kept, 2) << "episodes " << updated << " and " << between << " in episodes.csv";
  // Not a loss, but what the kill between episodes cost: the episodes started and aborted after it
  // until the next one completed (the coordinator's reasons printed).
  {
    std::uint64_t next_completed = 0;
    for (const auto& r : campaign::RunFolder(c.run).read_episodes())
      if (r.episode_id > between && (next_completed == 0 || r.episode_id < next_completed)) next_completed = r.episode_id;
    std::size_t aborted = 0;
    {
      std::lock_guard<std::mutex> lock(c.w.mutex);
      for (const auto& m : c.w.controls)
        aborted += m.command() == msgs::EPISODE_ABORT && m.episode_id() > between && m.episode_id() < next_completed ? 1 : 0;
    }
    std::printf("episodes aborted after the learner's kill between episodes, before the next one completed: %zu\n", aborted);
    // The coordinator starts an episode only on a learner status younger than half the episode's
    // staleness limit (1.5 s): a kill less than that before a START can still cost one episode;
    // before, every START until the restarted learner reported was aborted (up to 6 here).
    EXPECT_LE(aborted, 1u) << "episodes started on the dead learner's last status";
    std::istringstream log(testing::read_file(c.run + "/logs/coordinator.log"));
    for (std::string line; std::getline(log, line);)
      if (line.find(") aborted: ") != std::string::npos || line.find("campaign paused") != std::string::npos ||
          line.find("cleared the pause") != std::string::npos)
        std::printf("  coordinator: %s\n", line.c_str());
  }
  std::printf("%s", c.proc.output().c_str());
  std::printf("test time: %.0f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  remove_unless_failed(dir);
}

}  // namespace
}  // namespace airhockey
