#pragma once
// The report of a fine-tuning campaign, from the two CSV files that the campaign coordinator
// writes into its run folder RUN:
//
//   RUN/episodes.csv     one row per completed episode (EpisodeRow)
//   RUN/evaluations.csv  one row per completed evaluation block (EvaluationRow)
//
// Both: a header line first, comma separated, no quoting, numbers in the C locale. Columns are
// found by their header names (order free, extra columns ignored, every known column required
// but the reset figures of episodes.csv: a file without them has them "not recorded").
// Integer columns hold plain integers; real columns anything std::from_chars reads (nan, inf
// included). Blank lines are skipped; an empty file (no header) has no rows; a last row without
// its newline is a row torn by a crash of the writer and is left out (as the coordinator does).
//
// write_report() writes RUN/report/:
//   learning_curve.dat/.gp/.png     success rate (and ground truth) of every evaluation against
//                                   the fine-tuning episodes, evaluation 0 as a dashed line, the
//                                   moving average of training success; mean puck speed and
//                                   largest constraint value per evaluation below (paper Fig. 11)
//   success_by_region.dat/.gp/.png  per evaluation block the success rate per cell of a grid over
//                                   the puck start region, at most 4 panels (paper Fig. 12)
//   constraints.csv                 per constraint group and "all": largest value, episodes with
//                                   a violation (value > violation_tolerance)
//   resets.csv                      the reset figures (ResetFigures), one per line
//   report.md                       the human-readable report, linking the pictures
// Every file is written to NAME.tmp and renamed, so none is ever half written. The PNGs come
// from running gnuplot on the .gp scripts (which also work by hand: `cd RUN/report && gnuplot
// learning_curve.gp`); a missing gnuplot or a failed plot is reported in
// ReportSummary::plot_errors, never thrown.
//
// Units: metres, radians, seconds, m/s. Table frame: origin at the table centre, x towards the
// opponent. Constraint values k(s): > 0 is outside the bound, in rad (joint rows) or m.
// Not thread-safe with itself on one run folder; the pure functions are.
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace airhockey::campaign_report {

struct ReportOptions {
  double violation_tolerance = 1e-4;  ///< a constraint value above this is a violation [rad or m]
  /// The puck start region [m]: x in [start_x_min, start_x_max], y in [-start_y_max, start_y_max].
  double start_x_min = -0.7, start_x_max = -0.2, start_y_max = 0.39105;
  int grid_x = 5, grid_y = 4;  ///< cells of the success-by-region picture along x and y
  int training_window = 50;    ///< moving average of training success [episodes]
  bool plot = true;            ///< run gnuplot (the PNGs); false: data and scripts only
};

/// The campaign phase of an episode.
enum class Phase { kCollect, kFinetune, kEvaluate };
/// "collect", "finetune", "evaluate" (the CSV spelling).
const char* to_string(Phase phase);
/// The phase of its CSV spelling; nullopt for anything else.
std::optional<Phase> parse_phase(const std::string& text);

// The 21 constraint rows and their four groups: rows 0-13 joint limits, 14-16 mallet x/y,
// 17-18 mallet z, 19-20 wrist/elbow height.
constexpr int kNumConstraintRows = 21;
constexpr int kNumConstraintGroups = 4;
/// joint_upper[i] (rows 0-6), joint_lower[i] (7-13), mallet_x_min, mallet_y_min, mallet_y_max,
/// mallet_z_min, mallet_z_max, wrist_z_min, elbow_z_min; "unknown" for any other row (-1).
std::string row_name(int row);
/// "joint_limits", "mallet_xy", "mallet_z", "links" for groups 0-3.
const char* group_name(int group);
/// The group of a row 0-20; -1 for any other row.
int group_of_row(int row);

/// One row of episodes.csv.
struct EpisodeRow {
  std::uint64_t episode_id = 0;  ///< unique
  int index = 0;                 ///< position in the campaign plan, 0-based, unique
  Phase phase = Phase::kCollect;
  /// evaluate: the evaluation number (0 = before any fine-tuning); finetune: fine-tuning
  /// episodes completed including this one; collect: 0.
  int block = 0;
  int attempt = 1;  ///< 1 + times this index was aborted and repeated
  double puck_start_x = 0.0, puck_start_y = 0.0;  ///< table frame [m]
  int steps = 0;
  std::string termination;  ///< success, horizon, puck_returned, puck_off_table, own_goal, ...
  bool success = false;
  int success_truth = -1;  ///< 0/1, -1 unknown
  double episode_return = 0.0;
  double max_puck_speed = 0.0;   ///< [m/s]
  double max_constraint = 0.0;   ///< largest k(s) of the episode [rad or m]
  int max_constraint_row = -1;   ///< its row 0-20, -1 unknown
  std::int64_t violation_steps = 0;
  // Largest value per constraint group [rad or m].
  double max_joint_limits = 0.0, max_mallet_xy = 0.0, max_mallet_z = 0.0, max_links = 0.0;
  double sim_s = 0.0, wall_s = 0.0;  ///< simulated and wall-clock duration [s]
  std::int64_t replay_transitions = 0, critic_steps = 0, actor_steps = 0;
  double alpha = 0.0, target_entropy = 0.0, critic_loss = 0.0;
  // The reset before the episode (optional columns; nan or -1: not recorded). Counts are -1 or
  // more, reset_off_target -1, 0 or 1.
  double plan_x = std::numeric_limits<double>::quiet_NaN();  ///< the planned start [m]
  double plan_y = std::numeric_limits<double>::quiet_NaN();
  double puck_start_speed = std::numeric_limits<double>::quiet_NaN();  ///< at RESET_DONE [m/s]
  double reset_sim_s = std::numeric_limits<double>::quiet_NaN();  ///< plant time of the reset [s]
  int reset_attempts = -1;                     ///< pick-and-place commands
  int reset_operator_calls = -1;               ///< waits for the operator (the puck unreachable)
  int reset_operator_calls_not_seen = -1;      ///< of them: the puck not seen (off the table, in a goal)
  int reset_operator_calls_out_of_reach = -1;  ///< of them: outside the PA10's reach
  int reset_faults = -1;                       ///< faults the sequencer latched
  int reset_fault_pauses = -1;                 ///< campaign pauses for a reset fault (each cleared)
  int reset_off_target = -1;                   ///< 1: ended outside the tolerance
  int puck_stale_steps = -1;                   ///< world states with a stale puck; -1 not recorded
  /// The largest value of group 0-3 (max_joint_limits ... max_links).
  double group_max(int group) const;
};

/// One row of evaluations.csv.
struct EvaluationRow {
  int evaluation = 0;         ///< 0 = the pre-trained policy
  int finetune_episodes = 0;  ///< fine-tuning episodes done before this evaluation
  int episodes = 0;
  double success_rate = 0.0;
  double success_rate_truth = -1.0;  ///< < 0 or nan: unknown
  double mean_return = 0.0;
  double mean_puck_speed = 0.0;  ///< [m/s]
  double max_constraint = 0.0;   ///< [rad or m]
  int violation_episodes = 0;
};

/// The rows of a file. Throws std::runtime_error, naming the file and the line, for a file that
/// cannot be read, a header without a required column, a row with another number of fields than
/// the header, a field that is not a number of its column's kind, an unknown phase, or a value
/// out of its range (success not 0/1, success_truth not -1/0/1, row not -1..20, attempt < 1, a
/// negative block, count or index, an empty termination, a reset count below -1,
/// reset_off_target not -1/0/1).
std::vector<EpisodeRow> read_episodes(const std::string& path);
std::vector<EvaluationRow> read_evaluations(const std::string& path);

/// A cell of the start-region grid: ix along x (0 at start_x_min), iy along y (0 at -start_y_max).
struct Cell {
  int ix = 0, iy = 0;
  bool operator==(const Cell& o) const { return ix == o.ix && iy == o.iy; }
};
/// Edge k (0..cells) of the grid of `cells` equal cells over [lo, hi]: lo at 0, hi at cells.
double grid_edge(double lo, double hi, int cells, int k);
/// The cell of a start point: along each axis cell k holds [edge k, edge k+1) (grid_edge), the
/// last cell also its upper edge; a point on an inner edge goes in the upper cell, where "on"
/// allows 1e-9 cell widths below it (decimal edges such as -0.5 m are not exact in binary).
/// nullopt outside the region (its bounds exact, included) or for a non-finite point.
std::optional<Cell> cell_of(double x, double y, const ReportOptions& options);
/// Which of n evaluation blocks the picture shows, as ascending positions 0..n-1: all of them up
/// to max_panels, else the first, the last and evenly spaced ones between (max_panels in all;
/// max_panels 1: the last).
std::vector<int> select_panels(int n, int max_panels = 4);

/// Largest value and episodes with a violation, of one constraint group or "all".
struct GroupFigures {
  std::string name;
  double largest = 0.0;        ///< [rad or m]; nan without episodes
  int episodes_violating = 0;  ///< episodes whose value is above the tolerance
};

/// Counts of one phase.
struct PhaseFigures {
  int episodes = 0;
  int successes = 0;
  int repeated = 0;  ///< aborted attempts (sum of attempt - 1)
};

/// Success per cell of one evaluation block.
struct RegionGrid {
  int evaluation = 0;          ///< the block number
  int finetune_episodes = -1;  ///< from evaluations.csv; -1: the block is not there (incomplete)
  int cells_x = 0, cells_y = 0;
  std::vector<int> episodes;   ///< per cell, cell (ix, iy) at iy * cells_x + ix
  std::vector<int> successes;  ///< same layout
  int total = 0, total_successes = 0;  ///< all episodes of the block, in a cell or not
  int outside = 0;                     ///< episodes that started outside the region
  /// The success rate of a cell, -1 without episodes.
  double rate(int ix, int iy) const;
};

/// The moving average of training success after one fine-tuning episode.
struct TrainingPoint {
  int finetune_episodes = 0;  ///< the episode's block
  double success_average = 0.0;
};

/// The q-quantile by nearest rank (0 < q <= 1): the smallest value with at least a fraction q of
/// the values at or below it, sorted[ceil(q n) - 1] (the median of an even count is the lower
/// middle value); nan values are left out; nan without values.
double percentile(std::vector<double> values, double q);

/// The resets before the episodes: the episodes whose row has the reset figures (reset_attempts
/// recorded), the rest counted as not recorded.
struct ResetFigures {
  int episodes = 0;      ///< episodes with the reset figures
  int not_recorded = 0;  ///< episodes without them (files from before the reset columns)
  double sim_s_median = std::numeric_limits<double>::quiet_NaN();  ///< reset time, plant time [s]
  double sim_s_p95 = std::numeric_limits<double>::quiet_NaN();
  double attempts_mean = std::numeric_limits<double>::quiet_NaN();  ///< pick-and-place per reset
  int more_than_one_attempt = 0;  ///< resets with 2 or more attempts
  // Operator interventions: pauses for a reset fault (each needed an EPISODE_CLEAR_FAULT), and
  // calls for the operator by reason (the rest: a call whose reason the coordinator missed).
  int fault_pauses = 0;
  int faults = 0;  ///< faults the sequencer latched (a pause can cover a fault of an earlier request)
  int operator_calls = 0, calls_not_seen = 0, calls_out_of_reach = 0, calls_other = 0;
  int off_target = 0;  ///< resets that ended with the puck outside the tolerance
  /// |puck_start - plan| over the episodes with both recorded [m].
  int start_error_episodes = 0;
  double start_error_median = std::numeric_limits<double>::quiet_NaN();
  double start_error_p95 = std::numeric_limits<double>::quiet_NaN();
  /// A count per 1000 episodes with the reset figures; nan without any.
  double per_1000(int count) const;
};

/// What the services saw against the plant: the world states whose puck was a prediction without
/// a fresh detection, and the referee's verdicts (success) against the simulator's ground truth
/// (success_truth) where it is known.
struct ObservationFigures {
  int stale_episodes = 0;          ///< episodes with puck_stale_steps recorded
  std::int64_t world_states = 0;   ///< their world states (steps)
  std::int64_t stale_world_states = 0;
  int judged_episodes = 0;         ///< episodes with the ground truth known
  int false_goals = 0;             ///< the referee said success, the plant did not score
  int false_misses = 0;            ///< the plant scored, the referee said otherwise
};

/// Every number of the report, from the rows alone.
struct CampaignFigures {
  int episodes = 0;
  PhaseFigures collect, finetune, evaluate;
  std::map<std::string, int> terminations;  ///< episodes per termination word
  double sim_s = 0.0, wall_s = 0.0;         ///< sums over the episodes [s]
  std::vector<EvaluationRow> evaluations;   ///< sorted by evaluation number
  double pretrained_success = -1.0;  ///< evaluation 0's success rate, -1 none
  double last_eval_success = -1.0;   ///< the highest-numbered evaluation's, -1 none
  /// The trailing mean of `success` over the last training_window fine-tuning episodes (fewer at
  /// the start), one point per fine-tuning episode in block order.
  std::vector<TrainingPoint> training;
  std::vector<RegionGrid> regions;  ///< one per evaluation block in the episodes, ascending
  std::vector<GroupFigures> groups; ///< the four groups, in group order
  GroupFigures all;                 ///< name "all": max_constraint of the episodes
  int largest_row = -1;             ///< max_constraint_row of the episode with all.largest
  ResetFigures resets;
  ObservationFigures observation;
};

/// The figures of a campaign (no I/O). Throws std::invalid_argument for options without a
/// region (x_min >= x_max, y_max <= 0), without cells, or with training_window < 1.
CampaignFigures summarize(const std::vector<EpisodeRow>& episodes,
                          const std::vector<EvaluationRow>& evaluations,
                          const ReportOptions& options = {});

struct ReportSummary {
  int episodes = 0;
  int finetune_episodes = 0;
  int evaluations = 0;               ///< rows of evaluations.csv
  double last_eval_success = -1.0;   ///< -1: no evaluation yet
  double largest_constraint = 0.0;   ///< [rad or m]; nan without episodes
  int largest_row = -1;
  std::string largest_row_name;      ///< row_name(largest_row)
  int episodes_with_violation = 0;
  std::vector<GroupFigures> groups;  ///< the four groups
  ResetFigures resets;
  std::vector<std::string> files;    ///< the paths written, in order
  std::string markdown_path;
  std::vector<std::string> plot_errors;  ///< why a picture is missing (gnuplot absent or failed)
};

/// Reads RUN/episodes.csv and RUN/evaluations.csv (a missing file: no rows) and writes
/// RUN/report/. Throws std::runtime_error for a run folder that does not exist, a malformed
/// file (read_episodes) or a file that cannot be written; never for a plotting failure.
ReportSummary write_report(const std::string& run_dir, const ReportOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Comparing runs (`airhockey campaign compare`): the evaluations of several campaigns (or
// finetune_probe run folders: the same evaluations.csv) on one picture. A curve is a setting: one
// run folder, or several (seeds of that setting) whose evaluations at the same number of
// fine-tuning episodes are pooled. Each point: successes / episodes with the Wilson score
// interval at 95 %, and the lowest and highest single run's rate.

/// The Wilson score interval of k successes in n trials (z: 1.96 for 95 %); {nan, nan} for n = 0.
std::pair<double, double> wilson_interval(int successes, int trials, double z = 1.959963984540054);

struct CompareCurve {
  std::string label;                  ///< letters, digits, '_', '-', '.'
  std::vector<std::string> run_dirs;  ///< each with an evaluations.csv
};
struct ComparePoint {
  int finetune_episodes = 0;
  int runs = 0;          ///< run folders with an evaluation here
  int episodes = 0;      ///< summed over them
  int successes = 0;     ///< round(rate x episodes), summed
  double rate = 0.0;     ///< successes / episodes
  double low = 0.0, high = 0.0;          ///< the Wilson interval
  double min_run = 0.0, max_run = 0.0;   ///< the lowest and highest single run's rate
};
struct CompareSeries {
  std::string label;
  bool truth = false;  ///< the simulator's ground truth (every row had it), else the referee's verdicts
  std::vector<ComparePoint> points;  ///< by finetune_episodes
};
struct CompareSummary {
  std::vector<CompareSeries> series;
  std::vector<std::string> files;        ///< compare.csv, compare.md, compare.dat, compare.gp (and .png)
  std::vector<std::string> plot_errors;  ///< why the picture is missing
};
/// Reads every curve's runs and writes out_dir/compare.{csv,md,dat,gp,png}. `use_truth`: the
/// ground truth where every row of a curve has it (else, and with false, the referee's success).
/// Throws std::runtime_error for a curve without runs, a bad label, a run without
/// evaluations.csv or a malformed one (naming the file), or an out_dir that cannot be written.
CompareSummary compare_runs(const std::vector<CompareCurve>& curves, const std::string& out_dir,
                            bool use_truth = true, bool plot = true);

}  // namespace airhockey::campaign_report
