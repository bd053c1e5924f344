// The campaign file, plan, records and state on disk; the referee of the estimated puck.
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "campaign/campaign.hpp"

namespace airhockey::campaign {
namespace {

namespace fs = std::filesystem;
using hitting_task::Termination;

std::string temp_dir() {
  std::string t = (fs::temp_directory_path() / "campaign_test_XXXXXX").string();
  if (!mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
  return t;
}

CampaignConfig small() {
  CampaignConfig c;
  c.name = "small";
  c.collect_episodes = 3;
  c.value_batches = 2;
  c.finetune_episodes = 5;
  c.eval_every = 2;
  c.eval_episodes = 4;
  return c;
}

TEST(CampaignPlan, PhasesInThePapersOrderWithFixedEvaluationStarts) {
  const CampaignConfig c = small();
  const auto plan = make_plan(c);
  // collect x3, value, eval 0 (4), ft1, ft2, eval 1 (4), ft3, ft4, eval 2 (4), ft5.
  std::vector<std::string> phases;
  for (const auto& s : plan) phases.push_back(to_string(s.phase));
  ASSERT_EQ(plan.size(), 3u + 1u + 4u + 2u + 4u + 2u + 4u + 1u);
  EXPECT_EQ(plan_episodes(plan), 3 + 4 * 3 + 5);
  EXPECT_EQ(phases[3], "value_pretrain");
  EXPECT_EQ(plan[3].index, -1);
  for (int i = 4; i < 8; ++i) EXPECT_EQ(phases[static_cast<std::size_t>(i)], "evaluate");
  EXPECT_EQ(plan[8].phase, Phase::kFinetune);
  EXPECT_EQ(plan[8].block, 1);
  EXPECT_EQ(plan[9].block, 2);
  EXPECT_EQ(plan[10].phase, Phase::kEvaluate);
  EXPECT_EQ(plan[10].block, 1);
  EXPECT_EQ(plan.back().phase, Phase::kFinetune);
  EXPECT_EQ(plan.back().block, 5);
  int index = 0;
  for (const auto& s : plan)
    if (s.index >= 0) {
      EXPECT_EQ(s.index, index++);
    }
  // Every evaluation block has the same starts; training starts come from (seed, index).
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(plan[static_cast<std::size_t>(4 + k)].puck_x, plan[static_cast<std::size_t>(10 + k)].puck_x);
    EXPECT_EQ(plan[static_cast<std::size_t>(4 + k)].puck_y, plan[static_cast<std::size_t>(16 + k)].puck_y);
  }
  const auto expected = hitting_task::training_start(c.start, c.seed, static_cast<std::uint64_t>(plan[8].index));
  EXPECT_EQ(plan[8].puck_x, expected[0]);
  EXPECT_EQ(plan[8].puck_y, expected[1]);
  for (const auto& s : plan) {
    if (s.index < 0) continue;
    EXPECT_GE(s.puck_x, c.start.x_min);
    EXPECT_LE(s.puck_x, c.start.x_max);
    EXPECT_LE(std::abs(s.puck_y), c.start.y_max);
  }
  CampaignConfig other = c;
  other.seed = 7;
  EXPECT_NE(make_plan(other)[0].puck_x, plan[0].puck_x);
}

TEST(CampaignFile, TheShippedFilesLoadAndErrorsNameTheFileAndKey) {
  // Every campaign file shipped (the folder's other file is the coordinator service's own).
  int files = 0;
  for (const auto& e : fs::directory_iterator(std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/campaign")) {
    if (e.path().extension() != ".yaml" || e.path().filename() == "coordinator.yaml") continue;
    const CampaignConfig c = load_campaign_config(e.path().string());
    EXPECT_FALSE(make_plan(c).empty()) << e.path();
    ++files;
  }
  EXPECT_GE(files, 8);
  const CampaignConfig paper = load_campaign_config(std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/campaign/paper.yaml");
  EXPECT_EQ(paper.collect_episodes, 100);
  EXPECT_EQ(paper.value_batches, 100);
  EXPECT_EQ(paper.finetune_episodes, 3000);
  EXPECT_EQ(paper.eval_every, 500);
  EXPECT_EQ(paper.eval_episodes, 100);
  EXPECT_FALSE(paper.warmup_transitions) << "the paper's campaign keeps the SAC file's warm-up";
  const CampaignConfig short_job = load_campaign_config(std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/campaign/short.yaml");
  ASSERT_TRUE(short_job.warmup_transitions);
  EXPECT_EQ(*short_job.warmup_transitions, 128);
  const std::string dir = temp_dir();
  std::ofstream(dir + "/warmup.yaml") << "name: x\nwarmup_transitions: 10\n";
  try {
    load_campaign_config(dir + "/warmup.yaml");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("warmup_transitions"), std::string::npos) << e.what();
  }
  std::ofstream(dir + "/bad.yaml") << "name: x\nhorizon_steps: 1\n";
  try {
    load_campaign_config(dir + "/bad.yaml");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("horizon_steps"), std::string::npos) << e.what();
  }
  std::ofstream(dir + "/name.yaml") << "name: 'a b'\n";
  EXPECT_THROW(load_campaign_config(dir + "/name.yaml"), config::ConfigError);
  std::ofstream(dir + "/unknown.yaml") << "name: x\nfinetune: 3\n";
  EXPECT_THROW(load_campaign_config(dir + "/unknown.yaml"), config::ConfigError);
}

TEST(CampaignRecords, RowsRoundTripAndATornLastLineIsNotAnEpisode) {
  const std::string dir = temp_dir();
  RunFolder folder(dir);
  EpisodeRecord r;
  r.episode_id = 12;
  r.index = 4;
  r.phase = Phase::kEvaluate;
  r.block = 1;
  r.attempt = 2;
  r.puck_start_x = -0.45;
  r.puck_start_y = 0.125;
  r.steps = 77;
  r.termination = "success";
  r.success = true;
  r.success_truth = 1;
  r.episode_return = 231.5;
  r.max_constraint = -3.25e-4;
  r.max_constraint_row = 18;
  r.critic_steps = 123456789012ULL;
  folder.append_episode(r);
  r.index = 5;
  r.episode_id = 13;
  folder.append_episode(r);
  {
    std::ifstream in(folder.episodes_csv());
    std::string header;
    std::getline(in, header);
    EXPECT_EQ(header, kEpisodesHeader);
  }
  auto rows = folder.read_episodes();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].episode_id, 12u);
  EXPECT_EQ(rows[0].phase, Phase::kEvaluate);
  EXPECT_EQ(rows[0].termination, "success");
  EXPECT_EQ(rows[0].max_constraint, -3.25e-4);
  EXPECT_EQ(rows[0].critic_steps, 123456789012ULL);
  EXPECT_EQ(to_csv(rows[1]), to_csv(r));
  // A crash in the middle of a row.
  std::ofstream(folder.episodes_csv(), std::ios::app) << "14,6,finetune,1";
  EXPECT_EQ(folder.read_episodes().size(), 2u);
  r.index = 6;
  r.episode_id = 15;
  folder.append_episode(r);  // cuts the torn line first
  rows = folder.read_episodes();
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[2].episode_id, 15u);
  // A malformed complete row names the file and line.
  std::ofstream(folder.episodes_csv(), std::ios::app) << "16,7,nonsense,1,1,0,0,1,horizon,0,-1,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0\n";
  try {
    folder.read_episodes();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("episodes.csv:5"), std::string::npos) << e.what();
  }
}

TEST(CampaignRecords, TheResetColumnsRoundTripNotRecordedAsNanAndMinusOne) {
  const std::string header = kEpisodesHeader, without = kEpisodesHeaderWithoutReset;
  EXPECT_EQ(header.rfind(without + ",", 0), 0u) << "the reset columns come last";
  const std::string dir = temp_dir();
  RunFolder folder(dir);
  EpisodeRecord r;
  r.episode_id = 3;
  r.index = 2;
  r.puck_start_x = -0.41;
  r.puck_start_y = 0.12;
  r.plan_x = -0.4;
  r.plan_y = 0.1;
  r.puck_start_speed = 0.05;
  r.reset_sim_s = 31.25;
  r.reset_attempts = 3;
  r.reset_operator_calls = 2;
  r.reset_operator_calls_not_seen = 1;
  r.reset_operator_calls_out_of_reach = 1;
  r.reset_faults = 4;
  r.reset_fault_pauses = 5;
  r.reset_off_target = 1;
  folder.append_episode(r);
  EpisodeRecord blank;  // a reset without figures: not recorded
  blank.episode_id = 4;
  blank.index = 3;
  folder.append_episode(blank);
  const auto rows = folder.read_episodes();
  ASSERT_EQ(rows.size(), 2u);
  const EpisodeRecord& a = rows[0];
  EXPECT_EQ(a.plan_x, -0.4);
  EXPECT_EQ(a.plan_y, 0.1);
  EXPECT_EQ(a.puck_start_speed, 0.05);
  EXPECT_EQ(a.reset_sim_s, 31.25);
  EXPECT_EQ(a.reset_attempts, 3);
  EXPECT_EQ(a.reset_operator_calls, 2);
  EXPECT_EQ(a.reset_operator_calls_not_seen, 1);
  EXPECT_EQ(a.reset_operator_calls_out_of_reach, 1);
  EXPECT_EQ(a.reset_faults, 4);
  EXPECT_EQ(a.reset_fault_pauses, 5);
  EXPECT_EQ(a.reset_off_target, 1);
  EXPECT_EQ(to_csv(a), to_csv(r));
  const EpisodeRecord& b = rows[1];
  EXPECT_TRUE(std::isnan(b.plan_x) && std::isnan(b.plan_y) && std::isnan(b.puck_start_speed) &&
              std::isnan(b.reset_sim_s));
  EXPECT_EQ(b.reset_attempts, -1);
  EXPECT_EQ(b.reset_operator_calls, -1);
  EXPECT_EQ(b.reset_faults, -1);
  EXPECT_EQ(b.reset_fault_pauses, -1);
  EXPECT_EQ(b.reset_off_target, -1);
}

// A run folder from before the reset columns (runs are resumable): its rows read, with the reset
// figures not recorded; the next append rewrites it with the whole header, the old rows' values
// unchanged; a state whose stopped row has the old columns loads.
TEST(CampaignRecords, AFileWithoutTheResetColumnsReadsAndIsRewrittenAtTheNextAppend) {
  const std::string dir = temp_dir();
  RunFolder folder(dir);
  const std::string row1 =
      "1,0,collect,0,1,-0.624098883,0.404342352,70,success,1,1,230.208422,2.90737335,-0.00873383876,17,0,"
      "-0.614244405,-0.0117046184,-0.00878193221,-0.305609975,1.38,0.410442398,69,0,0,0.0215199797,-2.00166667,0";
  const std::string row2 =
      "2,1,collect,0,1,-0.235457739,-0.34269868,66,success,1,1,230.960514,2.18061501,-0.00260405957,18,0,"
      "-0.615326978,-0.00449506216,-0.00268191885,-0.218427003,1.3,0.378285924,134,0,0,0.0215199797,-2.00333333,0";
  std::ofstream(folder.episodes_csv()) << kEpisodesHeaderWithoutReset << "\n" << row1 << "\n" << row2 << "\n";
  auto rows = folder.read_episodes();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].episode_id, 1u);
  EXPECT_EQ(rows[0].max_constraint_row, 17);
  EXPECT_EQ(rows[1].puck_start_y, -0.34269868);
  EXPECT_EQ(rows[1].replay_transitions, 134u);
  for (const auto& r : rows) {
    EXPECT_TRUE(std::isnan(r.plan_x) && std::isnan(r.reset_sim_s) && std::isnan(r.puck_start_speed));
    EXPECT_EQ(r.reset_attempts, -1);
    EXPECT_EQ(r.reset_operator_calls, -1);
    EXPECT_EQ(r.reset_off_target, -1);
  }
  EpisodeRecord next;
  next.episode_id = 3;
  next.index = 2;
  next.reset_attempts = 1;
  next.reset_sim_s = 8.5;
  folder.append_episode(next);
  std::ifstream in(folder.episodes_csv());
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, kEpisodesHeader);
  std::getline(in, line);
  EXPECT_EQ(line.rfind(row1 + ",", 0), 0u) << line;
  rows = folder.read_episodes();
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1].puck_start_y, -0.34269868);
  EXPECT_EQ(rows[1].reset_attempts, -1);
  EXPECT_EQ(rows[2].reset_attempts, 1);
  EXPECT_EQ(rows[2].reset_sim_s, 8.5);
  // A row of neither header's length names its line.
  std::ofstream(folder.episodes_csv(), std::ios::app) << row1 << ",1\n";
  try {
    folder.read_episodes();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("episodes.csv:5: expected 40 columns"), std::string::npos) << e.what();
  }
  // state.yaml with a stopped row of the old columns.
  std::ofstream(folder.state_file()) << "campaign: c1\nnext_index: 2\nvalue_pretrain_done: false\nnext_episode_id: 3\n"
                                        "next_request_id: 3\nstage: stopped\nepisode_id: 2\nattempt: 1\n"
                                        "reset_request_id: 2\nstopped: \""
                                     << row2 << "\"\n";
  const CampaignState s = load_state(folder.state_file());
  EXPECT_EQ(s.stopped.episode_id, 2u);
  EXPECT_EQ(s.stopped.reset_attempts, -1);
}

TEST(CampaignState, SavedAndLoadedAtomicallyMalformedNamesTheFile) {
  const std::string dir = temp_dir();
  RunFolder folder(dir);
  CampaignState s;
  s.campaign = "c1";
  s.next_index = 17;
  s.value_pretrain_done = true;
  s.next_episode_id = 40;
  s.next_request_id = 51;
  s.stage = "stopped";
  s.episode_id = 39;
  s.attempt = 2;
  s.reset_request_id = 50;
  s.stopped.episode_id = 39;
  s.stopped.index = 17;
  s.stopped.termination = "horizon";
  s.aborted = 3;
  s.operator_clears = 4;
  s.referee_disagreements = 5;
  save_state(folder.state_file(), s);
  EXPECT_FALSE(fs::exists(folder.state_file() + ".tmp"));
  const CampaignState l = load_state(folder.state_file());
  EXPECT_EQ(l.campaign, "c1");
  EXPECT_EQ(l.next_index, 17);
  EXPECT_TRUE(l.value_pretrain_done);
  EXPECT_EQ(l.next_episode_id, 40u);
  EXPECT_EQ(l.stage, "stopped");
  EXPECT_EQ(l.stopped.index, 17);
  EXPECT_EQ(l.stopped.termination, "horizon");
  // The campaign's counts survive restarts.
  EXPECT_EQ(l.aborted, 3u);
  EXPECT_EQ(l.operator_clears, 4u);
  EXPECT_EQ(l.referee_disagreements, 5u);
  EXPECT_EQ(load_state(dir + "/none.yaml").next_index, 0);
  std::ofstream(folder.state_file()) << "campaign: c1\nnext_index: [\n";
  try {
    load_state(folder.state_file());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("state.yaml"), std::string::npos);
  }
}

TEST(CampaignRecords, EvaluationSummary) {
  std::vector<EpisodeRecord> block(4);
  for (int i = 0; i < 4; ++i) {
    block[static_cast<std::size_t>(i)].success = i < 3;
    block[static_cast<std::size_t>(i)].success_truth = i < 2 ? 1 : 0;
    block[static_cast<std::size_t>(i)].episode_return = 10.0 * i;
    block[static_cast<std::size_t>(i)].max_puck_speed = 1.0;
    block[static_cast<std::size_t>(i)].max_constraint = i == 3 ? 2e-4 : -1e-3;
  }
  const EvaluationRecord e = summarize_evaluation(2, 500, block, 1e-4);
  EXPECT_EQ(e.episodes, 4);
  EXPECT_DOUBLE_EQ(e.success_rate, 0.75);
  EXPECT_DOUBLE_EQ(e.success_rate_truth, 0.5);
  EXPECT_DOUBLE_EQ(e.mean_return, 15.0);
  EXPECT_DOUBLE_EQ(e.max_constraint, 2e-4);
  EXPECT_EQ(e.violation_episodes, 1);
  EXPECT_EQ(group_of_row(0), ConstraintGroup::kJointLimits);
  EXPECT_EQ(group_of_row(13), ConstraintGroup::kJointLimits);
  EXPECT_EQ(group_of_row(16), ConstraintGroup::kMalletXy);
  EXPECT_EQ(group_of_row(17), ConstraintGroup::kMalletZ);
  EXPECT_EQ(group_of_row(20), ConstraintGroup::kLinks);
}

// The referee of the estimated puck, rule by rule.
hitting_task::RefereeInput at(double x, double y, double vx, double vy = 0) {
  hitting_task::RefereeInput in;
  in.puck_x = x;
  in.puck_y = y;
  in.puck_vx = vx;
  in.puck_vy = vy;
  in.mallet_x = -0.9;
  in.mallet_y = 0.0;
  return in;
}

TEST(EstimatedReferee, EveryRule) {
  hitting_task::EstimatedReferee r;
  EXPECT_EQ(r.update(at(-0.5, 0, 0)), Termination::kNone);
  EXPECT_EQ(r.update(at(0.5, 0.0, 2.0)), Termination::kNone);
  // Across the line inside the mouth: a goal pending, confirmed goal_confirm_steps later.
  EXPECT_EQ(r.update(at(0.98, 0.1, 2.0)), Termination::kNone);
  EXPECT_EQ(r.pending_goal(), Termination::kSuccess);
  for (int i = 1; i < r.config().goal_confirm_steps; ++i)
    EXPECT_EQ(r.update(at(1.0 + 0.03 * i, 0.1, 2.0)), Termination::kNone) << "waiting " << i;
  EXPECT_EQ(r.update(at(1.2, 0.1, 2.0)), Termination::kSuccess) << "not seen back";
  EXPECT_EQ(r.update(at(0.0, 0.0, -3.0)), Termination::kSuccess) << "absorbing";
  // ... or by the track lost.
  r.reset();
  EXPECT_EQ(r.update(at(0.98, 0.1, 2.0)), Termination::kNone);
  auto gone = at(0, 0, 0);
  gone.puck_lost = true;
  EXPECT_EQ(r.update(gone), Termination::kSuccess);
  // Off the post: the estimate runs past the line, then a fresh detection shows the puck back
  // inside it, moving away from the goal: no goal; once out of the mouth region it has returned.
  r.reset();
  EXPECT_EQ(r.update(at(0.98, 0.11, 1.5)), Termination::kNone);
  auto coasting = at(1.01, 0.11, 1.5);
  coasting.puck_stale = true;
  EXPECT_EQ(r.update(coasting), Termination::kNone) << "a prediction is no evidence either way";
  EXPECT_EQ(r.update(at(0.94, 0.09, -0.4)), Termination::kNone);
  EXPECT_EQ(r.pending_goal(), Termination::kNone) << "seen back: cancelled";
  for (int i = 0; i < 2 * r.config().goal_confirm_steps; ++i)
    EXPECT_EQ(r.update(at(0.93 - 0.008 * i, 0.09, -0.4)), Termination::kNone) << i;
  EXPECT_EQ(r.update(at(0.80, 0.05, -0.4)), Termination::kPuckReturned);
  // A fresh estimate inside the line but still moving in is no return.
  r.reset();
  EXPECT_EQ(r.update(at(0.98, 0.0, 1.5)), Termination::kNone);
  EXPECT_EQ(r.update(at(0.96, 0.0, 0.5)), Termination::kNone);
  EXPECT_EQ(r.pending_goal(), Termination::kSuccess);
  // With goal_confirm_steps 0 the crossing decides.
  hitting_task::EstimatedRefereeConfig at_once;
  at_once.goal_confirm_steps = 0;
  hitting_task::EstimatedReferee r0(at_once);
  EXPECT_EQ(r0.update(at(0.98, 0.1, 2.0)), Termination::kSuccess);
  r.reset();
  EXPECT_EQ(r.update(at(0.98, 0.2, 2.0)), Termination::kNone) << "beside the mouth: the rim";
  EXPECT_EQ(r.update(at(0.9, 0.2, -1.0)), Termination::kPuckReturned);
  r.reset();
  EXPECT_EQ(r.update(at(-0.98, -0.1, -1.0)), Termination::kNone);
  EXPECT_EQ(r.update(gone), Termination::kOwnGoal);
  r.reset();
  EXPECT_EQ(r.update(at(0.0, 0.6, 0.0)), Termination::kOffTable);
  // Lost in front of the far goal, heading in: a goal; elsewhere: off the table.
  r.reset();
  r.update(at(0.9, 0.05, 2.0));
  auto lost = at(0, 0, 0);
  lost.puck_lost = true;
  EXPECT_EQ(r.update(lost), Termination::kSuccess);
  r.reset();
  r.update(at(0.2, 0.05, 2.0));
  EXPECT_EQ(r.update(lost), Termination::kOffTable);
  // The estimator's prediction bouncing a puck that went into the goal mouth (stale: no fresh
  // detection) is not a return; the track then lost heading in is a goal.
  r.reset();
  EXPECT_EQ(r.update(at(0.9, 0.05, 2.0)), Termination::kNone);
  auto bounced = at(0.92, 0.05, -1.5);
  bounced.puck_stale = true;
  EXPECT_EQ(r.update(bounced), Termination::kNone);
  EXPECT_EQ(r.update(lost), Termination::kSuccess);
  // The same turn-around from a fresh detection in front of the mouth decides nothing either; once
  // the puck is back out of that region it has returned.
  r.reset();
  EXPECT_EQ(r.update(at(0.9, 0.05, 2.0)), Termination::kNone);
  EXPECT_EQ(r.update(at(0.93, 0.05, -1.5)), Termination::kNone);
  EXPECT_EQ(r.update(at(0.85, 0.05, -1.5)), Termination::kNone);
  EXPECT_EQ(r.update(at(0.80, 0.05, -1.5)), Termination::kPuckReturned);
  r.reset();
  EXPECT_EQ(r.update(at(0.93, 0.3, -1.5)), Termination::kPuckReturned) << "off the rim beside the mouth";
  // Stopped: only after a hit, hit_confirm_steps later, on the robot's half, slow.
  r.reset();
  for (int i = 0; i < 30; ++i) EXPECT_EQ(r.update(at(-0.5, 0.0, 0.0)), Termination::kNone) << "never hit";
  auto hit = at(-0.5, 0.0, 0.0);
  hit.mallet_x = -0.55;
  EXPECT_EQ(r.update(hit), Termination::kNone);
  EXPECT_TRUE(r.hit());
  for (int i = 0; i < 3 * r.config().hit_confirm_steps; ++i)
    EXPECT_EQ(r.update(at(-0.5, 0.0, 0.01)), Termination::kNone) << "a close pass that never moved the puck: " << i;
  EXPECT_EQ(r.update(at(-0.5, 0.0, 0.3)), Termination::kNone) << "moving: it was hit";
  EXPECT_EQ(r.update(at(-0.5, 0.0, 0.01)), Termination::kPuckStopped);
}


// A referee trace written by the coordinator reads back row for row, and replaying it gives the
// verdict of the referee that wrote it; a damaged file names its line.
TEST(RefereeTrace, RoundTripAndReplay) {
  const std::string dir = temp_dir();
  const RunFolder folder(dir);
  std::vector<RefereeTraceRow> rows;
  // A shot off the post: the estimate runs past the line (steps 1-3), is seen back (4-9).
  const double xs[] = {0.90, 0.95, 0.99, 1.01, 0.93, 0.91, 0.89, 0.86, 0.83, 0.80};
  for (int k = 0; k < 10; ++k) {
    RefereeTraceRow r;
    r.kind = k < 3 ? "world" : "after";
    r.step = static_cast<std::uint32_t>(k + 1);
    r.stamp_ns = 1'000'000'000LL + 20'000'000LL * k;
    r.in = at(xs[k], 0.11, k < 4 ? 1.5 : -0.8);
    r.in.puck_stale = k == 3;
    r.verdict = k < 2 ? "none" : "success";
    r.truth_valid = true;
    r.truth_x = std::min(xs[k], 0.94);
    r.truth_event = k >= 3 ? "returned" : "none";
    rows.push_back(r);
  }
  RefereeTraceRow t;
  t.kind = "truth";
  t.truth_event = "returned";
  rows.push_back(t);
  const std::string path = folder.write_referee_trace(7, rows);
  const auto back = read_referee_trace(path);
  ASSERT_EQ(back.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(back[i].kind, rows[i].kind);
    EXPECT_EQ(back[i].step, rows[i].step);
    EXPECT_EQ(back[i].stamp_ns, rows[i].stamp_ns);
    EXPECT_DOUBLE_EQ(back[i].in.puck_x, rows[i].in.puck_x);
    EXPECT_EQ(back[i].in.puck_stale, rows[i].in.puck_stale);
    EXPECT_EQ(back[i].verdict, rows[i].verdict);
    EXPECT_EQ(back[i].truth_event, rows[i].truth_event);
  }
  EXPECT_FALSE(trace_truth_goal(back));
  hitting_task::EstimatedRefereeConfig at_once;
  at_once.goal_confirm_steps = 0;
  RefereeReplay p = replay_referee(back, at_once, 150);
  EXPECT_EQ(p.termination, Termination::kSuccess) << "the crossing decides: a false goal";
  EXPECT_EQ(p.final_step, 3u);
  EXPECT_EQ(p.final_stamp_ns, back[2].stamp_ns);
  p = replay_referee(back, {}, 150);
  EXPECT_EQ(p.termination, Termination::kPuckReturned) << "seen back with hindsight";
  EXPECT_EQ(p.final_step, 10u);
  EXPECT_EQ(replay_referee(back, {}, 5).termination, Termination::kHorizon) << "cancelled before the horizon";
  // A goal pending at the horizon counts, and the episode ends at its crossing.
  std::vector<RefereeTraceRow> cut(back.begin(), back.begin() + 5);
  cut[4].in = at(1.03, 0.11, 1.5);
  p = replay_referee(cut, {}, 5);
  EXPECT_EQ(p.termination, Termination::kSuccess);
  EXPECT_EQ(p.final_step, 3u) << "the crossing";
  // The ground truth within its window after the last world state.
  std::vector<RefereeTraceRow> goal = back;
  goal[9].truth_event = "goal_opponent";
  EXPECT_TRUE(trace_truth_goal(goal));
  EXPECT_TRUE(trace_truth_goal(goal, back[2].stamp_ns)) << "140 ms after the crossing: within the 0.5 s";
  EXPECT_FALSE(trace_truth_goal(goal, back[2].stamp_ns, 100'000'000)) << "beyond a 0.1 s window";
  EXPECT_TRUE(trace_truth_goal(goal, back[6].stamp_ns, 100'000'000));
  EXPECT_FALSE(trace_truth_goal(goal, back[2].stamp_ns, 0)) << "at the horizon: not after it";
  // The previous episode's goal still latched in the first rows is not this episode's.
  std::vector<RefereeTraceRow> latched = back;
  latched[0].truth_event = latched[1].truth_event = "goal_opponent";
  EXPECT_FALSE(trace_truth_goal(latched));
  // Damage.
  std::ofstream(path, std::ios::app) << "world,1,2,3\n";
  try {
    read_referee_trace(path);
    ADD_FAILURE() << "a short row was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":13: expected 19 columns"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}


// The referee on real traces (test/data/real_world_traces/referee: a real-world campaign over DDS,
// frame synchronisation on): 12 shots off the posts or the rim beside the mouth whose estimate ran
// past the goal line (the crossing alone judged each a goal; the plant did not score), and 4 goals
// that entered close to a post (|y| 0.09-0.11 m at the crossing). With hindsight every one is
// judged as the plant's ground truth says; the goals end at their crossing.
TEST(RefereeTrace, RealShotsOffThePostsAndGoalsBesideThemAreJudgedRight) {
  const fs::path dir = fs::path(AIRHOCKEY_SOURCE_DIR) / "common/campaign/test/data/real_world_traces/referee";
  hitting_task::EstimatedRefereeConfig at_once;
  at_once.goal_confirm_steps = 0;
  int traces = 0, goals = 0, wrong_at_once = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const auto rows = read_referee_trace(e.path().string());
    ASSERT_FALSE(rows.empty()) << e.path();
    ++traces;
    const RefereeReplay r = replay_referee(rows, {}, 150);
    const bool truth =
        trace_truth_goal(rows, r.final_stamp_ns, r.termination == Termination::kHorizon ? 0 : 500'000'000);
    goals += truth ? 1 : 0;
    EXPECT_EQ(r.termination == Termination::kSuccess, truth)
        << e.path().filename() << ": " << hitting_task::to_string(r.termination) << " at step " << r.final_step;
    if (r.termination == Termination::kSuccess) {
      // The last world state of a goal is its crossing: the estimate at the line, inside the mouth.
      const auto at = std::find_if(rows.begin(), rows.end(), [&](const RefereeTraceRow& x) {
        return (x.kind == "world" || x.kind == "after") && x.step == r.final_step;
      });
      ASSERT_NE(at, rows.end());
      EXPECT_GE(at->in.puck_x, 0.974);
      EXPECT_LT(at->in.puck_x, 1.05);
    }
    const RefereeReplay old = replay_referee(rows, at_once, 150);
    wrong_at_once += (old.termination == Termination::kSuccess) != truth ? 1 : 0;
  }
  std::printf("real traces: %d (%d goals); the crossing alone judged %d wrong, with hindsight 0\n", traces, goals,
              wrong_at_once);
  EXPECT_EQ(traces, 16);
  EXPECT_EQ(goals, 4);
  EXPECT_EQ(wrong_at_once, 12) << "the traces are the hard cases";
}

}  // namespace
}  // namespace airhockey::campaign
