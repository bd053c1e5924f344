// DDS Security over real processes: the lab's PKI from deploy/security/make-pki.sh, the
// services with the secure profile (airhockey.participant.secure), and participants without lab
// credentials, with the wrong identity, with a certificate of another CA and with an expired one.
//
//   - the secured safety loop runs: airhockey-safety and its test client (robot, learner and
//     coordinator), both secured, every action mapped to a command;
//   - a participant without credentials (the plain profile) sees no writer and receives none of a
//     secured simulator's joint states, and its joint velocity command writer never matches the
//     driver, which the lab's safety identity's writer does match (the control);
//   - a valid lab identity whose permissions do not allow it (vision's) cannot create a writer of
//     the joint velocity command or of the agent action (and can create its own topic's);
//   - a certificate from another CA, and an expired certificate of the lab's CA, are refused when
//     the participant is created, and another lab's whole PKI starts but is refused by the lab's
//     participants (no writer seen, no data);
//     the lab's own monitor identity, as a control, gets every joint state at 1 kHz.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;
using testing::bin;
using testing::result_value;
namespace fs = std::filesystem;

std::string source() {
  const char* s = std::getenv("AIRHOCKEY_SOURCE_DIR");
  return s ? s : ".";
}

/// Runs a shell command, returns its exit status (0: success) and appends its output to `log`.
int shell(const std::string& command, const std::string& log) {
  return std::system(("(" + command + ") >> '" + log + "' 2>&1").c_str());
}

class Security : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::make_temp_dir());
    const std::string log = *dir_ + "/pki.log";
    const std::string make = source() + "/deploy/security/make-pki.sh";
    const std::string env = "AIRHOCKEY_BIN_DIR='" + fs::path(bin("airhockey-security")).parent_path().string() + "' ";
    // The lab's PKI (with the tests' identities), and another lab's.
    ok_ = shell(env + make + " '" + lab() + "' --test-identities --days 30", log) == 0 &&
          shell(env + make + " '" + *dir_ + "/other' --days 30", log) == 0;
    if (!ok_) return;
    // Another CA: the lab's folder with the monitor's certificate and key from the other PKI.
    ok_ = shell("cp -r '" + lab() + "' '" + foreign() + "' && cp '" + *dir_ + "/other/identities/monitor/cert.pem' '" +
                    *dir_ + "/other/identities/monitor/key.pem' '" + foreign() + "/identities/monitor/'",
                log) == 0;
    // Expired: the monitor's key with a certificate of the lab's own CA valid for one day in 2025.
    const std::string m = expired() + "/identities/monitor";
    const std::string ca_dir = *dir_ + "/expired_ca";
    ok_ = ok_ && shell("cp -r '" + lab() + "' '" + expired() + "' && mkdir -p '" + ca_dir + "' && touch '" + ca_dir +
                           "/index.txt' && echo 1000 > '" + ca_dir + "/serial' && "
                           "printf '[ca]\\ndefault_ca=lab\\n[lab]\\ndir=" + ca_dir +
                           "\\ndatabase=$dir/index.txt\\nserial=$dir/serial\\nnew_certs_dir=$dir\\n"
                           "default_md=sha256\\npolicy=any\\nunique_subject=no\\n[any]\\ncommonName=supplied\\n' > '" +
                           ca_dir + "/ca.cnf' && "
                           "openssl req -new -key '" + m + "/key.pem' -subj /C=DE/O=AirHockeyLab/CN=monitor -out '" +
                           ca_dir + "/monitor.csr' && "
                           "openssl ca -batch -config '" + ca_dir + "/ca.cnf' -cert '" + lab() +
                           "/identity_ca.pem' -keyfile '" + lab() + "/private/identity_ca.key' -in '" + ca_dir +
                           "/monitor.csr' -out '" + m + "/cert.pem' -startdate 20250101000000Z -enddate 20250102000000Z "
                           "-notext && openssl x509 -in '" + m + "/cert.pem' -noout -checkend 0; test $? -eq 1",
                       log) == 0;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override {
    ASSERT_TRUE(ok_) << "the PKI was not made:\n" << testing::read_file(*dir_ + "/pki.log");
    domain_ = std::to_string(testing::unique_domain());
    run_dir_ = testing::make_temp_dir();
  }
  void TearDown() override { fs::remove_all(run_dir_); }

  static std::string lab() { return *dir_ + "/lab"; }
  static std::string foreign() { return *dir_ + "/foreign"; }
  static std::string expired() { return *dir_ + "/expired"; }

  std::vector<std::string> secure(const std::string& folder) const {
    return {"--dds-participant", "airhockey.participant.secure", "--dds-security", folder};
  }
  testing::ProcessLog start(std::vector<std::string> argv, const std::string& name,
                            const std::vector<std::string>& env = {}) const {
    testing::ProcessLog p;
    p.log = run_dir_ + "/" + name + ".log";
    p.process = launcher::Process::start(argv, p.log, env);
    return p;
  }
  testing::ProcessLog secured_simulator() const {
    std::vector<std::string> argv{bin("airhockey-simulator"), "--config", source() + "/configs/sim/service.yaml",
                                  "--domain", domain_};
    for (const auto& a : secure(lab())) argv.push_back(a);
    auto sim = start(argv, "simulator");
    EXPECT_TRUE(sim.wait_for_output("started on domain", 30s)) << sim.output();
    return sim;
  }
  /// `airhockey hz joint_state` for `seconds` with `extra` options; its RESULT line ("" if none).
  std::string joint_state_rate(const std::vector<std::string>& extra, const std::string& name, int seconds = 6) const {
    std::vector<std::string> argv{bin("airhockey-hz"), "airhockey/robot/joint_state", "--domain", domain_,
                                  "--duration-s", std::to_string(seconds)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    auto hz = start(argv, name);
    const auto exit = hz.process.wait_for(std::chrono::seconds(seconds + 30));
    if (!exit) hz.process.stop(5s);
    std::printf("%s: %s\n", name.c_str(), testing::result_line(hz.output()).c_str());
    return hz.output();
  }

  /// The lab's monitor identity got the joint states of the secured simulator: 1 kHz of stamps,
  /// at most 1 in 1000 lost. The stream is best effort: 0 lost on an idle machine, 2 of 4976 when
  /// a pre-training held both cores (2026-12-24); a refused reader gets none at all.
  static void expect_every_joint_state(const std::string& hz, const std::string& sim_log) {
    ASSERT_NE(hz.find("RESULT"), std::string::npos) << hz << "\n" << sim_log;
    EXPECT_GE(result_value(hz, "stamp_rate_hz"), 950.0) << hz << "\n" << sim_log;
    EXPECT_GE(result_value(hz, "rate_hz"), 950.0) << hz << "\n" << sim_log;
    EXPECT_LE(result_value(hz, "lost") * 1000.0, result_value(hz, "samples")) << hz;
  }

  static std::string* dir_;
  static bool ok_;
  std::string domain_, run_dir_;
};
std::string* Security::dir_ = nullptr;
bool Security::ok_ = false;

TEST_F(Security, SecuredSafetyLoopMapsEveryAction) {
  std::vector<std::string> service_argv{bin("airhockey-safety"), "--config", source() + "/configs/safety/safety.yaml",
                                        "--domain", domain_};
  for (const auto& a : secure(lab())) service_argv.push_back(a);
  auto service = start(service_argv, "safety");
  ASSERT_TRUE(service.wait_for_output("READY", 30s)) << service.output();
  // The client takes the folder from the environment and runs as its own identity (safety_client).
  auto client = start({bin("airhockey-safety-client"), "--scenario", "normal", "--domain", domain_, "--dds-participant",
                       "airhockey.participant.secure"},
                      "client", {"AIRHOCKEY_DDS_SECURITY_DIR=" + lab()});
  const auto exit = client.process.wait_for(120s);
  EXPECT_TRUE(exit && exit->success()) << (exit ? exit->describe() : "did not finish") << "\n"
                                       << client.output() << "\nservice:\n" << service.output();
  service.process.stop(10s);
  const std::string r = client.output();
  std::printf("secured loop: %s", testing::result_line(r).c_str());
  EXPECT_GT(result_value(r, "commands"), 10.0) << r;
  // The client's 60 actions (scenario normal), each mapped by ATACOM: no fallback, none late,
  // unknown or out of order.
  EXPECT_EQ(result_value(r, "fb_none"), 60.0) << r;
  EXPECT_EQ(result_value(r, "late"), 0.0) << r;
  EXPECT_EQ(result_value(r, "unknown"), 0.0) << r;
  EXPECT_EQ(result_value(r, "order"), 0.0) << r;
  EXPECT_EQ(result_value(r, "nonfinite"), 0.0) << r;
  EXPECT_EQ(result_value(r, "over_limit"), 0.0) << r;
  EXPECT_EQ(result_value(r, "malformed"), 0.0) << r;
}

TEST_F(Security, ParticipantWithoutCredentialsGetsNothingAndCommandsNothing) {
  auto sim = secured_simulator();
  // Control: the lab's monitor identity sees the secured joint states, every one at 1 kHz.
  const std::string control = joint_state_rate(secure(lab()), "hz_monitor");
  expect_every_joint_state(control, sim.output());
  // The plain profile: no samples, and no writer seen at all (discovery itself is protected).
  const std::string plain = joint_state_rate({}, "hz_plain");
  ASSERT_NE(plain.find("RESULT"), std::string::npos) << plain;
  EXPECT_EQ(result_value(plain, "samples"), 0.0) << plain;
  EXPECT_EQ(result_value(plain, "writers"), 0.0) << plain;
  // Control for the command check below: the lab's safety identity, which may write the joint
  // velocity command, is matched by the simulator's driver reader.
  {
    std::vector<std::string> argv{bin("airhockey-dds-peer"), "--role", "pub", "--topic",
                                  "airhockey/robot/joint_velocity_command", "--count", "1", "--wait-readers", "1",
                                  "--wait-readers-s", "20", "--domain", domain_, "--dds-identity", "safety"};
    for (const auto& a : secure(lab())) argv.push_back(a);
    auto permitted = start(argv, "safety_command");
    const auto exit = permitted.process.wait_for(60s);
    ASSERT_TRUE(exit.has_value()) << permitted.output();
    EXPECT_TRUE(exit->success()) << "the permitted writer matched no reader:\n" << permitted.output();
  }
  // Its joint velocity commands: the driver's reader never matches, so none can reach it.
  auto pub = start({bin("airhockey-dds-peer"), "--role", "pub", "--topic", "airhockey/robot/joint_velocity_command",
                    "--count", "10", "--wait-readers", "1", "--wait-readers-s", "8", "--domain", domain_},
                   "plain_command");
  const auto exit = pub.process.wait_for(60s);
  ASSERT_TRUE(exit.has_value()) << pub.output();
  EXPECT_FALSE(exit->success()) << pub.output();
  EXPECT_NE(pub.output().find("no reader matched"), std::string::npos) << pub.output();
  sim.process.stop(10s);
}

TEST_F(Security, LabIdentityWithoutThePermissionCannotWriteCommandsOrActions) {
  const auto writer_as_vision = [&](const std::string& topic, const std::string& name) {
    std::vector<std::string> argv{bin("airhockey-dds-peer"), "--role", "pub", "--topic", topic, "--count", "1",
                                  "--wait-readers", "0", "--domain", domain_, "--dds-identity", "vision"};
    for (const auto& a : secure(lab())) argv.push_back(a);
    auto p = start(argv, name);
    const auto exit = p.process.wait_for(60s);
    EXPECT_TRUE(exit.has_value()) << p.output();
    return std::make_pair(exit && exit->success(), p.output());
  };
  for (const char* topic : {"airhockey/robot/joint_velocity_command", "airhockey/learning/agent_action"}) {
    const auto [ok, out] = writer_as_vision(topic, std::string("vision_") + (topic[10] == 'r' ? "command" : "action"));
    EXPECT_FALSE(ok) << topic << "\n" << out;
    EXPECT_NE(out.find("cannot create a writer"), std::string::npos) << topic << "\n" << out;
  }
  // Control: the same identity writes its own topic.
  const auto [ok, out] = writer_as_vision("airhockey/vision/puck_detection", "vision_detection");
  EXPECT_TRUE(ok) << out;
}

TEST_F(Security, CertificatesOfAnotherCaOrExpiredGetNothing) {
  auto sim = secured_simulator();
  const std::string control = joint_state_rate(secure(lab()), "hz_monitor");
  expect_every_joint_state(control, sim.output());
  for (const auto& [folder, name] : {std::make_pair(foreign(), std::string("hz_foreign_ca")),
                                     std::make_pair(expired(), std::string("hz_expired"))}) {
    // Fast DDS refuses such a certificate when the participant is created (it checks its own
    // certificate against the folder's identity CA and its dates): the tool exits without a
    // RESULT line, having received nothing.
    const std::string out = joint_state_rate(secure(folder), name, 4);
    EXPECT_NE(out.find("cannot create a DDS participant"), std::string::npos) << name << "\n" << out;
    EXPECT_EQ(out.find("RESULT"), std::string::npos) << name << ": it ran\n" << out;
  }
  // Another lab's whole folder (its own CAs, governance and permissions): its participant starts,
  // but the lab's participants refuse its handshake (its certificate is not of the lab's CA).
  const std::string other = joint_state_rate(secure(*dir_ + "/other"), "hz_other_pki", 4);
  EXPECT_EQ(result_value(other, "samples"), 0.0) << other;
  EXPECT_EQ(result_value(other, "writers"), 0.0) << other;
  sim.process.stop(10s);
}

TEST_F(Security, SecurityFolderNeedsASecureProfileAndASecureProfileNeedsItsFiles) {
  // A folder with the plain profile is refused (whoever set it expects security) ...
  auto plain = start({bin("airhockey-hz"), "joint_state", "--domain", domain_, "--duration-s", "1", "--dds-security", lab()},
                     "folder_plain_profile");
  auto exit = plain.process.wait_for(30s);
  ASSERT_TRUE(exit.has_value());
  EXPECT_FALSE(exit->success()) << plain.output();
  EXPECT_NE(plain.output().find("does not enable DDS Security"), std::string::npos) << plain.output();
  // ... a secure profile without a folder names the fix ...
  auto none = start({bin("airhockey-hz"), "joint_state", "--domain", domain_, "--duration-s", "1", "--dds-participant",
                     "airhockey.participant.secure"},
                    "secure_no_folder");
  exit = none.process.wait_for(30s);
  ASSERT_TRUE(exit.has_value());
  EXPECT_FALSE(exit->success()) << none.output();
  EXPECT_NE(none.output().find("AIRHOCKEY_DDS_SECURITY_DIR"), std::string::npos) << none.output();
  // ... and an identity the folder has no certificate for names the missing file.
  std::vector<std::string> argv{bin("airhockey-hz"), "joint_state", "--domain", domain_, "--duration-s", "1",
                                "--dds-identity", "nobody"};
  for (const auto& a : secure(lab())) argv.push_back(a);
  auto nobody = start(argv, "unknown_identity");
  exit = nobody.process.wait_for(30s);
  ASSERT_TRUE(exit.has_value());
  EXPECT_FALSE(exit->success()) << nobody.output();
  EXPECT_NE(nobody.output().find("identities/nobody/cert.pem"), std::string::npos) << nobody.output();
}

}  // namespace
}  // namespace airhockey
