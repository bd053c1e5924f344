#include "recording/recording.hpp"

#include <sqlite3.h>

#include <filesystem>
#include <utility>

namespace airhockey::recording {

namespace {

[[noreturn]] void fail(const std::string& path, sqlite3* db, const std::string& what) {
  throw RecordingError("recording " + path + ": " + what + (db ? std::string(": ") + sqlite3_errmsg(db) : ""));
}

// A prepared statement, finalized on scope exit.
struct Statement {
  sqlite3_stmt* s = nullptr;
  Statement(const std::string& path, sqlite3* db, const char* sql) {
    if (sqlite3_prepare_v2(db, sql, -1, &s, nullptr) != SQLITE_OK) fail(path, db, std::string("prepare ") + sql);
  }
  ~Statement() { sqlite3_finalize(s); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
};

std::string column_text(sqlite3_stmt* s, int i) {
  const unsigned char* t = sqlite3_column_text(s, i);
  return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
}

constexpr const char* kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE idl(file TEXT PRIMARY KEY, text TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT UNIQUE NOT NULL, type TEXT NOT NULL, qos_class TEXT NOT NULL);
CREATE TABLE messages(topic_id INTEGER NOT NULL REFERENCES topics(id), recv_ns INTEGER NOT NULL,
                      source_stamp_ns INTEGER NOT NULL, seq INTEGER NOT NULL, source TEXT NOT NULL,
                      data BLOB NOT NULL);
CREATE INDEX messages_by_time ON messages(recv_ns);
)sql";

}  // namespace

RecordingWriter::RecordingWriter(const std::string& path, const std::map<std::string, std::string>& meta)
    : path_(path) {
  if (std::filesystem::exists(path)) throw RecordingError("recording " + path + ": exists (a recording is never overwritten)");
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw RecordingError("recording " + path + ": cannot create: " + why);
  }
  try {
    // WAL: a committed flush survives the recorder's crash; NORMAL: no fsync per transaction.
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=NORMAL");
    exec(kSchema);
    std::map<std::string, std::string> all = meta;
    all["format"] = kFormat;
    all["version"] = std::to_string(kVersion);
    all["serialization"] = "cdr: the bytes of the sample as a Fast DDS writer sends them (4-byte encapsulation header, then CDR)";
    all["recv_clock"] = "CLOCK_MONOTONIC of the recorder [ns]";
    Statement s(path_, db_, "INSERT INTO meta(key, value) VALUES(?, ?)");
    for (const auto& [k, v] : all) {
      sqlite3_bind_text(s.s, 1, k.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s.s, 2, v.c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(s.s) != SQLITE_DONE) fail(path_, db_, "write meta " + k);
      sqlite3_reset(s.s);
    }
    if (sqlite3_prepare_v2(db_,
                           "INSERT INTO messages(topic_id, recv_ns, source_stamp_ns, seq, source, data) "
                           "VALUES(?, ?, ?, ?, ?, ?)",
                           -1, &insert_, nullptr) != SQLITE_OK)
      fail(path_, db_, "prepare insert");
  } catch (...) {
    sqlite3_finalize(insert_);
    sqlite3_close(db_);
    throw;
  }
}

RecordingWriter::~RecordingWriter() {
  try {
    flush();
  } catch (...) {
    // the destructor does not throw; what was flushed before is in the file
  }
  sqlite3_finalize(insert_);
  sqlite3_close(db_);
}

void RecordingWriter::exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string why = err ? err : "?";
    sqlite3_free(err);
    throw RecordingError("recording " + path_ + ": " + why);
  }
}

void RecordingWriter::add_idl(const std::string& file, const std::string& text) {
  Statement s(path_, db_, "INSERT INTO idl(file, text) VALUES(?, ?)");
  sqlite3_bind_text(s.s, 1, file.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.s, 2, text.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.s) != SQLITE_DONE) fail(path_, db_, "write idl " + file);
}

std::int64_t RecordingWriter::add_topic(const std::string& name, const std::string& type, const std::string& qos_class) {
  Statement s(path_, db_, "INSERT INTO topics(name, type, qos_class) VALUES(?, ?, ?)");
  sqlite3_bind_text(s.s, 1, name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.s, 2, type.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.s, 3, qos_class.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.s) != SQLITE_DONE) fail(path_, db_, "write topic " + name);
  return sqlite3_last_insert_rowid(db_);
}

void RecordingWriter::append(Sample sample) { queue_.push_back(std::move(sample)); }

std::size_t RecordingWriter::flush() {
  if (queue_.empty()) return 0;
  exec("BEGIN");
  for (const Sample& m : queue_) {
    sqlite3_bind_int64(insert_, 1, m.topic_id);
    sqlite3_bind_int64(insert_, 2, m.recv_ns);
    sqlite3_bind_int64(insert_, 3, m.source_stamp_ns);
    sqlite3_bind_int64(insert_, 4, static_cast<sqlite3_int64>(m.seq));
    sqlite3_bind_text(insert_, 5, m.source.c_str(), -1, SQLITE_STATIC);
    // An empty payload is a zero-length blob, not NULL.
    if (m.data.empty()) sqlite3_bind_zeroblob(insert_, 6, 0);
    else sqlite3_bind_blob(insert_, 6, m.data.data(), static_cast<int>(m.data.size()), SQLITE_STATIC);
    if (sqlite3_step(insert_) != SQLITE_DONE) {
      const std::string why = sqlite3_errmsg(db_);
      sqlite3_reset(insert_);
      exec("ROLLBACK");
      throw RecordingError("recording " + path_ + ": write samples: " + why);
    }
    sqlite3_reset(insert_);
  }
  exec("COMMIT");
  const std::size_t n = queue_.size();
  written_ += n;
  queue_.clear();
  return n;
}

RecordingReader::RecordingReader(const std::string& path) : path_(path) {
  if (!std::filesystem::exists(path)) throw RecordingError("recording " + path + ": no such file");
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw RecordingError("recording " + path + ": cannot open: " + why);
  }
  try {
    {
      sqlite3_stmt* raw = nullptr;
      if (sqlite3_prepare_v2(db_, "SELECT key, value FROM meta", -1, &raw, nullptr) != SQLITE_OK) {
        sqlite3_finalize(raw);
        fail(path_, db_, "not an airhockey recording (no meta table)");
      }
      while (sqlite3_step(raw) == SQLITE_ROW) meta_[column_text(raw, 0)] = column_text(raw, 1);
      sqlite3_finalize(raw);
    }
    if (meta_["format"] != kFormat) fail(path_, nullptr, "not an airhockey recording (format '" + meta_["format"] + "')");
    if (meta_["version"] != std::to_string(kVersion))
      fail(path_, nullptr, "version " + meta_["version"] + ", this build reads version " + std::to_string(kVersion));
    Statement s(path_, db_, "SELECT id, name, type, qos_class FROM topics ORDER BY id");
    while (sqlite3_step(s.s) == SQLITE_ROW)
      topics_.push_back({sqlite3_column_int64(s.s, 0), column_text(s.s, 1), column_text(s.s, 2), column_text(s.s, 3)});
  } catch (...) {
    sqlite3_close(db_);
    throw;
  }
}

RecordingReader::~RecordingReader() { sqlite3_close(db_); }

std::map<std::string, std::string> RecordingReader::idl() const {
  std::map<std::string, std::string> out;
  Statement s(path_, db_, "SELECT file, text FROM idl");
  while (sqlite3_step(s.s) == SQLITE_ROW) out[column_text(s.s, 0)] = column_text(s.s, 1);
  return out;
}

std::map<std::int64_t, std::uint64_t> RecordingReader::counts() const {
  std::map<std::int64_t, std::uint64_t> out;
  Statement s(path_, db_, "SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id");
  while (sqlite3_step(s.s) == SQLITE_ROW)
    out[sqlite3_column_int64(s.s, 0)] = static_cast<std::uint64_t>(sqlite3_column_int64(s.s, 1));
  return out;
}

std::uint64_t RecordingReader::for_each(const std::vector<std::int64_t>& topic_ids,
                                        const std::function<bool(const Sample&)>& f) const {
  std::string sql = "SELECT topic_id, recv_ns, source_stamp_ns, seq, source, data FROM messages";
  if (!topic_ids.empty()) {
    sql += " WHERE topic_id IN (";
    for (std::size_t i = 0; i < topic_ids.size(); ++i) sql += (i ? "," : "") + std::to_string(topic_ids[i]);
    sql += ")";
  }
  sql += " ORDER BY recv_ns, rowid";
  Statement s(path_, db_, sql.c_str());
  std::uint64_t n = 0;
  Sample m;
  int rc = SQLITE_ROW;
  while ((rc = sqlite3_step(s.s)) == SQLITE_ROW) {
    m.topic_id = sqlite3_column_int64(s.s, 0);
    m.recv_ns = sqlite3_column_int64(s.s, 1);
    m.source_stamp_ns = sqlite3_column_int64(s.s, 2);
    m.seq = static_cast<std::uint64_t>(sqlite3_column_int64(s.s, 3));
    m.source = column_text(s.s, 4);
    const auto* blob = static_cast<const std::uint8_t*>(sqlite3_column_blob(s.s, 5));
    const int bytes = sqlite3_column_bytes(s.s, 5);
    if (blob) m.data.assign(blob, blob + bytes);
    else m.data.clear();
    ++n;
    if (!f(m)) return n;
  }
  if (rc != SQLITE_DONE) fail(path_, db_, "read samples");
  return n;
}

}  // namespace airhockey::recording
