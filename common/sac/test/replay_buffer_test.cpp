// Replay buffer: ring semantics, sampling, the episode file (round trip, torn tails, corruption,
// a writer killed mid-record, compaction).
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>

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

// A child process appends large episodes until it is SIGKILLed at a random moment; after each
// append returns it reports the episode's index over a pipe. Every reported episode must be in
// the file, exact, and at most one more. The parent kills when it sees the file end inside a
// record, so torn tails occur and must be detected and dropped.
TEST(ReplayFile, WriterKilledMidRecordLosesNoCompletedEpisode) {
  TempDir dir;
  const std::size_t O = 33, A = 7, L = 3000;  // ~0.9 MB per record
  int torn_seen = 0;
  std::mt19937 rng(11);
  for (int trial = 0; trial < 6; ++trial) {
    const auto path = dir.file("kill" + std::to_string(trial) + ".bin");
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      close(fds[0]);
      ReplayBuffer rb(O, A, 100000);
      rb.attach_file(path, {});
      for (std::uint64_t e = 0;; ++e) {
        rb.add_episode(make_episode(O, A, e, L));
        if (write(fds[1], &e, sizeof e) != sizeof e) _exit(3);
      }
    }
    close(fds[1]);
    std::uint64_t acked = 0, got = 0;
    while (got < 3 && read(fds[0], &acked, sizeof acked) == sizeof acked) ++got;
    // A kill that certainly lands inside a record: stop the writer (SIGSTOP takes effect between
    // its write() calls, so the file's size is then what the kill leaves), look at the file, and
    // kill it there if it ends inside a record; at a record boundary let it go on for a moment and
    // look again. Before 30 records are in: the buffer holds 33 episodes of L, after which it
    // wraps and the file starts again from the oldest kept episode.
    const std::uint64_t record = 16 + 4 * L * (2 * O + A + 1) + L + (4 - L % 4) % 4 + 4;
    int status = 0;
    bool inside = false;
    int looks = 0;
    for (; looks < 5000 && !inside; ++looks) {
      ASSERT_EQ(kill(pid, SIGSTOP), 0);
      ASSERT_EQ(waitpid(pid, &status, WUNTRACED), pid);
      ASSERT_TRUE(WIFSTOPPED(status));
      std::error_code ec;
      const auto size = fs::file_size(path, ec);
      ASSERT_FALSE(!ec && size >= 64 + 30 * record) << "trial " << trial << ": 30 records written without a stop inside one";
      inside = !ec && size > 64 && (size - 64) % record != 0;
      if (!inside) {
        ASSERT_EQ(kill(pid, SIGCONT), 0);
        usleep(std::uniform_int_distribution<unsigned>(0, 300)(rng));
      }
    }
    EXPECT_TRUE(inside) << "trial " << trial << ": no stop inside a record in " << looks << " looks";
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
    std::uint64_t v;
    while (read(fds[0], &v, sizeof v) == sizeof v) acked = v, ++got;
    close(fds[0]);
    const std::uint64_t completed = got;  // episodes 0..got-1 were acknowledged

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
