// The lab across hosts, with Linux network namespaces as the hosts: a switch namespace
// holding a bridge, and one namespace per host joined to it by a veth pair (10.217.0.1 robot,
// .2 vision, .3 learner, .4 an operator console). Each host namespace has a UTS namespace of its
// own (its host name is "robot", "vision", ...), so every heartbeat names its host as on real
// machines. The hosts share /dev/shm, which is why the lab profile has no shared-memory
// transport: between real hosts it could not work, here it would.
//
// The lab manifest (configs/launch/lab.yaml) runs with `airhockey launch lab.yaml --host NAME`
// in each host namespace: the discovery servers (primary on the robot, backup on the learner),
// simulator, safety and reset on the robot, vision and estimator on the vision host, health on
// the learner host. The learner and the coordinator of the manifest are replaced by the test
// agent (random actions) and the safety test client (episode control) on the learner host: the
// campaign's learner is the LibTorch build and minutes of campaign, not what this test is
// about; every other entry runs as the manifest has it (the test writes the manifest it runs,
// derived from lab.yaml, and fails if lab.yaml lacks an entry it expects).
//
// The tests share one lab (set up once, in order):
//  - DiscoveryGoesOnlyThroughTheServers: no lab process listens on the domain's SIMPLE discovery
//    port (multicast), and a participant with the one-host profile (SIMPLE, multicast) on the
//    operator console sees no lab service;
//  - StatusFromAFourthHostSeesEveryServiceAndItsHost: `airhockey status` on the console lists
//    every service alive, each on the host the manifest puts it on;
//  - TopicsFromTheConsoleListsTheEndpointsOfEveryHost: `airhockey topics` on the console lists
//    the writers and readers of every host, each with its service and host;
//  - TopicsFlowBetweenHostsAtTheirRates: a probe on the console receives every topic the running
//    set publishes, each from the host that writes it, at its rate (generous bounds; figures
//    printed);
//  - SafetyLoopCompletesAndTheRobotHoldsWhileTheLearnerLinkIsDown: the safety client on the
//    learner host runs 3 episodes and a homing; mid-episode the learner host's link goes down for
//    2 s: the safety service on the robot holds the arm within its guard time (measured from the
//    safety status in plant time, printed), holds through the outage, uses actions again after
//    it, and the episodes complete;
//  - DiscoveryServersKilledAndRestarted: the primary killed: a new participant still discovers
//    everyone through the backup; both killed: the running services keep talking (a probe
//    started before keeps receiving), a participant started while both are down discovers no one,
//    and after the launcher has restarted them one started then discovers everyone;
//  - StopsEverythingAndLeavesNothingBehind: every launcher stops cleanly, no process is left in
//    any namespace, every namespace is removed, and nothing is left in /dev/shm.
// Then the same lab secured (SecuredMultiHost: a PKI of deploy/security/make-pki.sh, `airhockey
// launch ... --dds-security DIR`, so every service on airhockey.participant.lab.secure and no
// discovery server):
//  - EveryServiceIsFoundFromTheConsoleWithoutServers: the console's secured status sees every
//    service on its host; neither server was started;
//  - TopicsFromTheConsoleListsTheEndpointsOfEveryHost, TopicsFlowBetweenHostsAtTheirRates: as
//    above, secured (encrypted), same bounds;
//  - SafetyLoopCompletes: 3 episodes and a homing from the learner host;
//  - ParticipantsWithoutTheLabsCredentialsGetNothingAndCommandNothing: on the console, a
//    participant without credentials and one with another lab's PKI receive no joint state and
//    their velocity commands match no reader; `airhockey topics` there without credentials learns
//    a plain writer's endpoint and none of the services';
//  - ARevokedIdentityIsRefusedOnceItsServiceRestarts: deploy/security/revoke.sh revokes vision,
//    its service killed cannot start again (the launcher gives up), and a stolen copy of its
//    identity (with the old list), taken before, is refused after by the estimator restarted
//    with the new list;
//  - StopsEverythingAndLeavesNothingBehind.
// Without the rights to make namespaces (not root, no CAP_SYS_ADMIN) every test is skipped with
// the reason printed. The namespaces and processes are removed also when a test fails
// (TearDownTestSuite, and the Lab destructor); namespaces of an earlier run of this test that was
// killed (named ah17-mh<pid>-..., pid no longer alive) are removed at the start.
#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <set>
#include <sstream>

#include "launcher/manifest.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using testing::bin;

struct HostSpec {
  std::string name, address;
};
const std::vector<HostSpec> kHosts{{"robot", "10.217.0.1"}, {"vision", "10.217.0.2"}, {"learner", "10.217.0.3"},
                                   {"ops", "10.217.0.4"}};
const char* kLabParticipant = "airhockey.participant.lab";
const char* kSecuredLabParticipant = "airhockey.participant.lab.secure";

std::string source_dir() {
  const char* src = std::getenv("AIRHOCKEY_SOURCE_DIR");
  return src ? src : ".";
}

/// A system program's path: $PATH, then the sbin folders (ip is in /usr/sbin, which a non-login
/// PATH may lack); the name itself if none has it (starting it then fails, saying so).
std::string system_program(const std::string& name) {
  try {
    return launcher::find_executable(name);
  } catch (const std::exception&) {
  }
  for (const char* dir : {"/usr/sbin", "/sbin", "/usr/bin", "/bin"}) {
    const std::string path = std::string(dir) + "/" + name;
    if (access(path.c_str(), X_OK) == 0) return path;
  }
  return name;
}

/// Runs a command to completion; returns its exit code (-1 if it could not start or took > 30 s)
/// and its output. A bare argv[0] is looked up with system_program().
int run_command(std::vector<std::string> argv, std::string* output = nullptr) {
  if (!argv.empty() && argv[0].find('/') == std::string::npos) argv[0] = system_program(argv[0]);
  char name[] = "/tmp/ah17_cmdXXXXXX";
  const int fd = mkstemp(name);
  if (fd < 0) return -1;
  close(fd);
  int code = -1;
  try {
    launcher::Process p = launcher::Process::start(argv, name);
    const auto st = p.wait_for(30s);
    if (!st) p.stop(1s);
    else code = st->signal ? -1 : st->code;
  } catch (const std::exception& e) {
    if (output) *output = e.what();
    fs::remove(name);
    return -1;
  }
  if (output) *output = testing::read_file(name);
  fs::remove(name);
  return code;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}

/// The namespaces: created in the constructor (throws with the failing command on error),
/// removed with every process in them by the destructor.
class Namespaces {
 public:
  explicit Namespaces(const std::string& prefix) : prefix_(prefix) {
    sh({"ip", "netns", "add", sw()});
    created_.push_back(sw());
    sh({"ip", "-n", sw(), "link", "set", "lo", "up"});
    sh({"ip", "-n", sw(), "link", "add", "br0", "type", "bridge"});
    sh({"ip", "-n", sw(), "link", "set", "br0", "up"});
    for (const auto& h : kHosts) {
      sh({"ip", "netns", "add", ns(h.name)});
      created_.push_back(ns(h.name));
      sh({"ip", "-n", ns(h.name), "link", "set", "lo", "up"});
      sh({"ip", "-n", sw(), "link", "add", port(h.name), "type", "veth", "peer", "name", "eth0", "netns", ns(h.name)});
      sh({"ip", "-n", sw(), "link", "set", port(h.name), "master", "br0"});
      sh({"ip", "-n", sw(), "link", "set", port(h.name), "up"});
      sh({"ip", "-n", ns(h.name), "addr", "add", h.address + "/24", "dev", "eth0"});
      sh({"ip", "-n", ns(h.name), "link", "set", "eth0", "up"});
    }
  }
  ~Namespaces() { remove(); }
  Namespaces(const Namespaces&) = delete;
  Namespaces& operator=(const Namespaces&) = delete;

  std::string sw() const { return prefix_ + "-sw"; }
  std::string ns(const std::string& host) const { return prefix_ + "-" + host; }
  static std::string port(const std::string& host) { return "p-" + host; }

  /// The argv that runs `argv` on `host`: in its network namespace, with a UTS namespace whose
  /// host name is the host's.
  std::vector<std::string> on(const std::string& host, const std::vector<std::string>& argv) const {
    std::vector<std::string> out{system_program("ip"), "netns", "exec", ns(host), system_program("unshare"), "--uts", "/bin/sh", "-c",
                                 "hostname " + host + " && exec \"$0\" \"$@\""};
    out.insert(out.end(), argv.begin(), argv.end());
    return out;
  }

  void set_link(const std::string& host, bool up) {
    sh({"ip", "-n", sw(), "link", "set", port(host), up ? "up" : "down"});
  }

  /// The pids of the processes in our namespaces.
  std::vector<pid_t> pids() const {
    std::vector<pid_t> out;
    for (const auto& n : created_) {
      std::string text;
      if (run_command({"ip", "netns", "pids", n}, &text) != 0) continue;
      std::istringstream in(text);
      long pid = 0;
      while (in >> pid) out.push_back(static_cast<pid_t>(pid));
    }
    return out;
  }

  /// SIGKILLs whatever still runs in our namespaces, removes them; returns what it had to kill.
  std::vector<pid_t> remove() {
    std::vector<pid_t> killed = pids();
    for (pid_t p : killed) kill(p, SIGKILL);
    if (!killed.empty()) std::this_thread::sleep_for(300ms);
    for (auto it = created_.rbegin(); it != created_.rend(); ++it) run_command({"ip", "netns", "del", *it});
    created_.clear();
    return killed;
  }

  /// Our namespaces that still exist.
  std::vector<std::string> existing() const {
    std::string text;
    run_command({"ip", "netns", "list"}, &text);
    std::vector<std::string> out;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line))
      if (line.rfind(prefix_ + "-", 0) == 0) out.push_back(line.substr(0, line.find(' ')));
    return out;
  }

 private:
  static void sh(const std::vector<std::string>& argv) {
    std::string out;
    if (run_command(argv, &out) != 0) throw std::runtime_error("'" + join(argv) + "' failed: " + out);
  }
  std::string prefix_;
  std::vector<std::string> created_;
};

/// Removes namespaces left by an earlier run of this test that was killed (its pid is in the name).
void remove_stale_namespaces() {
  std::string text;
  if (run_command({"ip", "netns", "list"}, &text) != 0) return;
  std::istringstream in(text);
  std::string line;
  const std::regex re("^(ah17-mh([0-9]+)-[a-z]+)");
  while (std::getline(in, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, re)) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(m[2].str()));
    if (pid == getpid() || kill(pid, 0) == 0) continue;
    std::string pids;
    run_command({"ip", "netns", "pids", m[1].str()}, &pids);
    std::istringstream p(pids);
    long q = 0;
    while (p >> q) kill(static_cast<pid_t>(q), SIGKILL);
    run_command({"ip", "netns", "del", m[1].str()});
    std::printf("removed stale namespace %s of an earlier run (pid %d)\n", m[1].str().c_str(), pid);
  }
}

std::string yaml_quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return out + "\"";
}

/// The manifest the test runs: lab.yaml with the learner and coordinator replaced (see the top).
/// The discovery servers restart after 15 s instead of 1 s, so that the test can look at the lab
/// while both are down.
std::string write_test_manifest(const launcher::Manifest& lab, const std::string& path) {
  std::ostringstream y;
  y << "name: lab_multihost_test\nlog_dir: logs\nstop_timeout_s: " << lab.stop_timeout_s << "\nhosts: [";
  for (std::size_t i = 0; i < lab.hosts.size(); ++i) y << (i ? ", " : "") << lab.hosts[i];
  y << "]\ndds_profiles: " << yaml_quote(lab.dds_profiles) << "\ndds_participant: " << lab.dds_participant
    << "\nclean_shared_memory: " << (lab.clean_shared_memory ? "true" : "false") << "\nservices:\n";
  const auto entry = [&](launcher::ServiceEntry e) {
    y << "  - name: " << e.name << "\n    executable: " << e.executable << "\n";
    if (!e.config.empty()) y << "    config: " << yaml_quote(e.config) << "\n";
    y << "    args: [";
    for (std::size_t i = 0; i < e.args.size(); ++i) y << (i ? ", " : "") << yaml_quote(e.args[i]);
    y << "]\n    restart: " << e.restart << "\n    max_restarts: " << e.max_restarts
      << "\n    restart_delay_s: " << e.restart_delay_s << "\n    service_options: " << (e.service_options ? "true" : "false")
      << "\n    when_secured: " << e.when_secured << "\n    hosts: [";
    for (std::size_t i = 0; i < e.hosts.size(); ++i) y << (i ? ", " : "") << e.hosts[i];
    y << "]\n";
  };
  std::set<std::string> seen;
  for (auto e : lab.services) {
    seen.insert(e.name);
    if (e.name == "learner" || e.name == "coordinator") continue;
    if (!e.service_options) e.restart_delay_s = 15.0;
    entry(e);
  }
  for (const char* needed : {"discovery_primary", "discovery_backup", "simulator", "safety", "reset", "vision", "estimator",
                             "health", "learner", "coordinator"})
    if (!seen.count(needed)) ADD_FAILURE() << "configs/launch/lab.yaml has no entry '" << needed << "'";
  launcher::ServiceEntry agent;
  agent.name = "test_agent";
  agent.executable = "airhockey-test-agent";
  agent.config = "configs/safety/test_agent.yaml";
  agent.restart = "on-failure";
  agent.hosts = {"learner"};
  entry(agent);
  std::ofstream(path) << y.str();
  return path;
}

/// Which host each running entry belongs to (from the test manifest).
const std::map<std::string, std::string> kServiceHost{
    {"simulator", "robot"}, {"safety", "robot"},   {"reset", "robot"},         {"vision", "vision"},
    {"estimator", "vision"}, {"health", "learner"}, {"test_agent", "learner"}};

struct Lab {
  std::string dir, domain, manifest;
  std::string security_dir;  // secured: the lab's PKI (make-pki.sh), else empty
  std::unique_ptr<Namespaces> net;
  std::map<std::string, testing::ProcessLog> launchers;  // by host
  std::set<std::string> shm_before;
  double discovery_s = -1;  // launch of the last host to `airhockey status` seeing every service

  std::string logs() const {
    std::string s;
    for (const auto& [host, p] : launchers) {
      s += "---- launcher on " + host + "\n" + p.output();
      for (const auto& e : fs::directory_iterator(dir + "/" + host))
        if (e.path().extension() == ".log")
          s += "---- " + host + "/" + e.path().filename().string() + " (last 1500 bytes)\n" +
               [](const std::string& t) { return t.size() > 1500 ? t.substr(t.size() - 1500) : t; }(testing::read_file(e.path()));
    }
    return s;
  }
  /// Runs `argv` on `host` to completion (at most `timeout`); its output.
  std::string run_on(const std::string& host, const std::vector<std::string>& argv, std::chrono::seconds timeout,
                     const std::string& name, int* exit_code = nullptr) {
    auto p = testing::start_logged(net->on(host, argv), dir, name);
    const auto st = p.process.wait_for(timeout);
    if (!st) p.process.stop(2s);
    if (exit_code) *exit_code = st ? (st->signal ? -st->signal : st->code) : -999;
    return p.output();
  }
  /// The options of a lab participant (secured: the lab profile's secured twin, the lab's folder,
  /// and `identity` if given, else the program's own).
  std::vector<std::string> lab_args(const std::string& identity = "") const {
    std::vector<std::string> a{"--domain", domain, "--dds-profiles", source_dir() + "/configs/dds/profiles.xml",
                               "--dds-participant", security_dir.empty() ? kLabParticipant : kSecuredLabParticipant};
    if (!security_dir.empty()) a.insert(a.end(), {"--dds-security", security_dir});
    if (!security_dir.empty() && !identity.empty()) a.insert(a.end(), {"--dds-identity", identity});
    return a;
  }
  std::string status(const std::string& host, const std::string& name, int* exit_code, const std::vector<std::string>& expect,
                     double listen_s = 3.0) {
    std::vector<std::string> argv{bin("airhockey-status"), "--listen-s", std::to_string(listen_s)};
    for (const auto& a : lab_args()) argv.push_back(a);
    for (const auto& e : expect) argv.insert(argv.end(), {"--expect", e});
    return run_on(host, argv, 40s, name, exit_code);
  }
  pid_t started_pid(const std::string& host, const std::string& service, int nth = -1) const {
    const std::string out = launchers.at(host).output();
    const std::regex re("started " + service + " \\(pid ([0-9]+)\\)");
    std::vector<pid_t> pids;
    for (auto it = std::sregex_iterator(out.begin(), out.end(), re); it != std::sregex_iterator(); ++it)
      pids.push_back(static_cast<pid_t>(std::stol((*it)[1].str())));
    if (pids.empty()) return -1;
    return nth < 0 ? pids.back() : pids.at(static_cast<std::size_t>(nth));
  }
};

/// A status table row: service -> host, for the services alive.
std::map<std::string, std::string> alive_hosts(const std::string& table) {
  std::map<std::string, std::string> out;
  const std::regex row("^([a-z_]+) +[0-9]+ +([^ ]+) +[a-z]+ +alive ");
  std::istringstream in(table);
  std::string line;
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_search(line, m, row)) out[m[1].str()] = m[2].str();
  }
  return out;
}

/// The per-second counts of a TIMELINE line.
std::vector<double> timeline(const std::string& out) {
  std::vector<double> v;
  std::smatch m;
  if (!std::regex_search(out, m, std::regex("TIMELINE name=[^ ]+ per_s=([0-9,]+)"))) {
    ADD_FAILURE() << "no TIMELINE line in\n" << out;
    return v;
  }
  std::istringstream in(m[1].str());
  std::string item;
  while (std::getline(in, item, ',')) v.push_back(std::stod(item));
  return v;
}

struct TopicLine {
  double count = 0, rate = 0;
  std::string sources;
};
std::map<std::string, TopicLine> topic_lines(const std::string& out) {
  std::map<std::string, TopicLine> m;
  const std::regex re("TOPIC name=([^ ]+) count=([0-9]+) rate_hz=([0-9.]+) sources=([^ \\n]+)");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), re); it != std::sregex_iterator(); ++it)
    m[(*it)[1].str()] = TopicLine{std::stod((*it)[2].str()), std::stod((*it)[3].str()), (*it)[4].str()};
  return m;
}

/// Runs a shell script's steps (make-pki.sh, revoke.sh) with the build's bin folder; fails the
/// test with its output if it fails.
void run_script(const std::vector<std::string>& argv, const std::string& what) {
  std::vector<std::string> a{system_program("env"), "AIRHOCKEY_BIN_DIR=" + bin("")};
  a.insert(a.end(), argv.begin(), argv.end());
  std::string out;
  const int code = run_command(a, &out);
  if (code != 0) throw std::runtime_error(what + " failed (" + std::to_string(code) + "): " + out);
}

/// Sets up a lab (see the top): the namespaces, and `airhockey launch` on the three lab hosts,
/// secured (a PKI of make-pki.sh with the tests' identities, `--dds-security`) or not. On the one
/// reason to skip (not root) fills `skip_reason`; on a failed set-up as root `setup_error`.
std::unique_ptr<Lab> start_lab(bool secured, std::string& skip_reason, std::string& setup_error) {
  if (geteuid() != 0) {
    skip_reason = "network namespaces need root (CAP_SYS_ADMIN, CAP_NET_ADMIN); running as uid " + std::to_string(geteuid());
    return nullptr;
  }
  std::string out;
  // As root the rest is this machine's set-up (deploy/install-deps.sh installs iproute2): a
  // failure is a failure, never a skip.
  if (run_command({"ip", "-V"}, &out) != 0) {
    setup_error = "no 'ip' command (Debian package iproute2): " + out;
    return nullptr;
  }
  if (run_command({"unshare", "--uts", "true"}, &out) != 0) {
    setup_error = "cannot make a UTS namespace (unshare --uts) as root: " + out;
    return nullptr;
  }
  remove_stale_namespaces();
  auto l = std::make_unique<Lab>();
  l->shm_before = testing::shm_files();
  l->dir = testing::make_temp_dir();
  l->domain = std::to_string(testing::unique_domain());
  if (secured) {
    l->security_dir = l->dir + "/pki";
    try {
      run_script({source_dir() + "/deploy/security/make-pki.sh", l->security_dir, "--test-identities", "--days", "30"},
                 "make-pki.sh");
    } catch (const std::exception& e) {
      setup_error = e.what();
      fs::remove_all(l->dir);
      return nullptr;
    }
  }
  const std::string prefix = "ah17-mh" + std::to_string(getpid());
  try {
    l->net = std::make_unique<Namespaces>(prefix);
  } catch (const std::exception& e) {
    setup_error = std::string("cannot build the namespace network as root: ") + e.what();
    l->net.reset();
    fs::remove_all(l->dir);
    return nullptr;
  }
  const launcher::Manifest m = launcher::load_manifest(source_dir() + "/configs/launch/lab.yaml");
  l->manifest = write_test_manifest(m, l->dir + "/lab_test.yaml");
  const auto t0 = std::chrono::steady_clock::now();
  for (const char* host : {"robot", "vision", "learner"}) {
    fs::create_directories(l->dir + "/" + host);
    std::vector<std::string> argv{bin("airhockey"), "launch", l->manifest, "--host", host, "--domain", l->domain,
                                  "--log-dir", l->dir + "/" + host};
    if (secured) argv.insert(argv.end(), {"--dds-security", l->security_dir});
    l->launchers.emplace(host, testing::start_logged(l->net->on(host, argv), l->dir, std::string("launch_") + host));
  }
  // Discovery across the hosts: the console's status sees every service (several tries: the
  // services take a few seconds to start on a loaded machine).
  std::vector<std::string> expect;
  for (const auto& [name, host] : kServiceHost) expect.push_back(name);
  for (int attempt = 0; attempt < 15; ++attempt) {
    int code = -1;
    l->status("ops", "status_startup", &code, expect, 1.5);
    if (code == 0) {
      l->discovery_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      break;
    }
  }
  return l;
}

/// Stops the lab's launchers and removes the namespaces and the folder.
void tear_down(std::unique_ptr<Lab>& lab) {
  if (!lab) return;
  for (auto& [host, p] : lab->launchers) p.process.signal(SIGINT);
  for (auto& [host, p] : lab->launchers) p.process.stop(20s);
  if (lab->net) lab->net->remove();
  fs::remove_all(lab->dir);
  lab.reset();
}

/// One lab for the suite: plain (MultiHost) or secured (SecuredMultiHost).
template <bool kSecured>
class LabSuite : public ::testing::Test {
 protected:
  static inline std::string skip_reason;  // the one reason to skip: not root
  static inline std::string setup_error;  // as root, a set-up that failed: every case fails
  static inline std::unique_ptr<Lab> lab;

  static void SetUpTestSuite() { lab = start_lab(kSecured, skip_reason, setup_error); }
  static void TearDownTestSuite() { tear_down(lab); }

  void SetUp() override {
    if (!skip_reason.empty()) GTEST_SKIP() << skip_reason;
    ASSERT_TRUE(setup_error.empty()) << setup_error;
    ASSERT_TRUE(lab && lab->net) << "the lab was not set up";
  }
};
class MultiHost : public LabSuite<false> {};
class SecuredMultiHost : public LabSuite<true> {};

TEST_F(MultiHost, DiscoveryGoesOnlyThroughTheServers) {
  // SIMPLE discovery's multicast port of the domain (RTPS: 7400 + 250 d); no lab process opens it.
  const int multicast_port = 7400 + 250 * std::stoi(lab->domain);
  for (const char* host : {"robot", "vision", "learner"}) {
    std::string sockets;
    ASSERT_EQ(run_command({"ip", "netns", "exec", lab->net->ns(host), "ss", "-uanp"}, &sockets), 0) << sockets;
    EXPECT_EQ(sockets.find(":" + std::to_string(multicast_port) + " "), std::string::npos)
        << host << ": a socket on the SIMPLE discovery port " << multicast_port << "\n" << sockets;
    EXPECT_NE(sockets.find("10.217.0."), std::string::npos) << host << ": no socket on the lab address\n" << sockets;
    EXPECT_EQ(sockets.find("127.0.0.1:"), std::string::npos) << host << ": a socket on loopback (allow-list)\n" << sockets;
  }
  ASSERT_GT(lab->discovery_s, 0) << "the console never saw every service\n" << lab->logs();
  std::printf("discovery across hosts: launchers started to `airhockey status` on the console seeing all %zu services: %.1f s\n",
              kServiceHost.size(), lab->discovery_s);
  // The one-host profile (SIMPLE discovery over multicast) on the console: no lab service.
  int code = -1;
  const std::string table = lab->run_on(
      "ops", {bin("airhockey-status"), "--listen-s", "3", "--domain", lab->domain, "--dds-profiles",
              source_dir() + "/configs/dds/profiles.xml", "--dds-participant", "airhockey.participant.udp"},
      30s, "status_simple", &code);
  EXPECT_EQ(code, 0) << table;
  EXPECT_TRUE(alive_hosts(table).empty()) << "a SIMPLE-discovery participant found lab services:\n" << table;
  EXPECT_NE(table.find("no service has sent a heartbeat"), std::string::npos) << table;
}

TEST_F(MultiHost, StatusFromAFourthHostSeesEveryServiceAndItsHost) {
  int code = -1;
  std::vector<std::string> expect;
  for (const auto& [name, host] : kServiceHost) expect.push_back(name);
  const std::string table = lab->status("ops", "status_ops", &code, expect, 6.0);
  std::printf("%s", table.c_str());
  EXPECT_EQ(code, 0) << table << lab->logs();
  const auto hosts = alive_hosts(table);
  for (const auto& [name, host] : kServiceHost) {
    ASSERT_TRUE(hosts.count(name)) << name << " not alive:\n" << table;
    EXPECT_EQ(hosts.at(name), host) << name << " on the wrong host:\n" << table;
  }
}

/// `airhockey topics` output: topic -> its endpoint lines ("writer simulator@robot", ...).
std::map<std::string, std::set<std::string>> topic_endpoints(const std::string& table) {
  std::map<std::string, std::set<std::string>> out;
  std::istringstream in(table);
  std::string line, topic;
  const std::regex topic_row("^(airhockey/[a-z_/]+) ");
  const std::regex endpoint_row("^    ((writer|reader) [^ ]+)");
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_search(line, m, topic_row)) {
      topic = m[1].str();
      out[topic];
    } else if (!topic.empty() && std::regex_search(line, m, endpoint_row)) {
      out[topic].insert(m[1].str());
    }
  }
  return out;
}

/// `airhockey topics` on the console lists the writers and readers of every host.
void check_endpoints_listed(Lab& lab, const std::string& log_name) {
  // `airhockey topics` listens to discovery: with the lab's servers it is a SUPER_CLIENT (a
  // server tells a CLIENT only of the endpoints of the topics the client uses itself).
  int code = -1;
  std::vector<std::string> argv{bin("airhockey-topics"), "--listen-s", "4"};
  for (const auto& a : lab.lab_args()) argv.push_back(a);
  const std::string table = lab.run_on("ops", argv, 40s, log_name, &code);
  std::printf("%s", table.c_str());
  EXPECT_EQ(code, 0) << table;
  const auto endpoints = topic_endpoints(table);
  const std::vector<std::pair<std::string, std::string>> expected{
      {"airhockey/robot/joint_state", "writer simulator@robot"},
      {"airhockey/robot/joint_state", "reader safety@robot"},
      {"airhockey/robot/joint_state", "reader estimator@vision"},
      {"airhockey/robot/joint_velocity_command", "writer safety@robot"},
      {"airhockey/robot/joint_velocity_command", "reader simulator@robot"},
      {"airhockey/vision/camera_frame", "writer simulator@robot"},
      {"airhockey/vision/camera_frame", "reader vision@vision"},
      {"airhockey/vision/puck_detection", "writer vision@vision"},
      {"airhockey/vision/puck_detection", "reader estimator@vision"},
      {"airhockey/estimation/world_state", "writer estimator@vision"},
      {"airhockey/robot/joint_state", "reader test_agent@learner"},
      {"airhockey/episode/control", "reader test_agent@learner"},
      {"airhockey/episode/control", "reader safety@robot"},
      {"airhockey/learning/agent_action", "writer test_agent@learner"},
      {"airhockey/learning/agent_action", "reader safety@robot"},
      {"airhockey/ops/heartbeat", "reader health@learner"}};
  for (const auto& [topic, endpoint] : expected) {
    ASSERT_TRUE(endpoints.count(topic)) << topic << " not listed:\n" << table;
    EXPECT_TRUE(endpoints.at(topic).count(endpoint)) << topic << ": no '" << endpoint << "'\n" << table;
  }
}

TEST_F(MultiHost, TopicsFromTheConsoleListsTheEndpointsOfEveryHost) { check_endpoints_listed(*lab, "topics_ops"); }

/// Every topic the running set publishes reaches a probe on the console, from the host that
/// writes it, at its rate.
void check_topic_rates(Lab& lab, const std::string& log_name) {
  const std::string out = lab.run_on("ops", [&] {
    std::vector<std::string> a{bin("airhockey-multihost-probe"), "--listen-s", "5"};
    for (const auto& x : lab.lab_args("monitor")) a.push_back(x);
    return a;
  }(), 40s, log_name);
  std::printf("%s", out.c_str());
  const auto topics = topic_lines(out);
  // What the running set publishes without an episode (the safety loop below adds the actions and
  // episode control; the coordinator's and the learner's topics need the campaign): the topic,
  // its writer, and the least rate accepted here (about half the nominal: a loaded 2-core VM; the
  // joint states, which the README quotes at 1000/s, at 95 %: the test runs alone, RUN_SERIAL).
  struct Expect {
    const char* topic;
    const char* writer;
    double least_hz;
  };
  const std::vector<Expect> expected{
      {"airhockey/robot/joint_state", "simulator", 950},       {"airhockey/robot/joint_velocity_command", "safety", 25},
      {"airhockey/sim/ground_truth", "simulator", 25},         {"airhockey/vision/camera_frame", "simulator", 60},
      {"airhockey/vision/puck_detection", "vision", 60},        {"airhockey/estimation/puck_state", "estimator", 60},
      {"airhockey/estimation/world_state", "estimator", 25},    {"airhockey/safety/status", "safety", 25},
      {"airhockey/pa10/state", "simulator", 10},                {"airhockey/ops/heartbeat", "", 3}};
  for (const auto& e : expected) {
    ASSERT_TRUE(topics.count(e.topic)) << "no TOPIC line for " << e.topic << "\n" << out;
    const TopicLine& t = topics.at(e.topic);
    EXPECT_GE(t.rate, e.least_hz) << e.topic << "\n" << out;
    if (*e.writer) {
      EXPECT_NE(t.sources.find(e.writer), std::string::npos) << e.topic << " from " << t.sources;
    }
  }
  // The latched reset status reaches a late joiner on another host.
  ASSERT_TRUE(topics.count("airhockey/reset/status"));
  EXPECT_GE(topics.at("airhockey/reset/status").count, 1) << out;
  // Heartbeats from every host's services.
  for (const auto& [name, host] : kServiceHost)
    EXPECT_NE(topics.at("airhockey/ops/heartbeat").sources.find(name), std::string::npos) << name << " sends no heartbeat";
}

TEST_F(MultiHost, TopicsFlowBetweenHostsAtTheirRates) { check_topic_rates(*lab, "probe_rates"); }

TEST_F(MultiHost, SafetyLoopCompletesAndTheRobotHoldsWhileTheLearnerLinkIsDown) {
  // The probe on the robot host follows the safety status; the client on the learner host plays
  // the coordinator: 3 episodes of 300 steps (6 s each), then HOME.
  std::vector<std::string> probe{bin("airhockey-multihost-probe"), "--listen-s", "40", "--guard", "--name", "guard_probe"};
  for (const auto& x : lab->lab_args()) probe.push_back(x);
  auto guard = testing::start_logged(lab->net->on("robot", probe), lab->dir, "probe_guard");
  ASSERT_TRUE(guard.wait_for_output("READY", 20s)) << guard.output();
  std::vector<std::string> client{bin("airhockey-safety-client"), "--scenario", "campaign", "--episodes", "3", "--steps",
                                  "300", "--home-every", "3", "--control-readers", "5", "--domain", lab->domain, "--dds-profiles",
                                  source_dir() + "/configs/dds/profiles.xml", "--dds-participant", kLabParticipant};
  const auto t0 = std::chrono::steady_clock::now();
  auto loop = testing::start_logged(lab->net->on("learner", client), lab->dir, "safety_client");
  // Mid-episode: once the probe has seen step 50 of the first episode (of 300), the learner
  // host's link goes down, and comes back 2 s later.
  ASSERT_TRUE(guard.wait_for_output("EPISODE id=1 running", 60s)) << guard.output() << loop.output() << lab->logs();
  lab->net->set_link("learner", false);
  const auto down_at = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(2s);
  lab->net->set_link("learner", true);
  const double down_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - down_at).count();
  const auto exit = loop.process.wait_for(120s);
  const double loop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string out = loop.output();
  ASSERT_TRUE(exit.has_value()) << "the safety loop did not finish in 120 s\n" << out << lab->logs();
  EXPECT_TRUE(exit->success()) << out << lab->logs();
  EXPECT_EQ(testing::result_value(out, "episodes"), 3.0) << out;
  EXPECT_EQ(testing::result_value(out, "homes_ok"), 1.0) << out;
  EXPECT_EQ(testing::result_value(out, "nonfinite"), 0.0) << out;
  EXPECT_EQ(testing::result_value(out, "over_limit"), 0.0) << out;
  EXPECT_GT(testing::result_value(out, "commands"), 0.0) << out;
  guard.process.signal(SIGINT);  // it reports what it saw until now and exits
  ASSERT_TRUE(guard.process.wait_for(30s).has_value()) << guard.output();
  const std::string g = guard.output();
  std::printf("safety loop across hosts: %s(%.1f s wall, learner link down %.2f s)\n", testing::result_line(out).c_str(),
              loop_s, down_s);
  // The outage: the safety service held within its guard time (action_timeout_s 30 ms of
  // configs/safety/safety.yaml, plus one 20 ms control period for the status to show it),
  // through the outage, and used actions again after it.
  const double guard_ms = testing::line_value(g, "GUARD", "guard_ms");
  const double outage_ms = testing::line_value(g, "GUARD", "outage_ms");
  std::printf("learner link down %.2f s: the robot host held the arm %.1f ms (plant time) after the last action it used, "
              "actions used again %.0f ms after that; %s\n",
              down_s, guard_ms, outage_ms, g.find("GUARD") == std::string::npos ? "(no GUARD line)" : g.substr(g.find("GUARD")).c_str());
  EXPECT_GT(guard_ms, 0.0) << g;
  EXPECT_LE(guard_ms, 50.0) << g;
  EXPECT_GE(outage_ms, 1500.0) << "the longest hold should be the 2 s outage\n" << g;
  EXPECT_LE(outage_ms, 10000.0) << g;
  EXPECT_EQ(testing::line_value(g, "GUARD", "resumed"), 1.0) << g;
  EXPECT_GE(testing::line_value(g, "GUARD", "held_statuses"), 50.0) << "about 100 statuses at 50 Hz in 2 s\n" << g;
  // The same outage at the plant, not in the safety service's word: the commands as they reached
  // the robot host, timed by the plant's joint states. The first fallback command came within the
  // guard time of the last one computed from an action, and the arm was at rest meanwhile.
  const double plant_guard_ms = testing::line_value(g, "AT_PLANT", "guard_ms");
  std::printf("at the plant: the first fallback command %.1f ms after the last action's, the longest hold %.0f ms, "
              "joint speeds from 0.5 s into it below %.2e rad/s\n",
              plant_guard_ms, testing::line_value(g, "AT_PLANT", "outage_ms"),
              testing::line_value(g, "AT_PLANT", "held_speed_rad_s"));
  EXPECT_GT(plant_guard_ms, 0.0) << g;
  EXPECT_LE(plant_guard_ms, 50.0) << g;
  EXPECT_GE(testing::line_value(g, "AT_PLANT", "outage_ms"), 1500.0) << g;
  EXPECT_EQ(testing::line_value(g, "AT_PLANT", "resumed"), 1.0) << g;
  EXPECT_GE(testing::line_value(g, "AT_PLANT", "held_commands"), 50.0) << g;
  EXPECT_GE(testing::line_value(g, "AT_PLANT", "held_speed_rad_s"), 0.0) << "no joint state in the hold\n" << g;
  // At rest: below 1e-3 rad/s on every joint (measured 2026-12-24: 2.2e-4, the drift compensation).
  EXPECT_LT(testing::line_value(g, "AT_PLANT", "held_speed_rad_s"), 1e-3) << "the arm moved in the hold\n" << g;
}

TEST_F(MultiHost, DiscoveryServersKilledAndRestarted) {
  std::vector<std::string> expect;
  for (const auto& [name, host] : kServiceHost) expect.push_back(name);
  // 1. The primary killed (its process group: `fastdds` runs fast-discovery-server as a child):
  //    a newcomer still finds everyone through the backup.
  const pid_t primary = lab->started_pid("robot", "discovery_primary");
  ASSERT_GT(primary, 0) << lab->logs();
  ASSERT_EQ(kill(-primary, SIGKILL), 0);
  const auto primary_killed_at = std::chrono::steady_clock::now();
  int code = -1;
  std::string table;
  for (int attempt = 0; attempt < 3 && code != 0; ++attempt) table = lab->status("ops", "status_backup_only", &code, expect, 4.0);
  std::printf("primary server killed: a newcomer saw every service through the backup %.1f s after the kill\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - primary_killed_at).count());
  EXPECT_EQ(code, 0) << "with the primary down the backup serves\n" << table;

  // 2. Both killed. A probe started before keeps receiving; a newcomer finds no one.
  std::vector<std::string> probe{bin("airhockey-multihost-probe"), "--listen-s", "20", "--skip",
                                 "airhockey/vision/camera_frame", "--timeline", "airhockey/robot/joint_state",
                                 "--name", "running_probe"};
  for (const auto& x : lab->lab_args()) probe.push_back(x);
  auto running = testing::start_logged(lab->net->on("ops", probe), lab->dir, "probe_running");
  ASSERT_TRUE(running.wait_for_output("READY", 20s)) << running.output();
  const auto probe_ready = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(3s);  // it discovers the services (the primary is back by now)
  ASSERT_TRUE(lab->launchers.at("robot").wait_for_output("restarting", 1s));
  // Wait for the primary's restart, then kill both at once.
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (lab->started_pid("robot", "discovery_primary") == primary && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(100ms);
  const pid_t primary2 = lab->started_pid("robot", "discovery_primary");
  const pid_t backup = lab->started_pid("learner", "discovery_backup");
  ASSERT_NE(primary2, primary) << "the launcher did not restart the primary\n" << lab->logs();
  ASSERT_GT(backup, 0);
  ASSERT_EQ(kill(-primary2, SIGKILL), 0);
  ASSERT_EQ(kill(-backup, SIGKILL), 0);
  const auto killed_at = std::chrono::steady_clock::now();
  // The launcher restarts them after 15 s (the test manifest's restart delay).
  table = lab->status("ops", "status_no_server", &code, {}, 3.0);
  const double newcomer_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed_at).count();
  EXPECT_LT(newcomer_s, 14.5) << "the newcomer ran into the servers' restart; the check below proves nothing";
  EXPECT_TRUE(alive_hosts(table).empty()) << "a newcomer discovered services with both servers down:\n" << table;
  const auto r = running.process.wait_for(30s);
  ASSERT_TRUE(r.has_value());
  const auto probe_end = std::chrono::steady_clock::now();
  const std::string kept = running.output();
  std::printf("a probe running through the servers' loss: %s", kept.c_str());
  const double down_in_window_s = std::chrono::duration<double>(probe_end - killed_at).count();
  EXPECT_GE(down_in_window_s, 3.0) << "the probe ended too soon after the kill to show anything";
  // Every second of the probe's 20 from the one the servers died in had the whole joint-state
  // stream: at least 950 of the nominal 1000 (measured 2026-12-24: 996-1009), seconds of the
  // samples' stamps (a probe the CPU left behind counts them in the second they were sent; by
  // arrival a loaded run once showed 538). The seconds before are the probe's own discovery (its
  // first second holds the matching: 1-5 samples), not what this case is about.
  const auto per_s = timeline(kept);
  EXPECT_EQ(per_s.size(), 20u) << kept;
  const auto kill_second = static_cast<std::size_t>(std::chrono::duration<double>(killed_at - probe_ready).count());
  EXPECT_GE(kill_second, 2u) << "the servers died before the probe had discovered the services";
  for (std::size_t i = kill_second; i < per_s.size(); ++i)
    EXPECT_GE(per_s[i], 950.0) << "second " << i << " (the servers died in second " << kill_second << ")\n" << kept;
  const auto topics = topic_lines(kept);
  ASSERT_TRUE(topics.count("airhockey/estimation/world_state")) << kept;
  EXPECT_GE(topics.at("airhockey/estimation/world_state").count, 300.0) << kept;

  // 3. Back (restarted by the launcher): a newcomer finds everyone again.
  const auto back_deadline = std::chrono::steady_clock::now() + 40s;
  while ((lab->started_pid("robot", "discovery_primary") == primary2 ||
          lab->started_pid("learner", "discovery_backup") == backup) &&
         std::chrono::steady_clock::now() < back_deadline)
    std::this_thread::sleep_for(100ms);
  ASSERT_NE(lab->started_pid("learner", "discovery_backup"), backup) << lab->logs();
  const auto back_at = std::chrono::steady_clock::now();
  bool all = false;
  for (int attempt = 0; attempt < 10 && !all; ++attempt) {
    table = lab->status("ops", "status_after_restart", &code, expect, 4.0);
    all = code == 0;
  }
  const double rejoin_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - back_at).count();
  std::printf("servers restarted: a newcomer saw every service %.1f s after the restart\n%s", rejoin_s, table.c_str());
  EXPECT_TRUE(all) << "after the servers returned, a newcomer did not find every service\n" << table << lab->logs();
}

/// Stops every launcher: each exits 0, or 4 (a service gave up) for the hosts in `gave_up`.
void stop_and_check_nothing_left(Lab& lab, const std::set<std::string>& gave_up = {}) {
  for (auto& [host, p] : lab.launchers) p.process.signal(SIGINT);
  for (auto& [host, p] : lab.launchers) {
    const auto st = p.process.wait_for(30s);
    ASSERT_TRUE(st.has_value()) << host << " launcher did not stop\n" << p.output();
    if (gave_up.count(host)) EXPECT_TRUE(!st->signal && st->code == 4) << host << ": " << st->describe() << "\n" << p.output();
    else EXPECT_TRUE(st->success()) << host << ": " << st->describe() << "\n" << p.output();
    EXPECT_NE(p.output().find("all services stopped"), std::string::npos) << p.output();
  }
  const auto left = lab.net->pids();
  EXPECT_TRUE(left.empty()) << left.size() << " processes left in the namespaces";
  const auto killed = lab.net->remove();
  EXPECT_TRUE(killed.empty());
  EXPECT_TRUE(lab.net->existing().empty()) << "namespaces left: " << join(lab.net->existing());
  const auto shm_left = testing::shm_files_left(lab.shm_before);
  EXPECT_TRUE(shm_left.empty()) << "left in /dev/shm: " << join({shm_left.begin(), shm_left.end()});
}

TEST_F(MultiHost, StopsEverythingAndLeavesNothingBehind) { stop_and_check_nothing_left(*lab); }

// ---- The secured lab: the same manifest with --dds-security (docs/deployment.md, "The secured
// lab"). Every service takes airhockey.participant.lab.secure; the discovery servers are not
// started (when_secured: skip; Fast DDS 2.9.1 cannot secure them).

TEST_F(SecuredMultiHost, EveryServiceIsFoundFromTheConsoleWithoutServers) {
  ASSERT_GT(lab->discovery_s, 0) << "the console never saw every secured service\n" << lab->logs();
  std::printf("secured lab: launchers started to `airhockey status` on the console seeing all %zu services: %.1f s\n",
              kServiceHost.size(), lab->discovery_s);
  int code = -1;
  const std::string table = lab->status("ops", "status_secured", &code, {}, 3.0);
  std::printf("%s", table.c_str());
  const auto alive = alive_hosts(table);
  for (const auto& [name, host] : kServiceHost) {
    ASSERT_TRUE(alive.count(name)) << name << " not alive\n" << table;
    EXPECT_EQ(alive.at(name), host) << name;
  }
  for (const char* server : {"discovery_primary", "discovery_backup"}) {
    const std::string host = std::string(server) == "discovery_primary" ? "robot" : "learner";
    EXPECT_NE(lab->launchers.at(host).output().find(std::string(server) + ": not started (when_secured: skip"),
              std::string::npos)
        << lab->launchers.at(host).output();
    EXPECT_EQ(lab->started_pid(host, server), -1) << server << " was started in a secured lab";
  }
}

TEST_F(SecuredMultiHost, TopicsFromTheConsoleListsTheEndpointsOfEveryHost) {
  check_endpoints_listed(*lab, "topics_ops_secured");
}

TEST_F(SecuredMultiHost, TopicsFlowBetweenHostsAtTheirRates) { check_topic_rates(*lab, "probe_rates_secured"); }

TEST_F(SecuredMultiHost, SafetyLoopCompletes) {
  std::vector<std::string> client{bin("airhockey-safety-client"), "--scenario", "campaign", "--episodes", "3", "--steps",
                                  "300", "--home-every", "3", "--control-readers", "5"};
  for (const auto& x : lab->lab_args()) client.push_back(x);  // the safety_client identity (its program's)
  int code = -1;
  const std::string out = lab->run_on("learner", client, 120s, "safety_client_secured", &code);
  std::printf("secured safety loop across hosts: %s", testing::result_line(out).c_str());
  EXPECT_EQ(code, 0) << out << lab->logs();
  EXPECT_EQ(testing::result_value(out, "episodes"), 3.0) << out;
  EXPECT_EQ(testing::result_value(out, "homes_ok"), 1.0) << out;
  EXPECT_EQ(testing::result_value(out, "nonfinite"), 0.0) << out;
  EXPECT_EQ(testing::result_value(out, "over_limit"), 0.0) << out;
  EXPECT_GT(testing::result_value(out, "commands"), 0.0) << out;
}

TEST_F(SecuredMultiHost, ParticipantsWithoutTheLabsCredentialsGetNothingAndCommandNothing) {
  const std::string profiles = source_dir() + "/configs/dds/profiles.xml";
  const auto peer = [&](const std::vector<std::string>& extra) {
    std::vector<std::string> a{bin("airhockey-dds-peer"), "--domain", lab->domain, "--dds-profiles", profiles};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  // A secured participant of this lab: a reference that the topics are there to be had.
  int code = -1;
  std::string out = lab->run_on("ops", peer({"--role", "sub", "--topic", "airhockey/robot/joint_state", "--count", "500",
                                             "--timeout-s", "15", "--dds-participant", kSecuredLabParticipant,
                                             "--dds-security", lab->security_dir, "--dds-identity", "monitor"}),
                                30s, "lab_subscriber", &code);
  EXPECT_GE(testing::result_value(out, "received"), 500.0) << "the lab's own monitor got no joint states\n" << out;
  // Without credentials (the plain profile of several hosts, SIMPLE to the lab hosts), and with
  // another lab's (a PKI of its own, whose 'safety' may command the arm there).
  const std::string other = lab->dir + "/other_pki";
  ASSERT_NO_THROW(run_script({source_dir() + "/deploy/security/make-pki.sh", other, "--days", "30"}, "make-pki.sh (other)"));
  const std::vector<std::pair<std::string, std::vector<std::string>>> intruders{
      {"no credentials", {"--dds-participant", "airhockey.participant.lan"}},
      {"another lab's", {"--dds-participant", kSecuredLabParticipant, "--dds-security", other}}};
  for (const auto& [who, how] : intruders) {
    std::vector<std::string> sub{"--role", "sub", "--topic", "airhockey/robot/joint_state", "--count", "100", "--timeout-s", "6"};
    std::vector<std::string> pub{"--role",         "pub", "--topic", "airhockey/robot/joint_velocity_command", "--count", "50",
                                 "--rate-hz",      "50",  "--wait-readers", "1", "--wait-readers-s", "6"};
    sub.insert(sub.end(), how.begin(), how.end());
    pub.insert(pub.end(), how.begin(), how.end());
    if (who == "another lab's") {
      sub.insert(sub.end(), {"--dds-identity", "monitor"});
      pub.insert(pub.end(), {"--dds-identity", "safety"});
    }
    out = lab->run_on("ops", peer(sub), 30s, "intruder_sub", &code);
    EXPECT_EQ(testing::result_value(out, "received"), 0.0) << who << ": joint states reached it\n" << out;
    out = lab->run_on("ops", peer(pub), 30s, "intruder_pub", &code);
    EXPECT_NE(code, 0) << who << ": its velocity commands matched a reader\n" << out;
    EXPECT_NE(out.find("no reader matched"), std::string::npos) << who << "\n" << out;
    std::printf("%s: 0 joint states, its commands matched no reader\n", who.c_str());
  }
  // Discovery without credentials: `airhockey topics` on the console with the plain profile that
  // announces itself to the lab hosts the way the services do (SIMPLE, unicast) learns every
  // plain endpoint there is (the control: a plain writer on the vision host) and no endpoint of a
  // lab service (those are told only to authenticated participants). A discovery server would
  // learn nothing either: a Fast DDS server learns only from its clients, and no service of the
  // secured lab is one (docs/deployment.md, "The secured lab").
  auto plain = testing::start_logged(
      lab->net->on("vision", peer({"--role", "pub", "--topic", "airhockey/safety/status", "--count", "1500", "--rate-hz", "100",
                                   "--dds-participant", "airhockey.participant.lan"})),
      lab->dir, "plain_control_pub");
  std::this_thread::sleep_for(1s);
  const std::string table = lab->run_on("ops", {bin("airhockey-topics"), "--listen-s", "5", "--domain", lab->domain,
                                                "--dds-profiles", profiles, "--dds-participant", "airhockey.participant.lan"},
                                        40s, "plain_topics", &code);
  plain.process.stop(5s);
  std::printf("what a participant without credentials learned by discovery:\n%s", table.c_str());
  EXPECT_EQ(code, 0) << table;
  const auto learned = topic_endpoints(table);
  ASSERT_TRUE(learned.count("airhockey/safety/status")) << "the control's writer was not learned\n" << table;
  EXPECT_EQ(learned.at("airhockey/safety/status").size(), 1u) << "only the control's, not the safety service's\n" << table;
  for (const auto& [topic, endpoints] : learned)
    for (const auto& e : endpoints)
      for (const char* service : {"simulator@", "safety@", "reset@", "vision@", "estimator@", "health@", "test_agent@"})
        EXPECT_EQ(e.find(service), std::string::npos) << "learned without credentials: " << topic << ": " << e << "\n" << table;
}

TEST_F(SecuredMultiHost, ARevokedIdentityIsRefusedOnceItsServiceRestarts) {
  const std::string profiles = source_dir() + "/configs/dds/profiles.xml";
  // Puck detections written on the console with the vision identity (as a stolen copy of its
  // folder would), waiting up to 6 s for a reader: whether the lab takes them.
  const auto publish_as_vision = [&](const std::string& folder, const std::string& name, int* code) {
    return lab->run_on("ops",
                       {bin("airhockey-dds-peer"), "--role", "pub", "--topic", "airhockey/vision/puck_detection", "--count",
                        "100", "--rate-hz", "100", "--wait-readers", "1", "--wait-readers-s", "6", "--domain", lab->domain,
                        "--dds-profiles", profiles, "--dds-participant", kSecuredLabParticipant, "--dds-security", folder,
                        "--dds-identity", "vision"},
                       30s, name, code);
  };
  // Before: the identity is the lab's; the estimator takes its detections. The copy of the folder
  // as it is now stands for a stolen one (its revocation list the old, empty one).
  const std::string stolen = lab->dir + "/stolen_pki";
  fs::copy(lab->security_dir, stolen, fs::copy_options::recursive);
  int code = -1;
  std::string pub = publish_as_vision(stolen, "vision_before", &code);
  EXPECT_EQ(code, 0) << "before the revocation the vision identity found no reader\n" << pub;

  // Revoke it, then kill the vision service: the launcher restarts it with the new list, which
  // refuses its own certificate, so it cannot start, and the launcher gives up.
  ASSERT_NO_THROW(run_script({source_dir() + "/deploy/security/revoke.sh", lab->security_dir, "vision"}, "revoke.sh"));
  const pid_t vision = lab->started_pid("vision", "vision");
  ASSERT_GT(vision, 0) << lab->logs();
  ASSERT_EQ(kill(vision, SIGKILL), 0);
  EXPECT_TRUE(lab->launchers.at("vision").wait_for_output("vision exited with code 1; restart budget of 5 spent, giving up", 40s))
      << lab->launchers.at("vision").output() << lab->logs();
  EXPECT_NE(testing::read_file(lab->dir + "/vision/vision.log").find("cannot create a DDS participant"), std::string::npos)
      << testing::read_file(lab->dir + "/vision/vision.log");

  // A running service keeps the list it started with: the estimator restarts (killed here, as an
  // operator restarts the lab's services after a revocation) and takes the new one.
  const pid_t estimator = lab->started_pid("vision", "estimator");
  ASSERT_GT(estimator, 0);
  ASSERT_EQ(kill(estimator, SIGKILL), 0);
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (lab->started_pid("vision", "estimator") == estimator && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(100ms);
  ASSERT_NE(lab->started_pid("vision", "estimator"), estimator) << lab->launchers.at("vision").output();
  std::vector<std::string> expect{"estimator"};
  bool estimator_back = false;
  for (int attempt = 0; attempt < 10 && !estimator_back; ++attempt) {
    lab->status("ops", "status_estimator_back", &code, expect, 1.5);
    estimator_back = code == 0;
  }
  ASSERT_TRUE(estimator_back) << "the restarted estimator (not revoked) is not alive\n" << lab->logs();
  std::string table = lab->status("ops", "status_revoked", &code, {}, 3.0);
  EXPECT_FALSE(alive_hosts(table).count("vision")) << "the revoked vision is alive\n" << table;

  // After: the stolen copy is refused by every reader (the estimator, with the new list).
  pub = publish_as_vision(stolen, "vision_after", &code);
  EXPECT_NE(code, 0) << "the revoked identity's detections found a reader\n" << pub;
  EXPECT_NE(pub.find("no reader matched"), std::string::npos) << pub;
  std::printf("revoked vision: its service could not restart (the launcher gave up); a stolen copy matched a reader "
              "before the revocation and none after the estimator's restart\n");
}

TEST_F(SecuredMultiHost, StopsEverythingAndLeavesNothingBehind) {
  // The vision host's launcher says that its (revoked) vision gave up: exit code 4.
  stop_and_check_nothing_left(*lab, {"vision"});
}

}  // namespace
}  // namespace airhockey
