#pragma once
// Helpers for integration tests that start real service processes over DDS.
//  - unique_domain(): a DDS domain of the test process's own ($AIRHOCKEY_TEST_DOMAIN, else the first
//    free id of 1..200 reserved with a lock file under /tmp, passing over domains a set that is not
//    a test's has sockets on), so that tests running at the same time, of one ctest run or of
//    several, cannot share a domain, with each other or with a user's set;
//  - result_value(): a key of a peer's RESULT line; a missing or unreadable key fails the test;
//  - ProcessLog: a started process whose output goes to a temporary log file we can read;
//  - shm_files(), shm_files_left(): Fast DDS files in /dev/shm, to check that nothing is left
//    behind (files live processes of other runs use are not counted).
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "launcher/process.hpp"

namespace airhockey::testing {

/// A domain id reserved by a lock on /tmp/airhockey_test_domain_<id>.lock (see unique_domain()).
struct DomainLock {
  int id = -1;  // -1: every id of the range was taken
  int fd = -1;  // the locked descriptor; closing it frees the id
};

/// Whether a UDP socket of this network namespace is bound to a port of DDS domain `domain` (RTPS
/// ports 7400 + 250 d .. + 249: its discovery and user-data ports): a set running on that domain
/// that is not a test's (a user's campaign, `airhockey launch`), which holds no test lock.
inline bool domain_in_use(int domain) {
  const int low = 7400 + 250 * domain, high = low + 250;
  for (const char* table : {"/proc/net/udp", "/proc/net/udp6"}) {
    std::ifstream in(table);
    std::string line;
    std::getline(in, line);  // the header
    while (std::getline(in, line)) {
      // "  sl  local_address rem_address ...": local_address is ADDR:PORT in hex.
      std::istringstream fields(line);
      std::string slot, local;
      if (!(fields >> slot >> local)) continue;
      const auto colon = local.rfind(':');
      if (colon == std::string::npos) continue;
      const int port = static_cast<int>(std::strtol(local.c_str() + colon + 1, nullptr, 16));
      if (port >= low && port < high) return true;
    }
  }
  return false;
}

/// Locks the first free id of [first, first + count), trying from first + start % count on; an id
/// whose domain is in use (domain_in_use(): a set that is not a test's) is passed over.
/// flock() locks belong to the open file description: another process, or another call here,
/// cannot lock the same id until this descriptor (and every copy a child inherited) is closed.
inline DomainLock reserve_domain(int start, int first = 1, int count = 200) {
  for (int i = 0; i < count; ++i) {
    const int id = first + (start + i) % count;
    const std::string path = "/tmp/airhockey_test_domain_" + std::to_string(id) + ".lock";
    const int fd = ::open(path.c_str(), O_RDONLY | O_CREAT, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0 && !domain_in_use(id)) return {id, fd};
    ::close(fd);
  }
  return {};
}

/// The DDS domain of this test process, the same for every call.
///
/// $AIRHOCKEY_TEST_DOMAIN, if set, is used as given. Otherwise the process reserves the first free
/// id of 1..200 (starting at one derived from the pid, to spread the search) with
/// reserve_domain(). The descriptor is never closed: the lock is held until this process and every
/// child that inherited the descriptor have exited (the kernel drops it then, after a crash or
/// SIGKILL too), so two test processes alive at the same time never get the same domain, whichever
/// ctest run or checkout they belong to. If all 200 are taken the test fails rather than share one.
inline int unique_domain() {
  static const int domain = [] {
    if (const char* env = std::getenv("AIRHOCKEY_TEST_DOMAIN"); env && *env) return std::atoi(env);
    return reserve_domain(static_cast<int>(static_cast<unsigned>(getpid()) % 200u)).id;
  }();
  if (domain < 0) ADD_FAILURE() << "no free test domain: all of /tmp/airhockey_test_domain_{1..200}.lock are locked";
  return domain;
}

inline std::string bin(const std::string& name) {
  const char* dir = std::getenv("AIRHOCKEY_BIN_DIR");
  return std::string(dir ? dir : ".") + "/" + name;
}

inline std::string make_temp_dir() {
  char name[] = "/tmp/airhockey_itestXXXXXX";
  return mkdtemp(name);
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// A child process with its output in a log file.
struct ProcessLog {
  launcher::Process process;
  std::string log;
  std::string output() const { return read_file(log); }
  /// Waits until the output contains `text`.
  bool wait_for_output(const std::string& text, std::chrono::milliseconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (output().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
};

inline ProcessLog start_logged(const std::vector<std::string>& argv, const std::string& dir, const std::string& name) {
  ProcessLog p;
  p.log = dir + "/" + name + ".log";
  p.process = launcher::Process::start(argv, p.log);
  return p;
}

/// The value of `key=` in the first line that starts with `tag` and has that key. A key that is
/// missing, or whose value is not a number, fails the test (naming the key) and reads as NaN, so
/// that every comparison with it fails as well: no bound can pass without its data.
inline double line_value(const std::string& output, const std::string& tag, const std::string& key) {
  const std::regex re(tag + "[^\\n]* " + key + "=([^ \\n]*)");
  std::smatch m;
  if (!std::regex_search(output, m, re)) {
    ADD_FAILURE() << "no " << key << "= in a " << tag << " line of the output:\n" << output;
    return std::numeric_limits<double>::quiet_NaN();
  }
  const std::string text = m[1].str();
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) {
    ADD_FAILURE() << key << "=" << text << " in the " << tag << " line is not a number";
    return std::numeric_limits<double>::quiet_NaN();
  }
  return value;
}

/// The value of `key=` in the RESULT line of a peer's output; a missing key fails the test (NaN).
inline double result_value(const std::string& output, const std::string& key) {
  return line_value(output, "RESULT", key);
}

/// A signed RESULT value printed as a magnitude `key=` and a sign `key_sign=` (1: positive;
/// 0 or -1: not positive, as the test clients print it). Either key missing, or any other sign,
/// fails the test and reads as NaN.
inline double signed_result_value(const std::string& output, const std::string& key) {
  const double magnitude = result_value(output, key);
  const double sign = result_value(output, key + "_sign");
  if (std::isnan(magnitude) || std::isnan(sign)) return std::numeric_limits<double>::quiet_NaN();
  if (sign != 1.0 && sign != 0.0 && sign != -1.0) {
    ADD_FAILURE() << key << "_sign=" << sign << " is none of 1, 0, -1";
    return std::numeric_limits<double>::quiet_NaN();
  }
  return sign == 1.0 ? magnitude : -magnitude;
}

/// The RESULT line of an output (for printing beside the figures), or a note that there is none;
/// never throws.
inline std::string result_line(const std::string& output) {
  const auto at = output.find("RESULT");
  if (at == std::string::npos) return "(no RESULT line in the output)\n";
  const auto end = output.find('\n', at);
  return output.substr(at, end == std::string::npos ? std::string::npos : end - at + 1);
}

/// Fast DDS shared-memory files now present.
inline std::set<std::string> shm_files() {
  std::set<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm")) {
    const std::string name = e.path().filename().string();
    if (name.find("fastrtps") != std::string::npos) out.insert(name);
  }
  return out;
}

/// Fast DDS files in /dev/shm that a live process has mapped (any process on this machine, of
/// this test or not: /proc/<pid>/maps).
inline std::set<std::string> shm_files_in_use() {
  std::set<std::string> out;
  for (const auto& p : std::filesystem::directory_iterator("/proc")) {
    const std::string pid = p.path().filename().string();
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream maps(p.path() / "maps");
    std::string line;
    while (std::getline(maps, line)) {
      const auto at = line.find("/dev/shm/");
      if (at == std::string::npos) continue;
      std::string name = line.substr(at + 9);
      if (const auto sp = name.find(' '); sp != std::string::npos) name.resize(sp);  // " (deleted)"
      if (name.find("fastrtps") != std::string::npos) out.insert(name);
    }
  }
  return out;
}

/// Fast DDS files in /dev/shm now that were not there `before` and that no live process uses: what
/// a test left behind. Files another test run's live participants created meanwhile (its segments,
/// ports and their _el lock files, semaphores) are not this test's and are not counted; a domain
/// of the test's own (unique_domain()) keeps their port files apart from this test's.
/// The RTPS port of a Fast DDS port file ("fastrtps_port<P>", "..._el", "sem.fastrtps_port<P>_mutex");
/// -1 for other files (participant segments).
inline int shm_port_of(const std::string& f) {
  const auto at = f.find("fastrtps_port");
  if (at == std::string::npos) return -1;
  const std::string digits = f.substr(at + 13, f.find_first_not_of("0123456789", at + 13) - at - 13);
  return digits.empty() ? -1 : std::stoi(digits);
}

/// Port files of another DDS domain than `domain` (RTPS ports 7400 + 250 d ...) belong to another
/// run on this machine (a campaign, another checkout's suite), never to this test; -1: count all.
inline std::set<std::string> shm_files_left(const std::set<std::string>& before, int domain = unique_domain()) {
  const auto in_use = shm_files_in_use();
  std::set<std::string> left;
  for (const auto& f : shm_files()) {
    if (before.count(f) || in_use.count(f)) continue;
    const int port = shm_port_of(f);
    if (domain >= 0 && port >= 7400 && (port - 7400) / 250 != domain) continue;
    const std::string base = f.size() > 3 && f.compare(f.size() - 3, 3, "_el") == 0 ? f.substr(0, f.size() - 3) : f;
    if (in_use.count(base)) continue;
    left.insert(f);
  }
  return left;
}

}  // namespace airhockey::testing
