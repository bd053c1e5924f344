// airhockey-multihost-probe: a test process that subscribes to every topic of the topic table
// (dds/topics.hpp) and reports what arrived, for the multi-host test (tests/integration/
// multihost_test.cpp), run in one network namespace while the services run in others.
//
//   airhockey-multihost-probe --listen-s S [--skip TOPIC ...] [--guard] [--domain N]
//                             [--dds-profiles XML] [--dds-participant PROFILE]
//
// After S seconds (or at SIGINT / SIGTERM) it prints one line per topic,
//   TOPIC name=<topic> count=<valid samples> rate_hz=<(count-1)/(last-first arrival)> sources=<a,b>
// (sources: the distinct header.source of the samples), and
//   RESULT topics_seen=<topics with a sample> listen_s=<S>
// With --guard it also follows the safety status through an outage of the learner's actions: an
// outage is a run of statuses in an episode that held instead of using an action (fallback other
// than FALLBACK_NONE). For the longest outage it prints
//   GUARD outages=<n> outage_ms=<plant time from the last status that used an action to the next
//     one that did> guard_ms=<from that last status that used an action to the first that held>
//     held_statuses=<statuses in the outage> resumed=<1 if actions were used again after it>
// (plant time: the statuses' header stamps; the safety service steps once per 20 ms), and, while
// listening, "EPISODE id=<n> running" once per episode when its step 50 is seen (so that a test
// can break something mid-episode).
// With --timeline TOPIC it prints the samples of that topic in each second of the listening:
//   TIMELINE name=<topic> per_s=<c0,c1,...>
#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "dds/participant.hpp"
#include "runtime/service_options.hpp"
#include "runtime/shutdown.hpp"
#include "runtime/time.hpp"

namespace airhockey {
namespace {

struct TopicCount {
  std::uint64_t count = 0;
  std::int64_t first_ns = 0, last_ns = 0;
  std::set<std::string> sources;
};

struct Outage {
  std::int64_t last_used = -1;   // stamp of the last status that used an action before it
  std::int64_t first_held = -1;  // stamp of its first holding status
  std::int64_t resumed = -1;     // stamp of the first status that used an action after it
  std::uint64_t held = 0;
};

struct Guard {
  std::int64_t last_used = -1;
  std::uint64_t last_episode = 0;
  std::set<std::uint64_t> announced;
  std::optional<Outage> open;
  std::vector<Outage> done;

  void on_status(const msgs::SafetyStatus& s) {
    if (s.mode() != msgs::SAFETY_EPISODE) {
      if (open) done.push_back(*open);  // ended with the episode: not resumed
      open.reset();
      last_used = -1;
      return;
    }
    if (s.episode_id() != last_episode) {
      last_episode = s.episode_id();
      last_used = -1;
    }
    if (s.step() >= 50 && announced.insert(s.episode_id()).second) {
      std::printf("EPISODE id=%llu running\n", static_cast<unsigned long long>(s.episode_id()));
      std::fflush(stdout);
    }
    const std::int64_t stamp = s.header().stamp_ns();
    if (s.fallback() == msgs::FALLBACK_NONE) {
      if (open) {
        open->resumed = stamp;
        done.push_back(*open);
        open.reset();
      }
      last_used = stamp;
    } else if (last_used >= 0) {  // a hold after actions were used in this episode
      if (!open) open = Outage{last_used, stamp, -1, 0};
      ++open->held;
    }
  }
};

int run(int argc, char** argv) {
  CLI::App app{"subscribe to every topic and report what arrived"};
  runtime::ServiceOptions options;
  runtime::add_service_options(app, options, /*config_required=*/false);
  double listen_s = 5.0;
  std::vector<std::string> skip;
  bool guard_mode = false;
  std::string timeline_topic;
  app.add_option("--listen-s", listen_s)->check(CLI::Range(0.1, 600.0));
  app.add_option("--skip", skip, "topics not to subscribe to (e.g. the camera frames)");
  app.add_flag("--guard", guard_mode, "follow the safety status through an outage of the actions");
  app.add_option("--timeline", timeline_topic, "print this topic's samples in each second");
  CLI11_PARSE(app, argc, argv);

  runtime::ShutdownSignal shutdown;
  dds::ParticipantOptions po;
  po.domain_id = runtime::resolve_domain_id(options);
  po.profiles_file = runtime::resolve_dds_profiles(options);
  po.participant_profile = options.dds_participant_profile;
  po.service_name = options.name.empty() ? "multihost_probe" : options.name;
  dds::Participant participant(po);

  std::mutex mutex;
  std::map<std::string, TopicCount> counts;
  Guard guard;
  std::vector<std::shared_ptr<void>> readers;
  std::vector<std::string> names;
  std::vector<std::uint64_t> timeline;
  std::int64_t start_ns = 0;
  dds::for_each_topic([&](const auto& spec) {
    using Msg = typename std::decay_t<decltype(spec)>::Message;
    names.emplace_back(spec.name);
    if (std::find(skip.begin(), skip.end(), spec.name) != skip.end()) return;
    const std::string name = spec.name;
    readers.push_back(std::shared_ptr<void>(participant.create_reader(spec, [&, name](const Msg& m) {
      const std::int64_t now = runtime::monotonic_ns();
      std::lock_guard<std::mutex> lock(mutex);
      TopicCount& c = counts[name];
      if (c.count == 0) c.first_ns = now;
      c.last_ns = now;
      ++c.count;
      c.sources.insert(m.header().source().to_string());
      if (name == timeline_topic && start_ns > 0) {
        const auto second = static_cast<std::size_t>((now - start_ns) / 1'000'000'000);
        if (timeline.size() <= second) timeline.resize(second + 1, 0);
        ++timeline[second];
      }
      if constexpr (std::is_same_v<Msg, msgs::SafetyStatus>) {
        if (guard_mode) guard.on_status(m);
      }
    })));
  });
  {
    std::lock_guard<std::mutex> lock(mutex);
    start_ns = runtime::monotonic_ns();
  }
  std::printf("READY listening %.1f s to %zu topics\n", listen_s, readers.size());
  std::fflush(stdout);
  // Ctrl-C / SIGTERM ends the listening early; what arrived until then is reported all the same.
  shutdown.wait_for(std::chrono::milliseconds(static_cast<int>(listen_s * 1000)));

  std::lock_guard<std::mutex> lock(mutex);
  int seen = 0;
  for (const auto& name : names) {
    if (std::find(skip.begin(), skip.end(), name) != skip.end()) continue;
    const TopicCount& c = counts[name];
    const double span_s = static_cast<double>(c.last_ns - c.first_ns) * 1e-9;
    const double rate = c.count > 1 && span_s > 0 ? static_cast<double>(c.count - 1) / span_s : 0.0;
    std::string sources;
    for (const auto& s : c.sources) sources += (sources.empty() ? "" : ",") + s;
    std::printf("TOPIC name=%s count=%llu rate_hz=%.1f sources=%s\n", name.c_str(),
                static_cast<unsigned long long>(c.count), rate, sources.empty() ? "-" : sources.c_str());
    if (c.count > 0) ++seen;
  }
  if (!timeline_topic.empty()) {
    timeline.resize(static_cast<std::size_t>(listen_s), 0);  // whole seconds only; missing ones are 0
    std::string per_s;
    for (auto c : timeline) per_s += (per_s.empty() ? "" : ",") + std::to_string(c);
    std::printf("TIMELINE name=%s per_s=%s\n", timeline_topic.c_str(), per_s.c_str());
  }
  if (guard_mode) {
    std::vector<Outage> all = guard.done;
    if (guard.open) all.push_back(*guard.open);
    const Outage* longest = nullptr;
    const auto length = [](const Outage& o) { return (o.resumed >= 0 ? o.resumed : o.first_held) - o.last_used; };
    for (const auto& o : all)
      if (!longest || length(o) > length(*longest)) longest = &o;
    if (longest)
      std::printf("GUARD outages=%zu outage_ms=%.1f guard_ms=%.1f held_statuses=%llu resumed=%d\n", all.size(),
                  static_cast<double>(length(*longest)) * 1e-6,
                  static_cast<double>(longest->first_held - longest->last_used) * 1e-6,
                  static_cast<unsigned long long>(longest->held), longest->resumed >= 0 ? 1 : 0);
    else
      std::printf("GUARD outages=0\n");
  }
  std::printf("RESULT topics_seen=%d listen_s=%.1f\n", seen, listen_s);
  std::fflush(stdout);
  return 0;
}

}  // namespace
}  // namespace airhockey

int main(int argc, char** argv) { return airhockey::run(argc, argv); }
