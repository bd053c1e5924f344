// airhockey-sim-probe: a DDS client of the simulator service, for its integration tests and for
// measuring it by hand.
//
//   airhockey-sim-probe --mode listen   --domain N [--duration-s 3] [--camera-rate-hz 120]
//   airhockey-sim-probe --mode lockstep --domain N [--commands 50] [--joint 0] [--velocity 0.3]
//                       [--quiet-ms 30] [--bad-commands]
//
// listen: receives joint states, camera frames, ground truth and PA10 states for duration-s
// (from the first joint state) and prints one line
//   RESULT js_count=.. js_rate_hz=.. js_lost=.. js_step_min_ms=.. js_step_max_ms=.. time_scale=..
//          js_period_median_us=.. js_period_p99_us=.. js_period_max_us=.. frames=.. frame_rate_hz=..
//          frame_width=.. frame_height=.. frame_bytes=.. frame_bad=.. gt_count=.. gt_rate_hz=..
//          gt_bad=.. pa10=.. js_sent_rate_hz=.. js_lost_on_time=.. js_lost_late=.. js_late_max_ms=..
// (rates per wall second; js_sent_rate_hz: joint states the simulator wrote (sequence numbers
// spanned) per wall second, lost ones included; js_lost_late: lost ones next to a sample that
// arrived more than 10 ms later than the stream's quickest (arrival minus stamp), i.e. while this
// reader was descheduled, its backlog overflowing the writer's shared-memory segment (camera
// frames fill 8 MiB in about 70 ms); js_lost_on_time: lost ones with no such lateness (best
// effort drops a single one now and then); js_late_max_ms: the largest lateness; js_step: spacing of consecutive joint-state stamps; time_scale:
// simulated seconds per wall second; js_period: wall spacing of arrivals; frame_bad: frames of
// the wrong size or encoding, or whose stamps are not whole camera periods apart; gt_bad: ground
// truths not whole control periods apart).
// lockstep: for a simulator in lock-step mode that holds without commands: checks that the clock
// holds, then sends `commands` joint velocity commands (joint `joint` at `velocity`, the others
// 0), each stamped with the newest joint-state stamp T, and checks that each one brings exactly
// the joint states T+1 ms .. T+20 ms and the ground truth T+20 ms, and nothing more within
// quiet-ms. With --bad-commands it first sends a command stamped 10 s ahead and one with a
// period of 0.01 s, which must not move the clock. Prints
//   RESULT commands=.. exact=.. missing=.. extra=.. held=0|1 bad_held=0|1 dq=.. dq_other_max=.. gt_exact=..
// Exit code 0 when the run completed (the numbers say whether it was right).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "dds/service.hpp"
#include "runtime/time.hpp"

namespace airhockey {
namespace {

struct ProbeConfig {
  std::optional<int> domain_id;
};
void read_config(config::Node& n, ProbeConfig& c) { n.optional("domain_id", c.domain_id); }

std::string mode = "listen";
double duration_s = 3.0;
double camera_rate_hz = 120.0;
int commands = 50;
int joint = 0;
double velocity = 0.3;
int quiet_ms = 30;
bool bad_commands = false;

constexpr std::int64_t kMs = 1'000'000;

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::min<double>(std::ceil(q * static_cast<double>(v.size())) - 1, static_cast<double>(v.size() - 1)));
  return v[std::max<std::size_t>(i, 0)];
}

int listen(dds::ServiceContext& ctx) {
  struct Js { std::int64_t arrival, stamp; std::uint64_t seq; };
  std::mutex mutex;
  std::vector<Js> js;
  js.reserve(200000);
  std::vector<std::int64_t> frame_stamps, frame_arrivals, gt_stamps, gt_arrivals;
  std::uint32_t width = 0, height = 0;
  std::size_t bytes = 0;
  std::uint64_t frame_bad = 0, pa10 = 0;
  bool started = false;
  std::int64_t start = 0;
  const std::int64_t span = runtime::s_to_ns(duration_s);
  const auto in_window = [&](std::int64_t now) { return started && now - start <= span; };
  auto js_reader = ctx.participant.create_reader(dds::topics::kJointState, [&](const msgs::JointState& m) {
    const std::int64_t now = runtime::monotonic_ns();
    std::lock_guard<std::mutex> lock(mutex);
    if (!started) {
      started = true;
      start = now;
    }
    if (in_window(now)) js.push_back({now, m.header().stamp_ns(), m.header().seq()});
  });
  auto frame_reader = ctx.participant.create_reader(dds::topics::kCameraFrame, [&](const msgs::CameraFrame& m) {
    const std::int64_t now = runtime::monotonic_ns();
    std::lock_guard<std::mutex> lock(mutex);
    if (!in_window(now)) return;
    width = m.width();
    height = m.height();
    bytes = m.data().size();
    if (m.encoding() != "bgr8" || m.step_bytes() != 3 * m.width() || bytes != std::size_t{3} * m.width() * m.height())
      ++frame_bad;
    frame_stamps.push_back(m.header().stamp_ns());
    frame_arrivals.push_back(now);
  });
  auto gt_reader = ctx.participant.create_reader(dds::topics::kGroundTruth, [&](const msgs::GroundTruth& m) {
    const std::int64_t now = runtime::monotonic_ns();
    std::lock_guard<std::mutex> lock(mutex);
    if (!in_window(now)) return;
    gt_stamps.push_back(m.header().stamp_ns());
    gt_arrivals.push_back(now);
  });
  auto pa10_reader = ctx.participant.create_reader(dds::topics::kPa10State, [&](const msgs::Pa10State&) {
    std::lock_guard<std::mutex> lock(mutex);
    ++pa10;
  });
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "listening");
  const std::int64_t give_up = runtime::monotonic_ns() + runtime::s_to_ns(duration_s + 20.0);
  while (!ctx.shutdown.wait_for(std::chrono::milliseconds(20))) {
    std::lock_guard<std::mutex> lock(mutex);
    const std::int64_t now = runtime::monotonic_ns();
    if ((started && now - start > span + 100 * kMs) || now > give_up) break;
  }
  std::lock_guard<std::mutex> lock(mutex);
  const auto rate = [](const std::vector<std::int64_t>& arrivals) {
    return arrivals.size() > 1 ? static_cast<double>(arrivals.size() - 1) / runtime::ns_to_s(arrivals.back() - arrivals.front()) : 0.0;
  };
  double js_rate = 0.0, step_min = 0.0, step_max = 0.0, scale = 0.0;
  std::uint64_t lost = 0;
  std::vector<double> periods;
  if (js.size() > 1) {
    js_rate = static_cast<double>(js.size() - 1) / runtime::ns_to_s(js.back().arrival - js.front().arrival);
    scale = static_cast<double>(js.back().stamp - js.front().stamp) / static_cast<double>(js.back().arrival - js.front().arrival);
    lost = js.back().seq - js.front().seq + 1 - js.size();
    step_min = 1e300;
    for (std::size_t i = 1; i < js.size(); ++i) {
      const double step = static_cast<double>(js[i].stamp - js[i - 1].stamp) * 1e-6;
      step_min = std::min(step_min, step);
      step_max = std::max(step_max, step);
      periods.push_back(static_cast<double>(js[i].arrival - js[i - 1].arrival) * 1e-3);
    }
  }
  // Lost joint states split by whether this reader was late around them (see the header).
  double sent_rate = 0.0, late_max_ms = 0.0;
  std::uint64_t lost_on_time = 0, lost_late = 0;
  if (js.size() > 1) {
    sent_rate = static_cast<double>(js.back().seq - js.front().seq) / runtime::ns_to_s(js.back().arrival - js.front().arrival);
    std::int64_t quickest = js.front().arrival - js.front().stamp;
    for (const auto& j : js) quickest = std::min(quickest, j.arrival - j.stamp);
    const auto lateness = [&](const Js& j) { return j.arrival - j.stamp - quickest; };
    for (const auto& j : js) late_max_ms = std::max(late_max_ms, static_cast<double>(lateness(j)) * 1e-6);
    for (std::size_t i = 1; i < js.size(); ++i) {
      const std::uint64_t gap = js[i].seq - js[i - 1].seq - 1;
      if (gap == 0) continue;
      if (std::max(lateness(js[i - 1]), lateness(js[i])) > 10 * kMs) lost_late += gap;
      else lost_on_time += gap;
    }
  }
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / camera_rate_hz));
  for (std::size_t i = 1; i < frame_stamps.size(); ++i) {
    const std::int64_t d = frame_stamps[i] - frame_stamps[i - 1];
    if (d <= 0 || d % period_ns != 0) ++frame_bad;
  }
  std::uint64_t gt_bad = 0;
  for (std::size_t i = 1; i < gt_stamps.size(); ++i) {
    const std::int64_t d = gt_stamps[i] - gt_stamps[i - 1];
    if (d <= 0 || d % (20 * kMs) != 0) ++gt_bad;
  }
  std::printf("RESULT js_count=%zu js_rate_hz=%.1f js_lost=%llu js_step_min_ms=%.3f js_step_max_ms=%.3f time_scale=%.4f "
              "js_period_median_us=%.1f js_period_p99_us=%.1f js_period_max_us=%.1f frames=%zu frame_rate_hz=%.1f "
              "frame_width=%u frame_height=%u frame_bytes=%zu frame_bad=%llu gt_count=%zu gt_rate_hz=%.1f gt_bad=%llu pa10=%llu "
              "js_sent_rate_hz=%.1f js_lost_on_time=%llu js_lost_late=%llu js_late_max_ms=%.1f\n",
              js.size(), js_rate, static_cast<unsigned long long>(lost), step_min, step_max, scale,
              quantile(periods, 0.5), quantile(periods, 0.99), periods.empty() ? 0.0 : *std::max_element(periods.begin(), periods.end()),
              frame_stamps.size(), rate(frame_arrivals), width, height, bytes, static_cast<unsigned long long>(frame_bad),
              gt_stamps.size(), rate(gt_arrivals), static_cast<unsigned long long>(gt_bad), static_cast<unsigned long long>(pa10),
              sent_rate, static_cast<unsigned long long>(lost_on_time), static_cast<unsigned long long>(lost_late), late_max_ms);
  std::fflush(stdout);
  return 0;
}

int lockstep(dds::ServiceContext& ctx) {
  std::mutex mutex;
  std::set<std::int64_t> stamps;
  std::map<std::int64_t, std::array<double, 7>> truth;  // ground truth q by stamp
  auto js_reader = ctx.participant.create_reader(dds::topics::kJointState, [&](const msgs::JointState& m) {
    std::lock_guard<std::mutex> lock(mutex);
    stamps.insert(m.header().stamp_ns());
  });
  auto gt_reader = ctx.participant.create_reader(dds::topics::kGroundTruth, [&](const msgs::GroundTruth& m) {
    std::lock_guard<std::mutex> lock(mutex);
    truth[m.header().stamp_ns()] = m.position_rad();
  });
  auto writer = ctx.participant.create_writer(dds::topics::kJointVelocityCommand);
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "lock-step probe");
  const auto newest = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return stamps.empty() ? std::int64_t{-1} : *stamps.rbegin();
  };
  const auto wait_until = [&](const std::function<bool()>& done, double timeout_s) {
    const std::int64_t end = runtime::monotonic_ns() + runtime::s_to_ns(timeout_s);
    while (runtime::monotonic_ns() < end && !ctx.shutdown.requested()) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (done()) return true;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    std::lock_guard<std::mutex> lock(mutex);
    return done();
  };
  if (!writer->wait_for_readers(1, std::chrono::seconds(20)) || !wait_until([&] { return !stamps.empty(); }, 20.0)) {
    std::fprintf(stderr, "no simulator on this domain\n");
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the reader matches back
  std::int64_t t = newest();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const bool held = newest() == t;

  msgs::JointVelocityCommand cmd;
  cmd.period_s(0.02);
  const auto send = [&](std::int64_t stamp, const std::array<double, 7>& v, double period) {
    cmd.header().stamp_ns(stamp);
    cmd.velocity_rad_s(v);
    cmd.period_s(period);
    cmd.step(cmd.step() + 1);
    writer->write(cmd);
  };
  bool bad_held = true;
  if (bad_commands) {
    send(t + 10'000 * kMs, {}, 0.02);  // another clock
    send(t, {}, 0.01);                 // another period
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    bad_held = newest() == t;
  }
  if (!wait_until([&] { return truth.count(t) > 0; }, 5.0)) {
    std::fprintf(stderr, "no ground truth at %lld\n", static_cast<long long>(t));
    return 1;
  }
  std::array<double, 7> q_start;
  {
    std::lock_guard<std::mutex> lock(mutex);
    q_start = truth[t];
  }
  std::array<double, 7> v{};
  v[static_cast<std::size_t>(joint)] = velocity;
  int exact = 0, gt_exact = 0;
  std::uint64_t missing = 0, extra = 0;
  for (int i = 0; i < commands && !ctx.shutdown.requested(); ++i) {
    send(t, v, 0.02);
    const std::int64_t end = t + 20 * kMs;
    wait_until([&] { return !stamps.empty() && *stamps.rbegin() >= end && truth.count(end) > 0; }, 5.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(quiet_ms));
    std::lock_guard<std::mutex> lock(mutex);
    std::uint64_t found = 0, beyond = 0;
    for (auto it = stamps.upper_bound(t); it != stamps.end(); ++it) {
      if (*it > end) ++beyond;
      else if ((*it - t) % kMs == 0) ++found;
      else ++beyond;  // not on the 1 ms grid
    }
    missing += 20 - std::min<std::uint64_t>(found, 20);
    extra += beyond;
    if (found == 20 && beyond == 0) ++exact;
    if (truth.count(end) && truth.upper_bound(end) == truth.end()) ++gt_exact;
    t = end;
  }
  std::array<double, 7> q_end;
  {
    std::lock_guard<std::mutex> lock(mutex);
    q_end = truth.count(t) ? truth[t] : q_start;
  }
  double dq_other = 0.0;
  for (std::size_t j = 0; j < 7; ++j)
    if (j != static_cast<std::size_t>(joint)) dq_other = std::max(dq_other, std::abs(q_end[j] - q_start[j]));
  std::printf("RESULT commands=%d exact=%d missing=%llu extra=%llu held=%d bad_held=%d dq=%.5f dq_other_max=%.5f gt_exact=%d\n",
              commands, exact, static_cast<unsigned long long>(missing), static_cast<unsigned long long>(extra), held ? 1 : 0,
              bad_held ? 1 : 0, q_end[static_cast<std::size_t>(joint)] - q_start[static_cast<std::size_t>(joint)], dq_other,
              gt_exact);
  std::fflush(stdout);
  writer->wait_for_acknowledgments(std::chrono::seconds(2));
  return 0;
}

}  // namespace
}  // namespace airhockey

int main(int argc, char** argv) {
  using namespace airhockey;
  return airhockey::dds::run_service<ProbeConfig>(
      "sim_probe", argc, argv,
      [](airhockey::dds::ServiceContext& ctx, const ProbeConfig&) { return mode == "listen" ? listen(ctx) : lockstep(ctx); },
      [](CLI::App& app) {
        app.add_option("--mode", mode, "listen | lockstep")->check(CLI::IsMember({"listen", "lockstep"}));
        app.add_option("--duration-s", duration_s, "listen: measuring window (wall) [s]")->check(CLI::Range(0.1, 3600.0));
        app.add_option("--camera-rate-hz", camera_rate_hz, "listen: the camera's configured rate")->check(CLI::Range(1.0, 1000.0));
        app.add_option("--commands", commands, "lockstep: commands to send")->check(CLI::Range(1, 100000));
        app.add_option("--joint", joint, "lockstep: the joint to move")->check(CLI::Range(0, 6));
        app.add_option("--velocity", velocity, "lockstep: its commanded velocity [rad/s]")->check(CLI::Range(-1.5, 1.5));
        app.add_option("--quiet-ms", quiet_ms, "lockstep: wait after each period for anything extra [ms]")->check(CLI::Range(0, 10000));
        app.add_flag("--bad-commands", bad_commands, "lockstep: first send commands that must be rejected");
      },
      /*config_required=*/false);
}
