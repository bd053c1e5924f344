// airhockey-hz (also `airhockey hz TOPIC`): the rate of one topic, like `ros2 topic hz`: per
// period (default 1 s) and over the whole run, the rate by the receive clock and by the samples'
// stamps, samples lost by the writers' sequence numbers, and the jitter of the receive intervals.
//
//   airhockey hz TOPIC [--domain N] [--period-s 1] [--duration-s S]
//
// Any topic of the table (dds/topics.hpp), by its full name or its last part ("joint_state"); the
// reader has the topic's QoS class and validates every sample as the services do (rejections are
// counted and printed). With --duration-s it stops after that long and prints a RESULT line.
#include <unistd.h>

#include <cstdio>
#include <mutex>

#include "dds/service.hpp"
#include "health/topic_rate.hpp"
#include "runtime/time.hpp"

namespace airhockey::status {

struct HzConfig {
  std::optional<int> domain_id;
};
void read_config(config::Node& n, HzConfig& c) { n.optional("domain_id", c.domain_id, config::Range{0, 232}); }

std::string topic_name;
double period_s = 1.0;
double duration_s = 0.0;

/// The table's topic called `name` (full, or its last path part), or an empty name.
std::string resolve_topic(const std::string& name) {
  std::string found;
  dds::for_each_topic([&](const auto& spec) {
    const std::string full = spec.name;
    if (full == name || full.substr(full.rfind('/') + 1) == name) found = full;
  });
  return found;
}

int run(dds::ServiceContext& ctx, const HzConfig&) {
  const std::string topic = resolve_topic(topic_name);
  if (topic.empty()) {
    std::fprintf(stderr, "airhockey hz: no topic '%s' (airhockey topics lists them)\n", topic_name.c_str());
    return 2;
  }
  std::mutex mutex;
  health::TopicRate window, total;
  const auto self = static_cast<std::uint32_t>(getpid());
  std::function<std::uint64_t()> rejected;
  std::shared_ptr<void> reader;  // the typed reader, kept alive
  dds::for_each_topic([&](const auto& spec) {
    using Msg = typename std::decay_t<decltype(spec)>::Message;
    if (topic != spec.name) return;
    auto r = ctx.participant.create_reader(spec, [&](const Msg& m) {
      if constexpr (std::is_same_v<Msg, msgs::Heartbeat>) {
        if (m.pid() == self) return;  // not our own
      }
      const std::int64_t now = runtime::monotonic_ns();
      std::lock_guard<std::mutex> lock(mutex);
      window.on_sample(now, m.header().stamp_ns(), m.header().source().to_string(), m.header().seq());
      total.on_sample(now, m.header().stamp_ns(), m.header().source().to_string(), m.header().seq());
    });
    auto* raw = r.get();
    rejected = [raw] { return raw->counters().rejected.load(); };
    reader = std::shared_ptr<void>(r.release(), [](void* p) { delete static_cast<dds::Reader<Msg>*>(p); });
  });
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "hz " + topic);
  std::printf("%s\n", topic.c_str());
  std::fflush(stdout);
  const auto period = std::chrono::nanoseconds(runtime::s_to_ns(period_s));
  const std::int64_t end = duration_s > 0 ? runtime::monotonic_ns() + runtime::s_to_ns(duration_s) : 0;
  while (!ctx.shutdown.wait_for(period)) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      const auto f = window.figures();
      if (f.samples == 0) std::printf("no samples\n");
      else std::printf("%s rejected %llu\n", health::format_rate(f).c_str(), static_cast<unsigned long long>(rejected()));
      window.reset();
    }
    std::fflush(stdout);
    if (end && runtime::monotonic_ns() >= end) break;
  }
  std::lock_guard<std::mutex> lock(mutex);
  const auto f = total.figures();
  std::printf("RESULT topic=%s samples=%llu rate_hz=%.2f stamp_rate_hz=%.2f lost=%llu writers=%llu jitter_ms=%.4f "
              "max_interval_ms=%.3f out_of_order=%llu rejected=%llu\n",
              topic.c_str(), static_cast<unsigned long long>(f.samples), f.rate_hz, f.stamp_rate_hz,
              static_cast<unsigned long long>(f.lost), static_cast<unsigned long long>(f.writers), f.jitter_ms,
              f.max_interval_ms, static_cast<unsigned long long>(f.out_of_order),
              static_cast<unsigned long long>(rejected()));
  std::fflush(stdout);
  reader.reset();
  return 0;
}

}  // namespace airhockey::status

int main(int argc, char** argv) {
  using namespace airhockey::status;
  return airhockey::dds::run_service<HzConfig>(
      "hz", argc, argv, run,
      [](CLI::App& app) {
        app.add_option("topic", topic_name, "topic name, full or its last part")->required();
        app.add_option("--period-s", period_s, "print every this long")->check(CLI::Range(0.1, 60.0));
        app.add_option("--duration-s", duration_s, "stop after this long (0: at Ctrl-C)")->check(CLI::Range(0.0, 86400.0));
      },
      /*config_required=*/false);
}
