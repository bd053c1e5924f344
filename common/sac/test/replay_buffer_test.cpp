// Replay buffer: ring semantics, sampling, the episode file (round trip, torn tails, corruption,
// a writer killed mid-record, compaction).
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "sac/replay_buffer.hpp"
#include "test_util.hpp"

using airhockey::sac::Episode;
using airhockey::sac::ReplayBuffer;
using sac_test::length_of;
using sac_test::make_episode;
using sac_test::TempDir;
namespace fs = std::filesystem;

namespace {

// Exact equality of two buffers' storage and counters.
void expect_same(const ReplayBuffer& a, const ReplayBuffer& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.total_added(), b.total_added());
  EXPECT_EQ(a.episodes_added(), b.episodes_added());
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t k = 0; k < a.obs_dim(); ++k) {
      ASSERT_EQ(a.obs_at(i)[k], b.obs_at(i)[k]) << "slot " << i;
      ASSERT_EQ(a.next_obs_at(i)[k], b.next_obs_at(i)[k]) << "slot " << i;
    }
    for (std::size_t k = 0; k < a.act_dim(); ++k) ASSERT_EQ(a.action_at(i)[k], b.action_at(i)[k]);
    ASSERT_EQ(a.reward_at(i), b.reward_at(i));
    ASSERT_EQ(a.terminal_at(i), b.terminal_at(i));
  }
}

std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}
void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace

TEST(ReplayBuffer, RingKeepsTheNewestTransitions) {
  ReplayBuffer rb(3, 2, 10);
  for (std::uint64_t e = 0; e < 5; ++e) rb.add_episode(make_episode(3, 2, e, 5));
  EXPECT_EQ(rb.size(), 10u);
  EXPECT_EQ(rb.total_added(), 25u);
  // Transitions 15..24 (episodes 3 and 4) remain; transition k sits in slot k % 10.
  for (std::size_t k = 15; k < 25; ++k) {
    const std::size_t slot = k % 10;
    EXPECT_EQ(rb.reward_at(slot), static_cast<float>((k / 5) * 1000 + k % 5));
  }
}

TEST(ReplayBuffer, SamplingIsUniformAndReproducible) {
  ReplayBuffer rb(1, 1, 10);
  Episode e(1, 1);
  for (int i = 0; i < 10; ++i) {
    const float v = static_cast<float>(i);
    e.add(&v, &v, v, &v, false);
  }
  rb.add_episode(e);
  std::mt19937_64 r1(7), r2(7);
  const std::size_t B = 100000;
  std::vector<float> o(B), a(B), r(B), n(B), t(B), o2(B), a2(B), rr2(B), n2(B), t2(B);
  rb.sample(r1, B, o.data(), a.data(), r.data(), n.data(), t.data());
  rb.sample(r2, B, o2.data(), a2.data(), rr2.data(), n2.data(), t2.data());
  EXPECT_EQ(r, rr2);
  std::vector<int> count(10, 0);
  for (std::size_t b = 0; b < B; ++b) {
    ASSERT_EQ(o[b], r[b]);  // rows stay together
    ++count[static_cast<std::size_t>(r[b])];
  }
  for (int c : count) EXPECT_NEAR(c, 10000, 400);  // > 4 sigma
}

TEST(ReplayFile, RoundTripIsExact) {
  TempDir dir;
  const auto path = dir.file("replay.bin");
  ReplayBuffer a(4, 2, 1000);
  const auto rep0 = a.attach_file(path, {});
  EXPECT_EQ(rep0.episodes, 0u);
  for (std::uint64_t e = 0; e < 20; ++e) a.add_episode(make_episode(4, 2, e, length_of(e)));
  a.detach_file();
  ReplayBuffer b(4, 2, 1000);
  const auto rep = b.attach_file(path, {});
  EXPECT_EQ(rep.episodes, 20u);
  EXPECT_FALSE(rep.torn_tail());
  expect_same(a, b);
  // Appending after a reload continues the same file.
  b.add_episode(make_episode(4, 2, 20, 5));
  a.add_episode(make_episode(4, 2, 20, 5));
  b.detach_file();
  ReplayBuffer c(4, 2, 1000);
  EXPECT_EQ(c.attach_file(path, {}).episodes, 21u);
  expect_same(a, c);
}

TEST(ReplayFile, RejectsOtherDimensionsAndForeignFiles) {
  TempDir dir;
  const auto path = dir.file("replay.bin");
  {
    ReplayBuffer a(4, 2, 100);
    a.attach_file(path, {});
    a.add_episode(make_episode(4, 2, 0, 3));
  }
  ReplayBuffer wrong(5, 2, 100);
  EXPECT_THROW(wrong.attach_file(path, {}), std::runtime_error);
  write_bytes(dir.file("junk.bin"), std::string(100, 'x'));
  ReplayBuffer b(4, 2, 100);
  EXPECT_THROW(b.attach_file(dir.file("junk.bin"), {}), std::runtime_error);
}

// Every possible cut inside the last record is detected, dropped, truncated on attach, and the
// file accepts new episodes afterwards.
TEST(ReplayFile, TornTailAtEveryByteIsDroppedAndTruncated) {
  TempDir dir;
  const auto path = dir.file("replay.bin");
  std::uint64_t size_two = 0;
  {
    ReplayBuffer a(2, 1, 100);
    a.attach_file(path, {});
    a.add_episode(make_episode(2, 1, 0, 4));
    a.add_episode(make_episode(2, 1, 1, 3));
    size_two = fs::file_size(path);
    a.add_episode(make_episode(2, 1, 2, 5));
  }
  const std::string full = read_bytes(path);
  ASSERT_GT(full.size(), size_two);
  for (std::size_t cut = size_two + 1; cut < full.size(); ++cut) {
    const auto torn = dir.file("torn.bin");
    write_bytes(torn, full.substr(0, cut));
    std::uint64_t episodes = 0;
    const auto rep = ReplayBuffer::read_file(torn, [&](const Episode&) { ++episodes; });
    ASSERT_EQ(episodes, 2u) << "cut at " << cut;
    ASSERT_TRUE(rep.torn_tail());
    ASSERT_EQ(rep.valid_bytes, size_two);
    ASSERT_EQ(rep.dropped_bytes, cut - size_two);
  }
  // attach truncates the torn tail, then appends.
  const auto torn = dir.file("torn.bin");
  write_bytes(torn, full.substr(0, full.size() - 3));
  ReplayBuffer b(2, 1, 100);
  const auto rep = b.attach_file(torn, {});
  EXPECT_EQ(rep.episodes, 2u);
  EXPECT_EQ(fs::file_size(torn), size_two);
  b.add_episode(make_episode(2, 1, 2, 5));
  b.detach_file();
  EXPECT_EQ(read_bytes(torn), full);  // byte-identical to the uninterrupted file
}

TEST(ReplayFile, CorruptPayloadFailsTheChecksum) {
  TempDir dir;
  const auto path = dir.file("replay.bin");
  std::uint64_t size_one = 0;
  {
    ReplayBuffer a(3, 2, 100);
    a.attach_file(path, {});
    a.add_episode(make_episode(3, 2, 0, 4));
    size_one = fs::file_size(path);
    a.add_episode(make_episode(3, 2, 1, 4));
    a.add_episode(make_episode(3, 2, 2, 4));
  }
  std::string bytes = read_bytes(path);
  bytes[size_one + 40] ^= 0x10;  // one bit inside the second record's payload
  write_bytes(path, bytes);
  std::uint64_t episodes = 0;
  const auto rep = ReplayBuffer::read_file(path, [&](const Episode&) { ++episodes; });
  EXPECT_EQ(episodes, 1u);
  EXPECT_EQ(rep.tail_problem, "record checksum mismatch");
  EXPECT_EQ(rep.valid_bytes, size_one);
}

// A child process appends large episodes and, after each append returns, reports the episode's
// index over a pipe, until it dies by a signal inside a record: at a random byte of a random
// record, set by its file size limit (SIGXFSZ), so that the kill lands mid-record whatever the
// machine's load. Every reported episode must be in the file, exact, and no other; the torn tail
// is detected, dropped to its first byte, and truncated by the next attach.
TEST(ReplayFile, WriterKilledMidRecordLosesNoCompletedEpisode) {
  TempDir dir;
  const std::size_t O = 33, A = 7, L = 3000;  // ~0.9 MB per record
  const std::uint64_t record = 16 + 4 * L * (2 * O + A + 1) + L + (4 - L % 4) % 4 + 4;
  int torn_seen = 0;
  std::mt19937 rng(11);
  for (int trial = 0; trial < 6; ++trial) {
    const auto path = dir.file("kill" + std::to_string(trial) + ".bin");
    // Where the writer dies: inside record `full` (after `full` complete ones), `cut` bytes in.
    const std::uint64_t full = std::uniform_int_distribution<std::uint64_t>(3, 20)(rng);
    const std::uint64_t cut = std::uniform_int_distribution<std::uint64_t>(1, record - 1)(rng);
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      // The writer dies by a signal at that byte, whatever the machine's load: the kernel writes
      // up to the file size limit and then ends the process with SIGXFSZ (its default action;
      // no core file). Each episode is acknowledged on the pipe once add_episode returned.
      close(fds[0]);
      struct rlimit no_core{0, 0}, size{64 + full * record + cut, 64 + full * record + cut};
      if (setrlimit(RLIMIT_CORE, &no_core) != 0 || setrlimit(RLIMIT_FSIZE, &size) != 0) _exit(4);
      signal(SIGXFSZ, SIG_DFL);
      ReplayBuffer rb(O, A, 100000);
      rb.attach_file(path, {});
      for (std::uint64_t e = 0;; ++e) {
        rb.add_episode(make_episode(O, A, e, L));
        if (write(fds[1], &e, sizeof e) != sizeof e) _exit(3);
      }
    }
    close(fds[1]);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGXFSZ)
        << "trial " << trial << ": the writer did not die at its byte (status " << status << ")";
    std::error_code ec;
    EXPECT_EQ(fs::file_size(path, ec), 64 + full * record + cut) << "the file ends inside the record";
    std::uint64_t got = 0, v = 0;
    while (read(fds[0], &v, sizeof v) == sizeof v) {
      EXPECT_EQ(v, got) << "acknowledgements in order";
      ++got;
    }
    close(fds[0]);
    const std::uint64_t completed = got;  // episodes 0..got-1 were acknowledged
    EXPECT_EQ(completed, full) << "every complete record, and only those, was acknowledged";

    std::uint64_t index = 0;
    const auto rep = ReplayBuffer::read_file(path, [&](const Episode& e) {
      const auto ref = make_episode(O, A, index, L);
      ASSERT_EQ(e.obs, ref.obs);
      ASSERT_EQ(e.actions, ref.actions);
      ASSERT_EQ(e.rewards, ref.rewards);
      ASSERT_EQ(e.next_obs, ref.next_obs);
      ASSERT_EQ(e.terminals, ref.terminals);
      ++index;
    });
    EXPECT_GE(rep.episodes, completed) << "trial " << trial;
    EXPECT_LE(rep.episodes, completed + 1) << "trial " << trial;
    EXPECT_EQ(rep.dropped_bytes, cut) << "the torn record is dropped, to its first byte";
    torn_seen += rep.torn_tail();
    std::printf("[ kill %d ] acknowledged %llu, loaded %llu, torn tail %llu bytes (%s)\n", trial,
                static_cast<unsigned long long>(completed),
                static_cast<unsigned long long>(rep.episodes),
                static_cast<unsigned long long>(rep.dropped_bytes), rep.tail_problem.c_str());
    // Reattach: truncated, and appending continues the sequence.
    ReplayBuffer rb(O, A, 100000);
    rb.attach_file(path, {});
    EXPECT_EQ(rb.episodes_added(), rep.episodes);
    rb.add_episode(make_episode(O, A, rep.episodes, 10));
    rb.detach_file();
    std::uint64_t n = 0;
    const auto rep2 = ReplayBuffer::read_file(path, [&](const Episode&) { ++n; });
    EXPECT_FALSE(rep2.torn_tail());
    EXPECT_EQ(n, rep.episodes + 1);
    fs::remove(path);
  }
  EXPECT_EQ(torn_seen, 6) << "every kill lands inside a record";
}

// Compaction keeps just the episodes still in memory; a reload reproduces the ring exactly,
// including partly overwritten episodes and the ring position.
TEST(ReplayFile, CompactionPreservesTheRingExactly) {
  TempDir dir;
  const auto path = dir.file("replay.bin");
  airhockey::sac::ReplayFileOptions opt;
  opt.fsync = false;
  opt.compact_factor = 2.0;
  ReplayBuffer a(3, 2, 50);
  a.attach_file(path, opt);
  for (std::uint64_t e = 0; e < 60; ++e) {
    a.add_episode(make_episode(3, 2, e, length_of(e)));
  }
  a.detach_file();
  // 60 episodes of 3..13 transitions (~480) never let the file exceed 2 x 50 + one episode.
  std::uint64_t in_file = 0;
  ReplayBuffer::read_file(path, [&](const Episode& e) { in_file += e.size(); });
  EXPECT_LE(in_file, 100u + 13u);
  EXPECT_GE(in_file, 50u);
  ReplayBuffer b(3, 2, 50);
  b.attach_file(path, opt);
  expect_same(a, b);
  EXPECT_FALSE(fs::exists(path + ".compact.tmp"));
}

namespace {
// An episode whose transitions chain (s'_t = s_{t+1}) except after `gap` (a world state the
// learner never received); its reward at step t is `base + t`.
Episode chain_episode(std::size_t len, float base, bool absorbing_end, std::size_t gap,
                      std::mt19937_64& rng) {
  std::normal_distribution<float> N(0.0f, 1.0f);
  Episode e(3, 2);
  std::vector<float> s(3), next(3), a(2);
  for (auto& x : s) x = N(rng);
  for (std::size_t t = 0; t < len; ++t) {
    for (auto& x : next) x = N(rng);
    for (auto& x : a) x = N(rng);
    e.add(s, a, base + static_cast<float>(t), next, absorbing_end && t + 1 == len);
    s = next;
    if (t == gap)
      for (auto& x : s) x = N(rng);  // the next transition starts elsewhere
  }
  return e;
}
}  // namespace

// n-step sampling over many random buffers (ring wrapped or not, episodes that end absorbing or
// at the horizon, runs broken by a lost world state): every sampled return and discount equals
// the one worked out from the episodes themselves, and the draws are sample()'s.
TEST(ReplayBuffer, NStepReturnsFollowTheirEpisodeAndStopWhereItEnds) {
  std::mt19937_64 rng(5);
  std::size_t checked = 0, shortened = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t capacity = 20 + rng() % 60, n = 1 + rng() % 6;
    const float gamma = 0.9f;
    ReplayBuffer rb(3, 2, capacity);
    // What each transition ever added is: its episode, its step, the episode's data.
    struct Origin { std::size_t episode, t; };
    std::vector<Episode> episodes;
    std::vector<Origin> order;
    const int count = 2 + static_cast<int>(rng() % 8);
    for (int k = 0; k < count; ++k) {
      const std::size_t len = 1 + rng() % 15;
      const std::size_t gap = rng() % 3 == 0 ? rng() % len : len;  // a third have a gap
      episodes.push_back(chain_episode(len, 100.0f * static_cast<float>(k), rng() % 2 == 0, gap, rng));
      for (std::size_t t = 0; t < len; ++t) order.push_back({episodes.size() - 1, t});
      rb.add_episode(episodes.back());
    }
    // Slot of the k-th transition ever added: k % capacity; the buffer holds the newest size().
    const std::size_t total = order.size(), first = total - rb.size();
    const std::size_t B = 32;
    std::vector<float> o(B * 3), a(B * 2), r(B), nx(B * 3), d(B), o1(B * 3), a1(B * 2), r1(B),
        nx1(B * 3), t1(B);
    std::mt19937_64 draw(trial), draw1(trial);
    rb.sample_n_step(draw, B, n, gamma, o.data(), a.data(), r.data(), nx.data(), d.data());
    rb.sample(draw1, B, o1.data(), a1.data(), r1.data(), nx1.data(), t1.data());
    EXPECT_EQ(o, o1) << "the same draws as sample()";
    for (std::size_t b = 0; b < B; ++b) {
      // Which transition was drawn: the held one whose state and action these are.
      std::size_t k = first;
      while (k < total && !(std::equal(o.begin() + 3 * b, o.begin() + 3 * b + 3, rb.obs_at(k % capacity)) &&
                            std::equal(a.begin() + 2 * b, a.begin() + 2 * b + 2, rb.action_at(k % capacity))))
        ++k;
      ASSERT_LT(k, total);
      const auto [ep, t0] = order[k];
      const Episode& e = episodes[ep];
      // Expected: follow the episode from t0 while held, chained, not absorbing, up to n steps.
      double ret = 0, g = 1;
      std::size_t t = t0, m = 0;
      for (;;) {
        ret += g * e.rewards[t];
        g *= gamma;
        ++m;
        const bool chained = t + 1 < e.size() &&
                             std::equal(e.next_obs.begin() + 3 * t, e.next_obs.begin() + 3 * t + 3,
                                        e.obs.begin() + 3 * (t + 1));
        if (m == n || e.terminals[t] || !chained) break;
        ++t;
      }
      EXPECT_NEAR(r[b], ret, 1e-3 * std::max(1.0, std::abs(ret))) << "trial " << trial;
      EXPECT_FLOAT_EQ(d[b], e.terminals[t] ? 0.0f : static_cast<float>(g));
      EXPECT_TRUE(std::equal(nx.begin() + 3 * b, nx.begin() + 3 * b + 3, e.next_obs.begin() + 3 * t));
      if (n == 1) {
        EXPECT_EQ(r[b], r1[b]);
        EXPECT_FLOAT_EQ(d[b], gamma * (1.0f - t1[b]));
      }
      ++checked;
      shortened += m < n ? 1 : 0;
    }
  }
  std::printf("n-step: %zu sampled transitions checked, %zu of them cut short by an episode's end, "
              "an absorbing state or a gap\n", checked, shortened);
  EXPECT_GT(shortened, checked / 10);
}
