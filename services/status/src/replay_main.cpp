// airhockey-replay (also `airhockey replay`): publishes a recording (airhockey record) again, on
// any domain, like `ros2 bag play`.
//
//   airhockey replay FILE.db [--domain N] [--topics a,b,...] [--rate X | --fast]
//                    [--wait-readers-s 5] [--start-after-s 0]
//
// The samples go out in the order they were received, each at its recorded receive time scaled
// by 1/rate from the start (--fast: as fast as the writers take them), with the topic's QoS
// class. Stamps and data are as recorded; header.seq and header.source are the replayer's own
// (like every writer of the system, it numbers what it writes). Before it starts it waits up to
// --wait-readers-s for every writer to match a reader. Prints a RESULT line.
#include <cstdio>
#include <map>
#include <sstream>
#include <thread>

#include "cdr.hpp"
#include "dds/service.hpp"
#include "recording/recording.hpp"
#include "runtime/time.hpp"

namespace airhockey::status {

struct ReplayConfig {
  std::optional<int> domain_id;
};
void read_config(config::Node& n, ReplayConfig& c) { n.optional("domain_id", c.domain_id, config::Range{0, 232}); }

std::string in_path;
std::string topic_list;
double rate = 1.0;
bool fast = false;
double wait_readers_s = 5.0;

struct Output {
  std::string name;
  std::function<bool(const std::vector<std::uint8_t>&)> write;  // false: not a valid sample or refused
  std::function<std::size_t()> matched;
  std::shared_ptr<void> writer;
  std::uint64_t written = 0, failed = 0;
};

int run(dds::ServiceContext& ctx, const ReplayConfig&) {
  std::unique_ptr<recording::RecordingReader> file;
  try {
    file = std::make_unique<recording::RecordingReader>(in_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "airhockey replay: %s\n", e.what());
    return 2;
  }
  std::vector<std::string> wanted;
  {
    std::stringstream ss(topic_list);
    std::string t;
    while (std::getline(ss, t, ','))
      if (!t.empty()) wanted.push_back(t);
  }
  auto is_wanted = [&](const std::string& full) {
    if (wanted.empty()) return true;
    for (const auto& w : wanted)
      if (full == w || full.substr(full.rfind('/') + 1) == w) return true;
    return false;
  };

  std::map<std::int64_t, Output> outputs;
  for (const auto& t : file->topics()) {
    if (!is_wanted(t.name)) continue;
    bool known = false;
    dds::for_each_topic([&](const auto& spec) {
      using Msg = typename std::decay_t<decltype(spec)>::Message;
      if (t.name != spec.name) return;
      known = true;
      const std::string type = std::string("airhockey::msgs::") + dds::MessageTraits<Msg>::type_name;
      if (t.type != type) {
        std::fprintf(stderr, "airhockey replay: %s is recorded as %s, this build has %s: left out\n", t.name.c_str(),
                     t.type.c_str(), type.c_str());
        return;
      }
      auto w = ctx.participant.create_writer(spec);
      auto* raw = w.get();
      Output o;
      o.name = t.name;
      o.write = [raw](const std::vector<std::uint8_t>& bytes) {
        Msg m;
        if (!from_cdr(bytes, m)) return false;
        return raw->write(m);
      };
      o.matched = [raw] { return raw->matched_readers(); };
      o.writer = std::shared_ptr<void>(w.release(), [](void* p) { delete static_cast<dds::Writer<Msg>*>(p); });
      outputs[t.id] = std::move(o);
    });
    if (!known) std::fprintf(stderr, "airhockey replay: %s is not a topic of this build: left out\n", t.name.c_str());
  }
  for (const auto& w : wanted) {
    bool found = false;
    for (const auto& [id, o] : outputs) found = found || o.name == w || o.name.substr(o.name.rfind('/') + 1) == w;
    if (!found) {
      std::fprintf(stderr, "airhockey replay: no topic '%s' in %s\n", w.c_str(), in_path.c_str());
      return 2;
    }
  }
  std::vector<std::int64_t> ids;
  for (const auto& [id, o] : outputs) ids.push_back(id);
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "replay " + in_path);

  // Readers first (a replay into nobody is lost: best-effort topics keep nothing).
  const std::int64_t wait_end = runtime::monotonic_ns() + runtime::s_to_ns(wait_readers_s);
  auto all_matched = [&] {
    for (const auto& [id, o] : outputs)
      if (o.matched() == 0) return false;
    return true;
  };
  while (!all_matched() && runtime::monotonic_ns() < wait_end && !ctx.shutdown.wait_for(std::chrono::milliseconds(20))) {
  }
  for (const auto& [id, o] : outputs)
    if (o.matched() == 0) std::fprintf(stderr, "airhockey replay: %s has no reader\n", o.name.c_str());
  std::printf("replaying %zu topics of %s at %s\n", outputs.size(), in_path.c_str(),
              fast ? "full speed" : (std::to_string(rate) + " x recorded speed").c_str());
  std::fflush(stdout);

  const std::int64_t wall0 = runtime::monotonic_ns();
  std::int64_t first_recv = -1;
  std::uint64_t late = 0;
  double max_late_ms = 0;
  bool interrupted = false;
  try {
    file->for_each(ids, [&](const recording::Sample& s) {
      if (first_recv < 0) first_recv = s.recv_ns;
      if (!fast) {
        const auto due = wall0 + static_cast<std::int64_t>(static_cast<double>(s.recv_ns - first_recv) / rate);
        const std::int64_t now = runtime::monotonic_ns();
        if (due > now) {
          if (ctx.shutdown.wait_for(std::chrono::nanoseconds(due - now))) {
            interrupted = true;
            return false;
          }
        } else if (now - due > 1'000'000) {
          ++late;
          max_late_ms = std::max(max_late_ms, static_cast<double>(now - due) * 1e-6);
        }
      } else if (ctx.shutdown.requested()) {
        interrupted = true;
        return false;
      }
      Output& o = outputs.at(s.topic_id);
      if (o.write(s.data)) ++o.written;
      else ++o.failed;
      return true;
    });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "airhockey replay: %s\n", e.what());
    return 1;
  }
  // Let reliable samples reach their readers before the writers go.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::uint64_t written = 0, failed = 0;
  std::string per_topic;
  for (const auto& [id, o] : outputs) {
    written += o.written;
    failed += o.failed;
    per_topic += " " + o.name.substr(o.name.find('/') + 1) + "=" + std::to_string(o.written);
  }
  std::printf("RESULT file=%s written=%llu failed=%llu late=%llu max_late_ms=%.2f wall_s=%.2f interrupted=%d%s\n",
              in_path.c_str(), static_cast<unsigned long long>(written), static_cast<unsigned long long>(failed),
              static_cast<unsigned long long>(late), max_late_ms,
              static_cast<double>(runtime::monotonic_ns() - wall0) * 1e-9, interrupted ? 1 : 0, per_topic.c_str());
  std::fflush(stdout);
  return failed == 0 ? 0 : 1;
}

}  // namespace airhockey::status

int main(int argc, char** argv) {
  using namespace airhockey::status;
  return airhockey::dds::run_service<ReplayConfig>(
      "replay", argc, argv, run,
      [](CLI::App& app) {
        app.add_option("file", in_path, "the recording")->required();
        app.add_option("--topics", topic_list, "comma-separated topics (full or last part); default: all recorded");
        app.add_option("--rate", rate, "speed relative to the recording")->check(CLI::Range(0.01, 100.0));
        app.add_flag("--fast", fast, "as fast as possible");
        app.add_option("--wait-readers-s", wait_readers_s, "wait this long for readers before starting")
            ->check(CLI::Range(0.0, 600.0));
      },
      /*config_required=*/false);
}
