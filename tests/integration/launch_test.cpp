// The launcher with real services: starts a manifest, `airhockey status` sees them and their
// topic rates, a killed service is restarted, Ctrl-C stops everything, and no process and no
// /dev/shm file is left behind.
#include <gtest/gtest.h>

#include <signal.h>

#include <fstream>
#include <regex>

#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

std::vector<pid_t> started_pids(const std::string& launcher_output, const std::string& service) {
  std::vector<pid_t> pids;
  const std::regex re("started " + service + " \\(pid ([0-9]+)\\)");
  for (auto it = std::sregex_iterator(launcher_output.begin(), launcher_output.end(), re); it != std::sregex_iterator(); ++it)
    pids.push_back(static_cast<pid_t>(std::stol((*it)[1].str())));
  return pids;
}

/// Processes whose command line contains `needle`.
std::vector<pid_t> processes_with(const std::string& needle) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = testing::read_file(e.path().string() + "/cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find(needle) != std::string::npos) out.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return out;
}

TEST(Launch, StartsRestartsStopsAndLeavesNothingBehind) {
  const auto shm_before = testing::shm_files();
  const std::string dir = testing::make_temp_dir();
  const std::string domain = std::to_string(testing::unique_domain());
  const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string manifest = dir + "/manifest.yaml";
  std::ofstream(manifest) << "name: itest\n"
                             "log_dir: " << dir << "/logs\n"
                             "stop_timeout_s: 5\n"
                             "services:\n"
                             "  - name: health\n"
                             "    executable: airhockey-health\n"
                             "    config: " << source << "/configs/health.yaml\n"
                             "  - name: stream\n"
                             "    executable: airhockey-dds-peer\n"
                             "    args: [--role, pub, --topic, airhockey/robot/joint_state, --count, '100000000',\n"
                             "           --rate-hz, '1000', --wait-readers, '0']\n"
                             "    restart: on-failure\n"
                             "    restart_delay_s: 0.5\n";

  auto launch = testing::start_logged({testing::bin("airhockey"), "launch", manifest, "--domain", domain}, dir, "launch");
  ASSERT_TRUE(launch.wait_for_output("started stream", 20s)) << launch.output();

  // The operator's view: both services alive, the stream at its rate.
  auto status = testing::start_logged({testing::bin("airhockey"), "status", "--domain", domain, "--listen-s", "3.5",
                                       "--expect", "health", "--expect", "dds_peer_pub"},
                                      dir, "status");
  const auto status_exit = status.process.wait_for(30s);
  ASSERT_TRUE(status_exit.has_value());
  const std::string table = status.output();
  std::cout << table << std::flush;
  EXPECT_TRUE(status_exit->success()) << table;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(table, m, std::regex("airhockey/robot/joint_state +1 +0 +([0-9.]+)"))) << table;
  const double rate = std::stod(m[1].str());
  EXPECT_GT(rate, 900.0) << table;
  EXPECT_LT(rate, 1100.0) << table;

  // Kill the stream: the launcher restarts it.
  const auto first = started_pids(launch.output(), "stream");
  ASSERT_EQ(first.size(), 1u);
  const auto health_pids = started_pids(launch.output(), "health");
  ASSERT_EQ(health_pids.size(), 1u);
  kill(first[0], SIGKILL);
  ASSERT_TRUE(launch.wait_for_output("restarting", 10s)) << launch.output();
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (started_pids(launch.output(), "stream").size() < 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(50ms);
  const auto after = started_pids(launch.output(), "stream");
  ASSERT_EQ(after.size(), 2u) << launch.output();
  EXPECT_NE(after[1], first[0]);
  EXPECT_EQ(kill(after[1], 0), 0) << "the restarted stream runs";
  std::this_thread::sleep_for(1s);

  // Ctrl-C: everything stops, cleanly.
  kill(launch.process.pid(), SIGINT);
  const auto launch_exit = launch.process.wait_for(30s);
  ASSERT_TRUE(launch_exit.has_value()) << launch.output();
  EXPECT_TRUE(launch_exit->success()) << launch.output();
  EXPECT_NE(launch.output().find("all services stopped"), std::string::npos) << launch.output();
  EXPECT_NE(kill(after[1], 0), 0);
  EXPECT_NE(kill(health_pids[0], 0), 0);
  EXPECT_TRUE(processes_with("--domain " + domain).empty()) << "a service of this test still runs";
  EXPECT_TRUE(fs::exists(dir + "/logs/health.log"));
  EXPECT_NE(testing::read_file(dir + "/logs/health.log").find("dds_peer_pub"), std::string::npos)
      << "the health monitor saw the stream";

  const std::set<std::string> left = testing::shm_files_left(shm_before);
  std::string names;
  for (const auto& f : left) names += f + " ";
  EXPECT_TRUE(left.empty()) << "left in /dev/shm: " << names;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
