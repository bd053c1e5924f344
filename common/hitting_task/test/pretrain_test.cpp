// airhockey-pretrain as a process: killed (SIGKILL, a crash) and interrupted (SIGINT, Ctrl-C)
// mid-run, then restarted with the same command: it resumes from its checkpoint and replay file,
// no completed episode is lost, metrics rows stay one per episode, and the run finishes.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hitting_task/task_config.hpp"
#include "sac/replay_buffer.hpp"

namespace fs = std::filesystem;

namespace {

std::string bin(const std::string& name) {
  const char* dir = std::getenv("AIRHOCKEY_BIN_DIR");
  return std::string(dir ? dir : ".") + "/" + name;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A small, fast run: 40-step episodes, small networks, updates from 100 transitions on.
std::string write_configs(const std::string& dir, int total_steps) {
  const std::string cfg = airhockey::hitting_task::default_config_dir();
  std::ofstream(dir + "/task.yaml") << "profile: nominal\nsim_config_dir: " << cfg << "/../sim\n"
                                    << "safety_config: " << cfg << "/../safety/safety.yaml\n"
                                    << "horizon: 40\nseed: 3\n";
  std::ofstream(dir + "/sac.yaml") << "hidden: [32, 32]\nactivation: relu\ninitial_replay_size: 100\n"
                                   << "warmup_transitions: 100\nreplay_capacity: 50000\nseed: 4\n";
  std::ofstream(dir + "/pretrain.yaml") << "task_file: task.yaml\nsac_file: sac.yaml\ntotal_steps: " << total_steps
                                        << "\neval_every_steps: 600\neval_episodes: 2\nplot: true\n";
  return dir + "/pretrain.yaml";
}

pid_t start(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

// Complete data rows of a CSV file.
std::vector<std::vector<std::string>> csv_rows(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(read_text(path));
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      header = false;
      continue;
    }
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    rows.push_back(f);
  }
  return rows;
}

bool wait_rows(const std::string& path, std::size_t n, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (csv_rows(path).size() >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

std::vector<std::vector<float>> replay_rewards(const std::string& path) {
  std::vector<std::vector<float>> out;
  airhockey::sac::ReplayBuffer::read_file(path, [&](const airhockey::sac::Episode& e) { out.push_back(e.rewards); });
  return out;
}

// Every episode of a replay file, whole: observations, actions, rewards, next observations,
// terminal flags.
std::vector<airhockey::sac::Episode> replay_episodes(const std::string& path) {
  std::vector<airhockey::sac::Episode> out;
  airhockey::sac::ReplayBuffer::read_file(path, [&](const airhockey::sac::Episode& e) { out.push_back(e); });
  return out;
}

// The episodes completed before a kill are in the file after the restart, first and unchanged in
// every number (the same floats, compared exactly) and every terminal flag.
void expect_same_first_episodes(const std::vector<airhockey::sac::Episode>& before,
                                const std::vector<airhockey::sac::Episode>& after) {
  ASSERT_GE(after.size(), before.size());
  for (std::size_t i = 0; i < before.size(); ++i) {
    const auto& b = before[i];
    const auto& a = after[i];
    ASSERT_EQ(a.size(), b.size()) << "episode " << i;
    EXPECT_EQ(a.obs, b.obs) << "episode " << i;
    EXPECT_EQ(a.actions, b.actions) << "episode " << i;
    EXPECT_EQ(a.rewards, b.rewards) << "episode " << i;
    EXPECT_EQ(a.next_obs, b.next_obs) << "episode " << i;
    EXPECT_EQ(a.terminals, b.terminals) << "episode " << i;
  }
}

// Final checks shared by both tests: one metrics row per replay episode, in order, steps adding up.
void check_finished_run(const std::string& run, int total_steps) {
  const auto rewards = replay_rewards(run + "/replay.bin");
  const auto rows = csv_rows(run + "/metrics.csv");
  ASSERT_EQ(rows.size(), rewards.size());
  long long steps = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(std::stoull(rows[i][0]), i) << "metrics row " << i;
    ASSERT_EQ(std::stoull(rows[i][2]), rewards[i].size()) << "episode " << i;
    double ret = 0;
    for (float r : rewards[i]) ret += r;
    EXPECT_NEAR(std::stod(rows[i][3]), ret, 1e-3 * (1 + std::abs(ret))) << "episode " << i;
    steps += static_cast<long long>(rewards[i].size());
    EXPECT_EQ(std::stoll(rows[i][1]), steps);
  }
  EXPECT_GE(steps, total_steps);
  EXPECT_GE(csv_rows(run + "/eval.csv").size(), 2u);
  EXPECT_TRUE(fs::exists(run + "/policy.pt"));
  EXPECT_TRUE(fs::exists(run + "/curve.png"));
}

}  // namespace

TEST(Pretrain, KilledMidRunResumesFromTheCheckpointLosingNoCompletedEpisode) {
  char tmpl[] = "/tmp/airhockey_pretrainXXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const int total = 1600;
  const std::string config = write_configs(dir, total);
  const std::string run = dir + "/run";
  const std::vector<std::string> cmd{bin("airhockey-pretrain"), "--config", config, "--out", run, "--no-progress"};

  const pid_t first = start(cmd, dir + "/first.log");
  ASSERT_TRUE(wait_rows(run + "/metrics.csv", 8, std::chrono::seconds(120))) << read_text(dir + "/first.log");
  kill(first, SIGKILL);
  EXPECT_EQ(wait_exit(first, std::chrono::seconds(10)), 128 + SIGKILL);
  const auto before = replay_episodes(run + "/replay.bin");
  ASSERT_GE(before.size(), 7u);
  std::printf("killed after %zu completed episodes (%zu metrics rows)\n", before.size(),
              csv_rows(run + "/metrics.csv").size());

  const pid_t second = start(cmd, dir + "/second.log");
  ASSERT_EQ(wait_exit(second, std::chrono::seconds(240)), 0) << read_text(dir + "/second.log");
  const std::string log = read_text(dir + "/second.log");
  std::printf("%s", log.c_str());
  EXPECT_NE(log.find("resumed from " + run + ": " + std::to_string(before.size()) + " episodes"), std::string::npos)
      << log;
  EXPECT_NE(log.find("done at"), std::string::npos);

  // Every episode completed before the kill is still there, bit for bit.
  const auto after = replay_episodes(run + "/replay.bin");
  ASSERT_GT(after.size(), before.size());
  expect_same_first_episodes(before, after);
  check_finished_run(run, total);
  fs::remove_all(dir);
}

TEST(Pretrain, InterruptedWithCtrlCCheckpointsAndResumes) {
  char tmpl[] = "/tmp/airhockey_pretrainXXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const int total = 1200;
  const std::string config = write_configs(dir, total);
  const std::string run = dir + "/run";
  const std::vector<std::string> cmd{bin("airhockey-pretrain"), "--config", config, "--out", run, "--no-progress"};

  const pid_t first = start(cmd, dir + "/first.log");
  ASSERT_TRUE(wait_rows(run + "/metrics.csv", 5, std::chrono::seconds(120))) << read_text(dir + "/first.log");
  kill(first, SIGINT);
  ASSERT_EQ(wait_exit(first, std::chrono::seconds(60)), 0) << read_text(dir + "/first.log");
  EXPECT_NE(read_text(dir + "/first.log").find("run the same command again to resume"), std::string::npos);
  // A clean stop: the checkpoint includes every episode of the replay.
  const auto before = replay_episodes(run + "/replay.bin");
  const std::string progress = read_text(run + "/progress.yaml");
  EXPECT_NE(progress.find("episodes: " + std::to_string(before.size()) + "\n"), std::string::npos) << progress;

  const pid_t second = start(cmd, dir + "/second.log");
  ASSERT_EQ(wait_exit(second, std::chrono::seconds(240)), 0) << read_text(dir + "/second.log");
  const std::string log = read_text(dir + "/second.log");
  EXPECT_NE(log.find("resumed from " + run + ": " + std::to_string(before.size()) + " episodes"), std::string::npos)
      << log;
  EXPECT_NE(log.find("checkpoint at episode " + std::to_string(before.size())), std::string::npos) << log;
  EXPECT_EQ(log.find("gradient steps owed"), std::string::npos) << "nothing owed after a clean stop";
  const auto after = replay_episodes(run + "/replay.bin");
  expect_same_first_episodes(before, after);
  check_finished_run(run, total);
  fs::remove_all(dir);
}

namespace {
// The mean return of an evaluation row of eval.csv (column 4), by index.
double eval_return(const std::string& run, std::size_t row) {
  const auto rows = csv_rows(run + "/eval.csv");
  if (rows.size() <= row || rows[row].size() < 5) return std::nan("");
  return std::stod(rows[row][4]);
}
}  // namespace

// initial_agent: a fresh run folder starts from another run's networks, so its evaluation at 0
// steps is that run's final evaluation (the same deterministic policy on the same fixed starts);
// without the key the evaluation at 0 is a random network's.
TEST(Pretrain, InitialAgentStartsFromTheCheckpointsNetworks) {
  char tmpl[] = "/tmp/airhockey_pretrainXXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string config = write_configs(dir, 600);
  const std::string first = dir + "/first";
  ASSERT_EQ(wait_exit(start({bin("airhockey-pretrain"), "--config", config, "--out", first, "--no-progress"},
                            dir + "/first.log"),
                      std::chrono::seconds(240)),
            0)
      << read_text(dir + "/first.log");
  const std::size_t last = csv_rows(first + "/eval.csv").size() - 1;
  ASSERT_GE(last, 1u);

  std::ofstream(dir + "/continue.yaml") << "task_file: task.yaml\nsac_file: sac.yaml\ntotal_steps: 40\n"
                                        << "eval_every_steps: 600\neval_episodes: 2\nplot: false\ninitial_agent: "
                                        << first << "/agent.ckpt\n";
  const std::string second = dir + "/second";
  ASSERT_EQ(wait_exit(start({bin("airhockey-pretrain"), "--config", dir + "/continue.yaml", "--out", second,
                             "--no-progress"},
                            dir + "/second.log"),
                      std::chrono::seconds(120)),
            0)
      << read_text(dir + "/second.log");
  EXPECT_NE(read_text(dir + "/second.log").find("a new run from the networks and temperature of"), std::string::npos);
  std::printf("first run's last evaluation return %.4f; the continued run's evaluation at 0 steps %.4f\n",
              eval_return(first, last), eval_return(second, 0));
  EXPECT_NEAR(eval_return(second, 0), eval_return(first, last), 1e-3);
  EXPECT_NE(eval_return(first, 0), eval_return(first, last)) << "the first run learned nothing: the test proves nothing";
  // A fresh run's replay: only its own episodes.
  EXPECT_EQ(replay_episodes(second + "/replay.bin").size(), csv_rows(second + "/metrics.csv").size());

  // A missing initial_agent file is a config error naming the key.
  std::ofstream(dir + "/bad.yaml") << "task_file: task.yaml\nsac_file: sac.yaml\ninitial_agent: nowhere.ckpt\n";
  const pid_t bad = start({bin("airhockey-pretrain"), "--config", dir + "/bad.yaml", "--out", dir + "/bad",
                           "--no-progress"},
                          dir + "/bad.log");
  EXPECT_NE(wait_exit(bad, std::chrono::seconds(60)), 0);
  EXPECT_NE(read_text(dir + "/bad.log").find("initial_agent"), std::string::npos) << read_text(dir + "/bad.log");
  fs::remove_all(dir);
}
