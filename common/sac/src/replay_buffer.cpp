#include "sac/replay_buffer.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "crc32.hpp"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the replay file format is little-endian");
static_assert(sizeof(float) == 4, "float must be IEEE 754 binary32");

namespace airhockey::sac {
namespace {

constexpr char kMagic[8] = {'A', 'H', 'S', 'A', 'C', 'R', 'B', '1'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeaderBytes = 64;
constexpr std::uint32_t kRecordMagic = 0x53495045u;  // "EPIS" as little-endian bytes
constexpr std::size_t kRecordHead = 16;              // magic, n, episode index
constexpr std::size_t kWriteChunk = 64 * 1024;

std::string errno_text() { return std::strerror(errno); }

template <typename T>
void put(char* base, std::size_t at, T v) {
  std::memcpy(base + at, &v, sizeof(T));
}
template <typename T>
T get(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

std::size_t pad4(std::size_t n) { return (4 - n % 4) % 4; }

std::size_t record_bytes(std::size_t n, std::size_t obs_dim, std::size_t act_dim) {
  return kRecordHead + 4 * n * (2 * obs_dim + act_dim + 1) + n + pad4(n) + 4;
}

std::array<char, kHeaderBytes> encode_header(std::size_t obs_dim, std::size_t act_dim,
                                             std::uint64_t base_t, std::uint64_t base_e,
                                             std::uint64_t capacity) {
  std::array<char, kHeaderBytes> h{};
  std::memcpy(h.data(), kMagic, 8);
  put<std::uint32_t>(h.data(), 8, kVersion);
  put<std::uint32_t>(h.data(), 12, static_cast<std::uint32_t>(kHeaderBytes));
  put<std::uint32_t>(h.data(), 16, static_cast<std::uint32_t>(obs_dim));
  put<std::uint32_t>(h.data(), 20, static_cast<std::uint32_t>(act_dim));
  put<std::uint64_t>(h.data(), 24, base_t);
  put<std::uint64_t>(h.data(), 32, base_e);
  put<std::uint64_t>(h.data(), 40, capacity);
  put<std::uint32_t>(h.data(), 60, detail::crc32(h.data(), 60));
  return h;
}

void write_all(int fd, const char* data, std::size_t n, const std::string& path) {
  std::size_t done = 0;
  while (done < n) {
    const std::size_t chunk = std::min(kWriteChunk, n - done);
    const ssize_t w = ::write(fd, data + done, chunk);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("replay file " + path + ": write failed: " + errno_text());
    }
    done += static_cast<std::size_t>(w);
  }
}

void fsync_dir_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

void Episode::add(const float* o, const float* a, float r, const float* next, bool terminal) {
  obs.insert(obs.end(), o, o + obs_dim);
  actions.insert(actions.end(), a, a + act_dim);
  rewards.push_back(r);
  next_obs.insert(next_obs.end(), next, next + obs_dim);
  terminals.push_back(terminal ? 1 : 0);
}

void Episode::add(const std::vector<float>& o, const std::vector<float>& a, float r,
                  const std::vector<float>& next, bool terminal) {
  if (o.size() != obs_dim || next.size() != obs_dim || a.size() != act_dim)
    throw std::invalid_argument("Episode::add: expected obs of " + std::to_string(obs_dim) +
                                " and action of " + std::to_string(act_dim) + " numbers");
  add(o.data(), a.data(), r, next.data(), terminal);
}

void Episode::check() const {
  const std::size_t n = size();
  if (obs.size() != n * obs_dim || next_obs.size() != n * obs_dim ||
      actions.size() != n * act_dim || terminals.size() != n)
    throw std::invalid_argument("Episode: array sizes disagree with " + std::to_string(n) +
                                " transitions and the dimensions");
}

ReplayBuffer::ReplayBuffer(std::size_t obs_dim, std::size_t act_dim, std::size_t capacity)
    : obs_dim_(obs_dim), act_dim_(act_dim), capacity_(capacity) {
  if (obs_dim == 0 || act_dim == 0 || capacity == 0)
    throw std::invalid_argument("ReplayBuffer: dimensions and capacity must be >= 1");
  obs_.resize(capacity * obs_dim);
  next_obs_.resize(capacity * obs_dim);
  act_.resize(capacity * act_dim);
  rew_.resize(capacity);
  term_.resize(capacity);
  last_.resize(capacity);
}

ReplayBuffer::~ReplayBuffer() { detach_file(); }

void ReplayBuffer::detach_file() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void ReplayBuffer::insert(const Episode& e) {
  const std::size_t n = e.size();
  for (std::size_t t = 0; t < n; ++t) {
    const std::size_t i = next_;
    std::memcpy(&obs_[i * obs_dim_], &e.obs[t * obs_dim_], obs_dim_ * sizeof(float));
    std::memcpy(&next_obs_[i * obs_dim_], &e.next_obs[t * obs_dim_], obs_dim_ * sizeof(float));
    std::memcpy(&act_[i * act_dim_], &e.actions[t * act_dim_], act_dim_ * sizeof(float));
    rew_[i] = e.rewards[t];
    term_[i] = e.terminals[t] ? 1.0f : 0.0f;
    last_[i] = t + 1 == n ? 1 : 0;
    next_ = (next_ + 1) % capacity_;
    if (size_ < capacity_) ++size_;
  }
  total_added_ += n;
  ++episodes_added_;
  recent_lengths_.push_back(static_cast<std::uint32_t>(n));
  recent_total_ += n;
  while (recent_lengths_.size() > 1 && recent_total_ - recent_lengths_.front() >= capacity_) {
    recent_total_ -= recent_lengths_.front();
    recent_lengths_.pop_front();
  }
}

void ReplayBuffer::write_record(int fd, const Episode& e) const {
  const std::size_t n = e.size();
  // std::string: its data() is never null (keeps -Wnull-dereference quiet).
  std::string buf(record_bytes(n, obs_dim_, act_dim_), '\0');
  put<std::uint32_t>(&buf[0], 0, kRecordMagic);
  put<std::uint32_t>(&buf[0], 4, static_cast<std::uint32_t>(n));
  put<std::uint64_t>(&buf[0], 8, episodes_added_);
  std::size_t at = kRecordHead;
  auto copy = [&](const void* src, std::size_t bytes) {
    if (bytes) std::memcpy(&buf[at], src, bytes);
    at += bytes;
  };
  copy(e.obs.data(), e.obs.size() * 4);
  copy(e.actions.data(), e.actions.size() * 4);
  copy(e.rewards.data(), e.rewards.size() * 4);
  copy(e.next_obs.data(), e.next_obs.size() * 4);
  copy(e.terminals.data(), e.terminals.size());
  at += pad4(n);
  put<std::uint32_t>(&buf[0], at, detail::crc32(buf.data(), at));
  write_all(fd, buf.data(), buf.size(), path_);
}

void ReplayBuffer::add_episode(const Episode& e) {
  e.check();
  if (e.obs_dim != obs_dim_ || e.act_dim != act_dim_)
    throw std::invalid_argument("ReplayBuffer::add_episode: episode dimensions differ");
  if (e.size() == 0) return;
  if (e.size() > 0xFFFFFFFFu) throw std::invalid_argument("ReplayBuffer: episode too long");
  if (fd_ >= 0) {
    const off_t before = ::lseek(fd_, 0, SEEK_END);
    try {
      write_record(fd_, e);
      if (options_.fsync && ::fdatasync(fd_) != 0)
        throw std::runtime_error("replay file " + path_ + ": fdatasync failed: " + errno_text());
    } catch (...) {
      // Leave no partial record behind; memory stays unchanged.
      if (before >= 0 && ::ftruncate(fd_, before) == 0) ::lseek(fd_, before, SEEK_SET);
      throw;
    }
    file_transitions_ += e.size();
  }
  insert(e);
  if (fd_ >= 0 && options_.compact_factor > 0 &&
      static_cast<double>(file_transitions_) >
          options_.compact_factor * static_cast<double>(capacity_))
    compact_file();
}

ReplayLoadReport ReplayBuffer::read_file_impl(const std::string& path, void* ctx,
                                              EpisodeCallback cb, std::uint64_t* base_count) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  if (!f) throw std::runtime_error("replay file " + path + ": cannot open: " + errno_text());
  std::fseek(f.get(), 0, SEEK_END);
  const long end = std::ftell(f.get());
  std::fseek(f.get(), 0, SEEK_SET);
  const std::uint64_t file_size = end < 0 ? 0 : static_cast<std::uint64_t>(end);

  char h[kHeaderBytes];
  if (file_size < kHeaderBytes || std::fread(h, 1, kHeaderBytes, f.get()) != kHeaderBytes)
    throw std::runtime_error("replay file " + path + ": shorter than its 64-byte header");
  if (std::memcmp(h, kMagic, 8) != 0)
    throw std::runtime_error("replay file " + path + ": not a replay file (bad magic)");
  if (get<std::uint32_t>(h + 60) != detail::crc32(h, 60))
    throw std::runtime_error("replay file " + path + ": header checksum mismatch");
  if (get<std::uint32_t>(h + 8) != kVersion)
    throw std::runtime_error("replay file " + path + ": unsupported version " +
                             std::to_string(get<std::uint32_t>(h + 8)));
  const std::size_t obs_dim = get<std::uint32_t>(h + 16);
  const std::size_t act_dim = get<std::uint32_t>(h + 20);
  if (obs_dim == 0 || act_dim == 0)
    throw std::runtime_error("replay file " + path + ": zero dimensions in header");
  const std::uint64_t base_t = get<std::uint64_t>(h + 24);
  const std::uint64_t base_e = get<std::uint64_t>(h + 32);
  if (base_count) {
    base_count[0] = base_t;
    base_count[1] = base_e;
    base_count[2] = obs_dim;
    base_count[3] = act_dim;
  }

  ReplayLoadReport rep;
  std::uint64_t pos = kHeaderBytes;
  std::vector<char> buf;
  Episode e(obs_dim, act_dim);
  while (pos < file_size) {
    const std::uint64_t left = file_size - pos;
    char head[kRecordHead];
    if (left < kRecordHead + 4 || std::fread(head, 1, kRecordHead, f.get()) != kRecordHead) {
      rep.tail_problem = "incomplete record header";
      break;
    }
    if (get<std::uint32_t>(head) != kRecordMagic) {
      rep.tail_problem = "bad record magic";
      break;
    }
    const std::size_t n = get<std::uint32_t>(head + 4);
    const std::uint64_t index = get<std::uint64_t>(head + 8);
    const std::size_t bytes = record_bytes(n, obs_dim, act_dim);
    if (n == 0) {
      rep.tail_problem = "empty record";
      break;
    }
    if (bytes > left) {
      rep.tail_problem = "incomplete record (" + std::to_string(left) + " of " +
                         std::to_string(bytes) + " bytes)";
      break;
    }
    buf.resize(bytes);
    std::memcpy(buf.data(), head, kRecordHead);
    if (std::fread(buf.data() + kRecordHead, 1, bytes - kRecordHead, f.get()) !=
        bytes - kRecordHead) {
      rep.tail_problem = "read error";
      break;
    }
    if (get<std::uint32_t>(buf.data() + bytes - 4) != detail::crc32(buf.data(), bytes - 4)) {
      rep.tail_problem = "record checksum mismatch";
      break;
    }
    if (index != base_e + rep.episodes) {
      rep.tail_problem = "episode index out of sequence";
      break;
    }
    const char* p = buf.data() + kRecordHead;
    auto take = [&p](auto& vec, std::size_t count) {
      using V = typename std::remove_reference_t<decltype(vec)>::value_type;
      vec.resize(count);
      std::memcpy(vec.data(), p, count * sizeof(V));
      p += count * sizeof(V);
    };
    take(e.obs, n * obs_dim);
    take(e.actions, n * act_dim);
    take(e.rewards, n);
    take(e.next_obs, n * obs_dim);
    take(e.terminals, n);
    cb(ctx, e);
    ++rep.episodes;
    rep.transitions += n;
    pos += bytes;
  }
  rep.valid_bytes = pos;
  rep.dropped_bytes = file_size - pos;
  return rep;
}

ReplayLoadReport ReplayBuffer::attach_file(const std::string& path, ReplayFileOptions options) {
  if (fd_ >= 0) throw std::logic_error("ReplayBuffer::attach_file: a file is already attached");
  if (total_added_ != 0)
    throw std::logic_error("ReplayBuffer::attach_file: the buffer must be empty");
  options_ = options;
  path_ = path;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    // New file: write the header to a temporary and rename, so no half header ever exists.
    const std::string tmp = path + ".tmp";
    const int t = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (t < 0) throw std::runtime_error("replay file " + tmp + ": cannot create: " + errno_text());
    const auto h = encode_header(obs_dim_, act_dim_, 0, 0, capacity_);
    try {
      write_all(t, h.data(), h.size(), tmp);
    } catch (...) {
      ::close(t);
      throw;
    }
    ::fsync(t);
    ::close(t);
    if (::rename(tmp.c_str(), path.c_str()) != 0)
      throw std::runtime_error("replay file " + path + ": rename failed: " + errno_text());
    fsync_dir_of(path);
  }

  std::uint64_t base[4] = {0, 0, 0, 0};
  // Validate the header (dimensions) before touching memory.
  struct Ctx {
    ReplayBuffer* self;
    bool started;
    std::uint64_t* base;
  } ctx{this, false, base};
  auto on_episode = [&ctx](const Episode& e) {
    if (!ctx.started) {
      ctx.started = true;
      ctx.self->total_added_ = ctx.base[0];
      ctx.self->episodes_added_ = ctx.base[1];
      ctx.self->next_ = static_cast<std::size_t>(ctx.base[0] % ctx.self->capacity_);
    }
    ctx.self->insert(e);
  };
  // The header is read before the first callback, so dimensions are checked in the callback.
  auto checked = [&](const Episode& e) {
    if (e.obs_dim != obs_dim_ || e.act_dim != act_dim_)
      throw std::runtime_error("replay file " + path + ": dimensions " +
                               std::to_string(e.obs_dim) + "x" + std::to_string(e.act_dim) +
                               " differ from the buffer's " + std::to_string(obs_dim_) + "x" +
                               std::to_string(act_dim_));
    on_episode(e);
  };
  ReplayLoadReport rep = read_file(path, checked, base);
  if (base[2] != obs_dim_ || base[3] != act_dim_)
    throw std::runtime_error("replay file " + path + ": dimensions " + std::to_string(base[2]) +
                             "x" + std::to_string(base[3]) + " differ from the buffer's " +
                             std::to_string(obs_dim_) + "x" + std::to_string(act_dim_));
  if (!ctx.started) {
    total_added_ = base[0];
    episodes_added_ = base[1];
    next_ = static_cast<std::size_t>(base[0] % capacity_);
  }
  file_transitions_ = rep.transitions;

  fd_ = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0) throw std::runtime_error("replay file " + path + ": cannot open: " + errno_text());
  if (rep.torn_tail()) {
    if (::ftruncate(fd_, static_cast<off_t>(rep.valid_bytes)) != 0)
      throw std::runtime_error("replay file " + path + ": cannot truncate torn tail: " +
                               errno_text());
    ::fsync(fd_);
  }
  ::lseek(fd_, 0, SEEK_END);
  return rep;
}

void ReplayBuffer::compact_file() {
  if (fd_ < 0) throw std::logic_error("ReplayBuffer::compact_file: no file attached");
  const std::uint64_t keep = recent_lengths_.size();
  const std::uint64_t base_e = episodes_added_ - keep;
  const std::uint64_t base_t = total_added_ - recent_total_;
  const std::string tmp = path_ + ".compact.tmp";
  const int t = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (t < 0) throw std::runtime_error("replay file " + tmp + ": cannot create: " + errno_text());
  std::uint64_t written = 0;
  try {
    const auto h = encode_header(obs_dim_, act_dim_, base_t, base_e, capacity_);
    write_all(t, h.data(), h.size(), tmp);
    // Copy the retained records from the current file (they may be partly overwritten in memory).
    std::uint64_t base[4] = {0, 0, 0, 0};
    std::uint64_t index = 0;
    ReplayBuffer* self = this;
    auto copy = [&](const Episode& e) {
      const std::uint64_t global = base[1] + index++;
      if (global < base_e) return;
      // write_record stamps episodes_added_ as the index: set it temporarily.
      const std::uint64_t saved = self->episodes_added_;
      self->episodes_added_ = global;
      try {
        self->write_record(t, e);
      } catch (...) {
        self->episodes_added_ = saved;
        throw;
      }
      self->episodes_added_ = saved;
      written += e.size();
    };
    read_file(path_, copy, base);
  } catch (...) {
    ::close(t);
    ::unlink(tmp.c_str());
    throw;
  }
  ::fsync(t);
  ::close(t);
  if (::rename(tmp.c_str(), path_.c_str()) != 0)
    throw std::runtime_error("replay file " + path_ + ": rename failed: " + errno_text());
  fsync_dir_of(path_);
  ::close(fd_);
  fd_ = ::open(path_.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0) throw std::runtime_error("replay file " + path_ + ": cannot reopen: " + errno_text());
  ::lseek(fd_, 0, SEEK_END);
  file_transitions_ = written;
}

void ReplayBuffer::sample(std::mt19937_64& rng, std::size_t batch, float* obs, float* act,
                          float* reward, float* next_obs, float* terminal) const {
  if (size_ == 0) throw std::logic_error("ReplayBuffer::sample: the buffer is empty");
  std::uniform_int_distribution<std::size_t> pick(0, size_ - 1);
  for (std::size_t b = 0; b < batch; ++b) {
    const std::size_t i = pick(rng);
    std::memcpy(obs + b * obs_dim_, &obs_[i * obs_dim_], obs_dim_ * sizeof(float));
    std::memcpy(next_obs + b * obs_dim_, &next_obs_[i * obs_dim_], obs_dim_ * sizeof(float));
    std::memcpy(act + b * act_dim_, &act_[i * act_dim_], act_dim_ * sizeof(float));
    reward[b] = rew_[i];
    terminal[b] = term_[i];
  }
}

void ReplayBuffer::sample_n_step(std::mt19937_64& rng, std::size_t batch, std::size_t n, float gamma,
                                 float* obs, float* act, float* ret, float* next_obs,
                                 float* discount) const {
  if (size_ == 0) throw std::logic_error("ReplayBuffer::sample_n_step: the buffer is empty");
  if (n < 1) throw std::invalid_argument("ReplayBuffer::sample_n_step: n must be >= 1");
  std::uniform_int_distribution<std::size_t> pick(0, size_ - 1);
  for (std::size_t b = 0; b < batch; ++b) {
    const std::size_t i = pick(rng);
    std::memcpy(obs + b * obs_dim_, &obs_[i * obs_dim_], obs_dim_ * sizeof(float));
    std::memcpy(act + b * act_dim_, &act_[i * act_dim_], act_dim_ * sizeof(float));
    // Walk forward while the run goes on: not absorbing, not the episode's last transition, a
    // newer slot that exists, and whose state is this transition's next state (a world state
    // the learner never received leaves a gap that must not be bridged).
    double r = 0.0, g = 1.0;
    std::size_t j = i;
    for (std::size_t m = 1;; ++m) {
      r += g * static_cast<double>(rew_[j]);
      g *= static_cast<double>(gamma);
      if (m == n || term_[j] != 0.0f || last_[j] != 0) break;
      const std::size_t k = (j + 1) % capacity_;
      if (k == next_ || (size_ < capacity_ && k >= size_)) break;
      if (std::memcmp(&next_obs_[j * obs_dim_], &obs_[k * obs_dim_], obs_dim_ * sizeof(float)) != 0)
        break;
      j = k;
    }
    std::memcpy(next_obs + b * obs_dim_, &next_obs_[j * obs_dim_], obs_dim_ * sizeof(float));
    ret[b] = static_cast<float>(r);
    discount[b] = term_[j] != 0.0f ? 0.0f : static_cast<float>(g);
  }
}

}  // namespace airhockey::sac
