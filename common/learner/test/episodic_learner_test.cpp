// EpisodicLearner: transitions from world states (reward, absorbing end, final step), what is
// stored and what is not, and the crash-safety of the state folder (ledger, replay, checkpoint).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "learner/episodic_learner.hpp"
#include "sac/config.hpp"
#include "sac/policy.hpp"

namespace airhockey::learner {
namespace {

namespace fs = std::filesystem;
const std::string kSource = AIRHOCKEY_SOURCE_DIR;

std::string temp_dir() {
  std::string t = (fs::temp_directory_path() / "learner_test_XXXXXX").string();
  if (!mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
  return t;
}

// A learner on the shipped task and policy, with a small warm-up so that updates happen.
LearnerConfig make_config(const std::string& dir) {
  std::ofstream(dir + "/sac.yaml") << "hidden: [128, 128, 128]\nactivation: selu\ncritic_loss: huber\n"
                                      "batch_size: 16\ninitial_replay_size: 20\nwarmup_transitions: 20\n"
                                      "replay_capacity: 10000\nactor_lr: 1.0e-4\ncritic_lr: 1.0e-4\n";
  LearnerConfig c;
  c.task_file = kSource + "/configs/hitting_task/task.yaml";
  c.sac_file = dir + "/sac.yaml";
  c.initial_policy = kSource + "/configs/policy/pretrained_nominal.pt";
  c.state_dir = dir + "/state";
  c.fsync = false;
  return c;
}

WorldInput world(std::uint32_t step, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  WorldInput w;
  w.step = step;
  for (auto& o : w.observation) o = u(rng);
  w.puck_x = -0.5 + 0.02 * step;
  w.puck_y = u(rng) * 0.2;
  w.puck_vx = 0.1 * step;
  w.mallet_x = -0.8 + 0.01 * step;
  w.mallet_y = 0.0;
  return w;
}

// Runs an episode of `states` world states; returns them.
std::vector<WorldInput> play(EpisodicLearner& l, std::uint64_t id, EpisodeKind kind, int states, std::mt19937_64& rng) {
  l.start_episode(id, kind);
  std::vector<WorldInput> in;
  std::array<double, 7> a{}, t{};
  for (int k = 1; k <= states; ++k) {
    in.push_back(world(static_cast<std::uint32_t>(k), rng));
    EXPECT_TRUE(l.act(in.back(), a, t));
    for (std::size_t i = 0; i < 7; ++i) {
      EXPECT_GE(a[i], -1.0);
      EXPECT_LE(a[i], 1.0);
      EXPECT_DOUBLE_EQ(t[i], a[i] * l.action_gain()[i]);
    }
  }
  return in;
}

TEST(EpisodicLearner, TransitionsRewardsAndTheAbsorbingEnd) {
  const std::string dir = temp_dir();
  EpisodicLearner l(make_config(dir));
  std::mt19937_64 rng(1);
  const auto in = play(l, 7, EpisodeKind::kTrain, 30, rng);
  // The referee ended it at step 25 (success); states 26..30 came before STOP and are dropped.
  const EpisodeOutcome out = l.end_episode(25, true);
  EXPECT_TRUE(out.stored);
  EXPECT_TRUE(out.update_due);
  EXPECT_EQ(out.transitions, 24u);
  EXPECT_EQ(out.dropped, 5u);
  const auto& rb = l.agent().replay();
  ASSERT_EQ(rb.size(), 24u);
  // The reward of the hitting task on the estimated states, r_pg on the last transition.
  hitting_task::HittingTaskConfig task = hitting_task::load_task_config(kSource + "/configs/hitting_task/task.yaml");
  task.reward.gamma = 0.99;
  hitting_task::HittingReward reward(task.reward);
  reward.reset(std::hypot(in[0].puck_x - in[0].mallet_x, in[0].puck_y - in[0].mallet_y));
  double total = 0;
  for (std::size_t i = 1; i < 25; ++i) {
    const auto r = reward.step(in[i].puck_x, in[i].puck_y, in[i].puck_vx, in[i].mallet_x, in[i].mallet_y, i == 24);
    total += r.total();
    EXPECT_NEAR(rb.reward_at(i - 1), r.total(), 1e-3 * std::max(1.0, std::abs(r.total()))) << i;
    EXPECT_EQ(rb.terminal_at(i - 1), i == 24) << i;
    EXPECT_FLOAT_EQ(rb.obs_at(i - 1)[3], static_cast<float>(in[i - 1].observation[3]));
    EXPECT_FLOAT_EQ(rb.next_obs_at(i - 1)[3], static_cast<float>(in[i].observation[3]));
  }
  EXPECT_GT(std::abs(rb.reward_at(23)), 50.0) << "r_pg / (1 - gamma) is on the last transition";
  EXPECT_NEAR(out.episode_return, total, 1e-6 * std::abs(total));
  EXPECT_EQ(l.last_stored_episode_id(), 7u);
  EXPECT_EQ(l.last_updated_episode_id(), 0u);
  ASSERT_EQ(l.pending_updates().size(), 1u);
  const BatchResult b = l.run_update(24);
  EXPECT_EQ(b.steps, 24);
  EXPECT_EQ(l.last_updated_episode_id(), 7u);
  EXPECT_TRUE(l.pending_updates().empty());
  EXPECT_TRUE(fs::exists(l.checkpoint_path()));
}

TEST(EpisodicLearner, HorizonEndBootstrapsAndStaleStatesAreRefused) {
  const std::string dir = temp_dir();
  EpisodicLearner l(make_config(dir));
  std::mt19937_64 rng(2);
  play(l, 1, EpisodeKind::kCollect, 10, rng);
  std::array<double, 7> a{}, t{};
  EXPECT_FALSE(l.act(world(10, rng), a, t)) << "a repeated step is refused";
  EXPECT_FALSE(l.act(world(3, rng), a, t)) << "an older step is refused";
  const EpisodeOutcome out = l.end_episode(10, false);
  EXPECT_EQ(out.transitions, 9u);
  EXPECT_FALSE(out.update_due) << "collection episodes are stored, not updated";
  for (std::size_t i = 0; i < 9; ++i) EXPECT_FALSE(l.agent().replay().terminal_at(i));
  EXPECT_EQ(l.last_updated_episode_id(), 1u);
  EXPECT_FALSE(l.act(world(11, rng), a, t)) << "no episode runs";
}

// A best-effort world state that never arrives: no transition bridges it (s' two periods after
// s, the step between without the agent's action); the ones lost are counted, in the ledger too.
TEST(EpisodicLearner, WorldStatesThatNeverArrivedAreNotBridgedAndCounted) {
  const std::string dir = temp_dir();
  std::mt19937_64 rng(9);
  std::uniform_int_distribution<int> coin(0, 9);
  std::size_t lost_sum = 0;
  {
    EpisodicLearner l(make_config(dir));
    std::array<double, 7> a{}, t{};
    // 40 episodes of 30 steps, each world state lost with probability 1/10 (step 1 and the final
    // step included).
    for (std::uint64_t id = 1; id <= 40; ++id) {
      l.start_episode(id, EpisodeKind::kCollect);
      std::vector<std::uint32_t> got;
      std::vector<WorldInput> in;
      for (std::uint32_t k = 1; k <= 30; ++k) {
        const WorldInput w = world(k, rng);
        if (coin(rng) == 0) continue;
        ASSERT_TRUE(l.act(w, a, t));
        got.push_back(k);
        in.push_back(w);
      }
      std::size_t pairs = 0;
      for (std::size_t i = 1; i < got.size(); ++i) pairs += got[i] == got[i - 1] + 1 ? 1 : 0;
      const std::size_t before = l.agent().replay().size();
      const EpisodeOutcome out = l.end_episode(30, true);
      EXPECT_EQ(out.transitions, pairs) << "episode " << id;
      EXPECT_EQ(out.lost, 29 - pairs) << "episode " << id;
      lost_sum += out.lost;
      // Each stored transition joins the observations of two consecutive received steps.
      const auto& rb = l.agent().replay();
      ASSERT_EQ(rb.size(), before + pairs);
      std::size_t j = before;
      for (std::size_t i = 1; i < got.size(); ++i) {
        if (got[i] != got[i - 1] + 1) continue;
        EXPECT_FLOAT_EQ(rb.obs_at(j)[0], static_cast<float>(in[i - 1].observation[0]));
        EXPECT_FLOAT_EQ(rb.next_obs_at(j)[0], static_cast<float>(in[i].observation[0]));
        // r_pg (absorbing) only where the final step itself arrived and ends this transition.
        EXPECT_EQ(rb.terminal_at(j), got[i] == 30u) << "episode " << id << " step " << got[i];
        ++j;
      }
    }
    EXPECT_EQ(l.lost_transitions(), lost_sum);
    EXPECT_GT(lost_sum, 100u) << "the draw loses world states";
    std::printf("40 episodes of 30 steps, 1 in 10 world states lost: %zu of 1160 transitions lost, none bridged\n",
                lost_sum);
  }
  // The ledger's pending lines carry them.
  std::ifstream ledger(dir + "/state/ledger.txt");
  std::string what;
  std::size_t from_ledger = 0, lines = 0;
  for (std::string line; std::getline(ledger, line);) {
    std::istringstream ls(line);
    std::int64_t seq = 0, total = 0;
    std::uint64_t id = 0, n = 0, lost = 0;
    std::string kind;
    ls >> what;
    if (what != "pending") continue;
    ls >> seq >> id >> kind >> n >> total >> lost;
    ASSERT_TRUE(ls) << line;
    from_ledger += lost;
    ++lines;
  }
  EXPECT_EQ(from_ledger, lost_sum);
  EXPECT_GT(lines, 30u);
  // And the ledger still loads.
  EpisodicLearner again(make_config(dir));
  EXPECT_EQ(again.episodes_stored(), lines);
}

// The estimator's world state and the coordinator's START race: a world state that comes before
// its episode's START is acted on at the START, so that the episode keeps every transition.
TEST(EpisodicLearner, WorldStatesBeforeTheirStartAreActedOnAtTheStart) {
  const std::string dir = temp_dir();
  EpisodicLearner l(make_config(dir));
  std::mt19937_64 rng(5);
  play(l, 3, EpisodeKind::kCollect, 5, rng);
  l.end_episode(5, false);
  std::array<double, 7> a{}, t{};
  // Of the stopped episode 3 (a state after its STOP) and of an older one: not kept.
  l.keep_early(3, world(6, rng));
  l.keep_early(2, world(1, rng));
  // Episode 4 first, then episode 5 (4 was never started): only 5's are kept, each step once.
  l.keep_early(4, world(1, rng));
  const WorldInput s2 = world(2, rng), s1 = world(1, rng);
  l.keep_early(5, s2);
  l.keep_early(5, s1);
  l.keep_early(5, s1);
  l.keep_early(4, world(2, rng));  // older than the newest early episode
  l.start_episode(5, EpisodeKind::kTrain);
  const auto early = l.take_early();
  ASSERT_EQ(early.size(), 2u);
  EXPECT_EQ(early[0].step, 1u);
  EXPECT_EQ(early[1].step, 2u);
  EXPECT_EQ(early[0].observation, s1.observation);
  EXPECT_TRUE(l.take_early().empty()) << "handed over once";
  for (const auto& w : early) EXPECT_TRUE(l.act(w, a, t));
  for (std::uint32_t k = 3; k <= 10; ++k) EXPECT_TRUE(l.act(world(k, rng), a, t));
  const EpisodeOutcome out = l.end_episode(10, false);
  EXPECT_EQ(out.transitions, 9u) << "every step of the episode, the early ones included";
  EXPECT_EQ(l.early_world_states(), 2u);
  EXPECT_FLOAT_EQ(l.agent().replay().obs_at(4)[0], static_cast<float>(s1.observation[0]));
  // At most kMaxEarlyWorldStates kept; none for an episode started without them.
  for (std::uint32_t k = 1; k <= 20; ++k) l.keep_early(6, world(k, rng));
  l.start_episode(6, EpisodeKind::kEval);
  EXPECT_EQ(l.take_early().size(), EpisodicLearner::kMaxEarlyWorldStates);
  l.start_episode(7, EpisodeKind::kEval);
  EXPECT_TRUE(l.take_early().empty());
}

TEST(EpisodicLearner, EvaluationIsDeterministicAndNotStoredAbortDropsEverything) {
  const std::string dir = temp_dir();
  EpisodicLearner l(make_config(dir));
  const sac::Policy policy = sac::Policy::load(kSource + "/configs/policy/pretrained_nominal.pt");
  std::mt19937_64 rng(3);
  l.start_episode(4, EpisodeKind::kEval);
  for (std::uint32_t k = 1; k <= 5; ++k) {
    const WorldInput w = world(k, rng);
    std::array<double, 7> a{}, t{};
    ASSERT_TRUE(l.act(w, a, t));
    std::vector<float> obs(w.observation.begin(), w.observation.end());
    const auto expected = policy.act(obs);
    for (std::size_t i = 0; i < 7; ++i) EXPECT_NEAR(a[i], expected[i], 1e-6) << "the shipped policy, deterministic";
  }
  const EpisodeOutcome e = l.end_episode(5, true);
  EXPECT_FALSE(e.stored);
  EXPECT_EQ(e.transitions, 4u);
  EXPECT_EQ(l.agent().replay().size(), 0u);
  play(l, 5, EpisodeKind::kTrain, 12, rng);
  const EpisodeOutcome ab = l.abort_episode();
  EXPECT_EQ(ab.dropped, 11u);
  EXPECT_EQ(l.aborted_episodes(), 1u);
  EXPECT_EQ(l.agent().replay().size(), 0u);
  EXPECT_EQ(l.episodes_stored(), 0u);
}

TEST(EpisodicLearner, AKilledLearnerRedoesTheUpdateItHadNotCheckpointed) {
  const std::string dir = temp_dir();
  const LearnerConfig c = make_config(dir);
  std::mt19937_64 rng(4);
  std::vector<float> actor_after;
  {
    EpisodicLearner l(c);
    play(l, 1, EpisodeKind::kCollect, 21, rng);
    l.end_episode(21, false);
    play(l, 2, EpisodeKind::kTrain, 31, rng);
    l.end_episode(31, true);
    // Killed here: stored, not updated.
  }
  {
    EpisodicLearner l(c);
    EXPECT_EQ(l.agent().replay().size(), 50u) << "both episodes are in the replay file";
    EXPECT_EQ(l.episodes_stored(), 2u);
    EXPECT_EQ(l.last_stored_episode_id(), 2u);
    EXPECT_EQ(l.last_updated_episode_id(), 1u);
    ASSERT_EQ(l.pending_updates().size(), 1u);
    EXPECT_EQ(l.pending_updates()[0], 30);
    const auto before = l.agent().parameters(sac::Agent::Net::Actor);
    EXPECT_EQ(l.run_update(30).steps, 30);
    EXPECT_NE(before, l.agent().parameters(sac::Agent::Net::Actor)) << "the full update trains the actor";
    actor_after = l.agent().parameters(sac::Agent::Net::Actor);
  }
  {
    EpisodicLearner l(c);
    EXPECT_TRUE(l.pending_updates().empty()) << "the checkpoint holds the batch";
    EXPECT_EQ(l.last_updated_episode_id(), 2u);
    EXPECT_EQ(l.agent().parameters(sac::Agent::Net::Actor), actor_after);
    EXPECT_EQ(l.agent().replay().size(), 50u);
  }
}

TEST(EpisodicLearner, LedgerSettlesAPendingLineFromTheReplayFile) {
  const std::string dir = temp_dir();
  const LearnerConfig c = make_config(dir);
  std::mt19937_64 rng(5);
  {
    EpisodicLearner l(c);
    play(l, 1, EpisodeKind::kCollect, 11, rng);
    l.end_episode(11, false);
    play(l, 2, EpisodeKind::kCollect, 6, rng);
    l.end_episode(6, false);
  }
  // Killed after the replay record of episode 2 but before its "stored" line.
  const std::string ledger = dir + "/state/ledger.txt";
  std::string text;
  {
    std::ifstream in(ledger);
    std::ostringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  text.erase(text.rfind("stored"));
  std::ofstream(ledger, std::ios::trunc) << text;
  {
    EpisodicLearner l(c);
    EXPECT_EQ(l.episodes_stored(), 2u) << "the replay holds it: settled as stored";
    EXPECT_EQ(l.aborted_episodes(), 0u);
    EXPECT_EQ(l.last_stored_episode_id(), 2u);
  }
  // Killed after a "pending" line, before the replay record, with a torn line after it.
  std::ofstream(ledger, std::ios::app) << "pending 3 3 collect 40 15\npend";
  {
    EpisodicLearner l(c);
    EXPECT_EQ(l.episodes_stored(), 2u);
    EXPECT_EQ(l.aborted_episodes(), 1u) << "not in the replay: dropped";
    EXPECT_EQ(l.agent().replay().size(), 15u);
    play(l, 4, EpisodeKind::kCollect, 3, rng);
    EXPECT_TRUE(l.end_episode(3, false).stored) << "the ledger goes on after the torn line";
  }
  {
    EpisodicLearner l(c);
    EXPECT_EQ(l.episodes_stored(), 3u);
    EXPECT_EQ(l.last_stored_episode_id(), 4u);
  }
}

TEST(EpisodicLearner, ValueBatchesTrainOnlyTheCriticsAndSurviveARestart) {
  const std::string dir = temp_dir();
  const LearnerConfig c = make_config(dir);
  std::mt19937_64 rng(6);
  std::vector<float> critic;
  {
    EpisodicLearner l(c);
    play(l, 1, EpisodeKind::kCollect, 41, rng);
    l.end_episode(41, false);
    const auto actor = l.agent().parameters(sac::Agent::Net::Actor);
    const auto critic0 = l.agent().parameters(sac::Agent::Net::Critic1);
    EXPECT_EQ(l.run_value_batch(25).steps, 25);
    EXPECT_EQ(l.run_value_batch(25).steps, 25);
    EXPECT_EQ(l.value_batches_done(), 2);
    EXPECT_EQ(actor, l.agent().parameters(sac::Agent::Net::Actor)) << "value-only: the policy is kept";
    EXPECT_NE(critic0, l.agent().parameters(sac::Agent::Net::Critic1));
    critic = l.agent().parameters(sac::Agent::Net::Critic1);
  }
  EpisodicLearner l(c);
  EXPECT_EQ(l.value_batches_done(), 2);
  EXPECT_EQ(critic, l.agent().parameters(sac::Agent::Net::Critic1));
}

// A campaign's warm-up replaces the SAC file's: the file's 20 transitions hold the batches back
// after a 16-step episode (15 transitions), the override's 64 behind 41 transitions too, and 64
// lets them run once the replay holds 80.
TEST(EpisodicLearner, AWarmupOverrideReplacesTheSacFilesWarmup) {
  std::mt19937_64 rng(9);
  {
    const std::string dir = temp_dir();
    EpisodicLearner l(make_config(dir));
    play(l, 1, EpisodeKind::kCollect, 16, rng);
    l.end_episode(16, false);
    EXPECT_EQ(l.run_value_batch(10).steps, 0) << "15 transitions, below the file's 20";
    play(l, 2, EpisodeKind::kCollect, 16, rng);
    l.end_episode(16, false);
    EXPECT_EQ(l.run_value_batch(10).steps, 10) << "30 transitions, above the file's 20";
  }
  const std::string dir = temp_dir();
  LearnerConfig c = make_config(dir);
  c.warmup_override = 64;
  EpisodicLearner l(c);
  play(l, 1, EpisodeKind::kCollect, 41, rng);
  l.end_episode(41, false);
  EXPECT_EQ(l.run_value_batch(10).steps, 0) << "40 transitions, below the override's 64";
  play(l, 2, EpisodeKind::kCollect, 41, rng);
  l.end_episode(41, false);
  EXPECT_EQ(l.run_value_batch(10).steps, 10) << "80 transitions, above the override's 64";
}

// The shipped learner configuration starts from the pre-training's whole agent: the policy it acts
// with is the shipped policy file bit for bit, the critics and the temperature are the checkpoint's.
TEST(EpisodicLearner, ShippedAgentIsTheShippedPolicy) {
  const std::string dir = temp_dir();
  const YAML::Node shipped = YAML::LoadFile(kSource + "/configs/learner/learner.yaml");
  ASSERT_TRUE(shipped["initial_agent"]) << "the service starts from the whole agent";
  EXPECT_FALSE(shipped["initial_policy"]);
  LearnerConfig c = make_config(dir);
  c.initial_policy.clear();
  c.initial_agent = (fs::path(kSource) / "configs/learner" / shipped["initial_agent"].as<std::string>()).lexically_normal().string();
  EpisodicLearner l(c);
  const sac::Policy policy = sac::Policy::load(kSource + "/configs/policy/pretrained_nominal.pt");
  std::mt19937_64 rng(5);
  l.start_episode(1, EpisodeKind::kEval);
  for (std::uint32_t k = 1; k <= 20; ++k) {
    const WorldInput w = world(k, rng);
    std::array<double, 7> a{}, t{};
    ASSERT_TRUE(l.act(w, a, t));
    std::vector<float> obs(w.observation.begin(), w.observation.end());
    const auto expected = policy.act(obs);
    for (std::size_t i = 0; i < 7; ++i) EXPECT_EQ(static_cast<float>(a[i]), expected[i]) << "step " << k << " joint " << i;
  }
  l.end_episode(20, false);
  // Critics and temperature: those of the checkpoint, loaded whole by a plain agent.
  sac::SacConfig sc = config::load_config_file<sac::SacConfig>(c.sac_file);
  sc.obs_dim = static_cast<std::int64_t>(hitting_task::kObservationSize);
  sc.act_dim = static_cast<std::int64_t>(hitting_task::kActionSize);
  hitting_task::HittingEnv env(hitting_task::load_task_config(c.task_file));
  env.observation_bounds(sc.observation_low, sc.observation_high);
  sac::Agent whole(sc);
  whole.load_checkpoint(c.initial_agent);
  for (auto n : {sac::Agent::Net::Critic1, sac::Agent::Net::Critic2, sac::Agent::Net::Target2})
    EXPECT_EQ(whole.parameters(n), l.agent().parameters(n)) << "net " << static_cast<int>(n);
  EXPECT_DOUBLE_EQ(whole.alpha(), l.agent().alpha());
  std::printf("shipped agent: temperature %.4f, %lld critic steps in pre-training\n", whole.alpha(),
              static_cast<long long>(whole.counters().critic_steps));
  EXPECT_LT(l.agent().alpha(), 0.1) << "the pre-training's temperature, not the SAC file's initial_alpha";
  EXPECT_EQ(l.agent().counters().critic_steps, 0) << "a new run: its own counters";
}

TEST(EpisodicLearner, ConfigErrorsNameTheFileAndKey) {
  const std::string dir = temp_dir();
  std::ofstream(dir + "/bad.yaml") << "task_file: nowhere.yaml\nsac_file: " << kSource << "/configs/sac/finetune.yaml\n";
  try {
    load_learner_config(dir + "/bad.yaml");
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("task_file"), std::string::npos) << e.what();
  }
  std::ofstream(dir + "/both.yaml") << "task_file: " << kSource << "/configs/hitting_task/task.yaml\nsac_file: " << kSource
                                   << "/configs/sac/finetune.yaml\ninitial_agent: " << kSource
                                   << "/configs/policy/pretrained_nominal_agent.ckpt\ninitial_policy: " << kSource
                                   << "/configs/policy/pretrained_nominal.pt\n";
  try {
    load_learner_config(dir + "/both.yaml");
    FAIL() << "no error for two starting points";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("initial_policy"), std::string::npos) << e.what();
  }
  std::ofstream(dir + "/missing.yaml") << "sac_file: x.yaml\n";
  EXPECT_THROW(load_learner_config(dir + "/missing.yaml"), config::ConfigError);
}

}  // namespace
}  // namespace airhockey::learner
