#pragma once
// A recording of DDS topics in one SQLite file (`airhockey record` / `airhockey replay`; the
// format is documented in docs/monitoring.md). No DDS here: the services/status tools serialize
// the samples (CDR, exactly the bytes a Fast DDS writer puts on the wire, encapsulation header
// included) and this library stores and reads them.
//
// Tables (format "airhockey-recording", version 1):
//   meta(key TEXT PRIMARY KEY, value TEXT)                 format, version, serialization,
//                                                          domain, started_utc, host, clock, ...
//   idl(file TEXT PRIMARY KEY, text TEXT)                  the IDL the types come from
//   topics(id INTEGER PRIMARY KEY, name TEXT UNIQUE, type TEXT, qos_class TEXT)
//   messages(topic_id INTEGER, recv_ns INTEGER, source_stamp_ns INTEGER, seq INTEGER,
//            source TEXT, data BLOB)                       one row per sample, index on recv_ns
// recv_ns: the recorder's CLOCK_MONOTONIC at reception [ns] (differences pace a replay);
// source_stamp_ns / seq / source: the sample's header (stamp on the robot's or simulator's clock).
//
// Crash safety: WAL journal, one transaction per flush (RecordingWriter::flush, every 100 ms in
// `airhockey record`): a killed recorder loses at most the samples queued since the last flush,
// and the file stays readable.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace airhockey::recording {

inline constexpr const char* kFormat = "airhockey-recording";
inline constexpr int kVersion = 1;

/// Any failure of the file (open, schema, write, read), with the file's path and SQLite's message.
class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TopicInfo {
  std::int64_t id = 0;
  std::string name;       ///< e.g. airhockey/robot/joint_state
  std::string type;       ///< fully scoped IDL name, e.g. airhockey::msgs::JointState
  std::string qos_class;  ///< sensor_stream | command | latched_state | event
};

struct Sample {
  std::int64_t topic_id = 0;
  std::int64_t recv_ns = 0;
  std::int64_t source_stamp_ns = 0;
  std::uint64_t seq = 0;
  std::string source;
  std::vector<std::uint8_t> data;  ///< CDR, as on the wire
};

/// Writes a new recording. Not thread-safe: one thread appends and flushes (the recorder queues
/// from its DDS callbacks and flushes on its own thread).
class RecordingWriter {
 public:
  /// Creates `path` (it must not exist: a recording is never overwritten) with the schema and
  /// `meta` (format, version and serialization are added).
  RecordingWriter(const std::string& path, const std::map<std::string, std::string>& meta);
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  void add_idl(const std::string& file, const std::string& text);
  /// Returns the topic's id.
  std::int64_t add_topic(const std::string& name, const std::string& type, const std::string& qos_class);
  /// Queued until the next flush.
  void append(Sample sample);
  /// Writes every queued sample in one transaction; returns how many.
  std::size_t flush();
  std::uint64_t samples_written() const { return written_; }

 private:
  void exec(const std::string& sql);
  std::string path_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  std::vector<Sample> queue_;
  std::uint64_t written_ = 0;
};

/// Reads a recording (read-only).
class RecordingReader {
 public:
  /// Throws RecordingError if the file is missing, not SQLite, or not this format and version.
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const std::map<std::string, std::string>& meta() const { return meta_; }
  const std::vector<TopicInfo>& topics() const { return topics_; }
  std::map<std::string, std::string> idl() const;
  /// Samples per topic id.
  std::map<std::int64_t, std::uint64_t> counts() const;
  /// Calls f for every sample of the given topics (all if empty), in order of recv_ns (then of
  /// insertion); stops early when f returns false. Returns the number of samples visited.
  std::uint64_t for_each(const std::vector<std::int64_t>& topic_ids, const std::function<bool(const Sample&)>& f) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
  std::map<std::string, std::string> meta_;
  std::vector<TopicInfo> topics_;
};

}  // namespace airhockey::recording
