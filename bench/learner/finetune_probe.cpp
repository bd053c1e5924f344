// The campaign's fine-tuning scheme in process, fast: the learner service's own object
// (learner::EpisodicLearner: transitions, rewards, replay, update batches) driven by the in-process
// hitting environment (hitting_task::HittingEnv, the safety action path, MuJoCo) instead of DDS.
// Phases as in a campaign file: collection episodes with the starting agent, value-only batches,
// fine-tuning episodes (each followed by as many full SAC steps as it had transitions), and an
// evaluation of the fixed evaluation starts (deterministic policy) before fine-tuning and every
// --eval-every fine-tuning episodes. The referee is the environment's (the true puck), so the
// figures separate what the learning scheme does from what the DDS pipeline adds.
//   build/bin/finetune_probe [--profile real_world] [--collect 100] [--value-batches 100]
//       [--value-steps 150] [--finetune 500] [--eval-every 100] [--eval-episodes 100]
//       [--seed S] [--eval-seed 1000] [--learner configs/learner/learner.yaml] [--csv out.csv]
//       [--run-dir DIR] [--puck-observation exact|camera]
// --seed S draws the training starts from S and seeds the agent (acting noise, minibatches) with
// it: the same seed gives the same run, episode for episode (without it: the task's and the
// learner file's seeds). --run-dir writes DIR/evaluations.csv in the campaign's format, so that
// `airhockey campaign compare` draws in-process runs beside campaigns.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <yaml-cpp/yaml.h>

#include "hitting_task/hitting_env.hpp"
#include "hitting_task/task_config.hpp"
#include "campaign/campaign.hpp"
#include "learner/episodic_learner.hpp"

namespace {
namespace fs = std::filesystem;
using namespace airhockey;

struct Outcome {
  bool success = false;
  bool hit = false;
  int steps = 0;
  double episode_return = 0;
  double max_constraint = -1e9;
  double max_puck_speed = 0;
  hitting_task::Termination termination = hitting_task::Termination::kNone;
};

learner::WorldInput world_input(const hitting_task::Observation& o, std::uint32_t step) {
  namespace ob = observation::obs;
  learner::WorldInput w;
  w.step = step;
  for (std::size_t i = 0; i < w.observation.size(); ++i) w.observation[i] = o[i];
  w.puck_x = o[ob::kPuckPose + 0];
  w.puck_y = o[ob::kPuckPose + 1];
  w.puck_vx = o[ob::kPuckVelocity + 0];
  // The mallet (universal joint) from the puck - mallet block.
  w.mallet_x = w.puck_x - o[ob::kRelativePosition + 0];
  w.mallet_y = w.puck_y - o[ob::kRelativePosition + 1];
  return w;
}

// One episode: the learner acts on every observation (as on every world state), the environment's
// referee or the horizon ends it.
Outcome play(learner::EpisodicLearner& l, hitting_task::HittingEnv& env, std::uint64_t id, learner::EpisodeKind kind,
             const std::array<double, 2>& start) {
  l.start_episode(id, kind);
  hitting_task::Observation o = env.reset(start[0], start[1]);
  std::uint32_t step = 1;
  std::array<double, 7> a{}, t{};
  bool absorbing = false;
  while (true) {
    if (!l.act(world_input(o, step), a, t)) throw std::runtime_error("the learner refused a world state");
    if (env.done()) break;
    hitting_task::Action act{};
    for (std::size_t i = 0; i < act.size(); ++i) act[i] = a[i];
    const hitting_task::StepResult r = env.step(act);
    o = r.observation;
    absorbing = r.terminal;
    ++step;
  }
  const learner::EpisodeOutcome e = l.end_episode(step, absorbing);
  Outcome out;
  const hitting_task::EpisodeStats& s = env.episode_stats();
  out.success = s.success;
  out.hit = s.mallet_hits > 0;
  out.steps = s.steps;
  out.episode_return = e.episode_return;
  out.max_constraint = s.max_constraint;
  out.max_puck_speed = std::max(0.0, s.puck_speed_after_hit);
  out.termination = s.termination;
  if (e.update_due) l.run_update(static_cast<std::int64_t>(e.transitions));
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  std::string profile = "real_world", learner_file, csv;
  int collect = 100, value_batches = 100, value_steps = 150, finetune = 500, eval_every = 100, eval_episodes = 100;
  std::optional<std::uint64_t> seed;
  std::uint64_t eval_seed = 1000;
  std::string run_dir;
  CLI::App app{"the campaign's fine-tuning scheme in process (EpisodicLearner + HittingEnv)"};
  app.add_option("--profile", profile, "simulation profile the fine-tuning runs on");
  app.add_option("--collect", collect)->check(CLI::Range(0, 100000));
  app.add_option("--value-batches", value_batches)->check(CLI::Range(0, 100000));
  app.add_option("--value-steps", value_steps)->check(CLI::Range(1, 100000));
  app.add_option("--finetune", finetune)->check(CLI::Range(0, 1000000));
  app.add_option("--eval-every", eval_every)->check(CLI::Range(1, 1000000));
  app.add_option("--eval-episodes", eval_episodes)->check(CLI::Range(0, 10000));
  app.add_option("--seed", seed, "training starts and the agent's seed");
  std::string puck_observation = "exact";
  app.add_option("--puck-observation", puck_observation,
                 "exact: the simulator's puck; camera: the DDS pipeline's (120 Hz frames, latency, noise, "
                 "the estimator's filter; hitting_task::PuckObservationConfig)")
      ->check(CLI::IsMember({"exact", "camera"}));
  app.add_option("--run-dir", run_dir, "write RUN/evaluations.csv (the campaign's format); the learner's state "
                 "(replay file, ledger, checkpoint) is kept in RUN/learner");
  app.add_option("--eval-seed", eval_seed, "the fixed evaluation starts");
  app.add_option("--learner", learner_file, "learner YAML (default configs/learner/learner.yaml)");
  app.add_option("--csv", csv, "per-episode CSV");
  CLI11_PARSE(app, argc, argv);

  const std::string src = AIRHOCKEY_SOURCE_DIR;
  if (learner_file.empty()) learner_file = src + "/configs/learner/learner.yaml";
  // The learner file of the service has service keys beside the learner's: read the learner's.
  learner::LearnerConfig lc;
  {
    const YAML::Node y = YAML::LoadFile(learner_file);
    const fs::path base = fs::path(learner_file).parent_path();
    const auto path = [&](const char* key) {
      if (!y[key]) return std::string();
      const fs::path p = y[key].as<std::string>();
      return (p.is_relative() ? base / p : p).lexically_normal().string();
    };
    lc.task_file = path("task_file");
    lc.sac_file = path("sac_file");
    lc.initial_agent = path("initial_agent");
    lc.initial_policy = path("initial_policy");
    if (y["initial_agent_optimiser_states"]) lc.initial_agent_optimiser_states = y["initial_agent_optimiser_states"].as<bool>();
    if (y["initial_agent_critics"]) lc.initial_agent_critics = y["initial_agent_critics"].as<bool>();
    if (y["seed"]) lc.seed = y["seed"].as<std::uint64_t>();
  }
  if (seed) lc.seed = *seed;
  std::string dir = (fs::temp_directory_path() / "finetune_probe_XXXXXX").string();
  if (!mkdtemp(dir.data())) return 1;
  lc.state_dir = run_dir.empty() ? dir + "/state" : (fs::path(run_dir) / "learner").string();
  if (!run_dir.empty()) fs::remove_all(lc.state_dir);
  lc.fsync = false;
  learner::EpisodicLearner l(lc);

  hitting_task::HittingTaskConfig task = hitting_task::load_task_config(lc.task_file);
  task.profile = profile;
  task.puck_observation.mode = puck_observation;
  if (seed) task.seed = *seed;
  std::optional<campaign::RunFolder> folder;
  if (!run_dir.empty()) {
    fs::create_directories(run_dir);
    folder.emplace(run_dir);
    fs::remove(folder->evaluations_csv());
  }
  int evaluation_number = 0;
  hitting_task::HittingEnv env(task);
  const auto eval_starts = hitting_task::evaluation_starts(task.start, eval_seed, eval_episodes);
  std::ofstream out;
  if (!csv.empty()) {
    out.open(csv);
    out << "episode,phase,block,success,hit,steps,return,max_constraint,alpha\n";
  }
  std::printf("finetune_probe: profile %s, puck observation %s, learner %s (starting from %s), collect %d, value %d x "
              "%d, finetune %d, evaluation %d every %d\n",
              profile.c_str(), puck_observation.c_str(), learner_file.c_str(),
              !lc.initial_agent.empty() ? lc.initial_agent.c_str() : lc.initial_policy.c_str(), collect, value_batches,
              value_steps, finetune, eval_episodes, eval_every);
  std::uint64_t id = 0;
  const auto row = [&](const char* phase, int block, const Outcome& o) {
    if (out) {
      out << id << ',' << phase << ',' << block << ',' << o.success << ',' << o.hit << ',' << o.steps << ','
          << o.episode_return << ',' << o.max_constraint << ',' << l.agent().alpha() << '\n';
    }
  };
  const auto evaluate = [&](int block, int done) {
    if (eval_episodes == 0) return;
    int success = 0, hits = 0, violations = 0;
    double worst = -1e9, ret = 0, speed = 0;
    for (const auto& s : eval_starts) {
      ++id;
      const Outcome o = play(l, env, id, learner::EpisodeKind::kEval, s);
      success += o.success;
      hits += o.hit;
      ret += o.episode_return;
      worst = std::max(worst, o.max_constraint);
      speed += o.max_puck_speed;
      violations += o.max_constraint > 1e-4 ? 1 : 0;
      row("evaluate", block, o);
    }
    if (folder) {
      // The in-process referee is the simulator's own: success and its ground truth are one.
      campaign::EvaluationRecord r;
      r.evaluation = evaluation_number++;
      r.finetune_episodes = done;
      r.episodes = eval_episodes;
      r.success_rate = r.success_rate_truth = static_cast<double>(success) / eval_episodes;
      r.mean_return = ret / eval_episodes;
      r.mean_puck_speed = speed / eval_episodes;
      r.max_constraint = worst;
      r.violation_episodes = violations;
      folder->append_evaluation(r);
    }
    std::printf("evaluation after %4d fine-tuning episodes: success %.2f, hits %d of %d, mean return %.1f, largest "
                "constraint %+.2e, alpha %.4f\n",
                done, static_cast<double>(success) / eval_episodes, hits, eval_episodes, ret / eval_episodes, worst,
                l.agent().alpha());
    std::fflush(stdout);
  };
  int collected_success = 0;
  for (int e = 0; e < collect; ++e) {
    ++id;
    const Outcome o = play(l, env, id, learner::EpisodeKind::kCollect, env.training_start(id));
    collected_success += o.success;
    row("collect", 0, o);
  }
  if (collect > 0)
    std::printf("collection: %d episodes, success %.2f (stochastic policy), %llu transitions\n", collect,
                static_cast<double>(collected_success) / collect,
                static_cast<unsigned long long>(l.transitions_stored()));
  double loss = 0;
  for (int b = 0; b < value_batches; ++b) loss = l.run_value_batch(value_steps).critic_loss;
  if (value_batches > 0) std::printf("value pre-training: %d batches of %d, critic loss %.3f\n", value_batches, value_steps, loss);
  evaluate(0, 0);
  int block_success = 0, block_n = 0, block_horizon = 0;
  for (int e = 1; e <= finetune; ++e) {
    ++id;
    const Outcome o = play(l, env, id, learner::EpisodeKind::kTrain, env.training_start(id));
    row("finetune", (e - 1) / eval_every, o);
    block_success += o.success;
    block_horizon += o.termination == hitting_task::Termination::kHorizon;
    ++block_n;
    if (e % eval_every == 0 || e == finetune) {
      std::printf("fine-tuning %4d-%4d: success %.2f (stochastic), horizon %d, critic loss %.3f, alpha %.4f\n",
                  e - block_n + 1, e, static_cast<double>(block_success) / block_n, block_horizon,
                  l.last_critic_loss(), l.agent().alpha());
      block_success = block_n = block_horizon = 0;
      evaluate(e / eval_every, e);
    }
  }
  fs::remove_all(dir);
  return 0;
}
