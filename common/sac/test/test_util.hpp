#pragma once
// Helpers shared by the sac tests: temporary directories and deterministic episodes.
#include <cstdlib>
#include <filesystem>
#include <string>

#include "sac/replay_buffer.hpp"

namespace sac_test {

/// A fresh directory under $TMPDIR, removed at scope exit.
struct TempDir {
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "sac_test_XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
  std::filesystem::path path;
};

/// Episode number `index` with `length` transitions whose every number is a function of
/// (index, t, component), so that a reader can check it exactly.
inline airhockey::sac::Episode make_episode(std::size_t obs_dim, std::size_t act_dim,
                                            std::uint64_t index, std::size_t length) {
  airhockey::sac::Episode e(obs_dim, act_dim);
  std::vector<float> o(obs_dim), a(act_dim), n(obs_dim);
  for (std::size_t t = 0; t < length; ++t) {
    for (std::size_t i = 0; i < obs_dim; ++i) {
      o[i] = static_cast<float>(index) + 0.001f * static_cast<float>(t) + 1e-6f * static_cast<float>(i);
      n[i] = -o[i];
    }
    for (std::size_t i = 0; i < act_dim; ++i) a[i] = 0.5f * static_cast<float>(index) - static_cast<float>(i);
    e.add(o, a, static_cast<float>(index * 1000 + t), n, t + 1 == length && index % 2 == 0);
  }
  return e;
}

inline std::size_t length_of(std::uint64_t index) { return 3 + (index * 7) % 11; }

}  // namespace sac_test
