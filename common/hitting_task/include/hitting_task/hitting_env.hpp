#pragma once
// The air hockey hitting task as an in-process environment over physics::Simulation (no DDS, no
// camera): the paper's 33-number observation (observation/observation.hpp), the action through the
// safety service's own action path (safety::ActionPath, common/safety: the same code the
// airhockey-safety service runs), the reward of Appendix A, the referee's termination and success.
//
// One step (50 Hz): action a in [-1, 1]^7 -> tangent action a_s = a * action_scale * v_limit ->
// safety::ActionPath: filter u = r_u a_s + (1 - r_u) u_prev (observation::ActionFilter) -> ATACOM
// on the 21 constraints at the measured joint state (rank loss: contraction only) -> tangential
// part scaled so that the driver can reach it within its acceleration limit (from the path's
// model of the driver's reference velocity, HittingTaskConfig::acceleration_aware) -> clamped to
// the velocity limits -> the driver for one control period (20 physics ticks). The 21 constraints
// are measured on the TRUE joint state at every tick. The environment has none of the service's
// guards (its actions are never late or stale). Observation and reward use the measured joint
// state with forward kinematics (as the estimator does) and the true puck state (no camera).
//
// Not thread-safe; one environment per thread.

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "observation/observation.hpp"
#include "hitting_task/task_config.hpp"
#include "physics/simulation.hpp"

namespace airhockey::atacom {
class ConstraintSet;
}  // namespace airhockey::atacom
namespace airhockey::safety {
class ActionPath;
class CommandTimingEstimator;
struct TimingEstimate;
}
namespace airhockey::kinematics {
class IiwaKinematics;
}

namespace airhockey::hitting_task {

// The observation and its layout are the shared ones (observation/observation.hpp).
using observation::assemble_observation;
using observation::kActionSize;
using observation::kObservationSize;
using observation::kPuckPointZ;
using observation::Observation;
using observation::ObservationInputs;

using Action = std::array<double, kActionSize>;

/// Why an episode ended (the IDL's Termination, without the fault case).
enum class Termination {
  kNone,          ///< still running
  kSuccess,       ///< puck crossed x > 0.974 with |y| < 0.125 (the referee's goal away)
  kHorizon,       ///< horizon steps done
  kPuckReturned,  ///< puck on the far half (x > 0) moving back (vx < 0)
  kOffTable,      ///< puck left the table elsewhere
  kOwnGoal,       ///< puck entered the robot's own goal
  kPuckStopped,   ///< the mallet hit the puck and it came to rest on the robot's half (x < 0)
};
const char* to_string(Termination t);

/// The referee's verdict for one instant: latched physics events plus the "returned" rule, and,
/// once the mallet has hit the puck (events.mallet_hits > 0), the "stopped" rule: the puck on
/// the robot's half slower than kPuckStoppedSpeed. Horizon is the environment's business (kNone
/// here). Every verdict but kNone is absorbing.
Termination classify(const physics::RefereeEvents& events, const physics::PuckState& puck);
/// A hit puck on the robot's half slower than this has stopped [m/s].
constexpr double kPuckStoppedSpeed = 0.05;

/// The three reward terms of one step.
struct RewardTerms {
  double approach = 0.0;  ///< r_pe
  double velocity = 0.0;  ///< r_pv
  double goal = 0.0;      ///< r_pg (absorbing ends only)
  double total() const { return approach + velocity + goal; }
};

/// Appendix A's reward, with the episode memory d_pe (smallest puck-mallet distance so far).
class HittingReward {
 public:
  explicit HittingReward(const RewardConfig& config = {}) : config_(config) {}
  /// Starts an episode: d_pe = the puck-mallet distance at the start.
  void reset(double initial_distance) { min_distance_ = initial_distance; }
  /// Reward of a step ending with the puck at (puck_x, puck_y) moving at puck_vx and the mallet
  /// at (mallet_x, mallet_y); `absorbing` (the referee ended the episode) adds r_pg, which is paid
  /// at absorbing ends only: at the horizon the episode is cut, not ended, and the critic
  /// bootstraps through it. Updates d_pe.
  RewardTerms step(double puck_x, double puck_y, double puck_vx, double mallet_x, double mallet_y,
                   bool absorbing);
  double min_distance() const { return min_distance_; }
  /// r_pg for an episode that ended with the puck at (puck_x, puck_y) [m].
  double goal_term(double puck_x, double puck_y) const;
  const RewardConfig& config() const { return config_; }

 private:
  RewardConfig config_;
  double min_distance_ = 0.0;
};

/// Per-episode figures (reset by reset()).
struct EpisodeStats {
  int steps = 0;
  double episode_return = 0.0;
  RewardTerms reward_sums;            ///< sums of each term
  Termination termination = Termination::kNone;
  bool success = false;
  int mallet_hits = 0;                ///< puck-mallet contact onsets (referee)
  /// Planar mallet (universal joint) speed at the first hit's onset tick [m/s]; -1 no hit.
  double mallet_speed_at_hit = -1;
  /// Largest planar puck speed within 0.1 s after the first hit's onset [m/s]; -1 no hit.
  double puck_speed_after_hit = -1;
  double puck_speed_at_midline = -1;  ///< |v| when the puck first crossed x = 0 [m/s]; -1 never
  double puck_start_x = 0, puck_start_y = 0;
  // Constraints, measured on the true joint state at every physics tick.
  double max_constraint = -1e9;       ///< largest value of any of the 21 rows [rad or m]
  int max_constraint_row = -1;
  std::int64_t violation_ticks = 0;   ///< ticks with some row above violation_tolerance
  int violation_events = 0;           ///< runs of violating ticks
  /// The largest value on the joint states the safety path sees (the published, noisy and late
  /// ones), at every tick: what the safety service would report [rad or m].
  double max_constraint_seen = -1e9;
  int atacom_not_ok = 0;              ///< steps whose ATACOM status was not ok or saturated
  int atacom_saturated = 0;
  int acceleration_scaled = 0;        ///< steps whose tangential part was scaled (step 4, s < 1)
  int braking_periods = 0;            ///< steps whose command left ATACOM's line to brake (step 4)
  int invalid_actions = 0;            ///< actions with non-finite or out-of-range entries
};

/// What one step returns.
struct StepResult {
  Observation observation{};
  double reward = 0.0;
  RewardTerms terms;
  bool done = false;      ///< the episode is over (any termination)
  bool terminal = false;  ///< absorbing: ended by the referee (not by the horizon)
  Termination termination = Termination::kNone;
};

class HittingEnv {
 public:
  /// Loads the simulation profile and the constraints named in the config. Throws
  /// config::ConfigError, std::invalid_argument or std::runtime_error when unusable.
  explicit HittingEnv(const HittingTaskConfig& config);
  ~HittingEnv();
  HittingEnv(const HittingEnv&) = delete;
  HittingEnv& operator=(const HittingEnv&) = delete;

  const HittingTaskConfig& config() const { return config_; }

  /// Uniform puck start in the start region from `rng`.
  std::array<double, 2> sample_start(std::mt19937_64& rng) const;
  /// Start of training episode `episode` (from config().seed and the index alone, so a resumed
  /// run draws the same starts).
  std::array<double, 2> training_start(std::uint64_t episode) const;

  /// New episode: robot at home at rest, puck at rest at (x, y). Throws std::invalid_argument
  /// for a start outside the table.
  Observation reset(double puck_x, double puck_y);
  /// One control step with the agent's action (entries in [-1, 1]; non-finite entries count as
  /// 0 and out-of-range ones are clamped, both counted in invalid_actions). Throws
  /// std::logic_error when called after the episode ended (call reset()).
  StepResult step(const Action& action);

  const Observation& observation() const { return observation_; }
  const EpisodeStats& episode_stats() const { return stats_; }
  int step_count() const { return stats_.steps; }
  bool done() const { return done_; }
  /// The filtered action of the last step (tangent-space coordinates).
  const Action& filtered_action() const { return u_prev_; }
  /// The safe joint velocity sent to the driver at the last step [rad/s].
  const physics::JointArray& last_command() const { return last_command_; }
  /// Tangent-space action per unit of agent action [rad/s] (action_scale * velocity limits).
  const Action& action_gain() const { return action_gain_; }
  /// The agent action (entries in [-1, 1]) whose filtered, ATACOM-mapped command comes closest
  /// to moving the joints at `joint_velocity` [rad/s] from the measured state now: the tangent
  /// action of the safety path (safety::ActionPath::tangent_action_for) with the action filter
  /// inverted, clamped. For scripted agents (ScriptedStriker); changes no state.
  Action agent_action_for(const physics::JointArray& joint_velocity);
  /// Fixed bounds of the 33 observation numbers, for the agent's observation scaling
  /// (sac::SacConfig::observation_low / high): the table for the puck (positions, +-3 m/s,
  /// +-50 rad/s), the joint and velocity limits for the arm, the table's extent for the
  /// puck-mallet offsets, the action gains for the previous action.
  void observation_bounds(std::vector<double>& low, std::vector<double>& high) const;
  /// The kinematics of the constraints file's striker (robot base frame).
  const kinematics::IiwaKinematics& kinematics() const { return *kinematics_; }

  /// The command timing the action path predicts with now, and the on-line identification's fit.
  /// The action path forgets its residual margin (safety::ActionPath::reset_residual_margin):
  /// an evaluation that starts with it is the same whatever ran before it in this environment.
  void reset_residual_margin();
  double command_latency_s() const;
  double tracking_lag_s() const;
  safety::TimingEstimate timing_estimate() const;

  /// The 21 constraint values at the true joint state now.
  std::array<double, 21> constraint_values() const;

  physics::Simulation& simulation() { return *sim_; }
  const physics::Simulation& simulation() const { return *sim_; }

 private:
  void build_observation();
  void measure_constraints();
  /// puck_observation camera: a frame's measurement at its exposure, delivered when due, and the
  /// mallet for the filter's hit model, at every tick.
  void camera_tick();
  /// The puck the agent sees (and the reward reads): the simulator's, or the filter's estimate
  /// predicted to the published joint state's stamp.
  physics::PuckState observed_puck() const;
  /// Takes the identified command timing into the action path (every few steps); throws
  /// std::runtime_error when it lies beyond the safety file's bounds (the path refuses to run).
  void update_timing();

  HittingTaskConfig config_;
  std::unique_ptr<physics::Simulation> sim_;
  std::unique_ptr<safety::ActionPath> path_;  ///< the safety service's action path
  /// The safety service's on-line identification of the command timing (config.safety.timing):
  /// fed with every joint state and command, kept over episodes (the same robot).
  std::unique_ptr<safety::CommandTimingEstimator> timing_;
  int steps_since_timing_ = 0;
  std::unique_ptr<atacom::ConstraintSet> constraints_;
  std::unique_ptr<kinematics::IiwaKinematics> kinematics_;
  HittingReward reward_;
  Action action_gain_{}, u_prev_{};
  physics::JointArray velocity_limit_{}, last_command_{};
  Observation observation_{};
  std::array<double, 3> mallet_{};  // from the measured joint state, table frame
  EpisodeStats stats_;
  bool done_ = true;
  bool in_violation_ = false;
  std::int64_t first_hit_ns_ = -1;  // simulation time of the first hit's onset; -1 none yet
  struct Workspace;
  std::unique_ptr<Workspace> ws_;
  // puck_observation camera
  struct PendingMeasurement {
    std::int64_t due_ns;
    estimator::PuckMeasurement m;
  };
  std::unique_ptr<estimator::PuckFilter> puck_filter_;
  std::deque<PendingMeasurement> pending_measurements_;
  std::int64_t next_exposure_ns_ = 0;
  std::mt19937_64 camera_rng_;
};

}  // namespace airhockey::hitting_task
