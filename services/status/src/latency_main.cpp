// airhockey-latency (also `airhockey latency`): the camera pipeline's latency, stage by stage, as
// seen from one more process on the domain (health/pipeline_latency.hpp has the stages and how the
// clock owner's stamps are mapped to this process's clock).
//
//   airhockey latency [--domain N] [--duration-s 30] [--warmup-s 2] [--report-s 5] [--no-frames]
//                     [--camera-id sim_camera]
//
// It prints the table every --report-s over the samples so far, and once more at the end (exit
// code 0; 3 if no world state was timed). --no-frames leaves the camera-frame topic alone (it
// costs the camera one more 0.9 MB copy per frame); the frame stages are then empty.
#include <iostream>
#include <mutex>

#include "dds/service.hpp"
#include "health/pipeline_latency.hpp"
#include "runtime/time.hpp"

namespace airhockey::latency {

struct LatencyConfig {
  std::optional<int> domain_id;
};

void read_config(config::Node& n, LatencyConfig& c) { n.optional("domain_id", c.domain_id, config::Range{0, 232}); }

double duration_s = 30.0, warmup_s = 2.0, report_s = 5.0;
bool no_frames = false;
std::string camera_id = "sim_camera";

int run(dds::ServiceContext& ctx, const LatencyConfig&) {
  std::mutex mutex;
  health::PipelineLatency lat;
  auto joints = ctx.participant.create_reader(dds::topics::kJointState, [&](const msgs::JointState& m) {
    const std::int64_t now = runtime::monotonic_ns();
    std::lock_guard<std::mutex> lock(mutex);
    lat.on_joint_state(m.header().stamp_ns(), now);
  });
  std::unique_ptr<dds::Reader<msgs::CameraFrame>> frames;
  if (!no_frames)
    frames = ctx.participant.create_reader(dds::topics::kCameraFrame, [&](const msgs::CameraFrame& m) {
      const std::int64_t now = runtime::monotonic_ns();
      if (m.camera_id() != camera_id) return;
      std::lock_guard<std::mutex> lock(mutex);
      lat.on_frame(m.header().stamp_ns(), m.exposure_start_ns() + m.exposure_duration_ns(), now);
    });
  auto detections = ctx.participant.create_reader(dds::topics::kPuckDetection, [&](const msgs::PuckDetection& m) {
    const std::int64_t now = runtime::monotonic_ns();
    if (m.camera_id() != camera_id || !m.detected()) return;
    std::lock_guard<std::mutex> lock(mutex);
    lat.on_detection(m.header().stamp_ns(), m.processing_ns(), now);
  });
  auto pucks = ctx.participant.create_reader(dds::topics::kPuckState, [&](const msgs::PuckState& m) {
    const std::int64_t now = runtime::monotonic_ns();
    std::lock_guard<std::mutex> lock(mutex);
    lat.on_puck_state(m.last_measurement_ns(), now);
  });
  auto worlds = ctx.participant.create_reader(dds::topics::kWorldState, [&](const msgs::WorldState& m) {
    const std::int64_t now = runtime::monotonic_ns();
    std::lock_guard<std::mutex> lock(mutex);
    lat.on_world_state(m.header().stamp_ns(), m.puck_measurement_ns(), now);
  });
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "latency probe");

  const auto ms = [](double s) { return std::chrono::milliseconds(static_cast<int>(s * 1000)); };
  if (ctx.shutdown.wait_for(ms(warmup_s))) return 130;
  {
    std::lock_guard<std::mutex> lock(mutex);
    lat.clear_samples();
  }
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + ms(duration_s);
  bool stopped = false;
  while (!stopped && std::chrono::steady_clock::now() < end) {
    const auto wait = std::min<std::chrono::steady_clock::duration>(ms(report_s), end - std::chrono::steady_clock::now());
    stopped = ctx.shutdown.wait_for(std::chrono::duration_cast<std::chrono::milliseconds>(wait));
    if (!stopped && std::chrono::steady_clock::now() < end) {
      std::lock_guard<std::mutex> lock(mutex);
      std::cout << lat.format() << "\n" << std::flush;
    }
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::lock_guard<std::mutex> lock(mutex);
  std::cout << "pipeline latency over " << elapsed << " s (domain " << ctx.domain_id
            << (lat.clock_mapped() ? "" : ", no joint states: no clock mapping") << "):\n"
            << lat.format() << std::flush;
  return lat.summary(health::PipelineLatency::kExposureToWorldState).count > 0 ? 0 : 3;
}

}  // namespace airhockey::latency

int main(int argc, char** argv) {
  using namespace airhockey::latency;
  return airhockey::dds::run_service<LatencyConfig>(
      "latency", argc, argv, run,
      [](CLI::App& app) {
        app.add_option("--duration-s", duration_s, "how long to measure after the warm-up")->check(CLI::Range(0.5, 86400.0));
        app.add_option("--warmup-s", warmup_s, "samples of the first seconds are dropped")->check(CLI::Range(0.0, 600.0));
        app.add_option("--report-s", report_s, "print the table this often")->check(CLI::Range(0.5, 3600.0));
        app.add_flag("--no-frames", no_frames, "do not subscribe to the camera frames");
        app.add_option("--camera-id", camera_id, "the camera whose frames and detections are timed");
      },
      /*config_required=*/false);
}
