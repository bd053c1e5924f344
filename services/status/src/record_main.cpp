// airhockey-record (also `airhockey record`): records topics of a running set into one SQLite
// file (recording/recording.hpp; format in docs/monitoring.md), like `ros2 bag record`.
//
//   airhockey record --out FILE.db [--domain N] [--topics a,b,...] [--camera-frames]
//                    [--duration-s S] [--flush-interval-s 0.1]
//
// Every topic of the table (dds/topics.hpp) by default, camera frames only with --camera-frames
// (900 KiB each, 120 per second). Each sample is stored with the recorder's receive time and
// its header's stamp, seq and source, as the CDR bytes a writer sends; the file also holds the
// IDL of the types. Samples are validated as the services validate them (rejections counted).
// Stops at Ctrl-C / SIGTERM or after --duration-s; prints a RESULT line with the samples per
// topic and the recorder's CPU time. Without camera frames its participant is UDP only
// (airhockey.participant.udp, cheaper per sample) unless --dds-participant names another.
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <map>
#include <mutex>
#include <sstream>

#include "cdr.hpp"
#include "dds/service.hpp"
#include "recording/recording.hpp"
#include "runtime/time.hpp"

namespace airhockey::status {

const std::map<std::string, std::string>& idl_sources();  // generated from idl/ (cmake/EmbedIdl.cmake)

struct RecordConfig {
  std::optional<int> domain_id;
};
void read_config(config::Node& n, RecordConfig& c) { n.optional("domain_id", c.domain_id, config::Range{0, 232}); }

std::string out_path;
std::string topic_list;
bool camera_frames = false;
double duration_s = 0.0;
double flush_interval_s = 0.1;

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

int run(dds::ServiceContext& ctx, const RecordConfig&) {
  // The topics: the list given (full names or last parts), else all but camera frames.
  std::vector<std::string> wanted;
  {
    std::stringstream ss(topic_list);
    std::string t;
    while (std::getline(ss, t, ','))
      if (!t.empty()) wanted.push_back(t);
  }
  std::vector<std::string> selected;
  for (const auto& w : wanted) {
    std::string found;
    dds::for_each_topic([&](const auto& spec) {
      const std::string full = spec.name;
      if (full == w || full.substr(full.rfind('/') + 1) == w) found = full;
    });
    if (found.empty()) {
      std::fprintf(stderr, "airhockey record: no topic '%s' (airhockey topics lists them)\n", w.c_str());
      return 2;
    }
    selected.push_back(found);
  }
  if (wanted.empty())
    dds::for_each_topic([&](const auto& spec) {
      using Msg = typename std::decay_t<decltype(spec)>::Message;
      if (!std::is_same_v<Msg, msgs::CameraFrame> || camera_frames) selected.push_back(spec.name);
    });

  std::unique_ptr<recording::RecordingWriter> file;
  try {
    file = std::make_unique<recording::RecordingWriter>(
        out_path, std::map<std::string, std::string>{{"domain", std::to_string(ctx.domain_id)},
                                                     {"host", runtime::host_name()},
                                                     {"started_utc", utc_now()},
                                                     {"recorder", "airhockey record"}});
    for (const auto& [name, text] : idl_sources()) file->add_idl(name, text);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "airhockey record: %s\n", e.what());
    return 2;
  }

  std::mutex mutex;
  std::vector<recording::Sample> queue;
  std::map<std::int64_t, std::string> names;
  std::map<std::int64_t, std::uint64_t> counts;
  std::uint64_t serialize_failures = 0;
  std::vector<std::shared_ptr<void>> readers;
  std::vector<std::function<std::uint64_t()>> rejected;
  const auto self = static_cast<std::uint32_t>(getpid());
  for (const auto& topic : selected) {
    dds::for_each_topic([&](const auto& spec) {
      using Msg = typename std::decay_t<decltype(spec)>::Message;
      if (topic != spec.name) return;
      const std::int64_t id = file->add_topic(spec.name, std::string("airhockey::msgs::") + dds::MessageTraits<Msg>::type_name,
                                              dds::qos_class_name(spec.qos));
      names[id] = spec.name;
      auto r = ctx.participant.create_reader(spec, [&, id](const Msg& m) {
        if constexpr (std::is_same_v<Msg, msgs::Heartbeat>) {
          if (m.pid() == self) return;  // not our own
        }
        recording::Sample s;
        s.topic_id = id;
        s.recv_ns = runtime::monotonic_ns();
        s.source_stamp_ns = m.header().stamp_ns();
        s.seq = m.header().seq();
        s.source = m.header().source().to_string();
        try {
          s.data = to_cdr(m);
        } catch (const std::exception&) {
          std::lock_guard<std::mutex> lock(mutex);
          ++serialize_failures;
          return;
        }
        std::lock_guard<std::mutex> lock(mutex);
        queue.push_back(std::move(s));
      });
      // The counters belong to the participant (they outlive the reader, which is deleted
      // before the RESULT line is printed): until 2026-12-22 this read them through the deleted
      // reader, and the recorder crashed at its end now and then.
      const dds::EndpointCounters* counters = &r->counters();
      rejected.push_back([counters] { return counters->rejected.load(); });
      readers.emplace_back(r.release(), [](void* p) { delete static_cast<dds::Reader<Msg>*>(p); });
    });
  }
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "record " + std::to_string(selected.size()) + " topics -> " + out_path);
  std::printf("recording %zu topics into %s\n", selected.size(), out_path.c_str());
  std::fflush(stdout);

  const double cpu0 = cpu_seconds();
  const std::int64_t wall0 = runtime::monotonic_ns();
  const std::int64_t end = duration_s > 0 ? wall0 + runtime::s_to_ns(duration_s) : 0;
  std::int64_t next_report = wall0 + runtime::s_to_ns(5.0);
  const auto period = std::chrono::nanoseconds(runtime::s_to_ns(flush_interval_s));
  int status = 0;
  bool first_reported = false;
  auto flush = [&] {
    std::vector<recording::Sample> batch;
    {
      std::lock_guard<std::mutex> lock(mutex);
      batch.swap(queue);
    }
    for (auto& s : batch) {
      ++counts[s.topic_id];
      file->append(std::move(s));
    }
    file->flush();
  };
  try {
    bool stop = false;
    while (!stop) {
      stop = ctx.shutdown.wait_for(period) || (end && runtime::monotonic_ns() >= end);
      flush();
      if (!first_reported && file->samples_written() > 0) {
        first_reported = true;
        std::printf("first samples after %.2f s\n", static_cast<double>(runtime::monotonic_ns() - wall0) * 1e-9);
        std::fflush(stdout);
      }
      if (runtime::monotonic_ns() >= next_report) {
        next_report += runtime::s_to_ns(5.0);
        std::printf("%llu samples\n", static_cast<unsigned long long>(file->samples_written()));
        std::fflush(stdout);
      }
    }
    readers.clear();  // no callback after this
    flush();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "airhockey record: %s\n", e.what());
    status = 1;
  }
  const double wall_s = static_cast<double>(runtime::monotonic_ns() - wall0) * 1e-9;
  const double cpu_s = cpu_seconds() - cpu0;
  std::uint64_t rejected_total = 0;
  for (const auto& f : rejected) rejected_total += f();
  std::string per_topic;
  for (const auto& [id, name] : names) per_topic += " " + name.substr(name.find('/') + 1) + "=" + std::to_string(counts[id]);
  std::printf("RESULT file=%s samples=%llu topics=%zu wall_s=%.2f cpu_s=%.3f cpu_percent=%.2f rejected=%llu "
              "serialize_failures=%llu%s\n",
              out_path.c_str(), static_cast<unsigned long long>(file->samples_written()), selected.size(), wall_s, cpu_s,
              wall_s > 0 ? 100.0 * cpu_s / wall_s : 0.0, static_cast<unsigned long long>(rejected_total),
              static_cast<unsigned long long>(serialize_failures), per_topic.c_str());
  std::fflush(stdout);
  return status;
}

}  // namespace airhockey::status

int main(int argc, char** argv) {
  using namespace airhockey::status;
  // Without camera frames the recorder takes UDP only (airhockey.participant.udp) unless told
  // otherwise: measured on a real-time demo set (2026-12-22), 34 us of CPU per sample against
  // 52 us with the default shared memory + UDP participant (4.4 % of a core against 7.2 %).
  std::vector<char*> args(argv, argv + argc);
  bool has_participant = false, frames = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    has_participant = has_participant || a == "--dds-participant" || a.rfind("--dds-participant=", 0) == 0;
    frames = frames || a == "--camera-frames" || (a == "--topics" && i + 1 < argc &&
                                                  std::string(argv[i + 1]).find("camera_frame") != std::string::npos);
  }
  static char option[] = "--dds-participant", udp[] = "airhockey.participant.udp";
  if (!has_participant && !frames) {
    args.push_back(option);
    args.push_back(udp);
  }
  return airhockey::dds::run_service<RecordConfig>(
      "record", static_cast<int>(args.size()), args.data(), run,
      [](CLI::App& app) {
        app.add_option("--out", out_path, "the recording to create (never overwritten)")->required();
        app.add_option("--topics", topic_list, "comma-separated topics (full or last part); default: all but camera frames");
        app.add_flag("--camera-frames", camera_frames, "with the default topic set, record camera frames too");
        app.add_option("--duration-s", duration_s, "stop after this long (0: at Ctrl-C)")->check(CLI::Range(0.0, 1e7));
        app.add_option("--flush-interval-s", flush_interval_s, "write to the file this often")->check(CLI::Range(0.01, 10.0));
      },
      /*config_required=*/false);
}
