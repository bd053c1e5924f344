// finetune_probe, the in-process fine-tuning scheme, run as the program it is: a seed reproduces a
// run exactly (every episode's row, with SAC updates in it: 75 collection episodes pass the 4096
// warm-up transitions), another seed gives another run, and --run-dir writes the campaign's
// evaluations.csv that `airhockey campaign compare` reads (its rows match the program's own
// evaluation lines).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "campaign_report/report.hpp"
#include "test_env.hpp"

namespace {
namespace fs = std::filesystem;
using airhockey::testing::bin;
using airhockey::testing::make_temp_dir;
using airhockey::testing::read_file;

// Runs the probe with `seed` into dir/<name>.csv, dir/<name>/ and dir/<name>.log.
std::string run(const std::string& dir, const std::string& name, int seed) {
  const std::string command = bin("finetune_probe") +
                              " --profile real_world --collect 75 --value-batches 2 --value-steps 20 --finetune 6"
                              " --eval-every 3 --eval-episodes 4 --seed " +
                              std::to_string(seed) + " --csv " + dir + "/" + name + ".csv --run-dir " + dir + "/" +
                              name + " > " + dir + "/" + name + ".log 2>&1";
  EXPECT_EQ(std::system(command.c_str()), 0) << read_file(dir + "/" + name + ".log");
  return read_file(dir + "/" + name + ".csv");
}

TEST(FinetuneProbe, ASeedReproducesTheRunAndWritesTheCampaignsEvaluations) {
  const std::string dir = make_temp_dir();
  const std::string a = run(dir, "a", 5), b = run(dir, "b", 5), c = run(dir, "c", 6);
  // 75 collection + 3 x 4 evaluation + 6 fine-tuning rows and the header.
  ASSERT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 75 + 12 + 6) << a;
  EXPECT_EQ(a, b) << "the same seed: the same run, episode for episode";
  EXPECT_NE(a, c) << "another seed: another run";
  const std::string log = read_file(dir + "/a.log");
  EXPECT_NE(log.find("value pre-training: 2 batches of 20"), std::string::npos) << log;

  const auto rows = airhockey::campaign_report::read_evaluations(dir + "/a/evaluations.csv");
  ASSERT_EQ(rows.size(), 3u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].evaluation, static_cast<int>(i));
    EXPECT_EQ(rows[i].finetune_episodes, static_cast<int>(3 * i));
    EXPECT_EQ(rows[i].episodes, 4);
    EXPECT_DOUBLE_EQ(rows[i].success_rate, rows[i].success_rate_truth);
    char line[96];
    std::snprintf(line, sizeof(line), "evaluation after %4d fine-tuning episodes: success %.2f", 3 * static_cast<int>(i),
                  rows[i].success_rate);
    EXPECT_NE(log.find(line), std::string::npos) << line << "\n" << log;
  }
  fs::remove_all(dir);
}

}  // namespace
