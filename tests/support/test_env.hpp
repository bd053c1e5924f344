#pragma once
// Helpers for integration tests that start real service processes over DDS.
//  - unique_domain(): a DDS domain of the test's own ($AIRHOCKEY_TEST_DOMAIN, else derived from
//    the pid), so that parallel test runs do not cross-talk;
//  - ProcessLog: a started process whose output goes to a temporary log file we can read;
//  - shm_files(): Fast DDS files in /dev/shm, to check that nothing is left behind.
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <thread>

#include "launcher/process.hpp"

namespace airhockey::testing {

inline int unique_domain() {
  if (const char* env = std::getenv("AIRHOCKEY_TEST_DOMAIN"); env && *env) return std::atoi(env);
  return 1 + static_cast<int>(static_cast<unsigned>(getpid()) % 200u);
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

/// The value of `key=` in the RESULT line of a peer's output, or -1.
inline double result_value(const std::string& output, const std::string& key) {
  const std::regex re("RESULT.* " + key + "=([0-9.]+)");
  std::smatch m;
  if (!std::regex_search(output, m, re)) return -1.0;
  return std::stod(m[1].str());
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

}  // namespace airhockey::testing
