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
// (plant time: the statuses' header stamps; the safety service steps once per 20 ms), and the same
// seen at the plant, from the commands as they reach the robot's host rather than the safety
// service's word:
//   AT_PLANT outages=<n> outage_ms=.. guard_ms=.. held_commands=.. resumed=..
//     held_speed_rad_s=<largest joint speed of the joint states from 0.5 s into the outage to its end:
//       the resuming command's own stamp or its arrival, the earlier>
// where a command of an episode with a step above the last one came from an action and one that
// repeats the step is a fallback, each timed by the newest joint state's stamp when it arrived
// (the plant's clock, 1 ms); and, while listening, "EPISODE id=<n> running" once per episode when
// its step 50 is seen (so that a test can break something mid-episode).
// With --timeline TOPIC it prints the samples of that topic in each second of the listening,
// binned by the samples' own stamps (the writer's clock, anchored at the first sample's arrival),
// so that a probe starved of the CPU counts a sample that arrived late in the second it was sent:
// a second short of samples is samples lost, not a slow reader (it listens 0.5 s longer for the
// last second's).
//   TIMELINE name=<topic> per_s=<c0,c1,...>
#include <algorithm>
#include <cmath>
#include <limits>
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
  std::int64_t resumed_own = -1; // that period's own stamp, where it has one (a command's)
  std::uint64_t held = 0;
};

// Runs of held periods between periods that used an action, within one episode.
struct Outages {
  std::int64_t last_used = -1;
  std::uint64_t last_episode = 0;
  std::optional<Outage> open;
  std::vector<Outage> done;

  void end_episode() {
    if (open) done.push_back(*open);  // ended with the episode: not resumed
    open.reset();
    last_used = -1;
  }
  // One period of `episode` at `stamp` [ns]: it used an action, or it held. `own_stamp`: the
  // period's own stamp, where it differs from `stamp` (-1: none).
  void on_period(std::uint64_t episode, bool used, std::int64_t stamp, std::int64_t own_stamp = -1) {
    if (episode != last_episode) {
      end_episode();
      last_episode = episode;
    }
    if (used) {
      if (open) {
        open->resumed = stamp;
        open->resumed_own = own_stamp;
        done.push_back(*open);
        open.reset();
      }
      last_used = stamp;
    } else if (last_used >= 0) {  // a hold after actions were used in this episode
      if (!open) open = Outage{last_used, stamp, -1, -1, 0};
      ++open->held;
    }
  }
  // The longest outage, open or closed; nullptr when there was none.
  std::optional<Outage> longest() const {
    std::vector<Outage> all = done;
    if (open) all.push_back(*open);
    std::optional<Outage> best;
    for (const auto& o : all)
      if (!best || length(o) > length(*best)) best = o;
    return best;
  }
  std::size_t count() const { return done.size() + (open ? 1 : 0); }
  static std::int64_t length(const Outage& o) { return (o.resumed >= 0 ? o.resumed : o.first_held) - o.last_used; }
};

// The outages in the safety service's status.
struct Guard {
  Outages outages;
  std::set<std::uint64_t> announced;

  void on_status(const msgs::SafetyStatus& s) {
    if (s.mode() != msgs::SAFETY_EPISODE) {
      outages.end_episode();
      return;
    }
    if (s.step() >= 50 && announced.insert(s.episode_id()).second) {
      std::printf("EPISODE id=%llu running\n", static_cast<unsigned long long>(s.episode_id()));
      std::fflush(stdout);
    }
    outages.on_period(s.episode_id(), s.fallback() == msgs::FALLBACK_NONE, s.header().stamp_ns());
  }
};

// The outages at the plant: the commands as they arrive, in the plant's time (the newest joint
// state's stamp), and the joint speeds meanwhile.
struct PlantGuard {
  Outages outages;
  std::uint64_t episode = 0;
  std::uint32_t step = 0;
  std::int64_t plant_ns = -1;  // the newest joint state's stamp
  struct Speed {
    std::int64_t stamp;
    double speed;
  };
  std::vector<Speed> speeds;  // the largest joint speed of every joint state

  void on_joint_state(const msgs::JointState& m) {
    plant_ns = m.header().stamp_ns();
    double v = 0.0;
    for (double x : m.velocity_rad_s()) v = std::max(v, std::abs(x));
    speeds.push_back({plant_ns, v});
  }
  void on_command(const msgs::JointVelocityCommand& c) {
    if (plant_ns < 0) return;
    if (c.episode_id() != episode) {
      episode = c.episode_id();
      step = 0;
    }
    // Step 0 is the START's before any action (idle's hold, the late guard before the first).
    if (c.step() == 0) return;
    const bool used = c.step() > step;
    step = std::max(step, c.step());
    outages.on_period(c.episode_id(), used, plant_ns, c.header().stamp_ns());
  }
  // The largest joint speed from 0.5 s into `o` to its end (or the last joint state). The end is
  // the resuming command's own stamp (the world state its action answered, plant time) where
  // that is earlier than its arrival: a command delivered after the joint states that followed it
  // (one reader's thread behind another's on a loaded machine) would count the arm moving again
  // as moving in the hold.
  double held_speed(const Outage& o) const {
    const std::int64_t from = o.first_held + 500'000'000;
    std::int64_t to = o.resumed >= 0 ? o.resumed : std::numeric_limits<std::int64_t>::max();
    if (o.resumed_own >= 0) to = std::min(to, o.resumed_own);
    double v = -1.0;
    for (const auto& s : speeds)
      if (s.stamp >= from && s.stamp < to) v = std::max(v, s.speed);
    return v;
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
  po.security_dir = options.dds_security_dir;
  po.security_identity = options.dds_identity;
  po.service_name = options.name.empty() ? "multihost_probe" : options.name;
  dds::Participant participant(po);

  std::mutex mutex;
  std::map<std::string, TopicCount> counts;
  Guard guard;
  PlantGuard plant;
  std::vector<std::shared_ptr<void>> readers;
  std::vector<std::string> names;
  std::vector<std::uint64_t> timeline;
  std::int64_t start_ns = 0;
  std::int64_t timeline_anchor_stamp_ns = -1, timeline_anchor_ns = 0;  // the first timeline sample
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
        const std::int64_t stamp = m.header().stamp_ns();
        if (timeline_anchor_stamp_ns < 0) {
          timeline_anchor_stamp_ns = stamp;
          timeline_anchor_ns = now - start_ns;
        }
        const std::int64_t at = timeline_anchor_ns + (stamp - timeline_anchor_stamp_ns);
        if (at >= 0) {
          const auto second = static_cast<std::size_t>(at / 1'000'000'000);
          if (timeline.size() <= second) timeline.resize(second + 1, 0);
          ++timeline[second];
        }
      }
      if constexpr (std::is_same_v<Msg, msgs::SafetyStatus>) {
        if (guard_mode) guard.on_status(m);
      }
      if constexpr (std::is_same_v<Msg, msgs::JointState>) {
        if (guard_mode) plant.on_joint_state(m);
      }
      if constexpr (std::is_same_v<Msg, msgs::JointVelocityCommand>) {
        if (guard_mode) plant.on_command(m);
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
  // The timeline's last second: samples sent in it may still be on their way (or waiting for
  // this process to be scheduled); half a second more for them, later seconds are cut off below.
  if (!timeline_topic.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(500));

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
    const auto print = [](const char* tag, const Outages& outages, const char* held_name, double held_speed) {
      const auto longest = outages.longest();
      if (!longest) {
        std::printf("%s outages=0\n", tag);
        return;
      }
      std::printf("%s outages=%zu outage_ms=%.1f guard_ms=%.1f %s=%llu resumed=%d", tag, outages.count(),
                  static_cast<double>(Outages::length(*longest)) * 1e-6,
                  static_cast<double>(longest->first_held - longest->last_used) * 1e-6, held_name,
                  static_cast<unsigned long long>(longest->held), longest->resumed >= 0 ? 1 : 0);
      if (held_speed > -2.0) std::printf(" held_speed_rad_s=%.6f", held_speed);
      std::printf("\n");
    };
    print("GUARD", guard.outages, "held_statuses", -3.0);
    const auto plant_longest = plant.outages.longest();
    print("AT_PLANT", plant.outages, "held_commands", plant_longest ? plant.held_speed(*plant_longest) : -1.0);
  }
  std::printf("RESULT topics_seen=%d listen_s=%.1f\n", seen, listen_s);
  std::fflush(stdout);
  return 0;
}

}  // namespace
}  // namespace airhockey

int main(int argc, char** argv) { return airhockey::run(argc, argv); }
