#include "hitting_task/task_config.hpp"

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "config/data_root.hpp"

namespace airhockey::hitting_task {

namespace {
namespace fs = std::filesystem;

// Resolves a path of the YAML file `n` against the file's folder.
std::string resolve(const config::Node& n, const std::string& p) {
  fs::path path(p);
  if (path.is_relative()) path = fs::path(n.file()).parent_path() / path;
  return path.lexically_normal().string();
}
}  // namespace

std::string default_config_dir() { return config::data_path("configs/hitting_task"); }

void read_config(config::Node& n, StartRegion& c) {
  n.optional("x_min", c.x_min, config::Range{-0.974, 0.974});
  n.optional("x_max", c.x_max, config::Range{-0.974, 0.974});
  n.optional("y_max", c.y_max, config::Range{0.0, 0.519});
  if (c.x_max < c.x_min) n.fail("x_max", "must not be below x_min");
}

void read_config(config::Node& n, RewardConfig& c) {
  n.optional("approach_gain", c.approach_gain, config::Range{0.0, 1e6});
  n.optional("velocity_gain", c.velocity_gain, config::Range{0.0, 1e6});
  n.optional("goal_offset", c.goal_offset, config::Range{-10.0, 10.0});
  n.optional("goal_x", c.goal_x, config::Range{-2.0, 2.0});
  n.optional("goal_y", c.goal_y, config::Range{-1.0, 1.0});
  n.optional("gamma", c.gamma, config::Range{0.0, 0.9999});
}

void read_config(config::Node& n, PuckObservationConfig& c) {
  n.optional("mode", c.mode, config::OneOf{{"exact", "camera"}});
  n.optional("position_std_m", c.position_std_m, config::Range{0.0, 0.1});
  n.optional("seed", c.seed);
  std::string file;
  n.optional("estimator_config", file);
  c.estimator_config = file.empty() ? config::data_path("configs/estimator/estimator.yaml")
                                    : resolve(n, file);
  if (!fs::exists(c.estimator_config)) n.fail("estimator_config", "no such file: " + c.estimator_config);
  // The estimator's own filter block (its file has the service's keys beside it).
  const YAML::Node y = config::parse_yaml_file(c.estimator_config);
  if (!y["world_state"] || !y["world_state"]["filter"])
    n.fail("estimator_config", c.estimator_config + " has no world_state.filter");
  c.filter = config::load_config_node<estimator::PuckFilterConfig>(y["world_state"]["filter"], c.estimator_config);
}

void read_config(config::Node& n, HittingTaskConfig& c) {
  n.optional("profile", c.profile);
  if (c.profile.empty()) n.fail("profile", "must not be empty");
  std::string dir;
  n.optional("sim_config_dir", dir);
  if (!dir.empty()) c.sim_config_dir = resolve(n, dir);
  if (!fs::exists(fs::path(c.sim_config_dir) / (c.profile + ".yaml")))
    n.fail("profile", "no profile file " + (fs::path(c.sim_config_dir) / (c.profile + ".yaml")).string());
  std::string safety_file;
  n.optional("safety_config", safety_file);
  c.safety_config = safety_file.empty() ? safety::default_config_path() : resolve(n, safety_file);
  if (!fs::exists(c.safety_config)) n.fail("safety_config", "no such file: " + c.safety_config);
  c.safety = config::load_config_file<safety::SafetyConfig>(c.safety_config);
  n.optional("horizon", c.horizon, config::Range{1, 1e7});
  n.optional("action_scale", c.action_scale, config::Range{1e-6, 10.0});
  n.optional("start", c.start);
  n.optional("reward", c.reward);
  n.optional("violation_tolerance", c.violation_tolerance, config::Range{0.0, 1.0});
  n.optional("seed", c.seed);
  n.optional("puck_observation", c.puck_observation);
}

HittingTaskConfig load_task_config(const std::string& path) {
  return config::load_config_file<HittingTaskConfig>(path);
}

void validate(const HittingTaskConfig& c) {
  auto fail = [](const std::string& what) { throw std::invalid_argument("hitting_task: " + what); };
  if (c.horizon < 1) fail("horizon must be at least 1");
  if (!(c.action_scale > 0.0) || !std::isfinite(c.action_scale)) fail("action_scale must be positive");
  if (!(c.start.x_min <= c.start.x_max) || !(c.start.y_max >= 0.0)) fail("empty start region");
  if (std::abs(c.start.x_min) > 0.974 || std::abs(c.start.x_max) > 0.974 || c.start.y_max > 0.519)
    fail("start region outside the table");
  if (!(c.reward.gamma >= 0.0 && c.reward.gamma < 1.0)) fail("reward.gamma must be in [0, 1)");
  if (!(c.violation_tolerance >= 0.0)) fail("violation_tolerance must be >= 0");
  safety::validate(c.safety);
}

std::array<double, 2> sample_start(const StartRegion& region, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> ux(region.x_min, region.x_max);
  std::uniform_real_distribution<double> uy(-region.y_max, region.y_max);
  const double x = ux(rng);
  return {x, uy(rng)};
}

std::array<double, 2> training_start(const StartRegion& region, std::uint64_t seed, std::uint64_t episode) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(episode), static_cast<std::uint32_t>(episode >> 32), 0x7e5u};
  std::mt19937_64 rng(seq);
  return sample_start(region, rng);
}

std::vector<std::array<double, 2>> evaluation_starts(const StartRegion& region, std::uint64_t seed, int count) {
  std::mt19937_64 rng(seed);
  std::vector<std::array<double, 2>> out;
  for (int i = 0; i < count; ++i) out.push_back(sample_start(region, rng));
  return out;
}

}  // namespace airhockey::hitting_task
