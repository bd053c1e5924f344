// airhockey-estimator: puck detections + joint states -> puck state and world state.
//
//   airhockey-estimator --config configs/estimator/estimator.yaml [common service options]
//
// Subscribes to the puck detections (of camera_id), the joint states, the agent's actions (the
// previous action of the observation) and the episode control (START: new episode id, the next
// world state is its step 1, previous action zero). Every sample was validated by the DDS layer (finite, enums, sizes) and
// is checked again by estimator::WorldStateAssembler (ranges, stamps from the future, stale,
// sequence gaps); rejections are counted and shown in the heartbeat.
// Publishes:
//  - PuckState after every detection, the filter predicted to the newest joint-state stamp ("the
//    present" of the clock owner), with its covariance, track status and outlier count;
//  - WorldState at the control rate: on every joint state that crosses a control tick (50 Hz on
//    the joint clock), stamped with it, the puck predicted to that stamp. When joint states stop
//    (none for joints_timeout_s of wall time) while detections go on, world states continue on
//    the detection clock, flagged joints_stale.
//    With frame synchronisation on (world_state.frame_sync, or --frame-sync-age S; the campaign
//    turns it on for a lock-step simulator), a world state due at a tick waits until the detection
//    of the newest frame the camera had delivered by then has arrived, at most timeout_s of wall
//    time (estimator::FrameSyncConfig).
// All state sits behind one mutex; the DDS callbacks do the (microsecond) work themselves.
#include <condition_variable>
#include <mutex>
#include <thread>

#include "dds/service.hpp"
#include "estimator/world_state.hpp"
#include "runtime/time.hpp"

namespace airhockey::estimator_service {

using config::Range;

struct EstimatorServiceConfig {
  std::optional<int> domain_id;
  std::string camera_id = "sim_camera";   ///< detections of other cameras are ignored
  estimator::WorldStateConfig world;
  double joints_timeout_s = 0.1;          ///< wall time without joint states before the fallback clock
  double report_period_s = 10.0;
};

void read_config(config::Node& n, EstimatorServiceConfig& c) {
  n.optional("domain_id", c.domain_id, Range{0, 232});
  n.optional("camera_id", c.camera_id);
  n.optional("world_state", c.world);
  n.optional("joints_timeout_s", c.joints_timeout_s, Range{0.001, 60.0});
  n.optional("report_period_s", c.report_period_s, Range{0.5, 3600.0});
}

msgs::TrackStatus to_msg(estimator::TrackStatus s) {
  switch (s) {
    case estimator::TrackStatus::kInitializing: return msgs::TRACK_INITIALIZING;
    case estimator::TrackStatus::kTracking: return msgs::TRACK_TRACKING;
    case estimator::TrackStatus::kCoasting: return msgs::TRACK_COASTING;
    case estimator::TrackStatus::kLost: return msgs::TRACK_LOST;
  }
  return msgs::TRACK_LOST;
}

void fill_puck(const estimator::PuckEstimate& e, msgs::PuckKinematics& p) {
  p.x_m(e.state[0]);
  p.y_m(e.state[1]);
  p.yaw_rad(e.state[2]);
  p.vx_m_s(e.state[3]);
  p.vy_m_s(e.state[4]);
  p.yaw_rate_rad_s(e.state[5]);
}

std::string counters_text(const char* what, const estimator::InputCounters& c) {
  return std::string(what) + " " + std::to_string(c.accepted) + " ok/" + std::to_string(c.rejected()) + " bad/" +
         std::to_string(c.sequence_gaps) + " gaps";
}

std::string breakdown(const char* what, const estimator::InputCounters& c) {
  return std::string(what) + ": accepted " + std::to_string(c.accepted) + ", not detected " +
         std::to_string(c.not_detected) + ", non-finite " + std::to_string(c.non_finite) + ", out of range " +
         std::to_string(c.out_of_range) + ", from the future " + std::to_string(c.from_future) + ", stale " +
         std::to_string(c.stale) + ", sequence gaps " + std::to_string(c.sequence_gaps) + ", clock resets " +
         std::to_string(c.clock_resets);
}

double g_frame_sync_age_s = -1.0;  ///< --frame-sync-age: turns frame synchronisation on with this age

int run(dds::ServiceContext& ctx, EstimatorServiceConfig cfg) {
  if (g_frame_sync_age_s >= 0.0) {
    cfg.world.frame_sync.enabled = true;
    cfg.world.frame_sync.frame_age_s = g_frame_sync_age_s;
  }
  std::mutex mutex;
  std::condition_variable frame_wait_cv;
  // A world state waiting for its frame (frame synchronisation): its stamp, or -1.
  std::int64_t waiting_stamp = -1;
  estimator::WorldStateAssembler assembler(cfg.world);
  auto puck_writer = ctx.participant.create_writer(dds::topics::kPuckState);
  auto world_writer = ctx.participant.create_writer(dds::topics::kWorldState);
  msgs::PuckState puck_msg;
  msgs::WorldState world_msg;
  std::int64_t last_joint_wall = 0;
  std::int64_t fallback_next_tick = 0;
  std::uint64_t world_states = 0, fallback_states = 0, other_cameras = 0;
  const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / cfg.world.control_rate_hz);

  auto publish_world = [&](std::int64_t stamp) {
    const auto w = assembler.assemble(stamp);
    world_msg.header().stamp_ns(w.stamp_ns);
    world_msg.episode_id(w.episode_id);
    world_msg.step(w.step);
    fill_puck(w.puck, world_msg.puck());
    world_msg.puck_measurement_ns(assembler.last_detection_ns());
    for (std::size_t i = 0; i < 7; ++i) {
      world_msg.position_rad()[i] = w.q[i];
      world_msg.velocity_rad_s()[i] = w.qd[i];
    }
    world_msg.mallet_position_m().x(w.mallet_position[0]);
    world_msg.mallet_position_m().y(w.mallet_position[1]);
    world_msg.mallet_position_m().z(w.mallet_position[2]);
    world_msg.mallet_velocity_m_s().x(w.mallet_velocity[0]);
    world_msg.mallet_velocity_m_s().y(w.mallet_velocity[1]);
    world_msg.mallet_velocity_m_s().z(w.mallet_velocity[2]);
    std::copy(w.observation.begin(), w.observation.end(), world_msg.observation().begin());
    world_msg.puck_stale(w.puck_stale);
    world_msg.puck_lost(w.puck_lost);
    world_msg.joints_stale(w.joints_stale);
    world_writer->write(world_msg);
    ++world_states;
  };

  auto joint_reader = ctx.participant.create_reader(dds::topics::kJointState, [&](const msgs::JointState& m) {
    estimator::JointInput in;
    in.stamp_ns = m.header().stamp_ns();
    in.seq = m.header().seq();
    in.source = m.header().source().to_string();
    std::copy(m.position_rad().begin(), m.position_rad().end(), in.q.begin());
    std::copy(m.velocity_rad_s().begin(), m.velocity_rad_s().end(), in.qd.begin());
    std::lock_guard<std::mutex> lock(mutex);
    const auto status = assembler.on_joint_state(in);
    if (status != estimator::InputStatus::kAccepted && status != estimator::InputStatus::kClockReset) return;
    last_joint_wall = runtime::monotonic_ns();
    if (status == estimator::InputStatus::kClockReset) spdlog::info("joint clock restarted at {} ns", in.stamp_ns);
    if (!assembler.due()) return;
    // A world state waiting for its frame: the joint states after its tick, up to the next tick,
    // change nothing (in lock-step the simulator publishes a few past the boundary before it
    // waits for the command). Treating them as ticks published the waiting world state without
    // its frame and then a second one a millisecond later: two actions, and two commands, for
    // one period.
    if (waiting_stamp >= 0 && !assembler.joint_state_crossed_tick()) return;
    // A world state still waiting when the next tick comes goes out first, as it is.
    if (waiting_stamp >= 0) {
      if (assembler.episode_active() && assembler.frame_wait_overtaken_in_episode() < 20)
        spdlog::warn("frame synchronisation: the world state of step {} (tick {} ns) was overtaken by the next tick "
                     "during the episode (the plant advanced without the learner's action; frames {}, action {})",
                     assembler.next_step(), waiting_stamp, assembler.frames_ready(waiting_stamp) ? "in" : "missing",
                     assembler.action_ready() ? "in" : "missing");
      publish_world(waiting_stamp);
      waiting_stamp = -1;
      assembler.frame_wait_overtaken();
    }
    if (assembler.frames_ready(assembler.now_ns()) && assembler.action_ready()) {
      publish_world(assembler.now_ns());
    } else {
      waiting_stamp = assembler.now_ns();
      assembler.count_frame_wait();
      frame_wait_cv.notify_all();
    }
  });

  auto detection_reader =
      ctx.participant.create_reader(dds::topics::kPuckDetection, [&](const msgs::PuckDetection& m) {
        if (m.camera_id().to_string() != cfg.camera_id) {
          std::lock_guard<std::mutex> lock(mutex);
          ++other_cameras;
          return;
        }
        estimator::DetectionInput in;
        in.stamp_ns = m.header().stamp_ns();
        in.seq = m.header().seq();
        in.source = m.header().source().to_string();
        in.detected = m.detected();
        in.x = m.x_m();
        in.y = m.y_m();
        in.yaw = m.yaw_rad();
        in.yaw_valid = m.yaw_valid();
        in.confidence = m.confidence();
        std::lock_guard<std::mutex> lock(mutex);
        const auto status = assembler.on_detection(in);
        if (waiting_stamp >= 0 && assembler.frames_ready(waiting_stamp) && assembler.action_ready()) {
          publish_world(waiting_stamp);
          waiting_stamp = -1;
        }
        if (status != estimator::InputStatus::kAccepted) return;
        // The present: the newest joint stamp, or this detection's when the joints are silent.
        const bool joints_silent = runtime::monotonic_ns() - last_joint_wall > runtime::s_to_ns(cfg.joints_timeout_s);
        const std::int64_t present = joints_silent ? in.stamp_ns : std::max(assembler.now_ns(), in.stamp_ns);
        const auto e = assembler.puck_at(present);
        puck_msg.header().stamp_ns(present);
        fill_puck(e, puck_msg.puck());
        for (int r = 0; r < 6; ++r)
          for (int c = 0; c < 6; ++c) puck_msg.covariance()[static_cast<std::size_t>(6 * r + c)] = e.covariance(r, c);
        puck_msg.status(to_msg(e.status));
        puck_msg.last_measurement_ns(e.last_measurement_ns);
        puck_msg.rejected_outliers(static_cast<std::uint32_t>(assembler.filter().counters().rejected_outliers));
        puck_writer->write(puck_msg);
        if (joints_silent && in.stamp_ns >= fallback_next_tick) {
          fallback_next_tick = (in.stamp_ns / period_ns) * period_ns + period_ns;
          publish_world(in.stamp_ns);
          ++fallback_states;
        }
      });

  auto action_reader = ctx.participant.create_reader(dds::topics::kAgentAction, [&](const msgs::AgentAction& m) {
    estimator::ActionInput in;
    in.stamp_ns = m.header().stamp_ns();
    in.seq = m.header().seq();
    in.source = m.header().source().to_string();
    in.episode_id = m.episode_id();
    in.action.assign(m.action().begin(), m.action().end());
    std::lock_guard<std::mutex> lock(mutex);
    assembler.on_action(in);
    if (waiting_stamp >= 0 && assembler.frames_ready(waiting_stamp) && assembler.action_ready()) {
      publish_world(waiting_stamp);
      waiting_stamp = -1;
    }
  });

  auto episode_reader =
      ctx.participant.create_reader(dds::topics::kEpisodeControl, [&](const msgs::EpisodeControl& m) {
        std::lock_guard<std::mutex> lock(mutex);
        if (m.command() == msgs::EPISODE_STOP || m.command() == msgs::EPISODE_ABORT) {
          assembler.end_episode();
          if (waiting_stamp >= 0 && assembler.frames_ready(waiting_stamp)) {
            publish_world(waiting_stamp);
            waiting_stamp = -1;
          }
          return;
        }
        if (m.command() != msgs::EPISODE_START) return;
        assembler.start_episode(m.episode_id());
        spdlog::info("episode {} started", m.episode_id());
      });

  // Frame synchronisation: a world state that waited timeout_s for its frame goes out without it.
  std::thread frame_wait_thread;
  if (cfg.world.frame_sync.enabled) {
    frame_wait_thread = std::thread([&] {
      const auto timeout = std::chrono::nanoseconds(runtime::s_to_ns(cfg.world.frame_sync.timeout_s));
      std::unique_lock<std::mutex> lock(mutex);
      while (!ctx.shutdown.requested()) {
        if (waiting_stamp < 0) {
          frame_wait_cv.wait_for(lock, std::chrono::milliseconds(100));
          continue;
        }
        const std::int64_t stamp = waiting_stamp;
        frame_wait_cv.wait_for(lock, timeout, [&] { return waiting_stamp != stamp || ctx.shutdown.requested(); });
        if (waiting_stamp == stamp) {
          const bool frame_missing = !assembler.frames_ready(stamp);
          if (frame_missing && assembler.frame_wait_timeouts() < 20)
            spdlog::warn("frame synchronisation: no frame for the tick at {} ns within {:.0f} ms: the newest frame is "
                         "{:.1f} ms older than the tick (waited for {:.1f} ms at most); the waiting stops until the "
                         "next detection",
                         stamp, cfg.world.frame_sync.timeout_s * 1e3,
                         assembler.newest_frame_ns() < 0 ? -1.0 : (stamp - assembler.newest_frame_ns()) * 1e-6,
                         cfg.world.frame_sync.frame_age_s * 1e3);
          else if (!frame_missing && assembler.action_wait_timeouts() < 20)
            spdlog::warn("frame synchronisation: no action on the previous world state within {:.0f} ms of the tick "
                         "at {} ns; published without it",
                         cfg.world.frame_sync.timeout_s * 1e3, stamp);
          assembler.frame_wait_timed_out(stamp);
          publish_world(stamp);
          waiting_stamp = -1;
        }
      }
    });
    spdlog::info("frame synchronisation: a world state waits for the frame stamped up to {:.1f} ms before its tick, "
                 "at most {:.0f} ms",
                 cfg.world.frame_sync.frame_age_s * 1e3, cfg.world.frame_sync.timeout_s * 1e3);
  }
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "waiting for joint states");
  std::int64_t next_report = runtime::monotonic_ns() + runtime::s_to_ns(cfg.report_period_s);
  std::size_t detection_writers = 0;
  while (!ctx.shutdown.wait_for(std::chrono::milliseconds(500))) {
    // Which vision services this estimator hears (a replay or a test waits for the match).
    if (const std::size_t w = detection_reader->matched_writers(); w != detection_writers) {
      spdlog::info("puck detections: {} writers matched (was {})", w, detection_writers);
      detection_writers = w;
    }
    std::string detail;
    bool degraded = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      const auto& f = assembler.filter().counters();
      const auto track = assembler.puck_at(assembler.now_ns()).status;
      detail = counters_text("joints", assembler.joint_counters()) + ", " +
               counters_text("detections", assembler.detection_counters()) + ", " +
               counters_text("actions", assembler.action_counters()) + "; track " + estimator::to_string(track) +
               ", outliers " + std::to_string(f.rejected_outliers) + ", restarts " +
               std::to_string(f.reinitializations) + "; world states " + std::to_string(world_states);
      if (fallback_states) detail += " (" + std::to_string(fallback_states) + " without joint states)";
      if (cfg.world.frame_sync.enabled)
        detail += "; frame waits " + std::to_string(assembler.frame_waits()) + " (" +
                  std::to_string(assembler.frame_wait_timeouts()) + " timed out for a frame, " +
                  std::to_string(assembler.action_wait_timeouts()) + " for an action, " +
                  std::to_string(assembler.frame_wait_overtaken_count()) + " overtaken by the next tick, " +
                  std::to_string(assembler.frame_wait_overtaken_in_episode()) + " of them in an episode)";
      const std::uint64_t dds_rejected = joint_reader->counters().rejected + detection_reader->counters().rejected +
                                         action_reader->counters().rejected + episode_reader->counters().rejected;
      if (dds_rejected) detail += "; " + std::to_string(dds_rejected) + " malformed messages";
      degraded = dds_rejected > 0 || assembler.joint_counters().rejected() > 0 ||
                 assembler.detection_counters().rejected() > 0 || assembler.action_counters().rejected() > 0;
    }
    ctx.heartbeat.set_state(degraded ? msgs::SERVICE_DEGRADED : msgs::SERVICE_RUNNING, detail);
    if (runtime::monotonic_ns() >= next_report) {
      next_report = runtime::monotonic_ns() + runtime::s_to_ns(cfg.report_period_s);
      spdlog::info("{}", detail);
    }
  }
  frame_wait_cv.notify_all();
  if (frame_wait_thread.joinable()) frame_wait_thread.join();
  std::lock_guard<std::mutex> lock(mutex);
  const auto& f = assembler.filter().counters();
  spdlog::info("final: {}; {}; {}; filter: accepted {}, outliers {}, track starts {}, restarts {}, mallet hits {}; "
               "world states {}; frame waits {} ({} timed out for a frame, {} for an action, {} overtaken by the next tick)",
               breakdown("joints", assembler.joint_counters()), breakdown("detections", assembler.detection_counters()),
               breakdown("actions", assembler.action_counters()), f.accepted, f.rejected_outliers, f.track_starts,
               f.reinitializations, f.mallet_hits, world_states, assembler.frame_waits(), assembler.frame_wait_timeouts(), assembler.action_wait_timeouts(),
               assembler.frame_wait_overtaken_count());
  return 0;
}

}  // namespace airhockey::estimator_service

int main(int argc, char** argv) {
  namespace es = airhockey::estimator_service;
  return airhockey::dds::run_service<es::EstimatorServiceConfig>(
      "estimator", argc, argv,
      [](airhockey::dds::ServiceContext& ctx, const es::EstimatorServiceConfig& cfg) { return es::run(ctx, cfg); },
      [](CLI::App& app) {
        app.add_option("--frame-sync-age", es::g_frame_sync_age_s,
                       "lock-step frame synchronisation on, with this frame age [s] (world_state.frame_sync)")
            ->check(CLI::Range(0.0, 1.0));
      });
}
