// Process supervision with plain system programs; the DDS services are exercised by the
// integration tests in tests/.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "launcher/supervisor.hpp"

namespace airhockey::launcher {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

bool alive(pid_t pid) { return pid > 0 && kill(pid, 0) == 0; }

std::string temp_dir() {
  char name[] = "/tmp/airhockey_launcher_testXXXXXX";
  return mkdtemp(name);
}

Manifest sleeper_manifest(const std::string& log_dir, const std::string& restart, int max_restarts = 3) {
  Manifest m;
  m.name = "test";
  m.log_dir = log_dir;
  m.stop_timeout_s = 2.0;
  ServiceEntry e;
  e.name = "sleeper";
  e.executable = "/bin/sleep";
  e.args = {"60"};
  e.restart = restart;
  e.max_restarts = max_restarts;
  e.restart_delay_s = 0.05;
  m.services.push_back(e);
  return m;
}

bool poll_until(Supervisor& s, const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    s.poll();
    if (done()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

TEST(Process, StartsWritesLogAndReportsExit) {
  const std::string dir = temp_dir();
  const std::string log = dir + "/echo.log";
  Process p = Process::start({"/bin/sh", "-c", "echo hello; echo oops >&2; exit 3"}, log);
  const auto status = p.wait_for(5s);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->code, 3);
  EXPECT_FALSE(status->success());
  std::ifstream in(log);
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("hello"), std::string::npos);
  EXPECT_NE(all.find("oops"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Process, StopEscalatesToSigkillForAChildThatIgnoresSigterm) {
  // The child says when its trap is set (a fixed wait raced the shell's start on a loaded machine).
  const std::string dir = temp_dir();
  const std::string ready = dir + "/trapped";
  Process p = Process::start({"/bin/sh", "-c", "trap '' TERM; touch " + ready + "; while true; do sleep 0.05; done"});
  for (int i = 0; i < 1000 && !fs::exists(ready); ++i) std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(fs::exists(ready)) << "the child did not set its trap within 10 s";
  ASSERT_TRUE(p.running());
  const ExitStatus e = p.stop(300ms);
  EXPECT_EQ(e.signal, SIGKILL);
  EXPECT_FALSE(alive(p.pid()));
  fs::remove_all(dir);
}

TEST(Process, StopEndsTheWholeProcessGroup) {
  const std::string dir = temp_dir();
  const std::string pid_file = dir + "/grandchild.pid";
  Process p = Process::start({"/bin/sh", "-c", "sleep 60 & echo $! > " + pid_file + "; wait"});
  pid_t grandchild = -1;
  for (int i = 0; i < 200 && grandchild <= 0; ++i) {
    std::this_thread::sleep_for(10ms);
    std::ifstream in(pid_file);
    in >> grandchild;
  }
  ASSERT_GT(grandchild, 0);
  ASSERT_TRUE(alive(grandchild));
  p.stop(2s);
  for (int i = 0; i < 200 && alive(grandchild); ++i) std::this_thread::sleep_for(10ms);
  EXPECT_FALSE(alive(grandchild));
  fs::remove_all(dir);
}

// A parent that ends without stopping its child (it exits, or is killed with SIGKILL as ctest
// kills a test binary at its timeout): the child must get SIGTERM and end. This test process is
// made the children's subreaper for the test, so the orphan becomes its child and how it ended
// can be read with waitpid.
ExitStatus orphan_fate(bool parent_killed) {
  const std::string dir = temp_dir();
  const std::string ready = dir + "/ready";
  EXPECT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t parent = fork();
  if (parent == 0) {
    close(fds[0]);
    Process child = Process::start({"/bin/sh", "-c", "touch " + ready + "; exec sleep 60"});
    const pid_t pid = child.pid();
    // The parent ends only once the child runs its program (past the parent-death request).
    for (int i = 0; i < 1000 && !fs::exists(ready); ++i) std::this_thread::sleep_for(5ms);
    if (write(fds[1], &pid, sizeof pid) != static_cast<ssize_t>(sizeof pid)) _exit(2);
    if (parent_killed) raise(SIGKILL);
    _exit(0);  // no destructor runs: the child is not stopped by its parent
  }
  close(fds[1]);
  pid_t orphan = -1;
  EXPECT_EQ(read(fds[0], &orphan, sizeof orphan), static_cast<ssize_t>(sizeof orphan));
  close(fds[0]);
  int status = 0;
  EXPECT_EQ(waitpid(parent, &status, 0), parent);
  EXPECT_EQ(parent_killed, WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  ExitStatus fate;
  fate.code = -1;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (orphan > 0 && std::chrono::steady_clock::now() < deadline) {
    if (waitpid(orphan, &status, WNOHANG) == orphan) {
      fate.code = WIFEXITED(status) ? WEXITSTATUS(status) : 0;
      fate.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
      break;
    }
    std::this_thread::sleep_for(10ms);
  }
  if (fate.code == -1 && orphan > 0) {  // still running after 10 s: end it, the test has failed
    kill(orphan, SIGKILL);
    waitpid(orphan, &status, 0);
  }
  EXPECT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 0), 0);
  fs::remove_all(dir);
  return fate;
}

TEST(Process, AChildEndsWithItsParentWhenTheParentExits) {
  const ExitStatus fate = orphan_fate(false);
  EXPECT_EQ(fate.signal, SIGTERM) << fate.describe();
}

TEST(Process, AChildEndsWithItsParentWhenTheParentIsKilled) {
  const ExitStatus fate = orphan_fate(true);
  EXPECT_EQ(fate.signal, SIGTERM) << fate.describe();
}

TEST(Process, MissingExecutableIsAClearError) {
  EXPECT_THROW(find_executable("airhockey-no-such-service"), std::runtime_error);
  EXPECT_THROW(Process::start({"/nonexistent/program"}), std::runtime_error);
  EXPECT_EQ(find_executable("/bin/sleep"), "/bin/sleep");
}

TEST(Supervisor, RestartsAKilledServiceOnFailurePolicy) {
  const std::string dir = temp_dir();
  Supervisor s(sleeper_manifest(dir, "on-failure"), SupervisorOptions{"host", "", {}, {}, {}, {}});
  s.start_all();
  const pid_t first = s.status().at(0).pid;
  ASSERT_TRUE(alive(first));
  kill(first, SIGKILL);
  ASSERT_TRUE(poll_until(s, [&] {
    auto st = s.status().at(0);
    return st.running && st.pid != first;
  }, 5s));
  const auto st = s.status().at(0);
  EXPECT_EQ(st.restarts, 1);
  ASSERT_TRUE(st.last_exit.has_value());
  EXPECT_EQ(st.last_exit->signal, SIGKILL);
  EXPECT_TRUE(alive(st.pid));
  s.stop_all();
  EXPECT_FALSE(alive(st.pid));
  fs::remove_all(dir);
}

TEST(Supervisor, GivesUpAfterTheRestartBudget) {
  const std::string dir = temp_dir();
  Manifest m = sleeper_manifest(dir, "always", 2);
  m.services[0].executable = "/bin/false";
  m.services[0].args.clear();
  Supervisor s(m, SupervisorOptions{"host", "", {}, {}, {}, {}});
  s.start_all();
  ASSERT_TRUE(poll_until(s, [&] { return s.status().at(0).gave_up; }, 5s));
  EXPECT_EQ(s.status().at(0).restarts, 2);
  fs::remove_all(dir);
}

TEST(Supervisor, AnExecutableGoneAtARestartSpendsTheBudgetWithoutThrowing) {
  // The executable is replaced (a build) or removed while its service is down: the restart fails,
  // is tried again, and the supervisor keeps running its other services.
  const std::string dir = temp_dir();
  const std::string exe = dir + "/failing";
  std::ofstream(exe) << "#!/bin/sh\nexit 1\n";
  fs::permissions(exe, fs::perms::owner_all);
  Manifest m = sleeper_manifest(dir, "always", 3);
  m.services[0].executable = exe;
  m.services[0].args.clear();
  ServiceEntry other = m.services[0];
  other.name = "other";
  other.executable = "/bin/sleep";
  other.args = {"60"};
  m.services.push_back(other);
  std::vector<std::string> log;
  Supervisor s(m, SupervisorOptions{"host", "", {}, {}, {}, {}}, [&](const std::string& l) { log.push_back(l); });
  s.start_all();
  fs::remove(exe);
  ASSERT_TRUE(poll_until(s, [&] { return s.status().at(0).gave_up; }, 5s));
  EXPECT_EQ(s.status().at(0).restarts, 3);
  EXPECT_TRUE(s.status().at(1).running) << "the other service is untouched";
  int cannot = 0;
  for (const auto& l : log) cannot += l.find("cannot restart") != std::string::npos ? 1 : 0;
  EXPECT_EQ(cannot, 3) << "every failed restart is logged";
  s.stop_all();
  fs::remove_all(dir);
}

/// Polls for `window` (well past the restart delay) and returns whether the service stayed down
/// with no restart.
bool stays_down(Supervisor& s, std::chrono::milliseconds window) {
  const auto deadline = std::chrono::steady_clock::now() + window;
  while (std::chrono::steady_clock::now() < deadline) {
    s.poll();
    const auto st = s.status().at(0);
    if (st.running || st.restarts != 0) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

TEST(Supervisor, NeverPolicyDoesNotRestartAFailedOrKilledService) {
  const std::string dir = temp_dir();
  {
    // Killed: a failure that on-failure restarts (RestartsAKilledServiceOnFailurePolicy).
    Supervisor s(sleeper_manifest(dir, "never"), SupervisorOptions{"host", "", {}, {}, {}, {}});
    s.start_all();
    const pid_t first = s.status().at(0).pid;
    ASSERT_TRUE(alive(first));
    kill(first, SIGKILL);
    ASSERT_TRUE(poll_until(s, [&] { return s.status().at(0).gave_up; }, 5s));
    EXPECT_TRUE(stays_down(s, 500ms)) << "restart delay 50 ms";
    const auto st = s.status().at(0);
    EXPECT_EQ(st.restarts, 0);
    ASSERT_TRUE(st.last_exit.has_value());
    EXPECT_EQ(st.last_exit->signal, SIGKILL);
  }
  {
    // A non-zero exit code.
    Manifest m = sleeper_manifest(dir, "never");
    m.services[0].executable = "/bin/false";
    m.services[0].args.clear();
    Supervisor s(m, SupervisorOptions{"host", "", {}, {}, {}, {}});
    s.start_all();
    ASSERT_TRUE(poll_until(s, [&] { return s.status().at(0).gave_up; }, 5s));
    EXPECT_TRUE(stays_down(s, 500ms));
    const auto st = s.status().at(0);
    EXPECT_EQ(st.restarts, 0);
    ASSERT_TRUE(st.last_exit.has_value());
    EXPECT_FALSE(st.last_exit->success());
  }
  fs::remove_all(dir);
}

TEST(Supervisor, OnFailurePolicyDoesNotRestartACleanExit) {
  const std::string dir = temp_dir();
  Manifest m = sleeper_manifest(dir, "on-failure");
  m.services[0].executable = "/bin/true";
  m.services[0].args.clear();
  Supervisor s(m, SupervisorOptions{"host", "", {}, {}, {}, {}});
  s.start_all();
  ASSERT_TRUE(poll_until(s, [&] { return s.status().at(0).gave_up; }, 5s));
  EXPECT_TRUE(stays_down(s, 500ms));
  EXPECT_EQ(s.status().at(0).restarts, 0);
  ASSERT_TRUE(s.status().at(0).last_exit.has_value());
  EXPECT_TRUE(s.status().at(0).last_exit->success());
  fs::remove_all(dir);
}

TEST(Supervisor, AlwaysPolicyRestartsACleanExit) {
  const std::string dir = temp_dir();
  Manifest m = sleeper_manifest(dir, "always", 2);
  m.services[0].executable = "/bin/true";
  m.services[0].args.clear();
  Supervisor s(m, SupervisorOptions{"host", "", {}, {}, {}, {}});
  s.start_all();
  ASSERT_TRUE(poll_until(s, [&] { return s.status().at(0).gave_up; }, 5s));
  EXPECT_EQ(s.status().at(0).restarts, 2);
  ASSERT_TRUE(s.status().at(0).last_exit.has_value());
  EXPECT_TRUE(s.status().at(0).last_exit->success());
  fs::remove_all(dir);
}

TEST(Supervisor, OnlyEntriesForThisHostStartAndArgsAreAppended) {
  const std::string dir = temp_dir();
  Manifest m = sleeper_manifest(dir, "never");
  m.services[0].hosts = {"other-host"};
  ServiceEntry here = m.services[0];
  here.name = "here";
  here.hosts = {"this-host"};
  here.config = "configs/x.yaml";
  m.services.push_back(here);
  Supervisor s(m, SupervisorOptions{"this-host", "/repo", {"--domain", "9"}, {}, {}, {}});
  ASSERT_EQ(s.status().size(), 1u);
  EXPECT_EQ(s.status()[0].name, "here");
  const auto argv = s.command_line(here);
  const std::vector<std::string> expected{"/bin/sleep", "--config", "/repo/configs/x.yaml", "60", "--domain", "9"};
  EXPECT_EQ(argv, expected);
  fs::remove_all(dir);
}

TEST(Manifest, ValidationErrorsNameTheKey) {
  const auto parse = [](const std::string& text) { return config::load_config_string<Manifest>(text, "m.yaml"); };
  EXPECT_NO_THROW(parse("name: x\nservices:\n  - {name: a, executable: b}\n"));
  try {
    parse("name: x\nservices:\n  - {name: a, executable: b, restart: sometimes}\n");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "services[0].restart");
  }
  try {
    parse("name: x\nservices:\n  - {name: a, executable: b}\n  - {name: a, executable: c}\n");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "services");
    EXPECT_NE(e.problem().find("used twice"), std::string::npos);
  }
  try {
    parse("name: x\nservices:\n  - {name: a}\n");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "services[0].executable");
  }
}

// The lab manifest (configs/launch/lab.yaml): each host starts its own part, and together the
// three parts start every entry exactly once.
std::string source_dir() {
  const char* src = std::getenv("AIRHOCKEY_SOURCE_DIR");
  return src ? src : ".";
}

std::vector<std::string> names_of(const std::vector<ServiceEntry>& entries) {
  std::vector<std::string> out;
  for (const auto& e : entries) out.push_back(e.name);
  return out;
}

TEST(LabManifest, EachHostStartsItsOwnPartAndTogetherEveryEntryOnce) {
  const Manifest m = load_manifest(source_dir() + "/configs/launch/lab.yaml");
  EXPECT_EQ(m.hosts, (std::vector<std::string>{"robot", "vision", "learner"}));
  EXPECT_EQ(names_of(m.services_on("robot")),
            (std::vector<std::string>{"discovery_primary", "simulator", "safety", "reset"}));
  EXPECT_EQ(names_of(m.services_on("vision")), (std::vector<std::string>{"vision", "estimator"}));
  EXPECT_EQ(names_of(m.services_on("learner")),
            (std::vector<std::string>{"discovery_backup", "learner", "coordinator", "health"}));
  std::map<std::string, int> started;
  for (const auto& host : m.hosts)
    for (const auto& e : m.services_on(host)) ++started[e.name];
  ASSERT_EQ(started.size(), m.services.size());
  for (const auto& e : m.services) {
    EXPECT_EQ(started[e.name], 1) << e.name << " must run on exactly one host";
    EXPECT_FALSE(e.hosts.empty()) << e.name << " names no host: it would start on every machine";
  }
  EXPECT_EQ(m.dds_participant, "airhockey.participant.lab");
  EXPECT_FALSE(m.clean_shared_memory) << "UDP only: the lab manifest must not run fastdds shm clean";
}

TEST(LabManifest, CommandLinesGiveServicesTheLabProfileAndTheServersNoServiceOptions) {
  const Manifest m = load_manifest(source_dir() + "/configs/launch/lab.yaml");
  SupervisorOptions options;
  options.host = "robot";
  options.config_root = "/repo";
  options.extra_args = {"--domain", "9"};
  Supervisor s(m, options);
  EXPECT_EQ(s.dds_profiles(), "/repo/configs/dds/profiles.xml");
  const auto env = s.child_env();
  EXPECT_NE(std::find(env.begin(), env.end(), "AIRHOCKEY_DDS_PROFILES=/repo/configs/dds/profiles.xml"), env.end());
  for (const auto& e : m.services) {
    if (e.name == "discovery_primary") {
      ServiceEntry server = e;
      server.executable = "/bin/sleep";  // fastdds need not be installed for this
      const auto argv = s.command_line(server);
      const std::vector<std::string> expected{"/bin/sleep", "discovery", "-x",
                                              "airhockey.discovery.primary@/repo/configs/dds/profiles.xml"};
      EXPECT_EQ(argv, expected);
    }
    if (e.name == "safety") {
      ServiceEntry safety = e;
      safety.executable = "/bin/sleep";
      const auto argv = s.command_line(safety);
      const std::vector<std::string> expected{"/bin/sleep", "--config", "/repo/configs/safety/safety.yaml",
                                              "--dds-participant", "airhockey.participant.lab", "--domain", "9"};
      EXPECT_EQ(argv, expected);
    }
    if (e.name == "coordinator") {
      ServiceEntry coordinator = e;
      coordinator.executable = "/bin/sleep";
      const auto argv = s.command_line(coordinator);
      ASSERT_GE(argv.size(), 5u);
      EXPECT_NE(std::find(argv.begin(), argv.end(), "/repo/configs/campaign/short.yaml"), argv.end()) << "{root} expanded";
    }
  }
}

TEST(LabManifest, AnEntrysOwnParticipantWinsAndAnOverrideReplacesTheProfiles) {
  Manifest m;
  m.name = "t";
  m.dds_profiles = "configs/dds/profiles.xml";
  m.dds_participant = "airhockey.participant.lab";
  ServiceEntry e;
  e.name = "a";
  e.executable = "/bin/sleep";
  e.args = {"--dds-participant", "airhockey.participant.udp"};
  m.services.push_back(e);
  SupervisorOptions options;
  options.config_root = "/repo";
  options.dds_profiles = "/etc/airhockey/secure.xml";
  Supervisor s(m, options);
  EXPECT_EQ(s.command_line(e), (std::vector<std::string>{"/bin/sleep", "--dds-participant", "airhockey.participant.udp"}));
  EXPECT_EQ(s.dds_profiles(), "/etc/airhockey/secure.xml");
  ServiceEntry placeholder = e;
  placeholder.args = {"{dds_profiles}"};
  m.dds_profiles.clear();
  Supervisor without(m, SupervisorOptions{});
  EXPECT_THROW(without.command_line(placeholder), std::runtime_error) << "{dds_profiles} with no profiles named";
}

TEST(Supervisor, ASecurityFolderSecuresEveryServicesOwnProfileAndLeavesOtherEntriesAlone) {
  Manifest m;
  m.name = "t";
  ServiceEntry own;  // its own profile: the UDP one
  own.name = "own";
  own.executable = "/bin/sleep";
  own.args = {"--dds-participant", "airhockey.participant.udp"};
  ServiceEntry plain = own;  // no profile: the default one
  plain.name = "plain";
  plain.args = {};
  ServiceEntry server = own;  // not an airhockey service
  server.name = "server";
  server.args = {"discovery"};
  server.service_options = false;
  m.services = {own, plain, server};
  SupervisorOptions options;
  options.dds_security_dir = "/etc/airhockey/security";
  options.extra_args = {"--domain", "9"};
  Supervisor s(m, options);
  EXPECT_EQ(s.command_line(own), (std::vector<std::string>{"/bin/sleep", "--dds-participant", "airhockey.participant.udp.secure",
                                                           "--dds-security", "/etc/airhockey/security", "--domain", "9"}));
  EXPECT_EQ(s.command_line(plain), (std::vector<std::string>{"/bin/sleep", "--dds-participant", "airhockey.participant.secure",
                                                             "--dds-security", "/etc/airhockey/security", "--domain", "9"}));
  EXPECT_EQ(s.command_line(server), (std::vector<std::string>{"/bin/sleep", "discovery"}));
  // The manifest's profile is secured the same way; a secured one stays as it is.
  m.dds_participant = "airhockey.participant.udp";
  EXPECT_EQ(Supervisor(m, options).command_line(plain).at(2), "airhockey.participant.udp.secure");
  EXPECT_EQ(secure_participant_profile("airhockey.participant.secure"), "airhockey.participant.secure");
  EXPECT_EQ(secure_participant_profile(""), "airhockey.participant.secure");
  // Without a folder nothing changes.
  EXPECT_EQ(Supervisor(m, SupervisorOptions{}).command_line(own),
            (std::vector<std::string>{"/bin/sleep", "--dds-participant", "airhockey.participant.udp"}));
}

TEST(LabManifest, SecuredTheServersStayOutAndEveryServiceTakesTheSecuredLabProfile) {
  // Fast DDS 2.9.1 cannot secure a discovery server: the secured lab discovers without them.
  const Manifest m = load_manifest(source_dir() + "/configs/launch/lab.yaml");
  SupervisorOptions options;
  options.host = "robot";
  options.dds_security_dir = "/etc/airhockey/security";
  std::vector<std::string> log;
  Supervisor secured(m, options, [&](const std::string& line) { log.push_back(line); });
  std::vector<std::string> names;
  for (const auto& s : secured.status()) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"simulator", "safety", "reset"}));
  ASSERT_EQ(log.size(), 1u);
  EXPECT_EQ(log[0], "discovery_primary: not started (when_secured: skip; the set runs secured)");
  for (const auto& e : m.services_on("robot")) {
    if (!e.service_options) continue;
    const auto argv = secured.command_line(e);
    const auto at = std::find(argv.begin(), argv.end(), "--dds-participant");
    ASSERT_NE(at, argv.end()) << e.name;
    EXPECT_EQ(*(at + 1), "airhockey.participant.lab.secure") << e.name;
  }
  // Plain, the server runs.
  options.dds_security_dir.clear();
  names.clear();
  for (const auto& s : Supervisor(m, options).status()) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"discovery_primary", "simulator", "safety", "reset"}));
  // The key is validated.
  try {
    config::load_config_string<Manifest>("name: x\nservices:\n  - {name: s, executable: e, when_secured: never}\n", "m.yaml");
    FAIL() << "when_secured: never accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "services[0].when_secured");
  }
}

TEST(LabManifest, AnUnknownHostIsAnErrorNamingTheHosts) {
  const Manifest m = load_manifest(source_dir() + "/configs/launch/lab.yaml");
  EXPECT_NO_THROW(check_host(m, "vision"));
  try {
    check_host(m, "robto");
    FAIL() << "a typo in --host must not start nothing silently";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("robto"), std::string::npos) << what;
    EXPECT_NE(what.find("robot, vision, learner"), std::string::npos) << what;
  }
  Manifest any;  // no hosts list: any name is fine (every entry without hosts runs everywhere)
  EXPECT_NO_THROW(check_host(any, "whatever"));
}

TEST(Manifest, HostErrorsNameTheKey) {
  const auto parse = [](const std::string& text) { return config::load_config_string<Manifest>(text, "m.yaml"); };
  EXPECT_NO_THROW(parse("name: x\nhosts: [a, b]\nservices:\n  - {name: s, executable: e, hosts: [b]}\n"));
  try {
    parse("name: x\nhosts: [a, b]\nservices:\n  - {name: s, executable: e, hosts: [c]}\n");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "services");
    EXPECT_NE(e.problem().find("'c'"), std::string::npos) << e.problem();
    EXPECT_NE(std::string(e.what()).find("m.yaml"), std::string::npos) << e.what();
  }
  try {
    parse("name: x\nhosts: [a, a]\nservices:\n  - {name: s, executable: e}\n");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "hosts");
  }
  try {
    parse("name: x\nservices:\n  - {name: s, executable: e, service_options: maybe}\n");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "services[0].service_options");
  }
}

}  // namespace
}  // namespace airhockey::launcher

#include "launcher/shm_cleanup.hpp"

namespace airhockey::launcher {
namespace {

TEST(ShmCleanup, RemovesLocklessPortsOfTheDomainOnly) {
  const std::string dir = temp_dir();
  const auto touch = [&](const std::string& name) { std::ofstream(dir + "/" + name) << "x"; };
  const PortRange r = domain_ports(3);
  EXPECT_EQ(r.first, 8150);
  const std::string orphan = "fastrtps_port" + std::to_string(r.first + 12);
  const std::string held = "fastrtps_port" + std::to_string(r.first + 14);
  const std::string other_domain = "fastrtps_port" + std::to_string(r.last + 12);
  touch(orphan);
  touch("sem." + orphan + "_mutex");
  touch(held);
  touch(held + "_el");
  touch(other_domain);
  const auto removed = clean_shared_memory(3, dir);
  ASSERT_EQ(removed.size(), 1u);
  EXPECT_EQ(removed[0], orphan);
  EXPECT_FALSE(fs::exists(dir + "/" + orphan));
  EXPECT_FALSE(fs::exists(dir + "/sem." + orphan + "_mutex"));
  EXPECT_TRUE(fs::exists(dir + "/" + held));
  EXPECT_TRUE(fs::exists(dir + "/" + other_domain));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace airhockey::launcher
