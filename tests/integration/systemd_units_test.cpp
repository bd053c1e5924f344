// The service units of deploy/systemd: `systemd-analyze verify` accepts the launcher
// unit template for every host of the lab manifest, with the robot PC's real-time drop-in, and
// prints no warning about them (an unknown key is a warning, not an error, so the output is
// checked too); a unit with a misspelt key or a missing executable is refused, so the check can
// fail. The units are verified as installed, with the paths pointed at this build.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "test_env.hpp"

namespace airhockey {
namespace {

namespace fs = std::filesystem;

// Runs a shell command; its exit status and combined output.
std::pair<int, std::string> run(const std::string& command) {
  std::string out;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return {-1, "popen failed"};
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) s.replace(at, from.size(), to);
  return s;
}

TEST(SystemdUnits, TheLauncherUnitAndTheRealTimeDropInVerify) {
  const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string src(source);
  const auto [has, where] = run("command -v systemd-analyze");
  ASSERT_EQ(has, 0) << "systemd-analyze not found: install systemd (deploy/install-deps.sh)";

  const std::string dir = testing::make_temp_dir();
  const std::string unit = testing::read_file(src + "/deploy/systemd/airhockey@.service");
  ASSERT_NE(unit.find("ExecStart=/usr/bin/airhockey launch"), std::string::npos);
  std::ofstream(dir + "/airhockey@.service")
      << replace_all(replace_all(unit, "/usr/bin/airhockey", testing::bin("airhockey")), "/etc/airhockey/airhockey.env",
                     src + "/deploy/systemd/airhockey.env");
  fs::copy(src + "/deploy/systemd/airhockey@robot.service.d", dir + "/airhockey@robot.service.d");
  // Every host of the lab manifest.
  const std::string manifest = testing::read_file(src + "/configs/launch/lab.yaml");
  for (const char* host : {"robot", "vision", "learner"}) {
    EXPECT_NE(manifest.find(std::string("[") + host + "]"), std::string::npos) << host << " is not a host of lab.yaml";
    const auto [rc, out] = run("cd " + dir + " && systemd-analyze verify ./airhockey@" + host + ".service");
    std::printf("systemd-analyze verify airhockey@%s.service: exit %d%s%s\n", host, rc, out.empty() ? "" : ": ", out.c_str());
    EXPECT_EQ(rc, 0) << out;
    EXPECT_EQ(out.find("airhockey@"), std::string::npos) << "a warning about our units:\n" << out;
  }
  // The drop-in is the robot's only, and it is read: a misspelt key in it is reported.
  EXPECT_NE(testing::read_file(dir + "/airhockey@robot.service.d/realtime.conf").find("LimitRTPRIO=99"), std::string::npos);
  std::ofstream(dir + "/airhockey@robot.service.d/realtime.conf", std::ios::app) << "LimitRTPRIOO=99\n";
  {
    const auto [rc, out] = run("cd " + dir + " && systemd-analyze verify ./airhockey@robot.service");
    EXPECT_NE(out.find("Unknown key 'LimitRTPRIOO'"), std::string::npos) << "exit " << rc << ": " << out;
  }
  // A unit whose executable is missing is refused.
  std::ofstream(dir + "/broken@.service") << replace_all(unit, "/usr/bin/airhockey", dir + "/no-such-airhockey");
  {
    const auto [rc, out] = run("cd " + dir + " && systemd-analyze verify ./broken@robot.service");
    EXPECT_NE(rc, 0) << out;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
