#pragma once
// Configuration of the air hockey hitting task (ATACOM paper, Section VII-D and Appendix A).
// YAML: configs/hitting_task/task.yaml; keys as the field names below, nested as the structs.
// Units: metres, seconds, radians; the table frame (origin at the table centre, x towards the
// opponent, z up).

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "config/config.hpp"
#include "estimator/puck_filter.hpp"
#include "physics/simulation.hpp"
#include "safety/safety_config.hpp"

namespace airhockey::hitting_task {

/// Where the puck starts (uniformly): the robot's half of the table (facts sheet).
struct StartRegion {
  double x_min = -0.7, x_max = -0.2;  ///< [m]
  double y_max = 0.39105;             ///< |y| <= y_max [m]
};

/// Reward of Appendix A: r = r_pe + r_pv + r_pg,
///   r_pe = approach_gain * max(d_pe - |p_puck - p_ee|, 0)  (d_pe: smallest distance so far),
///   r_pv = velocity_gain * vx_puck while x_puck > 0,
///   r_pg = (goal_offset - |p_puck - p_goal|) / (1 - gamma) at the last step of the episode.
/// Distances are planar (x, y): puck centre to the mallet (universal joint centre).
struct RewardConfig {
  double approach_gain = 10.0;
  double velocity_gain = 1.5;
  double goal_offset = 1.5;     ///< [m]
  double goal_x = 0.974;        ///< p_goal: the centre of the opponent's goal mouth [m]
  double goal_y = 0.0;
  /// Discount of the final reward's 1 / (1 - gamma); the pre-training command sets it to the
  /// SAC config's gamma.
  double gamma = 0.99;
};

/// What the agent sees of the puck. "exact": the simulator's puck (pre-training). "camera": what
/// the DDS pipeline gives the learner: measurements of the puck at the camera's rate, stamped
/// mid-exposure, delivered after half the exposure and the profile's camera latency, with
/// Gaussian noise of position_std_m per axis, through the estimator's puck filter
/// (estimator_config's world_state.filter, with the mallet from the published joint states),
/// predicted to the published joint state's stamp, as the estimator's world state does. The
/// reward then reads the estimate too; the referee stays the simulator's. Camera timing: the
/// simulation's (camera.yaml rate and exposure, the profile's camera_latency_s).
struct PuckObservationConfig {
  std::string mode = "exact";       ///< exact | camera
  double position_std_m = 0.0008;   ///< the detector's noise [m] (the filter's position_std)
  std::uint64_t seed = 5;           ///< the measurement noise
  std::string estimator_config;     ///< empty: the repository's configs/estimator/estimator.yaml
  estimator::PuckFilterConfig filter;  ///< read from estimator_config
};

struct HittingTaskConfig {
  /// The simulation profile ("nominal" or "real_world"), read from sim_config_dir:
  /// <profile>.yaml, driver.yaml, camera.yaml, pa10.yaml.
  std::string profile = "nominal";
  std::string sim_config_dir = physics::default_config_dir();
  /// The safety service's file (configs/safety/safety.yaml): the one source of the action path's
  /// settings (filter, nominal model and its constraints file, step 4, the command timing), read
  /// into `safety`. Empty: the repository's.
  std::string safety_config;
  safety::SafetyConfig safety;
  int horizon = 500;                 ///< control steps (50 Hz) per episode
  /// The agent's actions in [-1, 1] are multiplied by this fraction of the velocity limits in
  /// the constraints file to give ATACOM's tangent-space action [rad/s].
  double action_scale = 1.0;
  StartRegion start;
  RewardConfig reward;
  /// A constraint value above this is a violation [rad or m] (the safety service's default).
  double violation_tolerance = 1e-4;
  /// Seed of the training puck starts (episode e draws its start from seed and e).
  std::uint64_t seed = 0;
  PuckObservationConfig puck_observation;
};

void read_config(config::Node& node, StartRegion& c);
void read_config(config::Node& node, RewardConfig& c);
void read_config(config::Node& node, PuckObservationConfig& c);
void read_config(config::Node& node, HittingTaskConfig& c);

/// Absolute path of configs/hitting_task in the source tree.
std::string default_config_dir();

/// Loads a task YAML file; relative sim_config_dir and safety_config are resolved against the
/// file's folder. Throws config::ConfigError naming the file and key.
HittingTaskConfig load_task_config(const std::string& path);

/// A puck start drawn uniformly in the region from `rng` (x first, then y) [m, table frame].
std::array<double, 2> sample_start(const StartRegion& region, std::mt19937_64& rng);
/// The start of training episode `episode`: from the seed and the index alone, so that a resumed
/// run or campaign draws the same starts.
std::array<double, 2> training_start(const StartRegion& region, std::uint64_t seed, std::uint64_t episode);
/// The fixed evaluation starts: `count` draws of sample_start from mt19937_64(seed) (the
/// pre-training command's evaluation and the campaign's evaluation blocks use the same ones).
std::vector<std::array<double, 2>> evaluation_starts(const StartRegion& region, std::uint64_t seed, int count);

/// Throws std::invalid_argument for inconsistent values.
void validate(const HittingTaskConfig& c);

}  // namespace airhockey::hitting_task
