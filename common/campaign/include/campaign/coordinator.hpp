#pragma once
// The campaign coordinator's logic, without DDS: it walks the plan (campaign.hpp), runs every
// episode's protocol, referees it from the estimated puck, and keeps the campaign folder.
//
// Per episode (plan index i, attempt a, a fresh episode id e):
//   reset:    EPISODE_HOME(e) and a ResetRequest (puck to the planned start); wait RESET_DONE
//             (the puck where the sequencer verified it is the episode's recorded start).
//             A reset fault pauses the campaign with its reason until the operator's
//             EPISODE_CLEAR_FAULT; a lost request (the sequencer restarted) is sent again.
//   learner:  wait until the learner is ready and has stored (and, for training, updated) the
//             previous episode: the updates run while the reset runs.
//   running:  EPISODE_START(e); on every world state of e the referee (hitting_task::
//             EstimatedReferee) or the horizon may end it: EPISODE_STOP(e, final step, why).
//             Aborted (EPISODE_ABORT, the same index again with a new id) when the learner stops
//             acting (action_lag_steps world states without its action), its status goes stale,
//             world states stop, the safety service faults, or the episode runs too long.
//   stopped:  wait for the learner's "stored" (not for evaluation) and truth_grace_s of ground
//             truth; then the row goes to episodes.csv, the summary out, and the state on.
// The state is saved (atomically) at every stage change, the row appended (fsync) before the
// state moves on: after a restart, an episode that was running is aborted and repeated, one that
// was stopped is recorded once the learner confirms it, and the rows already in episodes.csv
// are never repeated.
//
// Time: every *_wall_ns argument is the caller's monotonic clock; plant time comes from stamps.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "campaign/campaign.hpp"

namespace airhockey::campaign {

enum class ControlCommand { kStart, kStop, kAbort, kHome, kClearFault };

struct ControlOut {
  ControlCommand command = ControlCommand::kStart;
  std::uint64_t episode_id = 0;
  Phase phase = Phase::kCollect;       ///< the episode's kind (collect / finetune = train / evaluate)
  int horizon_steps = 0;
  double puck_x = 0, puck_y = 0;
  std::uint32_t final_step = 0;        ///< STOP
  hitting_task::Termination termination = hitting_task::Termination::kNone;  ///< STOP
  bool fault = false;                  ///< ABORT: ended by a fault
};
struct ResetOut {
  std::uint64_t request_id = 0, episode_id = 0;
  double puck_x = 0, puck_y = 0, tolerance_m = 0;
};
struct LearnerCommandOut {
  std::uint64_t command_id = 0;
  int value_batches_target = 0;
  int steps_per_batch = 0;
};

enum class ProgressPhase { kStarting, kCollect, kValuePretrain, kFinetune, kEvaluate, kPaused, kDone };
const char* to_string(ProgressPhase p);
struct Progress {
  ProgressPhase phase = ProgressPhase::kStarting;
  int episodes_done = 0, episodes_total = 0;
  std::uint64_t current_episode_id = 0;
  double recent_success = 0;           ///< over the last training_window fine-tuning episodes
  double last_eval_success = -1;       ///< -1: no evaluation yet
  int evaluations = 0;
  std::uint64_t aborted = 0;
  std::uint64_t operator_clears = 0;   ///< reset faults and pauses for aborts the coordinator cleared as the operator
  std::string detail;
};

/// What the coordinator does to the world (the DDS shell implements it; tests record it).
class CoordinatorIo {
 public:
  virtual ~CoordinatorIo() = default;
  virtual void send_control(const ControlOut& c) = 0;
  virtual void send_reset(const ResetOut& r) = 0;
  virtual void send_learner_command(const LearnerCommandOut& c) = 0;
  virtual void episode_recorded(const EpisodeRecord& r) = 0;
  virtual void evaluation_recorded(const EvaluationRecord& e) = 0;
  virtual void log(const std::string& line) = 0;
};

struct WorldStateIn {
  std::uint64_t episode_id = 0;
  std::uint32_t step = 0;
  std::int64_t stamp_ns = 0;
  hitting_task::RefereeInput referee;
};
struct SafetyIn {
  enum class Mode { kIdle, kEpisode, kHoming, kFault } mode = Mode::kIdle;
  std::uint64_t episode_id = 0;
  double max_constraint = -1e9;        ///< the service's largest value of the episode
  std::vector<double> values;          ///< the 21 rows now
  bool homed = false;
  std::string fault_reason;
};
struct ResetIn {
  enum class Phase { kIdle, kBusy, kDone, kFault } phase = Phase::kIdle;
  std::uint64_t request_id = 0;
  std::string fault_reason;
  bool waiting_for_operator = false;
  std::string operator_reason;
  bool have_puck = false;              ///< the sequencer's last estimate of the puck (verified at DONE)
  double puck_x = 0, puck_y = 0;
  double puck_vx = 0, puck_vy = 0;     ///< its estimated velocity with puck_x, puck_y [m/s]
  // Figures of this request (the row's reset_* columns).
  std::uint32_t attempts = 0;          ///< pick-and-place commands (from 0 again after a clear)
  double elapsed_s = 0;                ///< plant time since the sequencer accepted it, frozen at DONE [s]
  std::uint32_t operator_calls = 0;    ///< times it waited for the operator (the puck unreachable)
  std::uint32_t faults = 0;            ///< faults latched during it (each needs a clear)
  bool off_target = false;             ///< DONE with the puck where it is, outside the tolerance
};
struct LearnerIn {
  enum class State { kStarting, kReady, kActing, kUpdating, kFault } state = State::kStarting;
  std::uint64_t episode_id = 0, last_stored = 0, last_updated = 0;
  int value_batches_done = 0;
  std::uint64_t transitions = 0, critic_steps = 0, actor_steps = 0;
  double alpha = 0, target_entropy = 0, critic_loss = 0, last_return = 0;
  std::string detail;
};
struct TruthIn {
  std::int64_t stamp_ns = 0;
  bool goal_opponent = false;          ///< the simulator's referee: the puck in the opponent's goal
  double puck_x = 0, puck_y = 0, puck_vx = 0, puck_vy = 0;  ///< the simulator's puck [m, m/s]
  bool puck_on_table = true;
  std::string event = "none";          ///< the simulator's referee event, for the trace
};

class Coordinator {
 public:
  /// Loads the folder's state and episodes.csv (throws on a state of another campaign).
  Coordinator(CampaignConfig config, RunFolder folder, CoordinatorIo& io);

  void on_world_state(const WorldStateIn& w, std::int64_t wall_ns);
  void on_action(std::uint64_t episode_id, std::uint32_t step);
  void on_safety(const SafetyIn& s, std::int64_t wall_ns);
  void on_reset(const ResetIn& r, std::int64_t wall_ns);
  void on_learner(const LearnerIn& l, std::int64_t wall_ns);
  void on_truth(const TruthIn& t);
  /// EPISODE_CLEAR_FAULT from the operator: a paused campaign goes on.
  void on_operator_clear(std::int64_t wall_ns);
  /// Timeouts and progress; call every few milliseconds.
  void tick(std::int64_t wall_ns);

  bool done() const { return stage_ == Stage::kDone; }
  bool paused() const { return paused_; }
  Progress progress() const;
  const CampaignState& state() const { return state_; }
  const std::vector<PlanStep>& plan() const { return plan_; }
  /// Episodes of the campaign whose referee verdict disagreed with the ground truth (each one's
  /// trace is in RUN/referee/).
  std::uint64_t referee_disagreements() const { return state_.referee_disagreements; }

 private:
  enum class Stage { kStartup, kValue, kReset, kWaitLearner, kRunning, kStopped, kDone };
  bool locate();                               // plan_pos_ at the first step not done; false: none
  void advance(std::int64_t wall_ns);          // to the next plan step from state_
  void enter_reset(std::int64_t wall_ns, bool new_episode);
  void send_reset_request(std::int64_t wall_ns);
  void start_episode(std::int64_t wall_ns);
  void stop_episode(std::uint32_t final_step, hitting_task::Termination why, std::int64_t wall_ns);
  void abort_episode(const std::string& why, std::int64_t wall_ns);
  void try_record(std::int64_t wall_ns);
  void pause(const std::string& why);
  void save();
  const PlanStep& current() const { return plan_[static_cast<std::size_t>(plan_pos_)]; }
  bool learner_caught_up(std::int64_t wall_ns) const;
  void fill_truth(RefereeTraceRow& row) const;
  void start_reset_tally();                    // a reset begins: its figures from 0
  void tally_reset(const ResetIn& r);          // a status of one of its requests

  CampaignConfig config_;
  RunFolder folder_;
  CoordinatorIo& io_;
  std::vector<PlanStep> plan_;
  int episodes_total_ = 0;
  CampaignState state_;
  Stage stage_ = Stage::kStartup;
  int plan_pos_ = 0;
  bool paused_ = false;
  bool paused_by_reset_ = false;         // a reset fault: the (simulated) operator may clear it
  bool paused_by_aborts_ = false;        // max_attempts aborts: the reset runs, no START until cleared
  int abort_clears_in_a_row_ = 0;        // the simulated operator's clears of those since an episode
  std::int64_t pause_wall_ns_ = 0;
  std::int64_t clear_sent_wall_ns_ = -1'000'000'000'000;  // the last EPISODE_CLEAR_FAULT sent [wall ns]
  int operator_clears_in_a_row_ = 0;
  std::string pause_reason_;

  // What the inputs said last.
  std::optional<LearnerIn> learner_;
  std::int64_t learner_wall_ns_ = 0;
  std::optional<SafetyIn> safety_;
  std::optional<ResetIn> reset_;
  std::int64_t stage_wall_ns_ = 0;       // when the stage began
  std::int64_t last_tick_wall_ns_ = 0;
  std::int64_t reset_sent_wall_ns_ = 0;
  std::int64_t home_sent_wall_ns_ = 0;
  std::int64_t value_sent_wall_ns_ = 0;
  std::uint64_t learner_command_id_ = 0;
  std::uint64_t last_stored_needed_ = 0; // the newest completed non-evaluation episode id

  // The running episode.
  hitting_task::EstimatedReferee referee_;
  EpisodeRecord record_;
  std::uint32_t last_world_step_ = 0, last_action_step_ = 0;
  double row_best_ = -1e9;
  bool have_reset_puck_ = false;         // where RESET_DONE saw the puck: the episode's recorded start
  double reset_puck_x_ = 0, reset_puck_y_ = 0;               // the largest row value seen in a status of the episode

  // The figures of the reset in progress, over its requests (a request sent again starts the
  // sequencer's figures again): the earlier requests' sums and the newest request's figures.
  struct ResetTally {
    double sim_s = 0;
    int attempts = 0, operator_calls = 0, calls_not_seen = 0, calls_out_of_reach = 0, faults = 0;
    void add(const ResetTally& o) {
      sim_s += o.sim_s;
      attempts += o.attempts;
      operator_calls += o.operator_calls;
      calls_not_seen += o.calls_not_seen;
      calls_out_of_reach += o.calls_out_of_reach;
      faults += o.faults;
    }
  };
  std::uint64_t reset_first_request_ = 0;  // the reset's first request id
  std::uint64_t tally_request_ = 0;        // the request tally_ is of (the newest seen)
  ResetTally tally_earlier_, tally_;
  int tally_attempts_cleared_ = 0;         // the newest request's attempts before its clears
  int tally_attempts_last_ = 0;
  int reset_fault_pauses_ = 0;             // pauses for a reset fault during the reset
  // At RESET_DONE: the reset's figures, for the episode's row.
  bool have_reset_figures_ = false;
  ResetTally reset_done_;
  int reset_done_pauses_ = 0;
  bool reset_off_target_ = false;
  double reset_puck_speed_ = 0;
  std::int64_t last_world_wall_ns_ = 0, first_stamp_ns_ = -1, last_stamp_ns_ = -1, stop_stamp_ns_ = -1;
  std::int64_t truth_stamp_ns_ = -1;
  // The running episode's referee trace (written when the verdict and the ground truth disagree).
  std::vector<RefereeTraceRow> trace_;
  TruthIn last_truth_;
  bool have_truth_sample_ = false;
  std::int64_t last_truth_row_ns_ = -1;
  bool truth_seen_ = false, truth_goal_ = false, truth_clear_seen_ = false;
  std::int64_t truth_goal_stamp_ns_ = -1;  ///< the plant's first goal of the episode [plant ns]
  std::int64_t final_stamp_ns_ = -1;       ///< the stamp of the episode's last world state [plant ns]

  // Figures of the completed episodes.
  std::vector<EpisodeRecord> finetune_recent_;
  std::vector<EpisodeRecord> eval_block_;
  int evaluations_ = 0;
  double last_eval_success_ = -1;
  int episodes_done_ = 0;
};

}  // namespace airhockey::campaign
