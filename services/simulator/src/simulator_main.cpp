// airhockey-simulator: the stand-in for the lab's hardware. A thin DDS shell around
// physics::Simulation (MuJoCo iiwa, table, puck, driver, camera, PA10) driven by the Runner
// (sim_runner.hpp: clock modes, command checks, what is published when).
//
//   airhockey-simulator --config configs/sim/service.yaml [--profile nominal|real_world|large_gap]
//                       [--clock real_time|scaled|lock_step] [--time-scale X] [common options]
//
// Publishes joint states (1 kHz of simulated time), camera frames (camera rate), the PA10 state
// (latched, on change and every 50 ms) and the ground truth (every control period, with the
// referee event), all stamped with the simulation clock. Subscribes to the joint velocity command,
// the PA10 command, the episode control (START clears the referee) and the reset status (the lab's
// operator: a reset sequencer waiting for the operator gets its puck put back, sim_events.hpp). Every received message is
// validated by the DDS layer and checked again by the Runner; rejections are counted and shown in
// the heartbeat (DEGRADED while any were rejected).
#include <unistd.h>

#include <cstdio>
#include <thread>

#include "dds/service.hpp"
#include "dds/stream_watch.hpp"
#include "runtime/time.hpp"
#include "sim_messages.hpp"

namespace airhockey::simulator {
namespace {

std::string cli_profile;
std::string cli_clock;
double cli_time_scale = 0.0;
std::int64_t cli_deaf_commands_after = -1;  // fault injection (tests): Reader::stop_accepting_after

/// The Runner's products onto DDS (physics thread only; each writer has one user).
class DdsOutputs : public Outputs {
 public:
  explicit DdsOutputs(dds::Participant& p)
      : joint_(p.create_writer(dds::topics::kJointState)),
        truth_(p.create_writer(dds::topics::kGroundTruth)),
        pa10_(p.create_writer(dds::topics::kPa10State)) {}
  void joint_state(const physics::JointStateSample& s) override {
    to_msg(s, joint_msg_);
    joint_->write(joint_msg_);
  }
  void ground_truth(const GroundTruthSample& s) override {
    to_msg(s, truth_msg_);
    truth_->write(truth_msg_);
  }
  void pa10_state(const Pa10Sample& s) override {
    to_msg(s, pa10_msg_);
    pa10_->write(pa10_msg_);
  }

 private:
  std::unique_ptr<dds::Writer<msgs::JointState>> joint_;
  std::unique_ptr<dds::Writer<msgs::GroundTruth>> truth_;
  std::unique_ptr<dds::Writer<msgs::Pa10State>> pa10_;
  msgs::JointState joint_msg_;
  msgs::GroundTruth truth_msg_;
  msgs::Pa10State pa10_msg_;
};

int run(dds::ServiceContext& ctx, const SimulatorServiceConfig& file_config) {
  SimulatorServiceConfig cfg = file_config;
  if (!cli_profile.empty()) cfg.profile = cli_profile;
  if (!cli_clock.empty()) cfg.clock.mode = cli_clock;
  if (cli_time_scale > 0.0) cfg.clock.time_scale = cli_time_scale;
  RunnerConfig runner_config;
  physics::SimulationConfig sim_config;
  try {
    runner_config = make_runner_config(cfg);
    if (runner_config.mode == ClockMode::kRealTime && cfg.clock.time_scale != 1.0)
      throw std::invalid_argument("--time-scale applies to the scaled clock only");
    sim_config = load_simulation_config(cfg);
  } catch (const std::exception& e) {
    spdlog::critical("configuration error: {}", e.what());
    return 2;
  }
  physics::Simulation sim(sim_config);
  sim.reset(cfg.initial_puck[0], cfg.initial_puck[1]);

  DdsOutputs outputs(ctx.participant);
  CameraJobQueue camera_jobs(static_cast<std::size_t>(cfg.camera.queue_depth));
  Runner runner(sim, runner_config, outputs, cfg.camera.enabled ? &camera_jobs : nullptr, sim.camera_timing());
  // Frames are rendered and written on their own thread: a tick never waits for them in real time.
  std::unique_ptr<dds::Writer<msgs::CameraFrame>> frame_writer;
  std::unique_ptr<CameraPublisher> camera;
  msgs::CameraFrame frame_msg;
  if (cfg.camera.enabled) {
    frame_writer = ctx.participant.create_writer(dds::topics::kCameraFrame);
    camera = std::make_unique<CameraPublisher>(sim.camera_config(), camera_jobs,
                                               [&](camera_model::CameraFrame& frame) {
                                                 frame_to_msg(frame, cfg.camera.camera_id, frame_msg);
                                                 frame_writer->write(frame_msg);
                                                 frame_from_msg(frame_msg, frame);
                                               });
  }

  auto command_reader = ctx.participant.create_reader(dds::topics::kJointVelocityCommand,
      [&](const msgs::JointVelocityCommand& m) {
        runner.post_joint_velocity(m.velocity_rad_s(), m.header().stamp_ns(), m.period_s());
      });
  if (cli_deaf_commands_after >= 0) {
    spdlog::warn("fault injection: the command reader goes deaf after {} commands", cli_deaf_commands_after);
    command_reader->stop_accepting_after(cli_deaf_commands_after);
  }
  // A command stream that stops while the safety service goes on writing it (seen once in
  // lock-step): found within command_watchdog.stall_after_s, the reader re-created.
  dds::WriterCounts writer_counts(ctx.participant);
  dds::StreamWatch<msgs::JointVelocityCommand> command_watch(*command_reader, writer_counts,
                                                             dds::topics::kJointVelocityCommand.name,
                                                             cfg.command_watchdog);
  auto pa10_reader = ctx.participant.create_reader(dds::topics::kPa10Command,
      [&](const msgs::Pa10Command& m) { runner.post_pa10(from_msg(m)); });
  auto episode_reader = ctx.participant.create_reader(dds::topics::kEpisodeControl,
      [&](const msgs::EpisodeControl& m) {
        if (m.command() == msgs::EPISODE_START) runner.post_episode_start(m.episode_id());
      });
  auto reset_reader = ctx.participant.create_reader(dds::topics::kResetStatus,
      [&](const msgs::ResetStatus& m) { runner.post_operator_request(m.waiting_for_operator()); });
  // Lock-step vision pacing (clock.lock_step_vision_lag_s): the detections of this camera's frames.
  std::unique_ptr<dds::Reader<msgs::PuckDetection>> detection_reader;
  if (cfg.camera.enabled && runner_config.mode == ClockMode::kLockStep && runner_config.vision_lag_ns > 0)
    detection_reader = ctx.participant.create_reader(dds::topics::kPuckDetection,
        [&](const msgs::PuckDetection& m) {
          if (m.camera_id().to_string() == cfg.camera.camera_id) runner.post_detection(m.header().stamp_ns());
        });

  spdlog::info("simulator: profile {}, clock {} (time scale {:.3g}), camera {}, puck at ({:.3f}, {:.3f}), config {}",
               cfg.profile, to_string(runner_config.mode), runner_config.time_scale,
               cfg.camera.enabled ? cfg.camera.camera_id : std::string("off"), cfg.initial_puck[0],
               cfg.initial_puck[1], resolve_config_dir(cfg));

  std::atomic<bool> camera_done{false};
  std::thread camera_thread;
  if (camera) camera_thread = std::thread([&] { camera->run(camera_done, runner.stats().sim_time_ns); });
  std::thread physics_thread([&] {
    try {
      runner.run();
    } catch (const std::exception& e) {
      spdlog::critical("physics thread failed: {}", e.what());
      ctx.shutdown.request();
    }
  });

  const RunnerStats& st = runner.stats();
  std::int64_t last_wall = runtime::monotonic_ns(), last_sim = st.sim_time_ns.load();
  std::int64_t next_report = last_wall + runtime::s_to_ns(cfg.report_period_s);
  TimingReport timing;
  std::uint64_t last_accepted = 0, last_timeouts = 0, reported_recovered = 0;
  std::int64_t next_status = runtime::monotonic_ns() + runtime::kNsPerSecond;
  while (!ctx.shutdown.wait_for(std::chrono::milliseconds(100))) {
    // The command stream's watchdog every 0.1 s; the heartbeat and the log every second.
    const std::int64_t now = runtime::monotonic_ns();
    const auto verdict = command_watch.check(now);
    if (verdict == health::StreamWatchdog::Verdict::kRecover)
      spdlog::warn("joint velocity commands: none for {:.1f} s while their writer wrote {} more: the command reader "
                   "is re-created (stall {}, recovery {})",
                   static_cast<double>(now - std::max<std::int64_t>(command_reader->last_sample_ns(), 0)) * 1e-9,
                   command_watch.last_samples_ahead(), command_watch.watchdog().stalls(),
                   command_watch.watchdog().recoveries());
    else if (verdict == health::StreamWatchdog::Verdict::kOk && command_watch.watchdog().recovered() > reported_recovered) {
      reported_recovered = command_watch.watchdog().recovered();
      spdlog::info("joint velocity commands arrive again after the stall ({} stalls, longest {:.1f} s)",
                   command_watch.watchdog().stalls(), command_watch.watchdog().longest_stall_s());
    }
    if (now < next_status) continue;
    next_status = now + runtime::kNsPerSecond;
    const std::int64_t wall = runtime::monotonic_ns(), simt = st.sim_time_ns.load();
    const double scale = static_cast<double>(simt - last_sim) / static_cast<double>(std::max<std::int64_t>(wall - last_wall, 1));
    last_wall = wall;
    last_sim = simt;
    const TimingReport t = runner.take_timing();
    if (t.samples > 0) timing = t;
    const std::uint64_t dds_rejected = command_reader->counters().rejected + pa10_reader->counters().rejected +
                                       episode_reader->counters().rejected + reset_reader->counters().rejected +
                                       (detection_reader ? detection_reader->counters().rejected.load() : 0);
    const std::uint64_t rejected = st.rejected() + dds_rejected + sim.driver_status().commands_rejected;
    char detail[448];
    std::snprintf(detail, sizeof(detail),
                  "%s %s t=%.2fs x%.2f cmd %llu ok %llu rej (dds %llu per %llu fut %llu stale %llu) dup %llu/%llu "
                  "to %llu pa10 %llu/%llu frm %llu drop %llu T p50/p99/max %.0f/%.0f/%.0f us miss %llu drv %s age %.0f ms tmo %llu vis %llu/%llu %.0f ms"
                  " cmd stalls %llu%s",
                  to_string(runner_config.mode), cfg.profile.c_str(), runtime::ns_to_s(simt), scale,
                  static_cast<unsigned long long>(st.commands_accepted.load()),
                  static_cast<unsigned long long>(rejected), static_cast<unsigned long long>(dds_rejected),
                  static_cast<unsigned long long>(st.rejected_period.load()),
                  static_cast<unsigned long long>(st.rejected_future.load()),
                  static_cast<unsigned long long>(st.rejected_stale.load() + sim.driver_status().commands_rejected),
                  static_cast<unsigned long long>(st.lock_step_duplicates.load()),
                  static_cast<unsigned long long>(st.lock_step_late.load()),
                  static_cast<unsigned long long>(st.lock_step_timeouts.load()),
                  static_cast<unsigned long long>(st.pa10_accepted.load()),
                  static_cast<unsigned long long>(st.pa10_refused.load()),
                  static_cast<unsigned long long>(camera ? camera->published() : 0),
                  static_cast<unsigned long long>(camera_jobs.dropped()),
                  timing.median_us, timing.p99_us, timing.max_us,
                  static_cast<unsigned long long>(st.deadline_misses.load()),
                  robot_driver::to_string(sim.driver_status().mode),
                  sim.driver_status().last_command_stamp_ns < 0
                      ? -1.0
                      : static_cast<double>(simt - sim.driver_status().last_command_stamp_ns) * 1e-6,
                  static_cast<unsigned long long>(sim.driver_status().command_timeouts),
                  static_cast<unsigned long long>(st.vision_waits.load()),
                  static_cast<unsigned long long>(st.vision_wait_timeouts.load()),
                  static_cast<double>(st.vision_wait_ns.load()) * 1e-6,
                  static_cast<unsigned long long>(command_watch.watchdog().stalls()),
                  command_watch.watchdog().stalled() ? " STALLED" : "");
    // Commands that keep coming but too late for the driver (it stops the arm: "drv stopping|stopped",
    // their age at "age") are a degraded robot, as rejected ones are: a controller that lags its
    // joint states, a loaded machine, a clock that is not the simulator's.
    const std::uint64_t accepted = st.commands_accepted.load(), timeouts = sim.driver_status().command_timeouts;
    const bool late_commands = accepted > last_accepted && timeouts > last_timeouts;
    last_accepted = accepted;
    last_timeouts = timeouts;
    ctx.heartbeat.set_state(rejected || late_commands || command_watch.watchdog().stalled() ? msgs::SERVICE_DEGRADED
                                                                                           : msgs::SERVICE_RUNNING,
                            detail);
    if (wall >= next_report) {
      next_report = wall + runtime::s_to_ns(cfg.report_period_s);
      spdlog::info("{} | resyncs {} | wake lag max {:.0f} us | operator placements {} | goal returns {}", detail,
                   st.resyncs.load(), timing.max_wake_lag_us, st.operator_placements.load(), st.goal_returns.load());
    }
  }
  runner.stop();
  camera_jobs.close();  // a lock-step physics thread may wait for room
  physics_thread.join();
  camera_done = true;
  if (camera_thread.joinable()) camera_thread.join();
  spdlog::info("simulator stopped at t={:.3f}s after {} ticks", runtime::ns_to_s(st.sim_time_ns.load()),
               st.ticks.load());
  const TimingReport total = runner.total_timing();
  if (total.samples > 0)
    spdlog::info("joint-state period over the run: {} periods, median {:.1f} us, p99 {:.1f} us, max {:.1f} us; "
                 "deadline misses {}, resyncs {}, max wake-up lag {:.1f} us, frames published {} dropped {}",
                 total.samples, total.median_us, total.p99_us, total.max_us, st.deadline_misses.load(),
                 st.resyncs.load(), total.max_wake_lag_us, camera ? camera->published() : 0, camera_jobs.dropped());
  return 0;
}

}  // namespace
}  // namespace airhockey::simulator

int main(int argc, char** argv) {
  using namespace airhockey::simulator;
  return airhockey::dds::run_service<SimulatorServiceConfig>(
      "simulator", argc, argv, run,
      [](CLI::App& app) {
        app.add_option("--profile", cli_profile, "simulation profile (overrides the config): nominal | real_world | large_gap");
        app.add_option("--clock", cli_clock, "clock mode (overrides the config): real_time | scaled | lock_step")
            ->check(CLI::IsMember({"real_time", "scaled", "lock_step"}));
        app.add_option("--time-scale", cli_time_scale, "simulated seconds per wall second (scaled clock)")
            ->check(CLI::Range(0.01, 1000.0));
        app.add_option("--test-deaf-commands-after", cli_deaf_commands_after,
                       "fault injection for tests: after N commands the command reader discards everything until "
                       "its watchdog re-creates it")
            ->check(CLI::Range(std::int64_t{0}, std::int64_t{1} << 40));
      },
      /*config_required=*/false);
}
