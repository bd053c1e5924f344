#pragma once
// Replay buffer of transitions (s, a, r, s', terminal) with fixed capacity (a ring: the oldest
// transitions are overwritten), uniform sampling, and an append-only file that receives one
// record per completed episode. The file format is documented in docs/sac.md ("Replay file").
//
// Crash safety: a record is appended (and, by default, fdatasync'ed) when add_episode returns, so
// a crash loses no completed episode. A record cut short by a crash, or one whose CRC-32 does not
// match, is a torn tail: loading stops there, reports it, and attach_file truncates it away
// before appending anything new. Not thread-safe; one writer per file.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

namespace airhockey::sac {

/// The transitions of one episode, row-major: obs is size() x obs_dim, and so on.
struct Episode {
  Episode(std::size_t obs_dimension, std::size_t act_dimension)
      : obs_dim(obs_dimension), act_dim(act_dimension) {}

  std::size_t obs_dim;
  std::size_t act_dim;
  std::vector<float> obs;
  std::vector<float> actions;
  std::vector<float> rewards;
  std::vector<float> next_obs;
  std::vector<std::uint8_t> terminals;  // 1: s' is absorbing (no bootstrap); 0: time limit or none

  std::size_t size() const { return rewards.size(); }
  /// Appends one transition; obs and next_obs have obs_dim numbers, action act_dim.
  void add(const float* obs, const float* action, float reward, const float* next_obs,
           bool terminal);
  void add(const std::vector<float>& o, const std::vector<float>& a, float r,
           const std::vector<float>& next, bool terminal);
  /// Throws std::invalid_argument if the arrays do not agree with size() and the dimensions.
  void check() const;
};

/// What reading a replay file found.
struct ReplayLoadReport {
  std::uint64_t episodes = 0;        // complete, verified episode records
  std::uint64_t transitions = 0;     // transitions in those records
  std::uint64_t valid_bytes = 0;     // file offset after the last good record
  std::uint64_t dropped_bytes = 0;   // bytes after it (a torn or corrupt tail), 0 if none
  std::string tail_problem;          // why the tail was dropped; empty if nothing was
  bool torn_tail() const { return dropped_bytes > 0; }
};

struct ReplayFileOptions {
  bool fsync = true;                 // fdatasync after every episode record
  // Rewrite the file (atomically) keeping only the episodes still in memory once it holds more
  // than compact_factor * capacity transitions; 0 disables compaction.
  double compact_factor = 2.0;
};

class ReplayBuffer {
 public:
  ReplayBuffer(std::size_t obs_dim, std::size_t act_dim, std::size_t capacity);
  ~ReplayBuffer();
  ReplayBuffer(const ReplayBuffer&) = delete;
  ReplayBuffer& operator=(const ReplayBuffer&) = delete;

  std::size_t obs_dim() const { return obs_dim_; }
  std::size_t act_dim() const { return act_dim_; }
  std::size_t capacity() const { return capacity_; }
  /// Transitions held now (<= capacity).
  std::size_t size() const { return size_; }
  /// Transitions ever added, including overwritten ones (also those before a compacted file).
  std::uint64_t total_added() const { return total_added_; }
  /// Episodes ever added.
  std::uint64_t episodes_added() const { return episodes_added_; }

  /// Adds a whole episode to memory and, if a file is attached, appends its record first (so an
  /// exception from the file leaves memory unchanged).
  void add_episode(const Episode& episode);

  /// Loads the file at `path` (creating it if missing) into this buffer, which must be empty,
  /// truncates a torn tail, and appends every later episode to it. Throws std::runtime_error on
  /// an unreadable file, a bad header, or dimensions that differ from this buffer's.
  ReplayLoadReport attach_file(const std::string& path, ReplayFileOptions options = {});
  bool has_file() const { return fd_ >= 0; }
  const std::string& file_path() const { return path_; }
  /// Stops writing to the file (also done by the destructor).
  void detach_file();

  /// Reads a replay file without changing it; calls `on_episode` for every verified episode.
  /// Header problems throw; a torn tail is reported, not thrown.
  template <typename F>
  static ReplayLoadReport read_file(const std::string& path, F&& on_episode,
                                    std::uint64_t* base_count = nullptr);

  /// Draws batch indices uniformly (with replacement) with `rng` and copies the transitions into
  /// the row-major arrays obs [batch x obs_dim], act [batch x act_dim], reward [batch],
  /// next_obs [batch x obs_dim], terminal [batch] (0 or 1). Throws if the buffer is empty.
  void sample(std::mt19937_64& rng, std::size_t batch, float* obs, float* act, float* reward,
              float* next_obs, float* terminal) const;

  /// n-step sampling: draws batch start indices as sample() does (the same draws) and follows
  /// each start's episode for up to n transitions t..t+m-1 (m < n where the episode ends, a
  /// transition is absorbing, or the next stored transition does not start from this one's next
  /// state). Writes obs and act of t, ret = sum_{j<m} gamma^j r_{t+j}, next_obs = s' of t+m-1,
  /// and discount = gamma^m, or 0 when t+m-1 is absorbing. With n = 1: sample()'s transitions
  /// with ret = r and discount = gamma (1 - terminal).
  void sample_n_step(std::mt19937_64& rng, std::size_t batch, std::size_t n, float gamma,
                     float* obs, float* act, float* ret, float* next_obs, float* discount) const;

  /// Transition i in storage order (0 <= i < size()), for inspection and tests.
  const float* obs_at(std::size_t i) const { return &obs_[i * obs_dim_]; }
  const float* action_at(std::size_t i) const { return &act_[i * act_dim_]; }
  const float* next_obs_at(std::size_t i) const { return &next_obs_[i * obs_dim_]; }
  float reward_at(std::size_t i) const { return rew_[i]; }
  bool terminal_at(std::size_t i) const { return term_[i] != 0.0f; }

  /// Rewrites the attached file keeping only episodes that still hold transitions in memory.
  void compact_file();

 private:
  using EpisodeCallback = void (*)(void*, const Episode&);
  static ReplayLoadReport read_file_impl(const std::string& path, void* ctx, EpisodeCallback cb,
                                         std::uint64_t* base_count);
  void insert(const Episode& episode);
  void write_record(int fd, const Episode& episode) const;

  std::size_t obs_dim_, act_dim_, capacity_;
  std::size_t size_ = 0;
  std::size_t next_ = 0;  // ring write position
  std::uint64_t total_added_ = 0;
  std::uint64_t episodes_added_ = 0;
  std::vector<float> obs_, act_, rew_, next_obs_, term_;
  std::vector<std::uint8_t> last_;  // 1: the last transition of its episode
  // Lengths of the most recent episodes that still have transitions in memory (for compaction).
  std::deque<std::uint32_t> recent_lengths_;
  std::uint64_t recent_total_ = 0;

  int fd_ = -1;
  std::string path_;
  ReplayFileOptions options_;
  std::uint64_t file_transitions_ = 0;  // transitions recorded in the attached file
};

template <typename F>
ReplayLoadReport ReplayBuffer::read_file(const std::string& path, F&& on_episode,
                                         std::uint64_t* base_count) {
  using Fn = std::remove_reference_t<F>;
  return read_file_impl(
      path, &on_episode,
      [](void* ctx, const Episode& e) { (*static_cast<Fn*>(ctx))(e); }, base_count);
}

}  // namespace airhockey::sac
