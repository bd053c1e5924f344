#include "launcher/shm_cleanup.hpp"

#include <filesystem>
#include <regex>

#include "launcher/process.hpp"

namespace airhockey::launcher {

namespace fs = std::filesystem;

PortRange domain_ports(int domain_id) {
  const int base = 7400 + 250 * domain_id;
  return PortRange{base, base + 249};
}

std::vector<std::string> remove_lockless_ports(int domain_id, const std::string& shm_dir) {
  const PortRange range = domain_ports(domain_id);
  const std::regex port_file("fastrtps_port([0-9]+)");
  std::vector<std::string> removed;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(shm_dir, ec)) {
    const std::string name = entry.path().filename().string();
    std::smatch m;
    if (!std::regex_match(name, m, port_file)) continue;
    const int port = std::stoi(m[1].str());
    if (port < range.first || port > range.last) continue;
    if (fs::exists(fs::path(shm_dir) / (name + "_el"))) continue;  // a listener holds it
    fs::remove(entry.path(), ec);
    fs::remove(fs::path(shm_dir) / ("sem." + name + "_mutex"), ec);
    removed.push_back(name);
  }
  return removed;
}

std::vector<std::string> clean_shared_memory(int domain_id, const std::string& shm_dir) {
  try {
    Process clean = Process::start({find_executable("fastdds"), "shm", "clean"}, "/dev/null");
    if (!clean.wait_for(std::chrono::seconds(20))) clean.stop(std::chrono::seconds(1));
  } catch (const std::exception&) {
    // fastdds-tools not installed: the lock-less ports below are still removed.
  }
  return remove_lockless_ports(domain_id, shm_dir);
}

}  // namespace airhockey::launcher
