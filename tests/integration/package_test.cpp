// The Debian package (cmake/Packaging.cmake): CPack builds it from this build; its
// control data declares Debian dependencies that this Debian 12 machine satisfies; it holds the
// programs, the data files, the shipped policy, the units and the security script; and, unpacked
// into a folder of its own (dpkg-deb -x: the files of `dpkg -i` without touching this machine's
// /usr), its `airhockey` runs the demo set from the package's own files, with `airhockey status`
// seeing every service.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <regex>
#include <set>
#include <sstream>

#include "test_env.hpp"

namespace airhockey {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

/// Runs a shell command; its exit status and its output (stdout and stderr).
std::pair<int, std::string> run(const std::string& command) {
  std::string out;
  FILE* p = popen(("(" + command + ") 2>&1").c_str(), "r");
  if (!p) return {-1, ""};
  std::array<char, 4096> buffer{};
  while (fgets(buffer.data(), buffer.size(), p)) out += buffer.data();
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

class Package : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::make_temp_dir());
    const std::string build = fs::path(testing::bin("airhockey")).parent_path().parent_path().string();
    const auto [code, out] = run("cd '" + build + "' && cpack -G DEB -B '" + *dir_ + "' --config CPackConfig.cmake");
    log_ = new std::string(out);
    for (const auto& e : fs::directory_iterator(*dir_))
      if (e.path().extension() == ".deb") deb_ = new std::string(e.path().string());
    if (code != 0 && deb_) {
      delete deb_;
      deb_ = nullptr;
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete log_;
    delete deb_;
  }
  void SetUp() override { ASSERT_NE(deb_, nullptr) << "cpack made no package:\n" << *log_; }

  static std::string* dir_;
  static std::string* log_;
  static std::string* deb_;
};
std::string* Package::dir_ = nullptr;
std::string* Package::log_ = nullptr;
std::string* Package::deb_ = nullptr;

TEST_F(Package, DeclaresDebianDependenciesThatThisMachineSatisfies) {
  const auto [code, depends] = run("dpkg-deb -f '" + *deb_ + "' Depends");
  ASSERT_EQ(code, 0) << depends;
  std::printf("Depends: %s", depends.c_str());
  // The libraries it links, found by dpkg-shlibdeps, and the programs it runs.
  for (const char* p : {"libfastrtps2.9", "libtorch1.13", "libmujoco2.2.2", "libyaml-cpp0.7", "gnuplot-nox", "openssl",
                        "fastdds-tools"})
    EXPECT_NE(depends.find(p), std::string::npos) << p << " not declared: " << depends;
  // Each dependency (one of its alternatives) is installed here, or provided by an installed
  // package (libspdlog1.10 provides libspdlog1.10-fmt9): `dpkg -i` would find them.
  const auto [qcode, installed_list] =
      run("dpkg-query -W -f='${db:Status-Abbrev}|${Package}|${Provides}\\n' | grep '^ii'");
  ASSERT_EQ(qcode, 0) << installed_list;
  std::set<std::string> installed;
  {
    std::stringstream lines(installed_list);
    std::string line;
    const std::regex name_re(R"(([a-z0-9][a-z0-9.+-]+))");
    while (std::getline(lines, line)) {
      const auto bar1 = line.find('|'), bar2 = line.find('|', bar1 + 1);
      if (bar1 == std::string::npos || bar2 == std::string::npos) continue;
      installed.insert(line.substr(bar1 + 1, bar2 - bar1 - 1));
      std::stringstream provides(line.substr(bar2 + 1));
      std::string p;
      std::smatch m;
      while (std::getline(provides, p, ','))
        if (std::regex_search(p, m, name_re)) installed.insert(m[1].str());
    }
  }
  EXPECT_TRUE(installed.count("libfastrtps2.9")) << installed_list;
  std::stringstream ss(depends);
  std::string dependency;
  int n = 0;
  while (std::getline(ss, dependency, ',')) {
    bool any = false;
    std::stringstream alternatives(dependency);
    std::string alternative;
    while (std::getline(alternatives, alternative, '|')) {
      std::smatch m;
      if (!std::regex_search(alternative, m, std::regex(R"(([a-z0-9][a-z0-9.+-]+))"))) continue;
      any = any || installed.count(m[1].str()) > 0;
    }
    EXPECT_TRUE(any) << "not installed here: " << dependency;
    ++n;
  }
  EXPECT_GE(n, 10);
}

TEST_F(Package, HoldsTheProgramsDataUnitsAndSecurityScript) {
  const auto [code, list] = run("dpkg-deb -c '" + *deb_ + "'");
  ASSERT_EQ(code, 0) << list;
  for (const char* f : {"./usr/bin/airhockey", "./usr/bin/airhockey-safety", "./usr/bin/airhockey-simulator",
                        "./usr/bin/airhockey-learner", "./usr/bin/airhockey-coordinator", "./usr/bin/airhockey-campaign",
                        "./usr/bin/airhockey-security", "./usr/bin/airhockey-record", "./usr/bin/airhockey-pretrain",
                        "./usr/share/airhockey/configs/dds/profiles.xml", "./usr/share/airhockey/configs/policy/pretrained_nominal.pt",
                        "./usr/share/airhockey/configs/campaign/short.yaml",
                        "./usr/share/airhockey/common/physics/models/iiwa_airhockey.xml",
                        "./usr/share/airhockey/deploy/security/make-pki.sh", "./usr/share/airhockey/idl/robot.idl",
                        "./usr/lib/systemd/system/airhockey@.service",
                        "./usr/lib/systemd/system/airhockey@robot.service.d/realtime.conf", "./etc/airhockey/airhockey.env",
                        "./usr/lib/sysctl.d/60-airhockey-dds.conf"})
    EXPECT_NE(list.find(std::string(f) + "\n"), std::string::npos) << f << " missing from the package";
  // No test or benchmark program.
  for (const char* f : {"airhockey-dds-peer", "airhockey-safety-client", "airhockey-sim-probe", "_bench"})
    EXPECT_EQ(list.find(f), std::string::npos) << f << " is in the package";
  const auto [c2, conffiles] = run("dpkg-deb --ctrl-tarfile '" + *deb_ + "' | tar -xO ./conffiles");
  EXPECT_NE(conffiles.find("/etc/airhockey/airhockey.env"), std::string::npos) << conffiles;
}

TEST_F(Package, UnpackedItsAirhockeyRunsTheDemoSetFromItsOwnFiles) {
  const std::string root = *dir_ + "/root";
  ASSERT_EQ(run("dpkg-deb -x '" + *deb_ + "' '" + root + "'").first, 0);
  const std::string bin = root + "/usr/bin", share = root + "/usr/share/airhockey";
  // The test environment's pointers to the build and the source tree are removed: what runs is
  // the package alone (programs next to each other, data in ../share/airhockey).
  const std::string clean = "env -u AIRHOCKEY_SOURCE_DIR -u AIRHOCKEY_BIN_DIR -u AIRHOCKEY_DDS_PROFILES ";
  const auto [help_code, help] = run(clean + "'" + bin + "/airhockey' --help");
  EXPECT_EQ(help_code, 0) << help;
  const std::string domain = std::to_string(testing::unique_domain());
  const std::string logs = *dir_ + "/logs";
  const auto [code, out] = run(clean + "'" + bin + "/airhockey' launch '" + share + "/configs/launch/demo.yaml' --domain " +
                               domain + " --log-dir '" + logs + "' --duration-s 16 --status-after-s 12");
  std::printf("%s", out.c_str());
  EXPECT_EQ(code, 0) << "airhockey launch (its status check) failed:\n" << out;
  // The services ran from the package: its programs, its profiles.
  const std::string sim = testing::read_file(logs + "/simulator.log");
  EXPECT_NE(sim.find("profiles " + share + "/configs/dds/profiles.xml"), std::string::npos) << sim;
}

}  // namespace
}  // namespace airhockey
