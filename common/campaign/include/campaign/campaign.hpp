#pragma once
// The fine-tuning campaign (ATACOM paper, Sec. VII-E), without DDS: its file, its plan, its state
// on disk and its records. services/coordinator is the DDS shell around campaign::Coordinator
// (coordinator.hpp).
//
// A campaign file (YAML, configs/campaign/*.yaml) names the phases of the paper:
//   data collection with the pre-trained policy (collect_episodes), value-function pre-training
//   (value_batches update batches of value_steps_per_batch gradient steps), fine-tuning
//   (finetune_episodes) with an evaluation block (eval_episodes, deterministic policy, the fixed
//   evaluation starts) every eval_every fine-tuning episodes, and one before fine-tuning.
// Units: metres (table frame), seconds; wall-clock timeouts are named *_wall_s.
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "hitting_task/estimated_referee.hpp"
#include "hitting_task/task_config.hpp"

namespace airhockey::campaign {

struct CampaignTimeouts {
  double reset_wall_s = 120.0;        ///< a reset not done by then is requested again
  double learner_wall_s = 900.0;      ///< the learner not ready (updates, start-up) by then: paused
  double learner_stale_wall_s = 3.0;  ///< no learner status for this long during an episode: abort
  double world_state_wall_s = 3.0;    ///< no world state of the running episode for this long: abort
  double episode_wall_s = 300.0;      ///< an episode running longer than this: abort
  double record_wall_s = 30.0;        ///< the learner's "stored" for an ended episode
  double truth_grace_s = 0.5;         ///< ground truth looked at this long (plant time) after STOP
  /// A plant goal counts this long after the episode's last world state (a slow puck crosses the
  /// line up to 0.12 s after its estimate was seen to), and at the horizon not after it.
  double truth_window_s = 0.5;
};

struct CampaignConfig {
  std::string name = "campaign";
  /// The simulator's profile (nominal | real_world | large_gap) and the services to run, for
  /// `airhockey campaign run` (the coordinator itself does not read them).
  std::string profile = "nominal";
  std::string launch;                 ///< launch manifest; empty: configs/launch/campaign.yaml
  int horizon_steps = 150;            ///< control steps (50 Hz) per episode: the task's horizon
  std::uint64_t seed = 0;             ///< training starts: plan index i draws from (seed, i)
  int collect_episodes = 100;         ///< Table VI
  int value_batches = 100;            ///< Table VI: value-function pre-training
  int value_steps_per_batch = 150;    ///< gradient steps per value batch (one episode's worth)
  int finetune_episodes = 3000;
  int eval_every = 500;               ///< an evaluation block after every this many fine-tuning episodes
  int eval_episodes = 100;
  bool eval_before_finetune = true;   ///< evaluation 0: the policy after value pre-training
  std::uint64_t eval_seed = 1000;     ///< the fixed evaluation starts (pre-training's)
  hitting_task::StartRegion start;
  double reset_tolerance_m = 0.03;    ///< the reset sequencer's placement tolerance
  double violation_tolerance = 1e-4;  ///< a constraint value above this is a violation
  int max_attempts = 5;               ///< aborts of one episode before the campaign pauses
  int action_lag_steps = 5;           ///< world states without the learner's action: abort
  int training_window = 50;           ///< recent success: over this many fine-tuning episodes
  /// RUN/referee/episode_N.csv: the referee's trace of the episodes whose verdict disagrees with
  /// the simulator's ground truth ("disagreements"), or of every episode with a ground truth ("all":
  /// data to check a referee against).
  std::string referee_traces = "disagreements";
  /// `airhockey campaign run` on a lock-step simulator: every camera frame detected before the world
  /// state of its tick, and the learner's action on the previous one (estimator::FrameSyncConfig).
  /// On by default: without it a lock-step simulator's camera outruns the vision and a quarter of
  /// the frames are never detected; with it 1000 real-world evaluation episodes had 0 referee
  /// errors, 0 episodes above 1e-4 and 0 reset faults (docs/campaign.md). Ignored in real time.
  bool frame_sync = true;
  /// The learner's replay warm-up for this campaign: its SAC file's initial_replay_size and
  /// warmup_transitions both replaced (`airhockey campaign run` passes it to the learner). Left
  /// out: the SAC file's (configs/sac/finetune.yaml: 4096, the paper's Table VI). A short campaign
  /// sets it low so that its fine-tuning episodes update the agent.
  std::optional<int> warmup_transitions;
  /// A reset fault pauses the campaign until the operator's EPISODE_CLEAR_FAULT. Against the
  /// simulator nobody watches: > 0 makes the coordinator play the lab's operator and clear it after
  /// this long [wall s], at most operator_max_clears times in a row (0: wait for a person).
  double operator_clear_after_s = 0.0;
  int operator_max_clears = 3;
  hitting_task::EstimatedRefereeConfig referee;
  CampaignTimeouts timeouts;
};
void read_config(config::Node& node, CampaignTimeouts& c);
void read_config(config::Node& node, CampaignConfig& c);
CampaignConfig load_campaign_config(const std::string& path);

enum class Phase { kCollect, kValuePretrain, kFinetune, kEvaluate };
const char* to_string(Phase p);  ///< "collect", "value_pretrain", "finetune", "evaluate"

/// One step of the plan: an episode, or the value pre-training.
struct PlanStep {
  Phase phase = Phase::kCollect;
  int index = -1;                  ///< episodes: 0, 1, ... in plan order (-1: value pre-training)
  int block = 0;                   ///< evaluate: the evaluation number; finetune: episodes so far incl. this
  double puck_x = 0, puck_y = 0;   ///< start [m]
};
/// The whole plan, in order.
std::vector<PlanStep> make_plan(const CampaignConfig& c);
/// Number of episodes in the plan.
int plan_episodes(const std::vector<PlanStep>& plan);

/// One completed episode: a row of episodes.csv (campaign_report reads the same columns).
struct EpisodeRecord {
  std::uint64_t episode_id = 0;
  int index = 0;
  Phase phase = Phase::kCollect;
  int block = 0;
  int attempt = 1;
  double puck_start_x = 0, puck_start_y = 0;
  int steps = 0;
  std::string termination = "none";
  bool success = false;
  int success_truth = -1;          ///< 1 / 0 from the simulator's ground truth, -1 unknown
  double episode_return = 0;
  double max_puck_speed = 0;
  double max_constraint = -1e9;
  int max_constraint_row = -1;
  int violation_steps = 0;         ///< safety statuses of the episode with a row above the tolerance
  double max_joint_limits = -1e9, max_mallet_xy = -1e9, max_mallet_z = -1e9, max_links = -1e9;
  double sim_s = 0, wall_s = 0;
  std::uint64_t replay_transitions = 0, critic_steps = 0, actor_steps = 0;
  double alpha = 0, target_entropy = 0, critic_loss = 0;
  // The reset before the episode, from its RESET_DONE (nan or -1: not recorded, as in the rows
  // of files without these columns). A request sent again (timeout, a restarted sequencer) starts
  // the sequencer's figures again: the figures are summed over the reset's requests.
  double plan_x = std::numeric_limits<double>::quiet_NaN();  ///< the start planned and requested [m]
  double plan_y = std::numeric_limits<double>::quiet_NaN();
  double puck_start_speed = std::numeric_limits<double>::quiet_NaN();  ///< the puck's estimated speed at DONE [m/s]
  double reset_sim_s = std::numeric_limits<double>::quiet_NaN();  ///< plant time of the reset (elapsed_s at DONE) [s]
  int reset_attempts = -1;                     ///< pick-and-place commands (those before a clear included)
  int reset_operator_calls = -1;               ///< waits for the operator (the puck unreachable)
  int reset_operator_calls_not_seen = -1;      ///< of them: the puck not seen by the vision (off the table, in a goal)
  int reset_operator_calls_out_of_reach = -1;  ///< of them: the puck outside the PA10's reach
  int reset_faults = -1;                       ///< faults the sequencer latched during the reset
  int reset_fault_pauses = -1;                 ///< campaign pauses for a reset fault (each needed a clear)
  int reset_off_target = -1;                   ///< 1: DONE with the puck outside the tolerance, where it was
  // The observation: world states of the episode whose puck was a prediction without a fresh
  // detection (puck_stale); -1: not recorded (files from before the column).
  int puck_stale_steps = -1;
};
/// The columns of episodes.csv.
extern const char* const kEpisodesHeader;
/// The first 28 of them: the columns of files without the reset figures (read with the figures
/// not recorded; the file is rewritten with the whole header at the next append).
extern const char* const kEpisodesHeaderWithoutReset;
extern const char* const kEvaluationsHeader;
std::string to_csv(const EpisodeRecord& r);
/// Parses a row of either header (throws std::runtime_error on a malformed one).
EpisodeRecord episode_from_csv(const std::string& line);

/// One completed evaluation block: a row of evaluations.csv.
struct EvaluationRecord {
  int evaluation = 0;
  int finetune_episodes = 0;
  int episodes = 0;
  double success_rate = 0, success_rate_truth = -1, mean_return = 0, mean_puck_speed = 0;
  double max_constraint = -1e9;
  int violation_episodes = 0;
};
std::string to_csv(const EvaluationRecord& r);
EvaluationRecord summarize_evaluation(int evaluation, int finetune_episodes, const std::vector<EpisodeRecord>& block,
                                      double violation_tolerance);

/// What the coordinator keeps on disk between restarts (RUN/state.yaml, replaced atomically).
struct CampaignState {
  std::string campaign;              ///< the campaign name (a state of another campaign is refused)
  int next_index = 0;                ///< the first plan episode not completed
  bool value_pretrain_done = false;
  std::uint64_t next_episode_id = 1; ///< ids are never reused, also across restarts and attempts
  std::uint64_t next_request_id = 1;
  // The episode in flight (stage none: nothing).
  std::string stage = "none";        ///< none | reset | running | stopped
  std::uint64_t episode_id = 0;
  int attempt = 1;
  std::uint64_t reset_request_id = 0;
  EpisodeRecord stopped;             ///< stage stopped: the record as it was at STOP
  // Counts over the whole campaign, across restarts (0 in files from before 2026-12-15).
  std::uint64_t aborted = 0;                ///< episodes aborted and repeated
  std::uint64_t operator_clears = 0;        ///< reset faults the simulated operator cleared
  std::uint64_t referee_disagreements = 0;  ///< referee verdicts that the ground truth contradicted
};
void save_state(const std::string& path, const CampaignState& s);
/// A missing file gives the initial state; a malformed one throws naming the file.
CampaignState load_state(const std::string& path);

/// One row of an episode's referee trace: what the referee saw at a world state (or, after the
/// STOP, a ground-truth sample alone), with the simulator's puck beside it.
struct RefereeTraceRow {
  /// "world": a world state the referee judged; after the STOP, "after": a world state (the
  /// estimate the referee would have judged next) and "truth": the ground truth alone
  std::string kind;
  std::uint32_t step = 0;           ///< the world state's step (0 for truth rows)
  std::int64_t stamp_ns = 0;        ///< world state or truth stamp [plant ns]
  hitting_task::RefereeInput in;    ///< the estimate the referee judged (world rows)
  std::string verdict;              ///< the referee's verdict after this row ("none" while running)
  bool truth_valid = false;         ///< a ground-truth sample had arrived
  double truth_x = 0, truth_y = 0, truth_vx = 0, truth_vy = 0;  ///< the simulator's puck [m, m/s]
  bool truth_on_table = true;
  std::string truth_event;          ///< the simulator's referee event ("none", "goal_opponent", ...)
};

/// A referee trace (RUN/referee/episode_N.csv) read back. Throws std::runtime_error naming the
/// file and line for a file that cannot be read, another header, or a malformed row.
std::vector<RefereeTraceRow> read_referee_trace(const std::string& path);

/// What a referee with `config` says of a trace, as the coordinator runs it: its world states
/// ("world" rows, then the "after" rows the episode's referee no longer judged) through
/// hitting_task::EstimatedReferee until a verdict or `horizon_steps` (a goal pending then counts);
/// kHorizon if the rows end first. The episode's last world state: the verdict's evidence (a
/// goal's crossing), its step and stamp (0 and -1 if the rows ended first).
struct RefereeReplay {
  hitting_task::Termination termination = hitting_task::Termination::kHorizon;
  std::uint32_t final_step = 0;
  std::int64_t final_stamp_ns = -1;
};
RefereeReplay replay_referee(const std::vector<RefereeTraceRow>& rows, const hitting_task::EstimatedRefereeConfig& config,
                             int horizon_steps);
/// The ground truth of a trace: a goal in the opponent's goal ("goal_opponent") in a row stamped
/// at most `window_ns` after `final_stamp_ns` (any row when final_stamp_ns < 0), after a row
/// without it (the previous episode's event can be latched in the first rows).
bool trace_truth_goal(const std::vector<RefereeTraceRow>& rows, std::int64_t final_stamp_ns = -1,
                      std::int64_t window_ns = 500'000'000);

/// The campaign folder's files.
struct RunFolder {
  explicit RunFolder(std::string dir);
  std::string dir;
  std::string episodes_csv() const;
  std::string evaluations_csv() const;
  std::string state_file() const;
  std::string learner_dir() const;
  std::string report_dir() const;
  /// Reads episodes.csv (cutting a torn last line); missing: empty.
  std::vector<EpisodeRecord> read_episodes() const;
  /// Appends one row (creating the file with its header), fsync'ed. A file with the header
  /// without the reset figures is first rewritten (atomically) with the whole header.
  void append_episode(const EpisodeRecord& r) const;
  void append_evaluation(const EvaluationRecord& r) const;
  /// RUN/referee/episode_<id>.csv: the trace of an episode whose referee verdict (on the estimated
  /// puck) disagreed with the simulator's ground truth. Returns the file's path.
  std::string write_referee_trace(std::uint64_t episode_id, const std::vector<RefereeTraceRow>& rows) const;
};

/// Appends `line` + newline to `path` (creating it with `header` first) and fdatasyncs it;
/// a torn last line left by a crash is cut before appending.
void append_line_durably(const std::string& path, const std::string& header, const std::string& line);

/// Constraint group of a row of the 21 (0-13 joint limits, 14-16 mallet x/y, 17-18 mallet z,
/// 19-20 wrist / elbow height).
enum class ConstraintGroup { kJointLimits, kMalletXy, kMalletZ, kLinks };
ConstraintGroup group_of_row(int row);

}  // namespace airhockey::campaign
