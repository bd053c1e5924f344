#include "campaign/campaign.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "runtime/durable_file.hpp"

namespace airhockey::campaign {

namespace fs = std::filesystem;
using config::Range;

void read_config(config::Node& n, CampaignTimeouts& c) {
  n.optional("reset_wall_s", c.reset_wall_s, Range{1.0, 1e5});
  n.optional("learner_wall_s", c.learner_wall_s, Range{1.0, 1e6});
  n.optional("learner_stale_wall_s", c.learner_stale_wall_s, Range{0.5, 1e4});
  n.optional("world_state_wall_s", c.world_state_wall_s, Range{0.1, 1e4});
  n.optional("episode_wall_s", c.episode_wall_s, Range{1.0, 1e5});
  n.optional("record_wall_s", c.record_wall_s, Range{0.5, 1e5});
  n.optional("truth_grace_s", c.truth_grace_s, Range{0.0, 60.0});
  n.optional("truth_window_s", c.truth_window_s, Range{0.0, 60.0});
}

void read_config(config::Node& n, CampaignConfig& c) {
  n.required("name", c.name);
  n.optional("profile", c.profile, config::OneOf{{"nominal", "real_world", "large_gap"}});
  n.optional("launch", c.launch);
  n.optional("horizon_steps", c.horizon_steps, Range{2, 100000});
  n.optional("seed", c.seed);
  n.optional("collect_episodes", c.collect_episodes, Range{0, 1000000});
  n.optional("value_batches", c.value_batches, Range{0, 1000000});
  n.optional("value_steps_per_batch", c.value_steps_per_batch, Range{1, 100000});
  n.optional("finetune_episodes", c.finetune_episodes, Range{0, 10000000});
  n.optional("eval_every", c.eval_every, Range{1, 10000000});
  n.optional("eval_episodes", c.eval_episodes, Range{0, 100000});
  n.optional("eval_before_finetune", c.eval_before_finetune);
  n.optional("eval_seed", c.eval_seed);
  n.optional("start", c.start);
  n.optional("reset_tolerance_m", c.reset_tolerance_m, Range{0.001, 0.49});
  n.optional("violation_tolerance", c.violation_tolerance, Range{0.0, 1.0});
  n.optional("max_attempts", c.max_attempts, Range{1, 1000});
  n.optional("action_lag_steps", c.action_lag_steps, Range{1, 1000});
  n.optional("training_window", c.training_window, Range{1, 100000});
  n.optional("referee_traces", c.referee_traces, config::OneOf{{"disagreements", "all"}});
  n.optional("frame_sync", c.frame_sync);
  n.optional("warmup_transitions", c.warmup_transitions, Range{64, 10000000});
  n.optional("operator_clear_after_s", c.operator_clear_after_s, Range{0.0, 1e6});
  n.optional("operator_max_clears", c.operator_max_clears, Range{0, 1000});
  n.optional("referee", c.referee);
  n.optional("timeouts", c.timeouts);
  for (char ch : c.name)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-'))
      n.fail("name", "only letters, digits, '_' and '-'");
  if (c.start.x_min >= c.start.x_max) n.fail("start", "x_min must be below x_max");
}

CampaignConfig load_campaign_config(const std::string& path) { return config::load_config_file<CampaignConfig>(path); }

const char* to_string(Phase p) {
  switch (p) {
    case Phase::kCollect: return "collect";
    case Phase::kValuePretrain: return "value_pretrain";
    case Phase::kFinetune: return "finetune";
    case Phase::kEvaluate: return "evaluate";
  }
  return "?";
}

Phase phase_from_string(const std::string& s) {
  if (s == "collect") return Phase::kCollect;
  if (s == "value_pretrain") return Phase::kValuePretrain;
  if (s == "finetune") return Phase::kFinetune;
  if (s == "evaluate") return Phase::kEvaluate;
  throw std::runtime_error("unknown phase '" + s + "'");
}

std::vector<PlanStep> make_plan(const CampaignConfig& c) {
  std::vector<PlanStep> plan;
  int index = 0;
  const auto episode = [&](Phase phase, int block, std::array<double, 2> start) {
    PlanStep s;
    s.phase = phase;
    s.index = index++;
    s.block = block;
    s.puck_x = start[0];
    s.puck_y = start[1];
    plan.push_back(s);
  };
  const auto evals = hitting_task::evaluation_starts(c.start, c.eval_seed, c.eval_episodes);
  int evaluation = 0;
  const auto eval_block = [&]() {
    for (const auto& s : evals) episode(Phase::kEvaluate, evaluation, s);
    ++evaluation;
  };
  for (int i = 0; i < c.collect_episodes; ++i)
    episode(Phase::kCollect, 0, hitting_task::training_start(c.start, c.seed, static_cast<std::uint64_t>(index)));
  if (c.value_batches > 0) {
    PlanStep v;
    v.phase = Phase::kValuePretrain;
    plan.push_back(v);
  }
  if (c.eval_before_finetune && c.eval_episodes > 0) eval_block();
  for (int k = 1; k <= c.finetune_episodes; ++k) {
    episode(Phase::kFinetune, k, hitting_task::training_start(c.start, c.seed, static_cast<std::uint64_t>(index)));
    if (k % c.eval_every == 0 && c.eval_episodes > 0) eval_block();
  }
  return plan;
}

int plan_episodes(const std::vector<PlanStep>& plan) {
  int n = 0;
  for (const auto& s : plan) n += s.index >= 0 ? 1 : 0;
  return n;
}

// The reset figures are the last columns: a file without them holds the first 28 (the test
// checks that kEpisodesHeader begins with kEpisodesHeaderWithoutReset).
const char* const kEpisodesHeaderWithoutReset =
    "episode_id,index,phase,block,attempt,puck_start_x,puck_start_y,steps,termination,success,success_truth,"
    "episode_return,max_puck_speed,max_constraint,max_constraint_row,violation_steps,max_joint_limits,max_mallet_xy,"
    "max_mallet_z,max_links,sim_s,wall_s,replay_transitions,critic_steps,actor_steps,alpha,target_entropy,critic_loss";
const char* const kEpisodesHeader =
    "episode_id,index,phase,block,attempt,puck_start_x,puck_start_y,steps,termination,success,success_truth,"
    "episode_return,max_puck_speed,max_constraint,max_constraint_row,violation_steps,max_joint_limits,max_mallet_xy,"
    "max_mallet_z,max_links,sim_s,wall_s,replay_transitions,critic_steps,actor_steps,alpha,target_entropy,critic_loss,"
    "plan_x,plan_y,puck_start_speed,reset_sim_s,reset_attempts,reset_operator_calls,reset_operator_calls_not_seen,"
    "reset_operator_calls_out_of_reach,reset_faults,reset_fault_pauses,reset_off_target,puck_stale_steps";
const char* const kEvaluationsHeader =
    "evaluation,finetune_episodes,episodes,success_rate,success_rate_truth,mean_return,mean_puck_speed,max_constraint,"
    "violation_episodes";

namespace {
std::string num(double v) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

double to_double(const std::string& s, const char* what) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || s.empty()) throw std::runtime_error(std::string("column ") + what + ": not a number '" + s + "'");
  return v;
}
}  // namespace

namespace {
const char* const kRefereeTraceHeader =
    "kind,step,stamp_ns,puck_x,puck_y,puck_vx,puck_vy,puck_lost,puck_stale,mallet_x,mallet_y,verdict,"
    "truth_valid,truth_x,truth_y,truth_vx,truth_vy,truth_on_table,truth_event";
}  // namespace

std::string to_csv(const EpisodeRecord& r) {
  std::ostringstream o;
  o << r.episode_id << ',' << r.index << ',' << to_string(r.phase) << ',' << r.block << ',' << r.attempt << ','
    << num(r.puck_start_x) << ',' << num(r.puck_start_y) << ',' << r.steps << ',' << r.termination << ','
    << (r.success ? 1 : 0) << ',' << r.success_truth << ',' << num(r.episode_return) << ',' << num(r.max_puck_speed)
    << ',' << num(r.max_constraint) << ',' << r.max_constraint_row << ',' << r.violation_steps << ','
    << num(r.max_joint_limits) << ',' << num(r.max_mallet_xy) << ',' << num(r.max_mallet_z) << ','
    << num(r.max_links) << ',' << num(r.sim_s) << ',' << num(r.wall_s) << ',' << r.replay_transitions << ','
    << r.critic_steps << ',' << r.actor_steps << ',' << num(r.alpha) << ',' << num(r.target_entropy) << ','
    << num(r.critic_loss) << ',' << num(r.plan_x) << ',' << num(r.plan_y) << ',' << num(r.puck_start_speed) << ','
    << num(r.reset_sim_s) << ',' << r.reset_attempts << ',' << r.reset_operator_calls << ','
    << r.reset_operator_calls_not_seen << ',' << r.reset_operator_calls_out_of_reach << ',' << r.reset_faults << ','
    << r.reset_fault_pauses << ',' << r.reset_off_target << ',' << r.puck_stale_steps;
  return o.str();
}

namespace {
// Columns of each header.
constexpr std::size_t kColumnsWithoutReset = 28, kColumnsWithoutStale = 39, kColumns = 40;
}  // namespace

EpisodeRecord episode_from_csv(const std::string& line) {
  const auto c = split(line);
  if (c.size() != kColumns && c.size() != kColumnsWithoutStale && c.size() != kColumnsWithoutReset)
    throw std::runtime_error("expected " + std::to_string(kColumns) + " columns (" +
                             std::to_string(kColumnsWithoutStale) + " without puck_stale_steps, " +
                             std::to_string(kColumnsWithoutReset) + " without the reset figures), found " +
                             std::to_string(c.size()));
  EpisodeRecord r;
  std::size_t i = 0;
  const auto d = [&](const char* what) { return to_double(c[i++], what); };
  r.episode_id = static_cast<std::uint64_t>(d("episode_id"));
  r.index = static_cast<int>(d("index"));
  r.phase = phase_from_string(c[i++]);
  r.block = static_cast<int>(d("block"));
  r.attempt = static_cast<int>(d("attempt"));
  r.puck_start_x = d("puck_start_x");
  r.puck_start_y = d("puck_start_y");
  r.steps = static_cast<int>(d("steps"));
  r.termination = c[i++];
  r.success = d("success") != 0;
  r.success_truth = static_cast<int>(d("success_truth"));
  r.episode_return = d("episode_return");
  r.max_puck_speed = d("max_puck_speed");
  r.max_constraint = d("max_constraint");
  r.max_constraint_row = static_cast<int>(d("max_constraint_row"));
  r.violation_steps = static_cast<int>(d("violation_steps"));
  r.max_joint_limits = d("max_joint_limits");
  r.max_mallet_xy = d("max_mallet_xy");
  r.max_mallet_z = d("max_mallet_z");
  r.max_links = d("max_links");
  r.sim_s = d("sim_s");
  r.wall_s = d("wall_s");
  r.replay_transitions = static_cast<std::uint64_t>(d("replay_transitions"));
  r.critic_steps = static_cast<std::uint64_t>(d("critic_steps"));
  r.actor_steps = static_cast<std::uint64_t>(d("actor_steps"));
  r.alpha = d("alpha");
  r.target_entropy = d("target_entropy");
  r.critic_loss = d("critic_loss");
  if (c.size() == kColumnsWithoutReset) return r;  // the reset figures not recorded
  r.plan_x = d("plan_x");
  r.plan_y = d("plan_y");
  r.puck_start_speed = d("puck_start_speed");
  r.reset_sim_s = d("reset_sim_s");
  r.reset_attempts = static_cast<int>(d("reset_attempts"));
  r.reset_operator_calls = static_cast<int>(d("reset_operator_calls"));
  r.reset_operator_calls_not_seen = static_cast<int>(d("reset_operator_calls_not_seen"));
  r.reset_operator_calls_out_of_reach = static_cast<int>(d("reset_operator_calls_out_of_reach"));
  r.reset_faults = static_cast<int>(d("reset_faults"));
  r.reset_fault_pauses = static_cast<int>(d("reset_fault_pauses"));
  r.reset_off_target = static_cast<int>(d("reset_off_target"));
  if (c.size() == kColumnsWithoutStale) return r;
  r.puck_stale_steps = static_cast<int>(d("puck_stale_steps"));
  return r;
}

std::string to_csv(const EvaluationRecord& r) {
  std::ostringstream o;
  o << r.evaluation << ',' << r.finetune_episodes << ',' << r.episodes << ',' << num(r.success_rate) << ','
    << num(r.success_rate_truth) << ',' << num(r.mean_return) << ',' << num(r.mean_puck_speed) << ','
    << num(r.max_constraint) << ',' << r.violation_episodes;
  return o.str();
}

EvaluationRecord summarize_evaluation(int evaluation, int finetune_episodes, const std::vector<EpisodeRecord>& block,
                                      double violation_tolerance) {
  EvaluationRecord e;
  e.evaluation = evaluation;
  e.finetune_episodes = finetune_episodes;
  e.episodes = static_cast<int>(block.size());
  int truth_known = 0, truth_success = 0, success = 0;
  double ret = 0, speed = 0;
  for (const auto& r : block) {
    success += r.success ? 1 : 0;
    if (r.success_truth >= 0) {
      ++truth_known;
      truth_success += r.success_truth;
    }
    ret += r.episode_return;
    speed += r.max_puck_speed;
    e.max_constraint = std::max(e.max_constraint, r.max_constraint);
    e.violation_episodes += r.max_constraint > violation_tolerance ? 1 : 0;
  }
  if (!block.empty()) {
    const double n = static_cast<double>(block.size());
    e.success_rate = success / n;
    e.mean_return = ret / n;
    e.mean_puck_speed = speed / n;
  }
  e.success_rate_truth = truth_known > 0 ? static_cast<double>(truth_success) / truth_known : -1.0;
  return e;
}


void append_line_durably(const std::string& path, const std::string& header, const std::string& line) {
  std::error_code ec;
  const bool fresh = !fs::exists(path, ec) || fs::file_size(path, ec) == 0;
  if (!fresh) {
    // Cut a torn last line (a crash in the middle of a write).
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    if (!text.empty() && text.back() != '\n') {
      const std::size_t keep = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
      fs::resize_file(path, keep);
    }
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot append to " + path);
  std::string text = (fresh || fs::file_size(path, ec) == 0 ? header + std::string("\n") : std::string()) + line + "\n";
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fdatasync(fd) == 0;
  ::close(fd);
  if (!ok) throw std::runtime_error("cannot append to " + path);
}

namespace {
void put_record(YAML::Emitter& e, const EpisodeRecord& r) { e << YAML::Key << "stopped" << YAML::Value << to_csv(r); }
}  // namespace

void save_state(const std::string& path, const CampaignState& s) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "campaign" << YAML::Value << s.campaign;
  e << YAML::Key << "next_index" << YAML::Value << s.next_index;
  e << YAML::Key << "value_pretrain_done" << YAML::Value << s.value_pretrain_done;
  e << YAML::Key << "next_episode_id" << YAML::Value << s.next_episode_id;
  e << YAML::Key << "next_request_id" << YAML::Value << s.next_request_id;
  e << YAML::Key << "stage" << YAML::Value << s.stage;
  e << YAML::Key << "episode_id" << YAML::Value << s.episode_id;
  e << YAML::Key << "attempt" << YAML::Value << s.attempt;
  e << YAML::Key << "reset_request_id" << YAML::Value << s.reset_request_id;
  put_record(e, s.stopped);
  e << YAML::Key << "aborted" << YAML::Value << s.aborted;
  e << YAML::Key << "operator_clears" << YAML::Value << s.operator_clears;
  e << YAML::Key << "referee_disagreements" << YAML::Value << s.referee_disagreements;
  e << YAML::EndMap;
  runtime::write_file_durably(path, std::string(e.c_str()) + "\n");
}

CampaignState load_state(const std::string& path) {
  CampaignState s;
  if (!fs::exists(path)) return s;
  try {
    const YAML::Node n = YAML::LoadFile(path);
    s.campaign = n["campaign"].as<std::string>();
    s.next_index = n["next_index"].as<int>();
    s.value_pretrain_done = n["value_pretrain_done"].as<bool>();
    s.next_episode_id = n["next_episode_id"].as<std::uint64_t>();
    s.next_request_id = n["next_request_id"].as<std::uint64_t>();
    s.stage = n["stage"].as<std::string>();
    s.episode_id = n["episode_id"].as<std::uint64_t>();
    s.attempt = n["attempt"].as<int>();
    s.reset_request_id = n["reset_request_id"].as<std::uint64_t>();
    s.stopped = episode_from_csv(n["stopped"].as<std::string>());
    if (n["aborted"]) s.aborted = n["aborted"].as<std::uint64_t>();
    if (n["operator_clears"]) s.operator_clears = n["operator_clears"].as<std::uint64_t>();
    if (n["referee_disagreements"]) s.referee_disagreements = n["referee_disagreements"].as<std::uint64_t>();
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": malformed campaign state: " + e.what());
  }
  if (s.stage != "none" && s.stage != "reset" && s.stage != "running" && s.stage != "stopped")
    throw std::runtime_error(path + ": unknown stage '" + s.stage + "'");
  return s;
}

RunFolder::RunFolder(std::string d) : dir(std::move(d)) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create the campaign folder " + dir + ": " + ec.message());
}
std::string RunFolder::episodes_csv() const { return (fs::path(dir) / "episodes.csv").string(); }
std::string RunFolder::evaluations_csv() const { return (fs::path(dir) / "evaluations.csv").string(); }
std::string RunFolder::state_file() const { return (fs::path(dir) / "state.yaml").string(); }
std::string RunFolder::learner_dir() const { return (fs::path(dir) / "learner").string(); }
std::string RunFolder::report_dir() const { return (fs::path(dir) / "report").string(); }

std::vector<EpisodeRecord> RunFolder::read_episodes() const {
  std::vector<EpisodeRecord> out;
  std::ifstream in(episodes_csv());
  if (!in) return out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1) {
      if (line != kEpisodesHeader && line != kEpisodesHeaderWithoutReset)
        throw std::runtime_error(episodes_csv() + ": unexpected header");
      continue;
    }
    if (in.eof() && !line.empty()) {
      // The last line without its newline: torn by a crash, not a completed episode.
      std::ifstream check(episodes_csv(), std::ios::binary | std::ios::ate);
      check.seekg(-1, std::ios::end);
      char last = 0;
      check.get(last);
      if (last != '\n') break;
    }
    if (line.empty()) continue;
    try {
      out.push_back(episode_from_csv(line));
    } catch (const std::exception& e) {
      throw std::runtime_error(episodes_csv() + ":" + std::to_string(line_no) + ": " + e.what());
    }
  }
  return out;
}

void RunFolder::append_episode(const EpisodeRecord& r) const {
  // A file without the reset columns (a campaign resumed from one): rewritten once with the whole
  // header, its rows' reset figures not recorded, so that every row has the header's columns.
  std::string header;
  {
    std::ifstream in(episodes_csv());
    std::getline(in, header);
  }
  if (header == kEpisodesHeaderWithoutReset) {
    std::string text = std::string(kEpisodesHeader) + "\n";
    for (const EpisodeRecord& old : read_episodes()) text += to_csv(old) + "\n";
    runtime::write_file_durably(episodes_csv(), text);
  }
  append_line_durably(episodes_csv(), kEpisodesHeader, to_csv(r));
}
void RunFolder::append_evaluation(const EvaluationRecord& r) const {
  append_line_durably(evaluations_csv(), kEvaluationsHeader, to_csv(r));
}

std::string RunFolder::write_referee_trace(std::uint64_t episode_id, const std::vector<RefereeTraceRow>& rows) const {
  const fs::path folder = fs::path(dir) / "referee";
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw std::runtime_error("cannot create " + folder.string() + ": " + ec.message());
  std::ostringstream o;
  o << kRefereeTraceHeader << '\n';
  for (const RefereeTraceRow& r : rows) {
    o << r.kind << ',' << r.step << ',' << r.stamp_ns << ',' << num(r.in.puck_x) << ',' << num(r.in.puck_y) << ','
      << num(r.in.puck_vx) << ',' << num(r.in.puck_vy) << ',' << (r.in.puck_lost ? 1 : 0) << ','
      << (r.in.puck_stale ? 1 : 0) << ',' << num(r.in.mallet_x) << ',' << num(r.in.mallet_y) << ',' << r.verdict << ','
      << (r.truth_valid ? 1 : 0) << ',' << num(r.truth_x) << ',' << num(r.truth_y) << ',' << num(r.truth_vx) << ','
      << num(r.truth_vy) << ',' << (r.truth_on_table ? 1 : 0) << ',' << r.truth_event << '\n';
  }
  const std::string path = (folder / ("episode_" + std::to_string(episode_id) + ".csv")).string();
  runtime::write_file_durably(path, o.str());
  return path;
}

std::vector<RefereeTraceRow> read_referee_trace(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot be read");
  std::string line;
  if (!std::getline(in, line) || line != kRefereeTraceHeader) throw std::runtime_error(path + ":1: not a referee trace header");
  std::vector<RefereeTraceRow> rows;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    const auto c = split(line);
    try {
      if (c.size() != 19) throw std::runtime_error("expected 19 columns, found " + std::to_string(c.size()));
      RefereeTraceRow r;
      r.kind = c[0];
      if (r.kind != "world" && r.kind != "after" && r.kind != "truth") throw std::runtime_error("unknown kind '" + r.kind + "'");
      r.step = static_cast<std::uint32_t>(to_double(c[1], "step"));
      r.stamp_ns = static_cast<std::int64_t>(to_double(c[2], "stamp_ns"));
      r.in.puck_x = to_double(c[3], "puck_x");
      r.in.puck_y = to_double(c[4], "puck_y");
      r.in.puck_vx = to_double(c[5], "puck_vx");
      r.in.puck_vy = to_double(c[6], "puck_vy");
      r.in.puck_lost = to_double(c[7], "puck_lost") != 0;
      r.in.puck_stale = to_double(c[8], "puck_stale") != 0;
      r.in.mallet_x = to_double(c[9], "mallet_x");
      r.in.mallet_y = to_double(c[10], "mallet_y");
      r.verdict = c[11];
      r.truth_valid = to_double(c[12], "truth_valid") != 0;
      r.truth_x = to_double(c[13], "truth_x");
      r.truth_y = to_double(c[14], "truth_y");
      r.truth_vx = to_double(c[15], "truth_vx");
      r.truth_vy = to_double(c[16], "truth_vy");
      r.truth_on_table = to_double(c[17], "truth_on_table") != 0;
      r.truth_event = c[18];
      rows.push_back(std::move(r));
    } catch (const std::exception& e) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ": " + e.what());
    }
  }
  return rows;
}

RefereeReplay replay_referee(const std::vector<RefereeTraceRow>& rows, const hitting_task::EstimatedRefereeConfig& config,
                             int horizon_steps) {
  using hitting_task::Termination;
  hitting_task::EstimatedReferee referee(config);
  RefereeReplay out;
  std::vector<std::pair<std::uint32_t, std::int64_t>> seen;  // step, stamp of the judged rows
  for (const RefereeTraceRow& r : rows) {
    if (r.kind != "world" && r.kind != "after") continue;
    seen.emplace_back(r.step, r.stamp_ns);
    Termination t = referee.update(r.in);
    int lag = t != Termination::kNone ? referee.verdict_lag_steps() : 0;
    if (t == Termination::kNone && static_cast<int>(r.step) >= horizon_steps) {
      t = referee.pending_goal() != Termination::kNone ? referee.pending_goal() : Termination::kHorizon;
      lag = referee.pending_lag_steps();
    }
    if (t == Termination::kNone) continue;
    out.termination = t;
    const auto& last = seen[seen.size() - 1 - std::min<std::size_t>(static_cast<std::size_t>(lag), seen.size() - 1)];
    out.final_step = last.first;
    out.final_stamp_ns = last.second;
    return out;
  }
  return out;
}

bool trace_truth_goal(const std::vector<RefereeTraceRow>& rows, std::int64_t final_stamp_ns, std::int64_t window_ns) {
  bool clear = false;  // a row without the event first: the previous episode's can still be latched
  for (const RefereeTraceRow& r : rows) {
    if (!r.truth_valid) continue;
    if (r.truth_event != "goal_opponent") {
      clear = true;
      continue;
    }
    if (clear && (final_stamp_ns < 0 || r.stamp_ns <= final_stamp_ns + window_ns)) return true;
  }
  return false;
}

ConstraintGroup group_of_row(int row) {
  if (row < 14) return ConstraintGroup::kJointLimits;
  if (row < 17) return ConstraintGroup::kMalletXy;
  if (row < 19) return ConstraintGroup::kMalletZ;
  return ConstraintGroup::kLinks;
}

}  // namespace airhockey::campaign
