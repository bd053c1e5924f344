// Another vendor's view of a running set: a Cyclone DDS program whose types come from our idl/
// through Cyclone's own generator (idlc, C), and which knows the system only as docs/topics.md
// and docs/interop.md describe it (topic names, type names, QoS classes). Nothing of Fast DDS or
// of the project's libraries is linked in.
//
//   airhockey-cyclone-probe --domain N --services a,b,c [--rate-window-s 5]
//       [--discovery-timeout-s 30] [--episode-timeout-s 30] [--actions 100] [--frames-window-s 2]
//
// 1. Discovery: waits for a heartbeat of every named service, then until every endpoint that
//    those heartbeats declare (service, topic, writer or reader) is discovered through Cyclone's
//    built-in topics (DCPSParticipant gives the participant's name, which is the service's),
//    with the same type name as idlc's. Prints a DISCOVERY line per service and MISSING lines.
// 2. Rates: reads every topic but the camera frames for --rate-window-s; the joint states'
//    fraction is samples received over samples published (by the writer's header.seq).
// 3. Actions: prints WAITING_EPISODE, waits for an EPISODE_START on the episode control topic,
//    then plays the learner: one AgentAction (zeros) per 20 ms of joint-state stamps, and counts
//    the safety statuses that report one of its steps mapped (mode EPISODE, fallback NONE).
// 4. Camera frames: reads them for --frames-window-s (900 KiB samples over UDP).
// Every sample is checked (header, finite numbers, enum ranges, sizes) before it is counted.
// The RESULT line carries the figures; the exit code is 0 only when the program ran through
// (the test judges the figures).
#include <dds/dds.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common.h"
#include "learning.h"
#include "ops.h"
#include "reset.h"
#include "robot.h"
#include "safety.h"
#include "vision.h"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// ---- checks -------------------------------------------------------------------------------

bool bounded_string_ok(const char* s, std::size_t capacity, bool non_empty) {
  const std::size_t n = strnlen(s, capacity);
  return n < capacity && (!non_empty || n > 0);
}
template <std::size_t N>
bool str_ok(const char (&s)[N], bool non_empty = false) {
  return bounded_string_ok(s, N, non_empty);
}
bool finite_all(const double* p, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(p[i])) return false;
  return true;
}
template <std::size_t N>
bool finite_all(const double (&a)[N]) {
  return finite_all(a, N);
}
bool header_ok(const airhockey_msgs_MessageHeader& h, std::string& why) {
  if (!str_ok(h.source, true)) return why = "header.source empty or unterminated", false;
  if (h.seq == 0) return why = "header.seq is 0", false;
  if (h.stamp_ns < 0) return why = "header.stamp_ns negative", false;
  return true;
}
bool kin_ok(const airhockey_msgs_PuckKinematics& k) {
  const double v[] = {k.x_m, k.y_m, k.yaw_rad, k.vx_m_s, k.vy_m_s, k.yaw_rate_rad_s};
  return finite_all(v);
}
bool vec_ok(const airhockey_msgs_Vector3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

#define FAIL_IF(cond, text) \
  if (cond) return why = text, false

bool check(const airhockey_msgs_JointState& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(!finite_all(m.position_rad) || !finite_all(m.velocity_rad_s) || !finite_all(m.torque_nm), "non-finite joint");
  return true;
}
bool check(const airhockey_msgs_JointVelocityCommand& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(!finite_all(m.velocity_rad_s) || !std::isfinite(m.period_s) || m.period_s <= 0, "bad command numbers");
  return true;
}
bool check(const airhockey_msgs_GroundTruth& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(!kin_ok(m.puck) || !finite_all(m.position_rad) || !finite_all(m.velocity_rad_s) ||
              !vec_ok(m.mallet_position_m) || !vec_ok(m.mallet_velocity_m_s),
          "non-finite ground truth");
  FAIL_IF(static_cast<int>(m.event) < 0 || m.event > airhockey_msgs_REFEREE_PUCK_RETURNED, "referee event out of range");
  return true;
}
bool check(const airhockey_msgs_CameraFrame& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(!str_ok(m.camera_id, true) || !str_ok(m.encoding, true), "bad camera id or encoding");
  const std::string enc = m.encoding;
  const std::uint32_t channels = enc == "bgr8" ? 3u : enc == "mono8" ? 1u : 0u;
  FAIL_IF(channels == 0, "unknown encoding");
  FAIL_IF(m.width == 0 || m.height == 0 || m.step_bytes < m.width * channels, "bad frame geometry");
  FAIL_IF(static_cast<std::uint64_t>(m.data._length) != static_cast<std::uint64_t>(m.height) * m.step_bytes,
          "frame data size is not height x step");
  return true;
}
bool check(const airhockey_msgs_PuckDetection& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  const double v[] = {m.x_m, m.y_m, m.yaw_rad, m.pixel_u, m.pixel_v, m.confidence};
  FAIL_IF(!str_ok(m.camera_id, true) || !finite_all(v) || m.confidence < 0 || m.confidence > 1, "bad detection");
  return true;
}
bool check(const airhockey_msgs_PuckState& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(!kin_ok(m.puck) || !finite_all(m.covariance), "non-finite puck state");
  FAIL_IF(static_cast<int>(m.status) < 0 || m.status > airhockey_msgs_TRACK_LOST, "track status out of range");
  return true;
}
bool check(const airhockey_msgs_WorldState& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(!kin_ok(m.puck) || !finite_all(m.position_rad) || !finite_all(m.velocity_rad_s) ||
              !vec_ok(m.mallet_position_m) || !vec_ok(m.mallet_velocity_m_s) || !finite_all(m.observation),
          "non-finite world state");
  return true;
}
bool check(const airhockey_msgs_SafetyStatus& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(static_cast<int>(m.mode) < 0 || m.mode > airhockey_msgs_SAFETY_FAULT, "safety mode out of range");
  FAIL_IF(static_cast<int>(m.fallback) < 0 || m.fallback > airhockey_msgs_FALLBACK_STOP, "fallback out of range");
  FAIL_IF(m.constraint_values._length > 128 || (m.constraint_values._length > 0 && !m.constraint_values._buffer),
          "constraint values size");
  FAIL_IF(!finite_all(m.constraint_values._buffer, m.constraint_values._length) ||
              !std::isfinite(m.max_constraint_value) || !str_ok(m.fault_reason),
          "bad safety status numbers");
  return true;
}
bool check(const airhockey_msgs_EpisodeControl& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(static_cast<int>(m.command) < 0 || m.command > airhockey_msgs_EPISODE_CLEAR_FAULT, "command out of range");
  FAIL_IF(static_cast<int>(m.kind) < 0 || m.kind > airhockey_msgs_EPISODE_EVAL, "kind out of range");
  FAIL_IF(!std::isfinite(m.puck_start_x_m) || !std::isfinite(m.puck_start_y_m), "non-finite puck start");
  return true;
}
bool check(const airhockey_msgs_Heartbeat& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(!str_ok(m.service, true) || !str_ok(m.host) || !str_ok(m.detail), "bad heartbeat strings");
  FAIL_IF(static_cast<int>(m.state) < 0 || m.state > airhockey_msgs_SERVICE_STOPPING, "state out of range");
  FAIL_IF(m.topics._length > 32 || (m.topics._length > 0 && !m.topics._buffer), "topic counter size");
  for (std::uint32_t i = 0; i < m.topics._length; ++i) FAIL_IF(!str_ok(m.topics._buffer[i].topic, true), "bad counter topic");
  return true;
}
bool check(const airhockey_msgs_Pa10State& m, std::string& why) {
  if (!header_ok(m.header, why)) return false;
  FAIL_IF(static_cast<int>(m.phase) < 0 || m.phase > airhockey_msgs_PA10_FAULT, "PA10 phase out of range");
  FAIL_IF(!vec_ok(m.gripper_position_m) || !str_ok(m.fault_reason), "bad PA10 state");
  return true;
}
// The types this probe reads without acting on them: the header, as every message has one.
template <typename T>
bool check(const T& m, std::string& why) {
  return header_ok(m.header, why);
}


// ---- the topic table: what docs/topics.md and docs/interop.md tell another vendor ---------

enum class QosClass { sensor_stream, command, latched_state, event };

const char* qos_name(QosClass q) {
  switch (q) {
    case QosClass::sensor_stream: return "sensor_stream";
    case QosClass::command: return "command";
    case QosClass::latched_state: return "latched_state";
    case QosClass::event: return "event";
  }
  return "?";
}

/// The QoS of a reader or writer of a class, as configs/dds/profiles.xml sets it.
/// `depth`: a sensor_stream reader's history (keep last), which must outlast the probe's longest
/// pause between takes on a loaded machine.
dds_qos_t* make_qos(QosClass q, bool writer, int32_t depth = 256) {
  dds_qos_t* qos = dds_create_qos();
  switch (q) {
    case QosClass::sensor_stream:
      dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, writer ? 4 : depth);
      break;
    case QosClass::command:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(50));
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
      break;
    case QosClass::latched_state:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
      dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case QosClass::event:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(200));
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
      break;
  }
  return qos;
}

struct TopicEntry {
  const char* name;
  const dds_topic_descriptor_t* descriptor;
  QosClass qos;
};

const std::vector<TopicEntry>& topic_table() {
  static const std::vector<TopicEntry> table = {
      {"airhockey/robot/joint_state", &airhockey_msgs_JointState_desc, QosClass::sensor_stream},
      {"airhockey/robot/joint_velocity_command", &airhockey_msgs_JointVelocityCommand_desc, QosClass::command},
      {"airhockey/sim/ground_truth", &airhockey_msgs_GroundTruth_desc, QosClass::sensor_stream},
      {"airhockey/vision/camera_frame", &airhockey_msgs_CameraFrame_desc, QosClass::sensor_stream},
      {"airhockey/vision/puck_detection", &airhockey_msgs_PuckDetection_desc, QosClass::sensor_stream},
      {"airhockey/estimation/puck_state", &airhockey_msgs_PuckState_desc, QosClass::sensor_stream},
      {"airhockey/estimation/world_state", &airhockey_msgs_WorldState_desc, QosClass::sensor_stream},
      {"airhockey/learning/agent_action", &airhockey_msgs_AgentAction_desc, QosClass::command},
      {"airhockey/learning/command", &airhockey_msgs_LearnerCommand_desc, QosClass::event},
      {"airhockey/learning/status", &airhockey_msgs_LearnerStatus_desc, QosClass::latched_state},
      {"airhockey/safety/status", &airhockey_msgs_SafetyStatus_desc, QosClass::sensor_stream},
      {"airhockey/episode/control", &airhockey_msgs_EpisodeControl_desc, QosClass::event},
      {"airhockey/episode/summary", &airhockey_msgs_EpisodeSummary_desc, QosClass::event},
      {"airhockey/reset/request", &airhockey_msgs_ResetRequest_desc, QosClass::event},
      {"airhockey/reset/status", &airhockey_msgs_ResetStatus_desc, QosClass::latched_state},
      {"airhockey/pa10/command", &airhockey_msgs_Pa10Command_desc, QosClass::command},
      {"airhockey/pa10/state", &airhockey_msgs_Pa10State_desc, QosClass::latched_state},
      {"airhockey/ops/heartbeat", &airhockey_msgs_Heartbeat_desc, QosClass::latched_state},
      {"airhockey/campaign/status", &airhockey_msgs_CampaignStatus_desc, QosClass::latched_state},
  };
  return table;
}

const TopicEntry* find_topic(const std::string& name) {
  for (const auto& t : topic_table())
    if (name == t.name) return &t;
  return nullptr;
}

// ---- readers ------------------------------------------------------------------------------

struct TopicCounts {
  std::uint64_t valid = 0;
  std::uint64_t invalid = 0;
  std::string last_invalid;
};

class AnyReader {
 public:
  virtual ~AnyReader() = default;
  virtual void poll() = 0;
  TopicCounts counts;
};

template <typename T>
class TypedReader : public AnyReader {
 public:
  TypedReader(dds_entity_t participant, dds_entity_t topic, QosClass q, std::function<void(const T&)> on_sample,
              int32_t depth = 256)
      : on_sample_(std::move(on_sample)) {
    dds_qos_t* qos = make_qos(q, false, depth);
    reader_ = dds_create_reader(participant, topic, qos, nullptr);
    dds_delete_qos(qos);
    if (reader_ < 0) throw std::runtime_error(std::string("dds_create_reader: ") + dds_strretcode(reader_));
  }
  ~TypedReader() override { dds_delete(reader_); }
  void poll() override {
    constexpr int kBatch = 64;
    while (true) {
      void* samples[kBatch] = {nullptr};
      dds_sample_info_t infos[kBatch];
      const dds_return_t n = dds_take(reader_, samples, infos, kBatch, kBatch);
      if (n <= 0) return;
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const T& m = *static_cast<const T*>(samples[i]);
        std::string why;
        if (check(m, why)) {
          ++counts.valid;
          if (on_sample_) on_sample_(m);
        } else {
          ++counts.invalid;
          counts.last_invalid = why;
        }
      }
      dds_return_loan(reader_, samples, n);
      if (n < kBatch) return;
    }
  }

 private:
  dds_entity_t reader_ = 0;
  std::function<void(const T&)> on_sample_;
};

/// The message type of a sample callback `[](const T&) {...}`.
template <typename F>
struct SampleOf;
template <typename C, typename T>
struct SampleOf<void (C::*)(const T&) const> {
  using type = T;
};

// ---- discovery through the built-in topics -------------------------------------------------

std::string guid_text(const dds_guid_t& g) {
  char out[2 * sizeof g.v + 1];
  for (std::size_t i = 0; i < sizeof g.v; ++i) std::snprintf(out + 2 * i, 3, "%02x", g.v[i]);
  return out;
}

struct DiscoveredEndpoint {
  std::string participant;  ///< participant GUID
  std::string topic;
  std::string type;
  bool is_writer = false;
  bool reliable = false;
  bool transient_local = false;
};

class Discovery {
 public:
  explicit Discovery(dds_entity_t participant) {
    participants_ = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
    publications_ = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
    subscriptions_ = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
    if (participants_ < 0 || publications_ < 0 || subscriptions_ < 0)
      throw std::runtime_error("cannot create the built-in topic readers");
    dds_guid_t own;
    if (dds_get_guid(participant, &own) != DDS_RETCODE_OK) throw std::runtime_error("dds_get_guid failed");
    own_ = guid_text(own);
  }
  ~Discovery() {
    dds_delete(participants_);
    dds_delete(publications_);
    dds_delete(subscriptions_);
  }

  void poll() {
    take_participants();
    take_endpoints(publications_, true);
    take_endpoints(subscriptions_, false);
  }

  /// Remote endpoints now alive (the probe's own left out).
  std::vector<DiscoveredEndpoint> endpoints() const {
    std::vector<DiscoveredEndpoint> out;
    for (const auto& [key, e] : endpoints_)
      if (e.participant != own_) out.push_back(e);
    return out;
  }
  /// The participant's name (its service), empty if it sent none.
  std::string participant_name(const std::string& guid) const {
    const auto it = names_.find(guid);
    return it == names_.end() ? std::string() : it->second;
  }
  std::size_t remote_participants() const { return names_.size() - (names_.count(own_) ? 1 : 0); }

 private:
  void take_participants() {
    constexpr int kBatch = 32;
    void* samples[kBatch] = {nullptr};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(participants_, samples, infos, kBatch, kBatch);
    for (int i = 0; i < n; ++i) {
      const auto* p = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
      const std::string key = guid_text(p->key);
      if (infos[i].instance_state != DDS_IST_ALIVE) {
        names_.erase(key);
        continue;
      }
      if (!infos[i].valid_data) continue;
      char* name = nullptr;
      names_[key] = (p->qos && dds_qget_entity_name(p->qos, &name) && name) ? std::string(name) : std::string();
      dds_free(name);
    }
    if (n > 0) dds_return_loan(participants_, samples, n);
  }
  void take_endpoints(dds_entity_t reader, bool is_writer) {
    constexpr int kBatch = 64;
    while (true) {
      void* samples[kBatch] = {nullptr};
      dds_sample_info_t infos[kBatch];
      const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
      if (n <= 0) return;
      for (int i = 0; i < n; ++i) {
        const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
        const std::string key = guid_text(e->key);
        if (infos[i].instance_state != DDS_IST_ALIVE) {
          endpoints_.erase(key);
          continue;
        }
        if (!infos[i].valid_data) continue;
        DiscoveredEndpoint d;
        d.participant = guid_text(e->participant_key);
        d.topic = e->topic_name ? e->topic_name : "";
        d.type = e->type_name ? e->type_name : "";
        d.is_writer = is_writer;
        dds_reliability_kind_t rel = DDS_RELIABILITY_BEST_EFFORT;
        dds_duration_t blocking = 0;
        if (e->qos && dds_qget_reliability(e->qos, &rel, &blocking)) d.reliable = rel == DDS_RELIABILITY_RELIABLE;
        dds_durability_kind_t dur = DDS_DURABILITY_VOLATILE;
        if (e->qos && dds_qget_durability(e->qos, &dur)) d.transient_local = dur == DDS_DURABILITY_TRANSIENT_LOCAL;
        endpoints_[key] = d;
      }
      dds_return_loan(reader, samples, n);
      if (n < kBatch) return;
    }
  }

  dds_entity_t participants_ = 0, publications_ = 0, subscriptions_ = 0;
  std::string own_;
  std::map<std::string, std::string> names_;
  std::map<std::string, DiscoveredEndpoint> endpoints_;
};

// ---- the program ----------------------------------------------------------------------------

struct Args {
  int domain = -1;
  std::vector<std::string> services;
  double rate_window_s = 5.0;
  double discovery_timeout_s = 30.0;
  double episode_timeout_s = 30.0;
  int actions = 100;
  double frames_window_s = 2.0;
};

bool parse(int argc, char** argv, Args& a) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) return std::fprintf(stderr, "%s needs a value\n", k.c_str()), false;
    const std::string v = argv[++i];
    try {
      if (k == "--domain") a.domain = std::stoi(v);
      else if (k == "--services") {
        std::stringstream ss(v);
        for (std::string s; std::getline(ss, s, ',');)
          if (!s.empty()) a.services.push_back(s);
      } else if (k == "--rate-window-s") a.rate_window_s = std::stod(v);
      else if (k == "--discovery-timeout-s") a.discovery_timeout_s = std::stod(v);
      else if (k == "--episode-timeout-s") a.episode_timeout_s = std::stod(v);
      else if (k == "--actions") a.actions = std::stoi(v);
      else if (k == "--frames-window-s") a.frames_window_s = std::stod(v);
      else return std::fprintf(stderr, "unknown option %s\n", k.c_str()), false;
    } catch (const std::exception&) {
      return std::fprintf(stderr, "%s: '%s' is not a number\n", k.c_str(), v.c_str()), false;
    }
  }
  if (a.domain < 0 || a.domain > 232) return std::fprintf(stderr, "--domain 0..232 is required\n"), false;
  if (a.services.empty()) return std::fprintf(stderr, "--services is required\n"), false;
  return true;
}

struct HeartbeatView {
  std::string service;
  std::vector<std::pair<std::string, bool>> endpoints;  ///< topic, is_writer
};

struct State {
  std::map<std::string, HeartbeatView> heartbeats;  ///< by service/pid
  // joint states in the rate window, per writer
  bool window_open = false;
  std::map<std::string, std::pair<std::uint64_t, std::uint64_t>> js_seq;  ///< source -> first, last
  std::uint64_t js_in_window = 0;
  std::int64_t js_first_stamp = 0, js_last_stamp = 0;
  std::uint64_t world_in_window = 0, heartbeats_in_window = 0;
  std::int64_t last_js_stamp = -1;
  // episode
  bool episode_started = false;
  std::uint64_t episode_id = 0;
  std::uint64_t episode_controls = 0;
  std::set<std::uint32_t> sent_steps, accepted_steps, commanded_steps;
  airhockey_msgs_SafetyGuardCounts guards{};
  bool have_guards = false;
  std::uint64_t frames = 0;
};

int run(const Args& args) {
  dds_qos_t* pqos = dds_create_qos();
  dds_qset_entity_name(pqos, "cyclone_probe");
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(args.domain), pqos, nullptr);
  dds_delete_qos(pqos);
  if (participant < 0) {
    std::fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(participant));
    return 1;
  }
  Discovery discovery(participant);
  std::map<std::string, dds_entity_t> topics;
  for (const auto& t : topic_table()) {
    const dds_entity_t topic = dds_create_topic(participant, t.descriptor, t.name, nullptr, nullptr);
    if (topic < 0) {
      std::fprintf(stderr, "dds_create_topic %s: %s\n", t.name, dds_strretcode(topic));
      return 1;
    }
    topics[t.name] = topic;
  }

  State st;
  std::map<std::string, std::unique_ptr<AnyReader>> readers;
  dds_entity_t action_writer = 0;
  airhockey_msgs_AgentAction action{};
  double action_data[7] = {0, 0, 0, 0, 0, 0, 0};
  std::uint64_t action_seq = 0;
  std::uint32_t step = 0;
  std::int64_t next_action_stamp = -1;
  std::uint64_t write_failures = 0;
  constexpr std::int64_t kControlPeriodNs = 20'000'000;

  auto send_action = [&](std::int64_t stamp) {
    action.header.stamp_ns = stamp;
    action.header.seq = ++action_seq;
    std::snprintf(action.header.source, sizeof action.header.source, "%s", "cyclone_probe");
    action.episode_id = st.episode_id;
    action.step = ++step;
    action.action._buffer = action_data;
    action.action._length = 7;
    action.action._maximum = 7;
    action.action._release = false;
    if (dds_write(action_writer, &action) != DDS_RETCODE_OK) ++write_failures;
    st.sent_steps.insert(step);
  };

  auto add = [&](const char* name, auto on_sample) {
    using Msg = typename SampleOf<decltype(&decltype(on_sample)::operator())>::type;
    const TopicEntry* t = find_topic(name);
    // The 1 kHz joint states: 4 s of history, so that no pause of this process loses any.
    const int32_t depth = std::string(name) == "airhockey/robot/joint_state" ? 4096 : 256;
    readers[name] = std::make_unique<TypedReader<Msg>>(participant, topics.at(name), t->qos, on_sample, depth);
  };
  int wanted_actions = args.actions;
  add("airhockey/robot/joint_state", [&](const airhockey_msgs_JointState& m) {
    st.last_js_stamp = m.header.stamp_ns;
    if (st.window_open) {
      auto [it, fresh] = st.js_seq.try_emplace(m.header.source, m.header.seq, m.header.seq);
      if (!fresh) {
        it->second.first = std::min(it->second.first, m.header.seq);
        it->second.second = std::max(it->second.second, m.header.seq);
      }
      if (st.js_in_window == 0) st.js_first_stamp = m.header.stamp_ns;
      st.js_last_stamp = std::max(st.js_last_stamp, m.header.stamp_ns);
      ++st.js_in_window;
    }
    if (st.episode_started && step < static_cast<std::uint32_t>(wanted_actions)) {
      // The first action 200 ms of joint-state time after the first joint state taken after the
      // START: the safety service orders actions after the joint state it held at the START,
      // and this reader's queue may still hold older ones.
      if (next_action_stamp < 0) next_action_stamp = m.header.stamp_ns + 10 * kControlPeriodNs;
      if (m.header.stamp_ns >= next_action_stamp) {
        send_action(m.header.stamp_ns);
        next_action_stamp += kControlPeriodNs;
        if (next_action_stamp <= m.header.stamp_ns) next_action_stamp = m.header.stamp_ns + kControlPeriodNs;
      }
    }
  });
  add("airhockey/robot/joint_velocity_command", [&](const airhockey_msgs_JointVelocityCommand& m) {
    if (st.episode_started && m.episode_id == st.episode_id && st.sent_steps.count(m.step)) st.commanded_steps.insert(m.step);
  });
  add("airhockey/sim/ground_truth", [](const airhockey_msgs_GroundTruth&) {});
  add("airhockey/vision/puck_detection", [](const airhockey_msgs_PuckDetection&) {});
  add("airhockey/estimation/puck_state", [](const airhockey_msgs_PuckState&) {});
  add("airhockey/estimation/world_state", [&](const airhockey_msgs_WorldState&) {
    if (st.window_open) ++st.world_in_window;
  });
  // airhockey/learning/agent_action: the probe writes it (a reader of its own would match its
  // writer and count as one of the writer's readers).
  add("airhockey/learning/command", [](const airhockey_msgs_LearnerCommand&) {});
  add("airhockey/learning/status", [](const airhockey_msgs_LearnerStatus&) {});
  add("airhockey/safety/status", [&](const airhockey_msgs_SafetyStatus& m) {
    if (!st.episode_started || m.episode_id != st.episode_id) return;
    st.guards = m.guards;
    st.have_guards = true;
    if (m.mode == airhockey_msgs_SAFETY_EPISODE && m.fallback == airhockey_msgs_FALLBACK_NONE && st.sent_steps.count(m.step))
      st.accepted_steps.insert(m.step);
  });
  add("airhockey/episode/control", [&](const airhockey_msgs_EpisodeControl& m) {
    ++st.episode_controls;
    if (m.command == airhockey_msgs_EPISODE_START && !st.episode_started) {
      st.episode_started = true;
      st.episode_id = m.episode_id;
    }
  });
  add("airhockey/episode/summary", [](const airhockey_msgs_EpisodeSummary&) {});
  add("airhockey/reset/request", [](const airhockey_msgs_ResetRequest&) {});
  add("airhockey/reset/status", [](const airhockey_msgs_ResetStatus&) {});
  add("airhockey/pa10/command", [](const airhockey_msgs_Pa10Command&) {});
  add("airhockey/pa10/state", [](const airhockey_msgs_Pa10State&) {});
  add("airhockey/ops/heartbeat", [&](const airhockey_msgs_Heartbeat& m) {
    if (st.window_open) ++st.heartbeats_in_window;
    HeartbeatView v;
    v.service = m.service;
    for (std::uint32_t i = 0; i < m.topics._length; ++i)
      v.endpoints.emplace_back(m.topics._buffer[i].topic, m.topics._buffer[i].is_writer);
    st.heartbeats[v.service + "/" + std::to_string(m.pid)] = v;
  });
  add("airhockey/campaign/status", [](const airhockey_msgs_CampaignStatus&) {});
  {
    dds_qos_t* qos = make_qos(QosClass::command, true);
    action_writer = dds_create_writer(participant, topics.at("airhockey/learning/agent_action"), qos, nullptr);
    dds_delete_qos(qos);
    if (action_writer < 0) {
      std::fprintf(stderr, "dds_create_writer: %s\n", dds_strretcode(action_writer));
      return 1;
    }
  }
  auto poll_all = [&] {
    discovery.poll();
    for (auto& [name, r] : readers) r->poll();
  };
  std::printf("STARTED domain=%d\n", args.domain);
  std::fflush(stdout);

  // 1. Discovery.
  struct Missing {
    std::string service, topic;
    bool is_writer;
  };
  std::vector<Missing> missing;
  std::size_t declared_total = 0, matched_total = 0, type_mismatches = 0, qos_mismatches = 0, unknown_topics = 0;
  std::set<std::string> services_seen;
  const auto discovery_start = Clock::now();
  while (true) {
    poll_all();
    missing.clear();
    services_seen.clear();
    declared_total = matched_total = type_mismatches = qos_mismatches = unknown_topics = 0;
    const auto eps = discovery.endpoints();
    for (const auto& [key, hb] : st.heartbeats) {
      if (std::find(args.services.begin(), args.services.end(), hb.service) == args.services.end()) continue;
      services_seen.insert(hb.service);
      std::map<std::pair<std::string, bool>, int> declared;
      for (const auto& e : hb.endpoints) ++declared[e];
      for (const auto& [what, n] : declared) {
        int found = 0;
        for (const auto& e : eps)
          if (e.topic == what.first && e.is_writer == what.second && discovery.participant_name(e.participant) == hb.service)
            ++found;
        declared_total += static_cast<std::size_t>(n);
        matched_total += static_cast<std::size_t>(std::min(found, n));
        for (int k = found; k < n; ++k) missing.push_back({hb.service, what.first, what.second});
      }
    }
    for (const auto& e : eps) {
      const TopicEntry* t = find_topic(e.topic);
      if (!t) {
        ++unknown_topics;
        continue;
      }
      if (e.type != t->descriptor->m_typename) ++type_mismatches;
      const bool reliable = t->qos != QosClass::sensor_stream;
      const bool latched = t->qos == QosClass::latched_state;
      if (e.reliable != reliable || e.transient_local != latched) ++qos_mismatches;
    }
    if (services_seen.size() == args.services.size() && missing.empty() && declared_total > 0) break;
    if (seconds_since(discovery_start) > args.discovery_timeout_s) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double discovery_s = seconds_since(discovery_start);
  for (const auto& s : args.services) {
    int declared = 0;
    for (const auto& [key, hb] : st.heartbeats)
      if (hb.service == s) declared += static_cast<int>(hb.endpoints.size());
    std::printf("DISCOVERY service=%s heartbeat=%d declared_endpoints=%d\n", s.c_str(), services_seen.count(s) ? 1 : 0,
                declared);
  }
  for (const auto& m : missing)
    std::printf("MISSING service=%s topic=%s %s\n", m.service.c_str(), m.topic.c_str(), m.is_writer ? "writer" : "reader");
  for (const auto& e : discovery.endpoints())
    std::printf("ENDPOINT participant=%s topic=%s type=%s %s %s %s\n",
                discovery.participant_name(e.participant).c_str(), e.topic.c_str(), e.type.c_str(),
                e.is_writer ? "writer" : "reader", e.reliable ? "reliable" : "best_effort",
                e.transient_local ? "transient_local" : "volatile");
  std::fflush(stdout);

  // 2. Rates.
  st.window_open = true;
  const auto window_start = Clock::now();
  while (seconds_since(window_start) < args.rate_window_s) {
    poll_all();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  poll_all();
  st.window_open = false;
  std::uint64_t js_published = 0;
  for (const auto& [source, range] : st.js_seq) js_published += range.second - range.first + 1;
  const double js_fraction = js_published > 0 ? static_cast<double>(st.js_in_window) / static_cast<double>(js_published) : 0.0;
  const double js_rate_stamps = st.js_last_stamp > st.js_first_stamp
                                    ? static_cast<double>(st.js_in_window - 1) / (1e-9 * static_cast<double>(st.js_last_stamp - st.js_first_stamp))
                                    : 0.0;

  // 3. Actions.
  std::printf("WAITING_EPISODE\n");
  std::fflush(stdout);
  const auto episode_wait = Clock::now();
  while (!st.episode_started && seconds_since(episode_wait) < args.episode_timeout_s) {
    poll_all();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  dds_publication_matched_status_t matched{};
  dds_get_publication_matched_status(action_writer, &matched);
  if (st.episode_started) {
    // At 50 Hz of joint-state time, plus time for the last statuses.
    const double budget_s = 5.0 + 0.04 * args.actions;
    const auto acting = Clock::now();
    while (seconds_since(acting) < budget_s && step < static_cast<std::uint32_t>(wanted_actions)) {
      poll_all();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const auto tail = Clock::now();
    while (seconds_since(tail) < 0.5) {
      poll_all();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  // 4. Camera frames.
  std::uint64_t frame_writers = 0;
  for (const auto& e : discovery.endpoints())
    if (e.is_writer && e.topic == "airhockey/vision/camera_frame") ++frame_writers;
  std::uint64_t frames = 0, frames_invalid = 0;
  {
    TypedReader<airhockey_msgs_CameraFrame> frame_reader(participant, topics.at("airhockey/vision/camera_frame"),
                                                         QosClass::sensor_stream, [&](const airhockey_msgs_CameraFrame&) { ++frames; },
                                                         /*depth=*/4);
    const auto start = Clock::now();
    while (seconds_since(start) < args.frames_window_s) {
      frame_reader.poll();
      discovery.poll();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    frames_invalid = frame_reader.counts.invalid;
  }

  // Every topic with a remote writer must have been read.
  std::set<std::string> written;
  for (const auto& e : discovery.endpoints())
    if (e.is_writer) written.insert(e.topic);
  std::size_t topics_written = 0, topics_read = 0;
  std::uint64_t invalid_total = frames_invalid;
  for (const auto& t : topic_table()) {
    const bool has_writer = written.count(t.name) > 0;
    std::uint64_t valid = 0, invalid = 0;
    std::string why;
    if (std::string(t.name) == "airhockey/vision/camera_frame") {
      valid = frames;
      invalid = frames_invalid;
    } else if (!readers.count(t.name)) {
      std::printf("TOPIC name=%s type=%s qos=%s written_by_probe=1\n", t.name, t.descriptor->m_typename, qos_name(t.qos));
      continue;
    } else {
      const auto& c = readers.at(t.name)->counts;
      valid = c.valid;
      invalid = c.invalid;
      why = c.last_invalid;
      invalid_total += invalid;
    }
    if (has_writer) {
      ++topics_written;
      if (valid > 0) ++topics_read;
    }
    std::printf("TOPIC name=%s type=%s qos=%s remote_writer=%d valid=%llu invalid=%llu%s%s\n", t.name,
                t.descriptor->m_typename, qos_name(t.qos), has_writer ? 1 : 0, static_cast<unsigned long long>(valid),
                static_cast<unsigned long long>(invalid), why.empty() ? "" : " last_invalid=", why.c_str());
  }

  std::printf(
      "RESULT services=%zu services_seen=%zu participants=%zu endpoints_declared=%zu endpoints_discovered=%zu "
      "endpoints_missing=%zu type_mismatches=%zu qos_mismatches=%zu unknown_topics=%zu discovery_s=%.2f "
      "joint_states=%llu joint_states_published=%llu joint_state_fraction=%.4f joint_state_rate_hz=%.1f "
      "world_states=%llu heartbeats=%llu episode_controls=%llu episode_id=%llu action_writer_matched=%d "
      "actions_sent=%zu actions_accepted=%zu commands_for_actions=%zu write_failures=%llu guards_seen=%d "
      "unknown_episode=%llu malformed_action=%llu out_of_order=%llu late_action=%llu camera_frame_writers=%llu camera_frames=%llu "
      "topics_with_writers=%zu topics_read=%zu invalid=%llu\n",
      args.services.size(), services_seen.size(), discovery.remote_participants(), declared_total, matched_total,
      missing.size(), type_mismatches, qos_mismatches, unknown_topics, discovery_s,
      static_cast<unsigned long long>(st.js_in_window), static_cast<unsigned long long>(js_published), js_fraction,
      js_rate_stamps, static_cast<unsigned long long>(st.world_in_window),
      static_cast<unsigned long long>(st.heartbeats_in_window), static_cast<unsigned long long>(st.episode_controls),
      static_cast<unsigned long long>(st.episode_id), static_cast<int>(matched.current_count), st.sent_steps.size(),
      st.accepted_steps.size(), st.commanded_steps.size(), static_cast<unsigned long long>(write_failures),
      st.have_guards ? 1 : 0, static_cast<unsigned long long>(st.guards.unknown_episode),
      static_cast<unsigned long long>(st.guards.malformed_action), static_cast<unsigned long long>(st.guards.out_of_order),
      static_cast<unsigned long long>(st.guards.late_action), static_cast<unsigned long long>(frame_writers), static_cast<unsigned long long>(frames), topics_written, topics_read,
      static_cast<unsigned long long>(invalid_total));
  std::fflush(stdout);
  readers.clear();
  dds_delete(participant);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!parse(argc, argv, args)) return 2;
  try {
    return run(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "airhockey-cyclone-probe: %s\n", e.what());
    return 1;
  }
}
