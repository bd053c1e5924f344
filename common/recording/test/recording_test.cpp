// The recording file: what is written is read back exactly and in time order; the format is
// self-describing (meta, IDL, topics); a file is never overwritten; a foreign or newer file is
// refused naming the file; a killed writer leaves every flushed sample readable.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "recording/recording.hpp"

namespace fs = std::filesystem;
using namespace airhockey::recording;

namespace {

std::string temp_path(const std::string& name) {
  char tmpl[] = "/tmp/airhockey_recordingXXXXXX";
  const std::string dir = mkdtemp(tmpl);
  return dir + "/" + name;
}

Sample make_sample(std::int64_t topic, std::int64_t recv, std::uint64_t seq, std::size_t bytes, std::mt19937& rng) {
  Sample s;
  s.topic_id = topic;
  s.recv_ns = recv;
  s.source_stamp_ns = recv / 2;
  s.seq = seq;
  s.source = "service_" + std::to_string(topic);
  s.data.resize(bytes);
  for (auto& b : s.data) b = static_cast<std::uint8_t>(rng());
  return s;
}

}  // namespace

TEST(Recording, SamplesComeBackExactlyInTimeOrder) {
  const std::string path = temp_path("a.db");
  std::mt19937 rng(7);
  std::vector<Sample> written;
  {
    RecordingWriter w(path, {{"domain", "7"}, {"host", "vm"}});
    w.add_idl("robot.idl", "module airhockey { module msgs { struct JointState { long x; }; }; };");
    const auto a = w.add_topic("airhockey/robot/joint_state", "airhockey::msgs::JointState", "sensor_stream");
    const auto b = w.add_topic("airhockey/vision/camera_frame", "airhockey::msgs::CameraFrame", "sensor_stream");
    EXPECT_NE(a, b);
    // Out of order across topics (two callbacks' threads), large and empty payloads.
    std::uniform_int_distribution<int> jitter(0, 500);
    for (int i = 0; i < 3000; ++i) {
      written.push_back(make_sample(i % 3 ? a : b, 1'000'000LL * i + jitter(rng), static_cast<std::uint64_t>(i + 1),
                                    i % 3 ? 200 : (i == 3 ? 0 : 921'600 / 64), rng));
      w.append(written.back());
      if (i % 500 == 499) {
        EXPECT_EQ(w.flush(), 500u);
      }
    }
    EXPECT_EQ(w.samples_written(), 3000u);
  }
  const RecordingReader r(path);
  EXPECT_EQ(r.meta().at("format"), "airhockey-recording");
  EXPECT_EQ(r.meta().at("version"), "1");
  EXPECT_EQ(r.meta().at("domain"), "7");
  EXPECT_NE(r.meta().at("serialization").find("cdr"), std::string::npos);
  ASSERT_EQ(r.topics().size(), 2u);
  EXPECT_EQ(r.topics()[0].name, "airhockey/robot/joint_state");
  EXPECT_EQ(r.topics()[1].type, "airhockey::msgs::CameraFrame");
  EXPECT_EQ(r.topics()[1].qos_class, "sensor_stream");
  EXPECT_EQ(r.idl().at("robot.idl"), "module airhockey { module msgs { struct JointState { long x; }; }; };");
  const auto counts = r.counts();
  EXPECT_EQ(counts.at(r.topics()[0].id), 2000u);
  EXPECT_EQ(counts.at(r.topics()[1].id), 1000u);

  std::sort(written.begin(), written.end(), [](const Sample& x, const Sample& y) { return x.recv_ns < y.recv_ns; });
  std::size_t i = 0;
  std::int64_t last = -1;
  const auto n = r.for_each({}, [&](const Sample& s) {
    EXPECT_GE(s.recv_ns, last);
    last = s.recv_ns;
    EXPECT_EQ(s.recv_ns, written[i].recv_ns);
    EXPECT_EQ(s.topic_id, written[i].topic_id);
    EXPECT_EQ(s.source_stamp_ns, written[i].source_stamp_ns);
    EXPECT_EQ(s.seq, written[i].seq);
    EXPECT_EQ(s.source, written[i].source);
    EXPECT_EQ(s.data, written[i].data) << "sample " << i;
    ++i;
    return true;
  });
  EXPECT_EQ(n, 3000u);
  // One topic only, and an early stop.
  EXPECT_EQ(r.for_each({r.topics()[1].id}, [&](const Sample& s) { return s.topic_id == r.topics()[1].id; }), 1000u);
  EXPECT_EQ(r.for_each({}, [](const Sample&) { return false; }), 1u);
  fs::remove_all(fs::path(path).parent_path());
}

TEST(Recording, NeverOverwritesAndRefusesForeignFiles) {
  const std::string path = temp_path("b.db");
  { RecordingWriter w(path, {}); }
  try {
    RecordingWriter again(path, {});
    FAIL() << "overwrote " << path;
  } catch (const RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_THROW(RecordingReader(path + ".missing"), RecordingError);
  // Not SQLite at all.
  const std::string text = path + ".txt";
  { std::ofstream(text) << "not a database\n"; }
  EXPECT_THROW(RecordingReader{text}, RecordingError);
  // SQLite, but another format / a newer version.
  const std::string other = path + ".other";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(other.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE meta(key TEXT, value TEXT); INSERT INTO meta VALUES('format','rosbag2');",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  try {
    RecordingReader r(other);
    FAIL();
  } catch (const RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find("not an airhockey recording"), std::string::npos) << e.what();
  }
  sqlite3* db2 = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db2), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db2, "UPDATE meta SET value='2' WHERE key='version';", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db2);
  try {
    RecordingReader r(path);
    FAIL();
  } catch (const RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find("version 2"), std::string::npos) << e.what();
  }
  fs::remove_all(fs::path(path).parent_path());
}

// A writer killed with SIGKILL after some flushes: every flushed sample is in the file, the
// unflushed queue is not, and the file opens.
TEST(Recording, AKilledWriterLeavesEveryFlushedSample) {
  const std::string path = temp_path("c.db");
  int pipefd[2];
  ASSERT_EQ(pipe(pipefd), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    std::mt19937 rng(1);
    RecordingWriter w(path, {});
    const auto t = w.add_topic("airhockey/robot/joint_state", "airhockey::msgs::JointState", "sensor_stream");
    for (int i = 0; i < 700; ++i) {
      w.append(make_sample(t, i, static_cast<std::uint64_t>(i + 1), 100, rng));
      if (i == 599) w.flush();
    }
    const char done = 'x';
    (void)!write(pipefd[1], &done, 1);
    pause();  // killed here with 100 samples queued
    _exit(0);
  }
  char c = 0;
  ASSERT_EQ(read(pipefd[0], &c, 1), 1);
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  const RecordingReader r(path);
  ASSERT_EQ(r.topics().size(), 1u);
  std::uint64_t seq = 0;
  EXPECT_EQ(r.for_each({}, [&](const Sample& s) { return s.seq == ++seq; }), 600u);
  EXPECT_EQ(seq, 600u);
  fs::remove_all(fs::path(path).parent_path());
}
