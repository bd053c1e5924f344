#include "pretrain.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <ostream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "hitting_task/hitting_env.hpp"
#include "runtime/durable_file.hpp"
#include "sac/agent.hpp"

namespace airhockey::hitting_task {

namespace fs = std::filesystem;

void read_config(config::Node& n, PretrainConfig& c) {
  n.required("task_file", c.task_file);
  n.required("sac_file", c.sac_file);
  n.optional("total_steps", c.total_steps, config::Range{1, 1e10});
  n.optional("eval_every_steps", c.eval_every_steps, config::Range{1, 1e10});
  n.optional("eval_episodes", c.eval_episodes, config::Range{0, 1e6});
  n.optional("eval_seed", c.eval_seed);
  n.optional("checkpoint_every_episodes", c.checkpoint_every_episodes, config::Range{1, 1e6});
  n.optional("success_window", c.success_window, config::Range{1, 1e6});
  n.optional("plot", c.plot);
  n.optional("progress_interval_s", c.progress_interval_s, config::Range{0.01, 3600.0});
  n.optional("initial_agent", c.initial_agent);
  auto resolve = [&](const std::string& p) {
    fs::path path(p);
    if (path.is_relative()) path = fs::path(n.file()).parent_path() / path;
    return path.lexically_normal().string();
  };
  c.task_file = resolve(c.task_file);
  c.sac_file = resolve(c.sac_file);
  if (!c.initial_agent.empty()) {
    c.initial_agent = resolve(c.initial_agent);
    if (!fs::exists(c.initial_agent)) n.fail("initial_agent", "no such file: " + c.initial_agent);
  }
  if (!fs::exists(c.task_file)) n.fail("task_file", "no such file: " + c.task_file);
  if (!fs::exists(c.sac_file)) n.fail("sac_file", "no such file: " + c.sac_file);
  c.task = load_task_config(c.task_file);
  c.sac = config::load_config_file<sac::SacConfig>(c.sac_file);
  if (c.sac.obs_dim != static_cast<std::int64_t>(kObservationSize) ||
      c.sac.act_dim != static_cast<std::int64_t>(kActionSize))
    n.fail("sac_file", "the SAC config must have obs_dim 33 and act_dim 7");
  // One discount for the learner and for the final reward's 1 / (1 - gamma).
  c.task.reward.gamma = c.sac.gamma;
}

PretrainConfig load_pretrain_config(const std::string& path) {
  return config::load_config_file<PretrainConfig>(path);
}

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Complete lines of a text file (a last line without its newline is a torn write: dropped).
std::vector<std::string> read_complete_lines(const std::string& path) {
  std::vector<std::string> lines;
  std::ifstream in(path, std::ios::binary);
  if (!in) return lines;
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t start = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') {
      lines.push_back(text.substr(start, i - start));
      start = i + 1;
    }
  }
  return lines;
}

void write_atomically(const std::string& path, const std::string& text) { runtime::write_file_durably(path, text); }

// An append-only text file whose every line reaches the disk before append() returns.
class DurableLog {
 public:
  explicit DurableLog(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error("pretrain: cannot open " + path + ": " + std::strerror(errno));
  }
  ~DurableLog() {
    if (fd_ >= 0) ::close(fd_);
  }
  DurableLog(const DurableLog&) = delete;
  DurableLog& operator=(const DurableLog&) = delete;
  void append(const std::string& line) {
    const std::string s = line + "\n";
    std::size_t done = 0;
    while (done < s.size()) {
      const ssize_t w = ::write(fd_, s.data() + done, s.size() - done);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) throw std::runtime_error("pretrain: cannot append to " + path_);
      done += static_cast<std::size_t>(w);
    }
    ::fdatasync(fd_);
  }

 private:
  std::string path_;
  int fd_ = -1;
};

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, ',')) out.push_back(f);
  return out;
}

const char* kMetricsHeader =
    "episode,env_steps,steps,return,success,termination,r_pe,r_pv,r_pg,mallet_hits,puck_speed_midline,"
    "max_constraint,max_constraint_row,violation_ticks,violation_events,atacom_not_ok,puck_x0,puck_y0,"
    "updates,alpha,critic_loss,actor_loss,entropy,train_success_rate,train_mean_return,wall_s,"
    "hit,mallet_speed_at_hit,puck_speed_after_hit,braking_periods,scaled_periods";
const char* kEvalHeader =
    "evaluation,env_steps,episodes,success_rate,mean_return,mean_steps,mean_puck_speed_midline,"
    "max_constraint,max_constraint_row,violation_episodes,atacom_not_ok,wall_s";
constexpr std::size_t kMetricsColumns = 31;
constexpr std::size_t kEvalColumns = 12;

struct EvalSummary {
  double success_rate = 0, mean_return = 0, mean_steps = 0, mean_speed = -1, max_constraint = -1e9;
  int max_constraint_row = -1;  ///< the constraint row of max_constraint (airhockey_constraints::row_name)
  int violation_episodes = 0, atacom_not_ok = 0;
};

EvalSummary evaluate(sac::Agent& agent, HittingEnv& env, const PretrainConfig& cfg) {
  EvalSummary s;
  std::mt19937_64 rng(cfg.eval_seed);
  int successes = 0, crossed = 0;
  double ret = 0, steps = 0, speed = 0;
  std::array<float, kObservationSize> obs{};
  std::array<float, kActionSize> act{};
  // The same figures for the same policy, whatever trained before this evaluation: the action
  // path's residual margin starts from nothing.
  env.reset_residual_margin();
  for (int e = 0; e < cfg.eval_episodes; ++e) {
    const auto start = env.sample_start(rng);
    Observation o = env.reset(start[0], start[1]);
    while (!env.done()) {
      for (std::size_t i = 0; i < kObservationSize; ++i) obs[i] = static_cast<float>(o[i]);
      agent.act(obs.data(), act.data(), true);
      Action a{};
      for (std::size_t i = 0; i < kActionSize; ++i) a[i] = act[i];
      o = env.step(a).observation;
    }
    const EpisodeStats& st = env.episode_stats();
    successes += st.success ? 1 : 0;
    ret += st.episode_return;
    steps += st.steps;
    if (st.puck_speed_at_midline >= 0) {
      ++crossed;
      speed += st.puck_speed_at_midline;
    }
    if (st.max_constraint > s.max_constraint) {
      s.max_constraint = st.max_constraint;
      s.max_constraint_row = st.max_constraint_row;
    }
    s.violation_episodes += st.violation_events > 0 ? 1 : 0;
    s.atacom_not_ok += st.atacom_not_ok;
  }
  const double n = std::max(cfg.eval_episodes, 1);
  s.success_rate = successes / n;
  s.mean_return = ret / n;
  s.mean_steps = steps / n;
  s.mean_speed = crossed > 0 ? speed / crossed : -1;
  return s;
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--:--";
  const auto t = static_cast<long long>(s);
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%02lld:%02lld:%02lld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

void write_plot(const std::string& dir, int window, std::ostream& log) {
  std::ostringstream gp;
  gp << "# The learning curve of airhockey-pretrain (regenerate: cd <run folder> && gnuplot curve.gp)\n"
     << "set terminal pngcairo size 960,560 font ',10'\n"
     << "set output 'curve.png'\n"
     << "set datafile separator ','\n"
     << "set title 'Pre-training on the hitting task (SAC + ATACOM)'\n"
     << "set xlabel 'environment steps'\n"
     << "set ylabel 'success rate'\n"
     << "set y2label 'mean evaluation return'\n"
     << "set yrange [0:1]\nset ytics nomirror\nset y2tics\nset grid\nset key top left\n"
     << "plot 'eval.csv' skip 1 using 2:4 with linespoints lw 2 pt 7 title 'evaluation success (deterministic)', \\\n"
     << "     'metrics.csv' skip 1 using 2:24 with lines lw 1 title 'training success (last " << window
     << " episodes)', \\\n"
     << "     'eval.csv' skip 1 using 2:5 axes x1y2 with lines dt 2 title 'evaluation return (right axis)'\n";
  write_atomically((fs::path(dir) / "curve.gp").string(), gp.str());
  const std::string cmd = "cd '" + dir + "' && gnuplot curve.gp > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) log << "pretrain: gnuplot failed (exit " << rc << "); curve.gp is in " << dir << "\n";
}

std::string fmt(double v, int precision = 6) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

}  // namespace

PretrainResult run_pretrain(const PretrainOptions& options, const std::function<bool()>& stop, std::ostream& log) {
  PretrainConfig cfg = load_pretrain_config(options.config_path);
  if (options.total_steps) cfg.total_steps = *options.total_steps;
  if (options.out_dir.empty()) throw std::invalid_argument("pretrain: no output folder");
  const fs::path dir(options.out_dir);
  if (options.fresh && fs::exists(dir)) {
    for (const char* f : {"replay.bin", "agent.ckpt", "progress.yaml", "metrics.csv", "eval.csv", "policy.pt",
                          "curve.gp", "curve.png"})
      fs::remove(dir / f);
  }
  fs::create_directories(dir);
  const std::string replay_path = (dir / "replay.bin").string();
  const std::string ckpt_path = (dir / "agent.ckpt").string();
  const std::string progress_path = (dir / "progress.yaml").string();
  const std::string metrics_path = (dir / "metrics.csv").string();
  const std::string eval_path = (dir / "eval.csv").string();
  const std::string policy_path = (dir / "policy.pt").string();

  PretrainResult result;
  HittingEnv env(cfg.task);
  // The agent scales the observation to the task's fixed bounds (saved in the exported policy).
  env.observation_bounds(cfg.sac.observation_low, cfg.sac.observation_high);
  sac::Agent agent(cfg.sac);

  // Resume: the checkpoint, then the replay file (the record of completed episodes).
  std::int64_t ckpt_steps = 0, ckpt_episodes = 0;
  const bool have_ckpt = fs::exists(ckpt_path);
  if (have_ckpt) {
    agent.load_checkpoint(ckpt_path);
    if (fs::exists(progress_path)) {
      const YAML::Node p = config::parse_yaml_file(progress_path);
      ckpt_steps = p["env_steps"].as<std::int64_t>();
      ckpt_episodes = p["episodes"].as<std::int64_t>();
    } else {
      ckpt_steps = agent.counters().env_steps;
      ckpt_episodes = agent.counters().episodes;
    }
  }
  const sac::ReplayLoadReport rep = agent.replay().attach_file(replay_path);
  auto episode = static_cast<std::int64_t>(agent.replay().episodes_added());
  auto env_steps = static_cast<std::int64_t>(agent.replay().total_added());
  result.resumed = episode > 0 || have_ckpt;
  result.resumed_episode = episode;
  result.resumed_steps = env_steps;
  if (result.resumed) {
    log << "pretrain: resumed from " << dir.string() << ": " << episode << " episodes, " << env_steps
        << " environment steps in the replay; checkpoint at episode " << ckpt_episodes
        << (have_ckpt ? "" : " (none)");
    if (rep.torn_tail()) log << "; dropped a torn replay tail of " << rep.dropped_bytes << " bytes (" << rep.tail_problem << ")";
    log << "\n";
  }
  if (ckpt_episodes > episode || ckpt_steps > env_steps)
    throw std::runtime_error("pretrain: the checkpoint is newer than the replay file in " + dir.string());
  if (!result.resumed && !cfg.initial_agent.empty()) {
    agent.load_networks(cfg.initial_agent);
    log << "pretrain: a new run from the networks and temperature of " << cfg.initial_agent << "\n";
  }

  // Metrics: keep the rows of the episodes in the replay, rebuild the rolling window from them.
  std::deque<int> window_success;
  std::deque<double> window_return;
  double wall_before = 0;  // training wall time of earlier sessions
  std::int64_t updates = 0;
  {
    std::vector<std::string> lines = read_complete_lines(metrics_path);
    std::string text = std::string(kMetricsHeader) + "\n";
    std::int64_t kept = 0;
    for (std::size_t i = 1; i < lines.size(); ++i) {
      const auto f = split_csv(lines[i]);
      if (f.size() != kMetricsColumns) continue;
      if (std::stoll(f[0]) != kept || kept >= episode) break;
      text += lines[i] + "\n";
      ++kept;
      window_success.push_back(std::stoi(f[4]));
      window_return.push_back(std::stod(f[3]));
      while (static_cast<int>(window_success.size()) > cfg.success_window) {
        window_success.pop_front();
        window_return.pop_front();
      }
      updates = std::stoll(f[18]);
      wall_before = std::stod(f[25]);
    }
    if (kept != episode)
      log << "pretrain: warning: metrics.csv holds " << kept << " of the " << episode << " episodes in the replay\n";
    write_atomically(metrics_path, text);
  }
  int evals_done = 0;
  double last_eval_success = -1;
  {
    std::vector<std::string> lines = read_complete_lines(eval_path);
    std::string text = std::string(kEvalHeader) + "\n";
    for (std::size_t i = 1; i < lines.size(); ++i) {
      auto f = split_csv(lines[i]);
      // Rows of runs started before max_constraint_row existed: the row is unknown (-1).
      if (f.size() == kEvalColumns - 1) f.insert(f.begin() + 8, "-1");
      if (f.size() != kEvalColumns || std::stoi(f[0]) != evals_done) break;
      std::string row;
      for (std::size_t k = 0; k < f.size(); ++k) row += (k ? "," : "") + f[k];
      text += row + "\n";
      ++evals_done;
      last_eval_success = std::stod(f[3]);
    }
    write_atomically(eval_path, text);
  }
  DurableLog metrics(metrics_path), evals(eval_path);

  // Updates owed for episodes that reached the replay after the last checkpoint.
  double update_seconds = 0;
  std::int64_t session_updates = 0;
  const Clock::time_point session_start = Clock::now();
  sac::UpdateStats last_update;
  if (env_steps > ckpt_steps) {
    const auto t0 = Clock::now();
    last_update = agent.update(env_steps - ckpt_steps);
    update_seconds += seconds_since(t0);
    updates += last_update.critic_steps;
    session_updates += last_update.critic_steps;
    log << "pretrain: did the " << (env_steps - ckpt_steps) << " gradient steps owed since the checkpoint\n";
  }

  auto save = [&]() {
    agent.save_checkpoint(ckpt_path);
    std::ostringstream p;
    p << "episodes: " << episode << "\nenv_steps: " << env_steps << "\nupdates: " << updates << "\n";
    write_atomically(progress_path, p.str());
  };
  auto run_eval = [&]() {
    const auto t0 = Clock::now();
    const EvalSummary s = evaluate(agent, env, cfg);
    const double wall = wall_before + seconds_since(session_start);
    std::ostringstream row;
    row << evals_done << ',' << env_steps << ',' << episode << ',' << fmt(s.success_rate) << ','
        << fmt(s.mean_return) << ',' << fmt(s.mean_steps) << ',' << fmt(s.mean_speed) << ','
        << fmt(s.max_constraint) << ',' << s.max_constraint_row << ',' << s.violation_episodes << ','
        << s.atacom_not_ok << ',' << fmt(wall);
    evals.append(row.str());
    ++evals_done;
    last_eval_success = s.success_rate;
    agent.export_policy(policy_path);
    if (cfg.plot) write_plot(dir.string(), cfg.success_window, log);
    log << (options.progress ? "\n" : "") << "pretrain: evaluation " << evals_done - 1 << " at " << env_steps
        << " steps: success " << fmt(s.success_rate, 3) << ", return " << fmt(s.mean_return, 4)
        << ", max constraint " << fmt(s.max_constraint, 3)
        << (s.max_constraint_row >= 0 ? " (" + airhockey_constraints::row_name(s.max_constraint_row) + ")" : "")
        << ", " << s.violation_episodes << " episodes with a violation (" << fmt(seconds_since(t0), 3) << " s)\n";
  };

  const bool tty = options.progress && ::isatty(STDERR_FILENO);
  Clock::time_point last_progress = Clock::now() - std::chrono::hours(1);
  const std::int64_t start_steps = env_steps;
  auto progress = [&](bool force) {
    if (!options.progress) return;
    const double interval = tty ? cfg.progress_interval_s : 20.0 * cfg.progress_interval_s;
    if (!force && seconds_since(last_progress) < interval) return;
    last_progress = Clock::now();
    const double elapsed = seconds_since(session_start);
    const double rate = elapsed > 0 ? static_cast<double>(env_steps - start_steps) / elapsed : 0.0;
    const double frac = std::min(1.0, static_cast<double>(env_steps) / static_cast<double>(cfg.total_steps));
    double sr = 0, mr = 0;
    for (int s : window_success) sr += s;
    for (double r : window_return) mr += r;
    if (!window_success.empty()) {
      sr /= static_cast<double>(window_success.size());
      mr /= static_cast<double>(window_return.size());
    }
    const int width = 24;
    const int filled = static_cast<int>(frac * width);
    std::ostringstream line;
    line << '[' << std::string(static_cast<std::size_t>(filled), '#')
         << std::string(static_cast<std::size_t>(width - filled), '.') << "] " << std::fixed << std::setprecision(1)
         << 100.0 * frac << "% " << env_steps << '/' << cfg.total_steps << " steps | ep " << episode
         << " | success " << std::setprecision(2) << sr << " | return " << std::setprecision(1) << mr << " | "
         << std::setprecision(0) << (update_seconds > 0 ? static_cast<double>(session_updates) / update_seconds : 0.0)
         << " upd/s | " << rate << " steps/s | eval " << std::setprecision(2) << last_eval_success << " | left "
         << format_duration(rate > 0 ? static_cast<double>(cfg.total_steps - env_steps) / rate : -1.0);
    if (tty)
      std::fprintf(stderr, "\r%s\033[K", line.str().c_str());
    else
      std::fprintf(stderr, "%s\n", line.str().c_str());
  };

  if (evals_done == 0 && cfg.eval_episodes > 0) run_eval();

  sac::Episode ep(kObservationSize, kActionSize);
  std::array<float, kObservationSize> obs{}, next{};
  std::array<float, kActionSize> act{};
  while (env_steps < cfg.total_steps && !stop()) {
    // Roll out one episode with the stochastic policy.
    const auto start = env.training_start(static_cast<std::uint64_t>(episode));
    Observation o = env.reset(start[0], start[1]);
    ep.obs.clear();
    ep.actions.clear();
    ep.rewards.clear();
    ep.next_obs.clear();
    ep.terminals.clear();
    bool interrupted = false;
    while (!env.done()) {
      if (stop()) {
        interrupted = true;
        break;
      }
      for (std::size_t i = 0; i < kObservationSize; ++i) obs[i] = static_cast<float>(o[i]);
      agent.act(obs.data(), act.data(), false);
      Action a{};
      for (std::size_t i = 0; i < kActionSize; ++i) a[i] = act[i];
      const StepResult r = env.step(a);
      for (std::size_t i = 0; i < kObservationSize; ++i) next[i] = static_cast<float>(r.observation[i]);
      ep.add(obs.data(), act.data(), static_cast<float>(r.reward), next.data(), r.terminal);
      o = r.observation;
    }
    if (interrupted) break;  // the incomplete episode is dropped

    const EpisodeStats& st = env.episode_stats();
    window_success.push_back(st.success ? 1 : 0);
    window_return.push_back(st.episode_return);
    while (static_cast<int>(window_success.size()) > cfg.success_window) {
      window_success.pop_front();
      window_return.pop_front();
    }
    double sr = 0, mr = 0;
    for (int s : window_success) sr += s;
    for (double r : window_return) mr += r;
    sr /= static_cast<double>(window_success.size());
    mr /= static_cast<double>(window_return.size());
    const std::int64_t steps_after = env_steps + st.steps;
    std::ostringstream row;
    row << episode << ',' << steps_after << ',' << st.steps << ',' << fmt(st.episode_return) << ','
        << (st.success ? 1 : 0) << ',' << to_string(st.termination) << ',' << fmt(st.reward_sums.approach) << ','
        << fmt(st.reward_sums.velocity) << ',' << fmt(st.reward_sums.goal) << ',' << st.mallet_hits << ','
        << fmt(st.puck_speed_at_midline) << ',' << fmt(st.max_constraint) << ',' << st.max_constraint_row << ','
        << st.violation_ticks << ',' << st.violation_events << ',' << st.atacom_not_ok << ','
        << fmt(st.puck_start_x) << ',' << fmt(st.puck_start_y) << ',' << updates << ',' << fmt(agent.alpha()) << ','
        << fmt(last_update.critic_loss) << ',' << fmt(last_update.actor_loss) << ',' << fmt(last_update.entropy)
        << ',' << fmt(sr) << ',' << fmt(mr) << ',' << fmt(wall_before + seconds_since(session_start)) << ','
        << (st.mallet_hits > 0 ? 1 : 0) << ',' << fmt(st.mallet_speed_at_hit) << ',' << fmt(st.puck_speed_after_hit)
        << ',' << st.braking_periods << ',' << st.acceleration_scaled;
    metrics.append(row.str());

    // The episode is complete once it is in the replay file.
    agent.add_episode(ep);
    ++episode;
    env_steps = steps_after;

    const auto t0 = Clock::now();
    last_update = agent.update(st.steps);
    update_seconds += seconds_since(t0);
    updates += last_update.critic_steps;
    session_updates += last_update.critic_steps;

    if (episode % cfg.checkpoint_every_episodes == 0) save();
    if (cfg.eval_episodes > 0 && env_steps >= static_cast<std::int64_t>(evals_done) * cfg.eval_every_steps) run_eval();
    progress(false);
  }
  result.interrupted = env_steps < cfg.total_steps;
  save();
  if (!result.interrupted && cfg.eval_episodes > 0) {
    // A last evaluation at the end unless one was just made.
    std::vector<std::string> lines = read_complete_lines(eval_path);
    const auto f = lines.size() > 1 ? split_csv(lines.back()) : std::vector<std::string>{};
    if (f.size() != kEvalColumns || std::stoll(f[1]) != env_steps) run_eval();
  }
  agent.export_policy(policy_path);
  progress(true);
  if (tty) std::fprintf(stderr, "\n");
  const double elapsed = seconds_since(session_start);
  log << "pretrain: " << (result.interrupted ? "stopped" : "done") << " at " << env_steps << " environment steps, "
      << episode << " episodes; this session " << (env_steps - start_steps) << " steps in " << fmt(elapsed, 4)
      << " s (" << fmt(elapsed > 0 ? static_cast<double>(env_steps - start_steps) / elapsed : 0.0, 4)
      << " steps/s including updates; " << session_updates << " gradient steps in " << fmt(update_seconds, 4)
      << " s)" << (result.interrupted ? "; run the same command again to resume" : "") << "\n";
  result.episodes = episode;
  result.env_steps = env_steps;
  result.last_eval_success = last_eval_success;
  return result;
}

}  // namespace airhockey::hitting_task
