#include "config/data_root.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#ifndef AIRHOCKEY_SOURCE_DIR_DEFAULT
#error "AIRHOCKEY_SOURCE_DIR_DEFAULT must be defined by the build"
#endif

namespace airhockey::config {

namespace {
namespace fs = std::filesystem;

bool has_configs(const fs::path& root) {
  std::error_code ec;
  return fs::is_directory(root / "configs", ec);
}

std::string resolve() {
  if (const char* env = std::getenv("AIRHOCKEY_SOURCE_DIR"); env && *env) return env;
  char exe[4096] = {};
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n > 0) {
    const fs::path installed = fs::path(std::string(exe, static_cast<std::size_t>(n))).parent_path().parent_path() /
                               "share" / "airhockey";
    if (has_configs(installed)) return installed.lexically_normal().string();
  }
  return AIRHOCKEY_SOURCE_DIR_DEFAULT;
}
}  // namespace

const std::string& data_root() {
  static const std::string root = resolve();
  return root;
}

std::string data_path(const std::string& relative) { return data_root() + "/" + relative; }

}  // namespace airhockey::config
