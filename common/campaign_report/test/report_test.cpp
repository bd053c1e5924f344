// The campaign report over synthetic campaigns written into temporary run folders: the CSV
// readers (values, column order, malformed rows with file and line), the grid cells (edges
// included), the figures (phases, success per cell, moving average, constraints with the
// tolerance), and the report folder (files, no leftovers, PNGs when gnuplot is here).
#include <gtest/gtest.h>

#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "campaign_report/report.hpp"

namespace airhockey::campaign_report {
namespace {

namespace fs = std::filesystem;

const char* const kEpisodesHeader =
    "episode_id,index,phase,block,attempt,puck_start_x,puck_start_y,steps,termination,success,"
    "success_truth,episode_return,max_puck_speed,max_constraint,max_constraint_row,violation_steps,"
    "max_joint_limits,max_mallet_xy,max_mallet_z,max_links,sim_s,wall_s,replay_transitions,"
    "critic_steps,actor_steps,alpha,target_entropy,critic_loss";
const char* const kEvaluationsHeader =
    "evaluation,finetune_episodes,episodes,success_rate,success_rate_truth,mean_return,"
    "mean_puck_speed,max_constraint,violation_episodes";

// A temporary folder (mkdtemp), removed with its contents.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "campaign_report_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  std::string str() const { return path_.string(); }

 private:
  fs::path path_;
};

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string real(double v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}

// One CSV line of an episode, in the header's column order.
std::string line_of(const EpisodeRow& e) {
  std::ostringstream s;
  s << e.episode_id << ',' << e.index << ',' << to_string(e.phase) << ',' << e.block << ','
    << e.attempt << ',' << real(e.puck_start_x) << ',' << real(e.puck_start_y) << ',' << e.steps
    << ',' << e.termination << ',' << (e.success ? 1 : 0) << ',' << e.success_truth << ','
    << real(e.episode_return) << ',' << real(e.max_puck_speed) << ',' << real(e.max_constraint)
    << ',' << e.max_constraint_row << ',' << e.violation_steps << ',' << real(e.max_joint_limits)
    << ',' << real(e.max_mallet_xy) << ',' << real(e.max_mallet_z) << ',' << real(e.max_links)
    << ',' << real(e.sim_s) << ',' << real(e.wall_s) << ',' << e.replay_transitions << ','
    << e.critic_steps << ',' << e.actor_steps << ',' << real(e.alpha) << ','
    << real(e.target_entropy) << ',' << real(e.critic_loss);
  return s.str();
}

// The reset columns (after the others in the coordinator's files).
const char* const kResetColumns =
    ",plan_x,plan_y,puck_start_speed,reset_sim_s,reset_attempts,reset_operator_calls,"
    "reset_operator_calls_not_seen,reset_operator_calls_out_of_reach,reset_faults,"
    "reset_fault_pauses,reset_off_target";
std::string line_with_reset(const EpisodeRow& e) {
  std::ostringstream s;
  s << line_of(e) << ',' << real(e.plan_x) << ',' << real(e.plan_y) << ','
    << real(e.puck_start_speed) << ',' << real(e.reset_sim_s) << ',' << e.reset_attempts << ','
    << e.reset_operator_calls << ',' << e.reset_operator_calls_not_seen << ','
    << e.reset_operator_calls_out_of_reach << ',' << e.reset_faults << ','
    << e.reset_fault_pauses << ',' << e.reset_off_target;
  return s.str();
}
std::string csv_with_reset(const std::vector<EpisodeRow>& rows) {
  std::string text = std::string(kEpisodesHeader) + kResetColumns + "\n";
  for (const EpisodeRow& e : rows) text += line_with_reset(e) + "\n";
  return text;
}

std::string line_of(const EvaluationRow& e) {
  std::ostringstream s;
  s << e.evaluation << ',' << e.finetune_episodes << ',' << e.episodes << ','
    << real(e.success_rate) << ',' << real(e.success_rate_truth) << ',' << real(e.mean_return)
    << ',' << real(e.mean_puck_speed) << ',' << real(e.max_constraint) << ','
    << e.violation_episodes;
  return s.str();
}

std::string csv_of(const std::vector<EpisodeRow>& rows) {
  std::string text = std::string(kEpisodesHeader) + "\n";
  for (const EpisodeRow& e : rows) text += line_of(e) + "\n";
  return text;
}
std::string csv_of(const std::vector<EvaluationRow>& rows) {
  std::string text = std::string(kEvaluationsHeader) + "\n";
  for (const EvaluationRow& e : rows) text += line_of(e) + "\n";
  return text;
}

// ---------------------------------------------------------------------------------------------
// A synthetic campaign with known outcomes.
//   collect: 3 episodes, 1 success, one repeated once.
//   finetune: blocks 1..6, success 1 0 1 1 0 0 (written out of order).
//   evaluate 0: corner (-0.7, -y_max) success and (-0.65, -0.3) failure -> cell (0,0) 1/2;
//     upper corner (-0.2, y_max) success -> cell (4,3) 1/1; the inner edge (-0.5, 0.0) failure ->
//     cell (2,2) 0/1; (-0.1, 0.0) success: outside the region.
//   evaluate 1: (-0.45, 0.1) twice, both successes -> cell (2,2) 2/2.
//   evaluate 2: one failure at (-0.3, -0.195525) -> cell (4,1); not in evaluations.csv.
// Constraints (tolerance 1e-4): every value -0.01 except
//   collect #0: joint_limits 1e-4 exactly (no violation), max 1e-4 at row 3;
//   finetune block 2: mallet_z 2e-4, max 2e-4 at row 17 (mallet_z_min);
//   evaluate 0 #1: links 3e-3 and mallet_xy 5e-4, max 3e-3 at row 20 (elbow_z_min);
//   finetune block 5: joint_limits 1.5e-4, max 1.5e-4 at row 8 (joint_lower[1]).
struct Campaign {
  std::vector<EpisodeRow> episodes;
  std::vector<EvaluationRow> evaluations;

  Campaign() {
    const auto add = [this](Phase phase, int block, double x, double y, bool success) -> EpisodeRow& {
      EpisodeRow e;
      e.episode_id = 1000 + episodes.size();
      e.index = static_cast<int>(episodes.size());
      e.phase = phase;
      e.block = block;
      e.puck_start_x = x;
      e.puck_start_y = y;
      e.steps = 150;
      e.termination = success ? "success" : "horizon";
      e.success = success;
      e.success_truth = success ? 1 : 0;
      e.episode_return = success ? 120.5 : -3.25;
      e.max_puck_speed = 1.2;
      e.max_constraint = -0.01;
      e.max_constraint_row = 15;
      e.max_joint_limits = e.max_mallet_xy = e.max_mallet_z = e.max_links = -0.01;
      e.sim_s = 3.0;
      e.wall_s = 4.5;
      e.replay_transitions = 150 * static_cast<std::int64_t>(episodes.size() + 1);
      e.alpha = 0.05;
      e.target_entropy = -7.0;
      e.critic_loss = 0.25;
      episodes.push_back(e);
      return episodes.back();
    };
    const double ym = 0.39105;

    EpisodeRow& c0 = add(Phase::kCollect, 0, -0.5, 0.0, true);
    c0.max_joint_limits = 1e-4;
    c0.max_constraint = 1e-4;
    c0.max_constraint_row = 3;
    c0.critic_loss = std::numeric_limits<double>::quiet_NaN();
    add(Phase::kCollect, 0, -0.4, 0.1, false).attempt = 2;
    add(Phase::kCollect, 0, -0.3, 0.2, false).termination = "puck_off_table";

    const bool train[] = {true, false, true, true, false, false};
    for (int b : {1, 3, 2, 4, 6, 5}) {
      EpisodeRow& e = add(Phase::kFinetune, b, -0.5, 0.0, train[b - 1]);
      e.critic_steps = e.actor_steps = 150 * b;
      if (b == 2) {
        e.max_mallet_z = 2e-4;
        e.max_constraint = 2e-4;
        e.max_constraint_row = 17;
      }
      if (b == 5) {
        e.max_joint_limits = 1.5e-4;
        e.max_constraint = 1.5e-4;
        e.max_constraint_row = 8;
      }
    }

    add(Phase::kEvaluate, 0, -0.7, -ym, true);
    EpisodeRow& v = add(Phase::kEvaluate, 0, -0.65, -0.3, false);
    v.max_links = 3e-3;
    v.max_mallet_xy = 5e-4;
    v.max_constraint = 3e-3;
    v.max_constraint_row = 20;
    add(Phase::kEvaluate, 0, -0.2, ym, true);
    add(Phase::kEvaluate, 0, -0.5, 0.0, false);
    add(Phase::kEvaluate, 0, -0.1, 0.0, true);
    add(Phase::kEvaluate, 1, -0.45, 0.1, true);
    add(Phase::kEvaluate, 1, -0.45, 0.1, true);
    add(Phase::kEvaluate, 2, -0.3, -0.195525, false);

    // Written last first: the report sorts by evaluation number.
    evaluations.push_back({1, 6, 2, 1.0, -1.0, 120.5, 1.1, -0.01, 0});
    evaluations.push_back({0, 0, 5, 0.6, 0.5, 70.0, 0.97, 3e-3, 1});
  }

  void write(const fs::path& run) const {
    write_file(run / "episodes.csv", csv_of(episodes));
    write_file(run / "evaluations.csv", csv_of(evaluations));
  }
};

bool is_png(const fs::path& path) {
  const std::string data = read_file(path);
  const std::string signature = "\x89PNG\r\n\x1a\n";
  return data.size() > 100 && data.compare(0, 8, signature) == 0;
}

bool have_gnuplot() { return std::system("gnuplot --version >/dev/null 2>&1") == 0; }

std::vector<std::string> leftovers(const fs::path& dir) {
  std::vector<std::string> found;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".tmp" || ext == ".log") found.push_back(entry.path().filename().string());
  }
  return found;
}

// ---------------------------------------------------------------------------------------------
// Names.

TEST(Names, RowsGroupsPhases) {
  EXPECT_EQ(row_name(0), "joint_upper[0]");
  EXPECT_EQ(row_name(6), "joint_upper[6]");
  EXPECT_EQ(row_name(7), "joint_lower[0]");
  EXPECT_EQ(row_name(13), "joint_lower[6]");
  EXPECT_EQ(row_name(14), "mallet_x_min");
  EXPECT_EQ(row_name(16), "mallet_y_max");
  EXPECT_EQ(row_name(17), "mallet_z_min");
  EXPECT_EQ(row_name(18), "mallet_z_max");
  EXPECT_EQ(row_name(19), "wrist_z_min");
  EXPECT_EQ(row_name(20), "elbow_z_min");
  EXPECT_EQ(row_name(-1), "unknown");
  EXPECT_EQ(row_name(21), "unknown");

  const int groups[kNumConstraintRows] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                          1, 1, 1, 2, 2, 3, 3};
  for (int r = 0; r < kNumConstraintRows; ++r) EXPECT_EQ(group_of_row(r), groups[r]) << r;
  EXPECT_EQ(group_of_row(-1), -1);
  EXPECT_EQ(group_of_row(21), -1);
  EXPECT_STREQ(group_name(0), "joint_limits");
  EXPECT_STREQ(group_name(1), "mallet_xy");
  EXPECT_STREQ(group_name(2), "mallet_z");
  EXPECT_STREQ(group_name(3), "links");

  for (Phase p : {Phase::kCollect, Phase::kFinetune, Phase::kEvaluate})
    EXPECT_EQ(parse_phase(to_string(p)), p);
  EXPECT_FALSE(parse_phase("train").has_value());
  EXPECT_FALSE(parse_phase("Collect").has_value());
}

// ---------------------------------------------------------------------------------------------
// The grid.

TEST(CellOf, CornersEdgesAndOutsideOfTheDefaultRegion) {
  const ReportOptions o;
  const double ym = o.start_y_max;
  const auto cell = [&o](double x, double y) { return cell_of(x, y, o); };

  // Corners: the upper edges go in the last cells.
  EXPECT_EQ(cell(-0.7, -ym), (Cell{0, 0}));
  EXPECT_EQ(cell(-0.2, ym), (Cell{4, 3}));
  EXPECT_EQ(cell(-0.2, -ym), (Cell{4, 0}));
  EXPECT_EQ(cell(-0.7, ym), (Cell{0, 3}));

  // Inner edges (decimal, as written): the upper cell; just below: the lower one.
  const double x_edges[] = {-0.6, -0.5, -0.4, -0.3};
  for (int k = 1; k <= 4; ++k) {
    EXPECT_EQ(cell(x_edges[k - 1], 0.1)->ix, k) << x_edges[k - 1];
    EXPECT_EQ(cell(x_edges[k - 1] - 1e-7, 0.1)->ix, k - 1) << x_edges[k - 1];
    // The computed edges (the picture's) agree.
    EXPECT_EQ(cell(grid_edge(-0.7, -0.2, 5, k), 0.1)->ix, k);
  }
  const double y_edges[] = {-0.195525, 0.0, 0.195525};
  for (int k = 1; k <= 3; ++k) {
    EXPECT_EQ(cell(-0.45, y_edges[k - 1])->iy, k) << y_edges[k - 1];
    EXPECT_EQ(cell(-0.45, y_edges[k - 1] - 1e-7)->iy, k - 1) << y_edges[k - 1];
    EXPECT_EQ(cell(-0.45, grid_edge(-ym, ym, 4, k))->iy, k);
  }
  // Within the slack (1e-9 cell widths, here 2e-10 m) below an edge: on it; beyond: below.
  EXPECT_EQ(cell(-0.45, -1e-12), (Cell{2, 2}));
  EXPECT_EQ(cell(-0.45, -1e-9), (Cell{2, 1}));
  EXPECT_EQ(cell(-0.65, -0.3), (Cell{0, 0}));

  // Outside, and non-finite.
  EXPECT_FALSE(cell(-0.7 - 1e-9, 0.0));
  EXPECT_FALSE(cell(-0.2 + 1e-9, 0.0));
  EXPECT_FALSE(cell(-0.45, ym + 1e-9));
  EXPECT_FALSE(cell(-0.45, -ym - 1e-9));
  EXPECT_FALSE(cell(-0.1, 0.0));
  EXPECT_FALSE(cell(std::nan(""), 0.0));
  EXPECT_FALSE(cell(-0.45, std::numeric_limits<double>::infinity()));
}

TEST(CellOf, OtherGridsAndEveryCellOnce) {
  ReportOptions o;
  o.start_x_min = 0.0;
  o.start_x_max = 1.0;
  o.start_y_max = 1.0;
  o.grid_x = 2;
  o.grid_y = 2;
  EXPECT_EQ(cell_of(0.5, 0.0, o), (Cell{1, 1}));
  EXPECT_EQ(cell_of(0.4999, -0.0001, o), (Cell{0, 0}));
  EXPECT_EQ(cell_of(1.0, 1.0, o), (Cell{1, 1}));
  o.grid_x = 1;
  o.grid_y = 1;
  EXPECT_EQ(cell_of(1.0, -1.0, o), (Cell{0, 0}));

  // Every cell centre of a 7 x 3 grid lands in its own cell.
  o = ReportOptions{};
  o.grid_x = 7;
  o.grid_y = 3;
  for (int ix = 0; ix < 7; ++ix)
    for (int iy = 0; iy < 3; ++iy) {
      const double x = 0.5 * (grid_edge(-0.7, -0.2, 7, ix) + grid_edge(-0.7, -0.2, 7, ix + 1));
      const double y = 0.5 * (grid_edge(-o.start_y_max, o.start_y_max, 3, iy) +
                              grid_edge(-o.start_y_max, o.start_y_max, 3, iy + 1));
      EXPECT_EQ(cell_of(x, y, o), (Cell{ix, iy}));
    }
  EXPECT_EQ(grid_edge(-0.7, -0.2, 7, 0), -0.7);
  EXPECT_EQ(grid_edge(-0.7, -0.2, 7, 7), -0.2);
}

TEST(SelectPanels, FirstLastAndEvenlySpaced) {
  EXPECT_EQ(select_panels(0), std::vector<int>{});
  EXPECT_EQ(select_panels(1), (std::vector<int>{0}));
  EXPECT_EQ(select_panels(3), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(select_panels(4), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(select_panels(5), (std::vector<int>{0, 1, 3, 4}));
  EXPECT_EQ(select_panels(7), (std::vector<int>{0, 2, 4, 6}));
  EXPECT_EQ(select_panels(10), (std::vector<int>{0, 3, 6, 9}));
  EXPECT_EQ(select_panels(5, 2), (std::vector<int>{0, 4}));
  EXPECT_EQ(select_panels(5, 1), (std::vector<int>{4}));
}

// ---------------------------------------------------------------------------------------------
// Reading.

TEST(Read, EpisodesAndEvaluationsRoundTrip) {
  TempDir dir;
  const Campaign c;
  c.write(dir.path());
  const auto episodes = read_episodes((dir.path() / "episodes.csv").string());
  ASSERT_EQ(episodes.size(), c.episodes.size());
  for (std::size_t i = 0; i < episodes.size(); ++i) {
    const EpisodeRow &a = episodes[i], &b = c.episodes[i];
    EXPECT_EQ(a.episode_id, b.episode_id);
    EXPECT_EQ(a.index, b.index);
    EXPECT_EQ(a.phase, b.phase);
    EXPECT_EQ(a.block, b.block);
    EXPECT_EQ(a.attempt, b.attempt);
    EXPECT_EQ(a.puck_start_x, b.puck_start_x);
    EXPECT_EQ(a.puck_start_y, b.puck_start_y);
    EXPECT_EQ(a.termination, b.termination);
    EXPECT_EQ(a.success, b.success);
    EXPECT_EQ(a.success_truth, b.success_truth);
    EXPECT_EQ(a.max_constraint, b.max_constraint);
    EXPECT_EQ(a.max_constraint_row, b.max_constraint_row);
    for (int k = 0; k < kNumConstraintGroups; ++k) EXPECT_EQ(a.group_max(k), b.group_max(k));
    EXPECT_EQ(a.replay_transitions, b.replay_transitions);
    EXPECT_EQ(a.critic_steps, b.critic_steps);
    if (std::isnan(b.critic_loss))
      EXPECT_TRUE(std::isnan(a.critic_loss));
    else
      EXPECT_EQ(a.critic_loss, b.critic_loss);
  }
  const auto evaluations = read_evaluations((dir.path() / "evaluations.csv").string());
  ASSERT_EQ(evaluations.size(), 2u);
  EXPECT_EQ(evaluations[0].evaluation, 1);
  EXPECT_EQ(evaluations[0].finetune_episodes, 6);
  EXPECT_EQ(evaluations[0].success_rate, 1.0);
  EXPECT_EQ(evaluations[1].success_rate_truth, 0.5);
  EXPECT_EQ(evaluations[1].max_constraint, 3e-3);
  EXPECT_EQ(evaluations[1].violation_episodes, 1);
}

TEST(Read, ColumnsByNameBlankLinesAndCrLf) {
  TempDir dir;
  const fs::path path = dir.path() / "evaluations.csv";
  write_file(path,
             "extra,violation_episodes,max_constraint,mean_puck_speed,mean_return,success_rate_truth,"
             "success_rate,episodes,finetune_episodes,evaluation\r\n"
             "\r\n"
             "x,3,-0.002,0.9,55.5,nan,0.25,40,500,1\r\n");
  const auto rows = read_evaluations(path.string());
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].evaluation, 1);
  EXPECT_EQ(rows[0].finetune_episodes, 500);
  EXPECT_EQ(rows[0].episodes, 40);
  EXPECT_EQ(rows[0].success_rate, 0.25);
  EXPECT_TRUE(std::isnan(rows[0].success_rate_truth));
  EXPECT_EQ(rows[0].max_constraint, -0.002);
  EXPECT_EQ(rows[0].violation_episodes, 3);

  // A last row without its newline (torn by a crash): left out, even malformed.
  write_file(path, std::string(kEvaluationsHeader) + "\n0,0,100,0.12,0.1,5,0.97,0.001,0\n1,50");
  ASSERT_EQ(read_evaluations(path.string()).size(), 1u);
  write_file(path, std::string(kEvaluationsHeader) + "\n0,0,100,0.12,0.1,5,0.97,0.001,0");
  EXPECT_TRUE(read_evaluations(path.string()).empty());

  // Header only (with or without its newline), and an empty file: no rows.
  write_file(path, kEvaluationsHeader);
  EXPECT_TRUE(read_evaluations(path.string()).empty());
  write_file(path, std::string(kEvaluationsHeader) + "\n");
  EXPECT_TRUE(read_evaluations(path.string()).empty());
  write_file(path, "");
  EXPECT_TRUE(read_evaluations(path.string()).empty());
}

// The message of the error that reading `text` as episodes.csv throws ("" if none).
std::string episodes_error(const TempDir& dir, const std::string& text) {
  const fs::path path = dir.path() / "episodes.csv";
  write_file(path, text);
  try {
    read_episodes(path.string());
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(Read, MalformedRowsNameFileAndLine) {
  TempDir dir;
  const std::string path = (dir.path() / "episodes.csv").string();
  const Campaign c;
  const std::string head = std::string(kEpisodesHeader) + "\n" + line_of(c.episodes[0]) + "\n";
  const std::string good = line_of(c.episodes[1]);
  // Replaces field `k` (0-based) of the good line.
  const auto with_field = [&good](int k, const std::string& value) {
    std::vector<std::string> f;
    std::stringstream s(good);
    std::string item;
    while (std::getline(s, item, ',')) f.push_back(item);
    f[static_cast<std::size_t>(k)] = value;
    std::string line;
    for (std::size_t i = 0; i < f.size(); ++i) line += (i ? "," : "") + f[i];
    return line;
  };
  ASSERT_EQ(episodes_error(dir, head + good + "\n"), "");

  struct Case {
    std::string row, says;
  };
  const std::vector<Case> cases = {
      {good.substr(0, good.rfind(',')), "27 fields, the header has 28"},  // a column short
      {good + ",1", "29 fields"},                                         // a column more
      {with_field(7, "abc"), "column steps: not an integer: 'abc'"},
      {with_field(7, "12.5"), "column steps: not an integer"},
      {with_field(5, "-0.5x"), "column puck_start_x: not a number: '-0.5x'"},
      {with_field(5, ""), "column puck_start_x: not a number"},
      {with_field(0, "-3"), "column episode_id: not an unsigned integer"},
      {with_field(2, "train"), "column phase: unknown phase 'train'"},
      {with_field(9, "2"), "column success: 2 is outside [0, 1]"},
      {with_field(10, "-2"), "column success_truth"},
      {with_field(14, "21"), "column max_constraint_row"},
      {with_field(4, "0"), "column attempt"},
      {with_field(8, ""), "column termination: empty"},
  };
  for (const Case& k : cases) {
    // The bad row is line 4 (a blank line 3 counts).
    const std::string what = episodes_error(dir, head + "\n" + k.row + "\n" + good + "\n");
    EXPECT_NE(what.find(path + " line 4: "), std::string::npos) << what;
    EXPECT_NE(what.find(k.says), std::string::npos) << what;
  }

  // A header without a column: line 1.
  std::string header = kEpisodesHeader;
  header.replace(header.find("critic_steps,"), 13, "");
  const std::string what = episodes_error(dir, header + "\n");
  EXPECT_NE(what.find(path + " line 1: no column critic_steps"), std::string::npos) << what;

  // evaluations.csv too.
  const fs::path eval = dir.path() / "evaluations.csv";
  write_file(eval, std::string(kEvaluationsHeader) + "\n0,0,100,0.12,0.1,5,0.97,0.001,0\n"
                                                     "1,500,100,zero,0.1,5,0.97,0.001,0\n");
  try {
    read_evaluations(eval.string());
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(eval.string() + " line 3: column success_rate"),
              std::string::npos)
        << e.what();
  }

  // A file that is not there.
  EXPECT_THROW(read_episodes((dir.path() / "none.csv").string()), std::runtime_error);
}

// ---------------------------------------------------------------------------------------------
// The reset figures.

// The reset columns are optional: a file without them reads with them not recorded; a file with
// them round-trips; their values are checked.
TEST(Read, TheResetColumnsAreOptional) {
  TempDir dir;
  const Campaign c;
  c.write(dir.path());
  const std::string path = (dir.path() / "episodes.csv").string();
  for (const EpisodeRow& e : read_episodes(path)) {
    EXPECT_TRUE(std::isnan(e.plan_x) && std::isnan(e.plan_y) && std::isnan(e.reset_sim_s) &&
                std::isnan(e.puck_start_speed));
    EXPECT_EQ(e.reset_attempts, -1);
    EXPECT_EQ(e.reset_operator_calls, -1);
    EXPECT_EQ(e.reset_fault_pauses, -1);
    EXPECT_EQ(e.reset_off_target, -1);
  }
  std::vector<EpisodeRow> rows = {c.episodes[0], c.episodes[1]};
  EpisodeRow& a = rows[0];
  a.plan_x = -0.4;
  a.plan_y = 0.1;
  a.puck_start_speed = 0.05;
  a.reset_sim_s = 31.25;
  a.reset_attempts = 3;
  a.reset_operator_calls = 4;
  a.reset_operator_calls_not_seen = 2;
  a.reset_operator_calls_out_of_reach = 1;
  a.reset_faults = 5;
  a.reset_fault_pauses = 6;
  a.reset_off_target = 1;
  write_file(path, csv_with_reset(rows));
  const auto back = read_episodes(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].plan_x, -0.4);
  EXPECT_EQ(back[0].plan_y, 0.1);
  EXPECT_EQ(back[0].puck_start_speed, 0.05);
  EXPECT_EQ(back[0].reset_sim_s, 31.25);
  EXPECT_EQ(back[0].reset_attempts, 3);
  EXPECT_EQ(back[0].reset_operator_calls, 4);
  EXPECT_EQ(back[0].reset_operator_calls_not_seen, 2);
  EXPECT_EQ(back[0].reset_operator_calls_out_of_reach, 1);
  EXPECT_EQ(back[0].reset_faults, 5);
  EXPECT_EQ(back[0].reset_fault_pauses, 6);
  EXPECT_EQ(back[0].reset_off_target, 1);
  EXPECT_TRUE(std::isnan(back[1].reset_sim_s)) << "written as nan: not recorded";
  EXPECT_EQ(back[1].reset_attempts, -1);
  // Out of range.
  rows[1].reset_off_target = 2;
  EXPECT_NE(episodes_error(dir, csv_with_reset(rows)).find("line 3: column reset_off_target"), std::string::npos);
  rows[1].reset_off_target = 0;
  rows[1].reset_attempts = -2;
  EXPECT_NE(episodes_error(dir, csv_with_reset(rows)).find("line 3: column reset_attempts"), std::string::npos);
}

TEST(Percentile, NearestRank) {
  EXPECT_TRUE(std::isnan(percentile({}, 0.5)));
  EXPECT_EQ(percentile({7.0}, 0.5), 7.0);
  EXPECT_EQ(percentile({7.0}, 0.95), 7.0);
  EXPECT_EQ(percentile({4.0, 1.0, 3.0, 2.0}, 0.5), 2.0) << "an even count: the lower middle";
  EXPECT_EQ(percentile({5.0, 1.0, 3.0}, 0.5), 3.0);
  std::vector<double> v;
  for (int i = 1; i <= 20; ++i) v.push_back(i);
  EXPECT_EQ(percentile(v, 0.95), 19.0) << "ceil(0.95 * 20) = 19";
  v.push_back(21.0);
  EXPECT_EQ(percentile(v, 0.95), 20.0) << "ceil(0.95 * 21) = 20";
  EXPECT_EQ(percentile({std::numeric_limits<double>::quiet_NaN(), 2.0, 1.0}, 1.0), 2.0) << "nan left out";
}

// Eight episodes with reset figures and two without, written to episodes.csv; every figure
// worked out by hand below.
TEST(WriteReport, ResetFiguresOfASyntheticCampaignMatchTheHandValues) {
  TempDir dir;
  const Campaign c;
  std::vector<EpisodeRow> rows;
  const double sim_s[] = {5, 1, 3, 40, 2, 8, 4, 6};
  const int attempts[] = {1, 1, 2, 1, 3, 1, 1, 0};
  const int error_k[] = {2, 0, 1, 7, 3, 4, 5, 6};  // start error 0.005 m * k: a 3-4-5 offset
  for (int i = 0; i < 10; ++i) {
    EpisodeRow e = c.episodes[static_cast<std::size_t>(i)];
    if (i < 8) {
      e.plan_x = -0.4;
      e.plan_y = 0.1;
      e.puck_start_x = -0.4 + 0.003 * error_k[i];
      e.puck_start_y = 0.1 - 0.004 * error_k[i];
      e.puck_start_speed = 0.01;
      e.reset_sim_s = sim_s[i];
      e.reset_attempts = attempts[i];
      e.reset_operator_calls = e.reset_operator_calls_not_seen = e.reset_operator_calls_out_of_reach = 0;
      e.reset_faults = e.reset_fault_pauses = 0;
      e.reset_off_target = 0;
    }
    rows.push_back(e);
  }
  rows[1].reset_operator_calls = 1;  // the puck in a goal
  rows[1].reset_operator_calls_not_seen = 1;
  rows[2].reset_off_target = 1;
  rows[3].reset_faults = 1;
  rows[3].reset_fault_pauses = 1;
  rows[4].reset_faults = 1;
  rows[4].reset_fault_pauses = 2;  // one more pause than the sequencer's faults
  rows[4].reset_operator_calls = 3;  // not seen, out of reach, and one whose reason was missed
  rows[4].reset_operator_calls_not_seen = 1;
  rows[4].reset_operator_calls_out_of_reach = 1;
  rows[5].reset_off_target = 1;
  write_file(dir.path() / "episodes.csv", csv_with_reset(rows));

  ReportOptions o;
  o.plot = false;
  const ReportSummary s = write_report(dir.str(), o);
  const ResetFigures& r = s.resets;
  EXPECT_EQ(r.episodes, 8);
  EXPECT_EQ(r.not_recorded, 2);
  // Reset time, sorted 1 2 3 4 5 6 8 40: median rank ceil(0.5 * 8) = 4 -> 4 s; p95 rank
  // ceil(0.95 * 8) = 8 -> 40 s.
  EXPECT_EQ(r.sim_s_median, 4.0);
  EXPECT_EQ(r.sim_s_p95, 40.0);
  // Attempts: 10 / 8; two resets with more than one.
  EXPECT_DOUBLE_EQ(r.attempts_mean, 1.25);
  EXPECT_EQ(r.more_than_one_attempt, 2);
  // Interventions per 1000 of the 8 episodes.
  EXPECT_EQ(r.fault_pauses, 3);
  EXPECT_EQ(r.faults, 2);
  EXPECT_EQ(r.operator_calls, 4);
  EXPECT_EQ(r.calls_not_seen, 2);
  EXPECT_EQ(r.calls_out_of_reach, 1);
  EXPECT_EQ(r.calls_other, 1);
  EXPECT_DOUBLE_EQ(r.per_1000(r.fault_pauses), 375.0);
  EXPECT_DOUBLE_EQ(r.per_1000(r.calls_not_seen), 250.0);
  EXPECT_DOUBLE_EQ(r.per_1000(r.calls_out_of_reach), 125.0);
  EXPECT_EQ(r.off_target, 2);
  // Start errors 0.005 * (0 1 2 3 4 5 6 7) m: median rank 4 -> 0.015, p95 rank 8 -> 0.035.
  EXPECT_EQ(r.start_error_episodes, 8);
  EXPECT_NEAR(r.start_error_median, 0.015, 1e-12);
  EXPECT_NEAR(r.start_error_p95, 0.035, 1e-12);

  const fs::path report = dir.path() / "report";
  const std::string md = read_file(report / "report.md");
  const auto has = [&md](const std::string& text) {
    EXPECT_NE(md.find(text), std::string::npos) << text << "\n" << md;
  };
  has("## Resets (before each episode)\n\nEpisodes with reset figures: **8** of 10 (2 not recorded");
  has("| reset time, plant time: median / p95 [s] | 4 / 40 |");
  has("| pick-and-place attempts per reset: mean | 1.25 |");
  has("| resets with more than 1 attempt | 2 (25.0 %) |");
  has("| resets that ended off target (the episode started where the puck was) | 2 (25.0 %) |");
  has("median / p95 [m] | 0.015 / 0.035 |");
  has("| reset fault: the campaign paused until an EPISODE_CLEAR_FAULT | 3 | 375.0 |");
  has("| operator call: puck not seen by the vision (off the table or in a goal) | 2 | 250.0 |");
  has("| operator call: puck outside the PA10's reach | 1 | 125.0 |");
  has("| operator call: reason not recorded | 1 | 125.0 |");
  has("| all | 7 | 875.0 |");
  has("Faults latched by the sequencer: 2 (pauses above: 3;");
  const std::string csv = read_file(report / "resets.csv");
  for (const char* line : {"figure,value,episodes\n", "episodes_not_recorded,2,10\n", "reset_sim_s_median,4,8\n",
                           "reset_sim_s_p95,40,8\n", "reset_attempts_mean,1.25,8\n",
                           "reset_fault_pauses_per_1000,375,8\n", "operator_calls_not_seen_per_1000,250,8\n",
                           "resets_off_target,2,8\n"})
    EXPECT_NE(csv.find(line), std::string::npos) << line << csv;
}

// ---------------------------------------------------------------------------------------------
// The figures.

TEST(Summarize, PhasesTerminationsAndEvaluations) {
  const Campaign c;
  const CampaignFigures f = summarize(c.episodes, c.evaluations);
  EXPECT_EQ(f.episodes, 17);
  EXPECT_EQ(f.collect.episodes, 3);
  EXPECT_EQ(f.collect.successes, 1);
  EXPECT_EQ(f.collect.repeated, 1);
  EXPECT_EQ(f.finetune.episodes, 6);
  EXPECT_EQ(f.finetune.successes, 3);
  EXPECT_EQ(f.finetune.repeated, 0);
  EXPECT_EQ(f.evaluate.episodes, 8);
  EXPECT_EQ(f.evaluate.successes, 5);
  EXPECT_EQ(f.terminations.at("success"), 9);
  EXPECT_EQ(f.terminations.at("horizon"), 7);
  EXPECT_EQ(f.terminations.at("puck_off_table"), 1);
  EXPECT_DOUBLE_EQ(f.sim_s, 17 * 3.0);
  EXPECT_DOUBLE_EQ(f.wall_s, 17 * 4.5);

  ASSERT_EQ(f.evaluations.size(), 2u);
  EXPECT_EQ(f.evaluations[0].evaluation, 0);
  EXPECT_EQ(f.evaluations[1].evaluation, 1);
  EXPECT_DOUBLE_EQ(f.pretrained_success, 0.6);
  EXPECT_DOUBLE_EQ(f.last_eval_success, 1.0);

  const CampaignFigures none = summarize({}, {});
  EXPECT_EQ(none.episodes, 0);
  EXPECT_EQ(none.pretrained_success, -1.0);
  EXPECT_EQ(none.last_eval_success, -1.0);
  EXPECT_TRUE(std::isnan(none.all.largest));
  EXPECT_EQ(none.largest_row, -1);
  EXPECT_TRUE(none.training.empty());
  EXPECT_TRUE(none.regions.empty());
}

TEST(Summarize, SuccessPerCell) {
  const Campaign c;
  const CampaignFigures f = summarize(c.episodes, c.evaluations);
  ASSERT_EQ(f.regions.size(), 3u);

  // Evaluation 0: (0,0) 1/2, (4,3) 1/1, (2,2) 0/1, one outside, every other cell empty.
  const RegionGrid& r0 = f.regions[0];
  EXPECT_EQ(r0.evaluation, 0);
  EXPECT_EQ(r0.finetune_episodes, 0);
  EXPECT_EQ(r0.cells_x, 5);
  EXPECT_EQ(r0.cells_y, 4);
  EXPECT_EQ(r0.total, 5);
  EXPECT_EQ(r0.total_successes, 3);
  EXPECT_EQ(r0.outside, 1);
  for (int ix = 0; ix < 5; ++ix)
    for (int iy = 0; iy < 4; ++iy) {
      double expected = -1.0;
      if (ix == 0 && iy == 0) expected = 0.5;
      if (ix == 4 && iy == 3) expected = 1.0;
      if (ix == 2 && iy == 2) expected = 0.0;
      EXPECT_DOUBLE_EQ(r0.rate(ix, iy), expected) << ix << "," << iy;
    }
  EXPECT_EQ(r0.episodes[0], 2);
  EXPECT_EQ(r0.successes[0], 1);
  EXPECT_EQ(r0.episodes[3 * 5 + 4], 1);

  // Evaluation 1: (2,2) 2/2.
  const RegionGrid& r1 = f.regions[1];
  EXPECT_EQ(r1.finetune_episodes, 6);
  EXPECT_EQ(r1.total, 2);
  EXPECT_DOUBLE_EQ(r1.rate(2, 2), 1.0);
  EXPECT_EQ(r1.episodes[2 * 5 + 2], 2);

  // Evaluation 2, not in evaluations.csv: incomplete; its episode on the y edge -0.195525.
  const RegionGrid& r2 = f.regions[2];
  EXPECT_EQ(r2.evaluation, 2);
  EXPECT_EQ(r2.finetune_episodes, -1);
  EXPECT_DOUBLE_EQ(r2.rate(4, 1), 0.0);
  EXPECT_EQ(r2.outside, 0);

  // Another grid: one cell holds all but the outside one.
  ReportOptions one;
  one.grid_x = one.grid_y = 1;
  const CampaignFigures g = summarize(c.episodes, c.evaluations, one);
  EXPECT_DOUBLE_EQ(g.regions[0].rate(0, 0), 2.0 / 4.0);
}

TEST(Summarize, TrainingMovingAverage) {
  const Campaign c;
  ReportOptions o;
  o.training_window = 3;
  const CampaignFigures f = summarize(c.episodes, c.evaluations, o);
  // Success by block 1..6: 1 0 1 1 0 0 (the rows out of order).
  const double expected[] = {1.0, 0.5, 2.0 / 3, 2.0 / 3, 2.0 / 3, 1.0 / 3};
  ASSERT_EQ(f.training.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(f.training[static_cast<std::size_t>(i)].finetune_episodes, i + 1);
    EXPECT_DOUBLE_EQ(f.training[static_cast<std::size_t>(i)].success_average, expected[i]) << i;
  }
  // The default window (50) is the running mean here.
  const CampaignFigures d = summarize(c.episodes, c.evaluations);
  const double running[] = {1.0, 0.5, 2.0 / 3, 3.0 / 4, 3.0 / 5, 3.0 / 6};
  for (int i = 0; i < 6; ++i)
    EXPECT_DOUBLE_EQ(d.training[static_cast<std::size_t>(i)].success_average, running[i]) << i;
  // Window 1: the outcomes themselves.
  o.training_window = 1;
  const CampaignFigures w = summarize(c.episodes, c.evaluations, o);
  const double outcome[] = {1, 0, 1, 1, 0, 0};
  for (int i = 0; i < 6; ++i)
    EXPECT_DOUBLE_EQ(w.training[static_cast<std::size_t>(i)].success_average, outcome[i]) << i;
}

TEST(Summarize, ConstraintsWithTheTolerance) {
  const Campaign c;
  const CampaignFigures f = summarize(c.episodes, c.evaluations);
  EXPECT_DOUBLE_EQ(f.all.largest, 3e-3);
  EXPECT_EQ(f.largest_row, 20);
  EXPECT_EQ(row_name(f.largest_row), "elbow_z_min");
  // 2e-4, 3e-3, 1.5e-4 are above 1e-4; 1e-4 itself is not.
  EXPECT_EQ(f.all.episodes_violating, 3);
  ASSERT_EQ(f.groups.size(), 4u);
  EXPECT_EQ(f.groups[0].name, "joint_limits");
  EXPECT_DOUBLE_EQ(f.groups[0].largest, 1.5e-4);
  EXPECT_EQ(f.groups[0].episodes_violating, 1);
  EXPECT_EQ(f.groups[1].name, "mallet_xy");
  EXPECT_DOUBLE_EQ(f.groups[1].largest, 5e-4);
  EXPECT_EQ(f.groups[1].episodes_violating, 1);
  EXPECT_EQ(f.groups[2].name, "mallet_z");
  EXPECT_DOUBLE_EQ(f.groups[2].largest, 2e-4);
  EXPECT_EQ(f.groups[2].episodes_violating, 1);
  EXPECT_EQ(f.groups[3].name, "links");
  EXPECT_DOUBLE_EQ(f.groups[3].largest, 3e-3);
  EXPECT_EQ(f.groups[3].episodes_violating, 1);

  // A larger tolerance: only the 3e-3 episode violates.
  ReportOptions o;
  o.violation_tolerance = 1e-3;
  const CampaignFigures g = summarize(c.episodes, c.evaluations, o);
  EXPECT_EQ(g.all.episodes_violating, 1);
  EXPECT_EQ(g.groups[0].episodes_violating, 0);
  EXPECT_EQ(g.groups[1].episodes_violating, 0);
  EXPECT_EQ(g.groups[2].episodes_violating, 0);
  EXPECT_EQ(g.groups[3].episodes_violating, 1);
  // A smaller one: the 1e-4 episode too.
  o.violation_tolerance = 5e-5;
  const CampaignFigures h = summarize(c.episodes, c.evaluations, o);
  EXPECT_EQ(h.all.episodes_violating, 4);
  EXPECT_EQ(h.groups[0].episodes_violating, 2);

  // Without the 3e-3 episode the largest is 2e-4 at mallet_z_min.
  std::vector<EpisodeRow> rest = c.episodes;
  rest.erase(rest.begin() + 10);
  const CampaignFigures r = summarize(rest, c.evaluations);
  EXPECT_DOUBLE_EQ(r.all.largest, 2e-4);
  EXPECT_EQ(row_name(r.largest_row), "mallet_z_min");

  // A nan value counts nowhere.
  rest[0].max_constraint = std::nan("");
  rest[0].max_joint_limits = std::nan("");
  const CampaignFigures n = summarize(rest, c.evaluations);
  EXPECT_DOUBLE_EQ(n.all.largest, 2e-4);
  EXPECT_DOUBLE_EQ(n.groups[0].largest, 1.5e-4);
}

TEST(Summarize, RejectsBadOptions) {
  ReportOptions o;
  o.grid_x = 0;
  EXPECT_THROW(summarize({}, {}, o), std::invalid_argument);
  o = ReportOptions{};
  o.start_x_max = o.start_x_min;
  EXPECT_THROW(summarize({}, {}, o), std::invalid_argument);
  o = ReportOptions{};
  o.training_window = 0;
  EXPECT_THROW(summarize({}, {}, o), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// The report folder.

TEST(WriteReport, MissingOrHeaderOnlyFilesGiveAnEmptyReport) {
  TempDir dir;
  ReportOptions o;
  o.plot = false;
  for (int round = 0; round < 2; ++round) {
    if (round == 1) {
      write_file(dir.path() / "episodes.csv", std::string(kEpisodesHeader) + "\n");
      write_file(dir.path() / "evaluations.csv", std::string(kEvaluationsHeader) + "\n");
    }
    const ReportSummary s = write_report(dir.str(), o);
    EXPECT_EQ(s.episodes, 0);
    EXPECT_EQ(s.finetune_episodes, 0);
    EXPECT_EQ(s.evaluations, 0);
    EXPECT_EQ(s.last_eval_success, -1.0);
    EXPECT_TRUE(std::isnan(s.largest_constraint));
    EXPECT_EQ(s.largest_row, -1);
    EXPECT_EQ(s.episodes_with_violation, 0);
    EXPECT_EQ(s.groups.size(), 4u);
    EXPECT_TRUE(s.plot_errors.empty());
    EXPECT_EQ(s.markdown_path, (dir.path() / "report" / "report.md").string());
    EXPECT_NE(read_file(s.markdown_path).find("No episode yet."), std::string::npos);
    EXPECT_TRUE(fs::exists(dir.path() / "report" / "constraints.csv"));
  }
  EXPECT_THROW(write_report((dir.path() / "no_such_run").string(), o), std::runtime_error);
}

TEST(WriteReport, MalformedFileThrowsWithItsName) {
  TempDir dir;
  write_file(dir.path() / "episodes.csv", std::string(kEpisodesHeader) + "\n1,2,3\n");
  ReportOptions o;
  o.plot = false;
  try {
    write_report(dir.str(), o);
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("episodes.csv line 2: 3 fields"), std::string::npos)
        << e.what();
  }
}

TEST(WriteReport, DataAndScriptsWithoutPlotting) {
  TempDir dir;
  const Campaign c;
  c.write(dir.path());
  const fs::path report = dir.path() / "report";
  fs::create_directories(report);
  write_file(report / "learning_curve.png", "stale");  // an old picture: removed

  ReportOptions o;
  o.plot = false;
  const ReportSummary s = write_report(dir.str(), o);
  EXPECT_EQ(s.episodes, 17);
  EXPECT_EQ(s.finetune_episodes, 6);
  EXPECT_EQ(s.evaluations, 2);
  EXPECT_DOUBLE_EQ(s.last_eval_success, 1.0);
  EXPECT_DOUBLE_EQ(s.largest_constraint, 3e-3);
  EXPECT_EQ(s.largest_row, 20);
  EXPECT_EQ(s.largest_row_name, "elbow_z_min");
  EXPECT_EQ(s.episodes_with_violation, 3);
  ASSERT_EQ(s.groups.size(), 4u);
  EXPECT_EQ(s.groups[2].name, "mallet_z");
  EXPECT_EQ(s.groups[2].episodes_violating, 1);
  EXPECT_TRUE(s.plot_errors.empty());

  // Files: data and scripts, no PNG, nothing half written.
  const std::vector<std::string> names = {"learning_curve.dat", "learning_curve.gp",
                                          "success_by_region.dat", "success_by_region.gp",
                                          "constraints.csv", "resets.csv", "report.md"};
  ASSERT_EQ(s.files.size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(s.files[i], (report / names[i]).string());
    EXPECT_GT(fs::file_size(report / names[i]), 0u) << names[i];
  }
  EXPECT_FALSE(fs::exists(report / "learning_curve.png"));
  EXPECT_FALSE(fs::exists(report / "success_by_region.png"));
  EXPECT_EQ(leftovers(report), std::vector<std::string>{});

  // constraints.csv: the groups and "all" with its row.
  const std::string csv = read_file(report / "constraints.csv");
  EXPECT_NE(csv.find("group,rows,largest,episodes_violating,episodes,tolerance,largest_row\n"),
            std::string::npos);
  EXPECT_NE(csv.find("joint_limits,0-13,0.00015,1,17,1e-04,\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("mallet_xy,14-16,5e-04,1,17,1e-04,\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("mallet_z,17-18,2e-04,1,17,1e-04,\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("links,19-20,0.003,1,17,1e-04,\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("all,0-20,0.003,3,17,1e-04,elbow_z_min\n"), std::string::npos) << csv;

  // report.md: phases, evaluations, constraints, no picture links.
  const std::string md = read_file(report / "report.md");
  EXPECT_NE(md.find("| finetune | 6 | 3 | 0.50 | 0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| collect | 3 | 1 | 0.33 | 1 |"), std::string::npos) << md;
  EXPECT_NE(md.find("success rate **1.00**"), std::string::npos) << md;
  EXPECT_NE(md.find("pre-trained policy (evaluation 0): 0.60"), std::string::npos) << md;
  EXPECT_NE(md.find("**0.003** (row elbow_z_min)"), std::string::npos) << md;
  EXPECT_NE(md.find("episodes with a violation: **3** of 17"), std::string::npos) << md;
  EXPECT_NE(md.find("Evaluation 2 is incomplete"), std::string::npos) << md;
  EXPECT_EQ(md.find("](learning_curve.png)"), std::string::npos) << md;
  EXPECT_NE(md.find("## Resets (before each episode)\n\nNot recorded: the 17 rows"), std::string::npos)
      << "a file without the reset columns: " << md;

  // success_by_region.dat: a block per evaluation, a row per cell; cell (0,0) of block 0.
  const std::string dat = read_file(report / "success_by_region.dat");
  EXPECT_NE(dat.find("# evaluation 0:"), std::string::npos);
  EXPECT_NE(dat.find("# evaluation 2:"), std::string::npos);
  EXPECT_NE(dat.find("\n0 0 -0.7 -0.6 -0.39105 -0.195525"), std::string::npos) << dat;
  EXPECT_NE(dat.find(" 2 1 0.5 0.50 1/2\n"), std::string::npos) << dat;
  // learning_curve.dat: both blocks, evaluations first.
  const std::string lc = read_file(report / "learning_curve.dat");
  EXPECT_NE(lc.find("\n0 0 0.6 0.5 0.97 0.003\n1 6 1 ? 1.1 -0.01\n"), std::string::npos) << lc;
  EXPECT_NE(lc.find("\n6 0.5\n"), std::string::npos) << lc;
}

TEST(WriteReport, PicturesWithGnuplot) {
  if (!have_gnuplot()) GTEST_SKIP() << "no gnuplot";
  TempDir dir;
  const Campaign c;
  c.write(dir.path());
  const ReportSummary s = write_report(dir.str());
  EXPECT_TRUE(s.plot_errors.empty()) << s.plot_errors.front();
  const fs::path report = dir.path() / "report";
  for (const char* png : {"learning_curve.png", "success_by_region.png"}) {
    EXPECT_TRUE(is_png(report / png)) << png;
    EXPECT_NE(std::find(s.files.begin(), s.files.end(), (report / png).string()), s.files.end());
  }
  EXPECT_EQ(leftovers(report), std::vector<std::string>{});
  const std::string md = read_file(report / "report.md");
  EXPECT_NE(md.find("](learning_curve.png)"), std::string::npos);
  EXPECT_NE(md.find("](success_by_region.png)"), std::string::npos);
}

TEST(WriteReport, PicturesOfAnEmptyAndOfALongCampaign) {
  if (!have_gnuplot()) GTEST_SKIP() << "no gnuplot";
  // Empty: placeholder axes, still pictures.
  {
    TempDir dir;
    const ReportSummary s = write_report(dir.str());
    EXPECT_TRUE(s.plot_errors.empty()) << s.plot_errors.front();
    EXPECT_TRUE(is_png(dir.path() / "report" / "learning_curve.png"));
    EXPECT_TRUE(is_png(dir.path() / "report" / "success_by_region.png"));
  }
  // Seven evaluations of 40 episodes and 600 fine-tuning episodes: four panels (0, 2, 4, 6).
  TempDir dir;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-0.7, -0.2), uy(-0.39105, 0.39105), u(0.0, 1.0);
  std::vector<EpisodeRow> episodes;
  std::vector<EvaluationRow> evaluations;
  int index = 0;
  for (int k = 0; k <= 6; ++k) {
    const double skill = 0.12 + 0.1 * k;
    int successes = 0;
    for (int i = 0; i < 40; ++i) {
      EpisodeRow e;
      e.episode_id = static_cast<std::uint64_t>(index);
      e.index = index++;
      e.phase = Phase::kEvaluate;
      e.block = k;
      e.puck_start_x = ux(rng);
      e.puck_start_y = uy(rng);
      // Worse on one side, as in the paper.
      e.success = u(rng) < skill * (1.2 - e.puck_start_y);
      successes += e.success ? 1 : 0;
      e.termination = e.success ? "success" : "horizon";
      e.max_constraint = -0.02 + 0.001 * u(rng);
      episodes.push_back(e);
    }
    evaluations.push_back({k, 100 * k, 40, successes / 40.0, successes / 40.0 - 0.05, 50.0 + k,
                           0.9 + 0.02 * k, -0.02 + 0.0001 * k, 0});
    if (k == 6) break;
    for (int i = 1; i <= 100; ++i) {
      EpisodeRow e;
      e.episode_id = static_cast<std::uint64_t>(index);
      e.index = index++;
      e.phase = Phase::kFinetune;
      e.block = 100 * k + i;
      e.success = u(rng) < skill + 0.001 * i;
      e.termination = e.success ? "success" : "horizon";
      e.max_constraint = -0.02;
      episodes.push_back(e);
    }
  }
  write_file(dir.path() / "episodes.csv", csv_of(episodes));
  write_file(dir.path() / "evaluations.csv", csv_of(evaluations));
  const ReportSummary s = write_report(dir.str());
  EXPECT_TRUE(s.plot_errors.empty()) << s.plot_errors.front();
  EXPECT_EQ(s.evaluations, 7);
  EXPECT_EQ(s.finetune_episodes, 600);
  const fs::path report = dir.path() / "report";
  EXPECT_TRUE(is_png(report / "learning_curve.png"));
  EXPECT_TRUE(is_png(report / "success_by_region.png"));
  const std::string gp = read_file(report / "success_by_region.gp");
  EXPECT_NE(gp.find("# Panel 4"), std::string::npos);
  EXPECT_EQ(gp.find("# Panel 5"), std::string::npos);
  EXPECT_NE(gp.find("evaluation 6\\nafter 600 fine-tuning episodes"), std::string::npos);
  EXPECT_EQ(gp.find("evaluation 5\\n"), std::string::npos);
  // Kept for a look: AIRHOCKEY_REPORT_KEEP=folder copies the report there.
  if (const char* keep = std::getenv("AIRHOCKEY_REPORT_KEEP"))
    fs::copy(report, keep, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
}

TEST(WriteReport, AFailedPlotIsReportedNotThrown) {
  if (!have_gnuplot()) GTEST_SKIP() << "no gnuplot";
  TempDir dir;
  const Campaign c;
  c.write(dir.path());
  // A folder where gnuplot's output file would go: the learning curve cannot be written.
  fs::create_directories(dir.path() / "report" / "learning_curve.png.tmp" / "blocker");
  ReportSummary s;
  ASSERT_NO_THROW(s = write_report(dir.str()));
  ASSERT_EQ(s.plot_errors.size(), 1u);
  EXPECT_NE(s.plot_errors[0].find("learning_curve.gp: gnuplot"), std::string::npos)
      << s.plot_errors[0];
  EXPECT_FALSE(fs::exists(dir.path() / "report" / "learning_curve.png"));
  EXPECT_TRUE(is_png(dir.path() / "report" / "success_by_region.png"));
  const std::string md = read_file(dir.path() / "report" / "report.md");
  EXPECT_NE(md.find("`learning_curve.png` not drawn (learning_curve.gp: gnuplot"), std::string::npos) << md;
}


// The Wilson score interval against hand values, and its edges.
TEST(Compare, WilsonInterval) {
  auto [lo, hi] = wilson_interval(45, 50);
  EXPECT_NEAR(lo, 0.7864, 5e-4);
  EXPECT_NEAR(hi, 0.9565, 5e-4);
  std::tie(lo, hi) = wilson_interval(0, 100);
  EXPECT_NEAR(lo, 0.0, 1e-12);
  EXPECT_NEAR(hi, 0.0370, 5e-4);
  std::tie(lo, hi) = wilson_interval(100, 100);
  EXPECT_NEAR(lo, 0.9630, 5e-4);
  EXPECT_DOUBLE_EQ(hi, 1.0);
  EXPECT_TRUE(std::isnan(wilson_interval(0, 0).first));
}

// Two settings, one of two seeds (pooled) and one of a single run: the table holds exactly the
// runs' evaluation files (rates, episodes, pooled successes, the runs' range), the ground truth
// where every row has it and the referee's rate where one does not; bad input names its cause.
TEST(Compare, TheTableMatchesTheRunsEvaluationFiles) {
  TempDir dir;
  const auto run = [&](const std::string& name, const std::string& rows) {
    const fs::path d = dir.path() / name;
    fs::create_directories(d);
    std::ofstream(d / "evaluations.csv") << kEvaluationsHeader << "\n" << rows;
    return d.string();
  };
  const std::string a1 = run("a1", "0,0,200,0.9,0.88,220,1.9,-0.001,0\n1,300,200,0.8,0.79,210,1.8,-0.002,0\n");
  const std::string a2 = run("a2", "0,0,200,0.94,0.92,220,1.9,-0.001,0\n1,300,200,0.7,0.71,210,1.8,-0.002,0\n");
  const std::string b = run("b", "0,0,100,0.5,-1,220,1.9,-0.001,0\n1,300,100,0.61,-1,210,1.8,-0.002,0\n");
  const fs::path out = dir.path() / "cmp";
  const CompareSummary s = compare_runs({{"seeds", {a1, a2}}, {"single", {b}}}, out.string(), true, false);
  ASSERT_EQ(s.series.size(), 2u);
  const CompareSeries& seeds = s.series[0];
  EXPECT_TRUE(seeds.truth);
  ASSERT_EQ(seeds.points.size(), 2u);
  EXPECT_EQ(seeds.points[0].finetune_episodes, 0);
  EXPECT_EQ(seeds.points[0].runs, 2);
  EXPECT_EQ(seeds.points[0].episodes, 400);
  EXPECT_EQ(seeds.points[0].successes, 176 + 184);
  EXPECT_DOUBLE_EQ(seeds.points[0].rate, 360.0 / 400);
  EXPECT_DOUBLE_EQ(seeds.points[0].min_run, 0.88);
  EXPECT_DOUBLE_EQ(seeds.points[0].max_run, 0.92);
  const auto [lo, hi] = wilson_interval(360, 400);
  EXPECT_DOUBLE_EQ(seeds.points[0].low, lo);
  EXPECT_DOUBLE_EQ(seeds.points[0].high, hi);
  EXPECT_EQ(seeds.points[1].successes, 158 + 142);
  const CompareSeries& single = s.series[1];
  EXPECT_FALSE(single.truth) << "no ground truth in its rows: the referee's";
  EXPECT_EQ(single.points[1].successes, 61);
  EXPECT_EQ(single.points[1].episodes, 100);
  // The CSV, line for line.
  const std::string csv = read_file(out / "compare.csv");
  EXPECT_NE(csv.find("seeds,ground_truth,0,2,400,360,0.9,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("seeds,ground_truth,300,2,400,300,0.75,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("single,referee,300,1,100,61,0.61,"), std::string::npos) << csv;
  EXPECT_NE(read_file(out / "compare.md").find("| seeds | ground truth | 300 | 2 | 400 | 0.750 |"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "compare.gp"));
  // The referee's rate on request.
  const CompareSummary r = compare_runs({{"seeds", {a1, a2}}}, out.string(), false, false);
  EXPECT_FALSE(r.series[0].truth);
  EXPECT_EQ(r.series[0].points[0].successes, 180 + 188);
  // Bad input.
  const auto fails = [&](const std::vector<CompareCurve>& c, const std::string& what) {
    try {
      compare_runs(c, out.string(), true, false);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  fails({{"bad label", {a1}}}, "label 'bad label'");
  fails({{"empty", {}}}, "has no run folder");
  fails({{"missing", {(dir.path() / "nothing").string()}}}, "evaluations.csv: no such file");
}

TEST(Compare, APictureWithGnuplot) {
  if (!have_gnuplot()) GTEST_SKIP() << "no gnuplot";
  TempDir dir;
  const fs::path d = dir.path() / "r";
  fs::create_directories(d);
  std::ofstream(d / "evaluations.csv") << kEvaluationsHeader << "\n0,0,100,0.9,0.9,220,1.9,-0.001,0\n1,300,100,0.8,0.8,210,1.8,-0.002,0\n";
  const CompareSummary s = compare_runs({{"r", {d.string()}}}, (dir.path() / "cmp").string());
  EXPECT_TRUE(s.plot_errors.empty()) << s.plot_errors.front();
  EXPECT_TRUE(is_png(dir.path() / "cmp" / "compare.png"));
}

}  // namespace
}  // namespace airhockey::campaign_report
