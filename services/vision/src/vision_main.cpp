// airhockey-vision: camera frames -> puck detections.
//
//   airhockey-vision --config configs/vision/vision.yaml [common service options]
//
// Frames come from the DDS camera-frame topic (source: dds; frames of other cameras than
// camera_id are ignored) or from a cv::VideoCapture device or video file (source: video; a lab
// camera plugs in here); the same processing follows: the calibration (a file; without a table
// pose in it, the pose is found from the ArUco markers of the first frames and refused when its
// reprojection error exceeds the bound), vision::PuckDetector, one PuckDetection per processed
// frame stamped with the frame's exposure stamp, and vision::Diagnostics (frame and detection
// rates, dropped frames, processing percentiles) in the log and the heartbeat.
//
// Frames are handed from the DDS thread to one processing thread through a mailbox of
// max_queued_frames (1 by default): when processing falls behind, the oldest waiting frame is
// replaced (and counted as skipped), so in real time the detection is of the newest frame. A
// lock-step campaign processes every frame (`airhockey campaign run` passes --queue-frames 8: the
// estimator's frame synchronisation holds the simulator until the frames are detected).
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <mutex>
#include <thread>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "dds/service.hpp"
#include "runtime/time.hpp"
#include "vision/calibration.hpp"
#include "vision/detector.hpp"
#include "vision/diagnostics.hpp"

namespace airhockey::vision_service {

using config::Range;

struct VideoSourceConfig {
  std::optional<int> device; ///< camera index for cv::VideoCapture; absent: use `path`
  std::string path;          ///< video file (or a GStreamer / URL string OpenCV understands)
  double exposure_s = 0.004; ///< for the mid-exposure stamp of a live camera
  bool loop = false;         ///< files: start again at the end
  bool realtime = true;      ///< files: pace frames at the file's rate
};

struct VisionServiceConfig {
  std::optional<int> domain_id;
  std::string source = "dds";         ///< dds | video
  std::string camera_id = "sim_camera";
  VideoSourceConfig video;
  std::string calibration_file;       ///< relative to this config file's folder
  std::string markers_file;           ///< marker layout for the start-up pose (relative, as above)
  double max_reprojection_px = 1.0;   ///< a start-up pose with a larger RMS is refused
  int calibration_frames = 3;         ///< frames combined for the start-up pose
  std::string calibration_output;     ///< where to store the start-up calibration ("" : nowhere)
  vision::DetectorConfig detector;
  double report_period_s = 10.0;      ///< diagnostics in the log this often [s, wall]
  double min_detection_rate = 0.5;    ///< below this the heartbeat says DEGRADED
  int max_queued_frames = 1;          ///< frames waiting for processing; more replace the oldest
};

std::string resolve(const config::Node& n, const std::string& path) {
  if (path.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (std::filesystem::path(n.file()).parent_path() / path).lexically_normal().string();
}

void read_config(config::Node& n, VideoSourceConfig& c) {
  n.optional("device", c.device, Range{0, 1000});
  n.optional("path", c.path);
  n.optional("exposure_s", c.exposure_s, Range{0.0, 1.0});
  n.optional("loop", c.loop);
  n.optional("realtime", c.realtime);
}

void read_config(config::Node& n, VisionServiceConfig& c) {
  n.optional("domain_id", c.domain_id, Range{0, 232});
  n.optional("source", c.source, config::OneOf{{"dds", "video"}});
  n.optional("camera_id", c.camera_id);
  if (c.camera_id.empty() || c.camera_id.size() > 32) n.fail("camera_id", "must have 1 to 32 characters");
  n.optional("video", c.video);
  if (c.source == "video" && !c.video.device && c.video.path.empty())
    n.fail("video", "source 'video' needs video.device or video.path");
  n.required("calibration_file", c.calibration_file);
  c.calibration_file = resolve(n, c.calibration_file);
  n.optional("markers_file", c.markers_file);
  c.markers_file = resolve(n, c.markers_file);
  n.optional("max_reprojection_px", c.max_reprojection_px, Range{0.01, 100.0});
  n.optional("calibration_frames", c.calibration_frames, Range{1, 100});
  n.optional("calibration_output", c.calibration_output);
  n.optional("detector", c.detector);
  n.optional("report_period_s", c.report_period_s, Range{0.5, 3600.0});
  n.optional("min_detection_rate", c.min_detection_rate, Range{0.0, 1.0});
  n.optional("max_queued_frames", c.max_queued_frames, Range{1, 64});
}

/// One frame for the processing thread.
struct Frame {
  cv::Mat bgr;
  std::int64_t stamp_ns = 0;
  std::uint64_t sequence = 0;
};

/// The newest frames (at most `capacity`), handed from the source thread to the processing thread
/// in order.
class Mailbox {
 public:
  explicit Mailbox(std::size_t capacity) : capacity_(capacity) {}
  /// Returns true if an unprocessed frame was replaced (the oldest, when full).
  bool put(Frame&& f) {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool replaced = frames_.size() >= capacity_;
    if (replaced) frames_.pop_front();
    frames_.push_back(std::move(f));
    cv_.notify_one();
    return replaced;
  }
  bool take(Frame& out, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!cv_.wait_for(lock, timeout, [&] { return !frames_.empty(); })) return false;
    out = std::move(frames_.front());
    frames_.pop_front();
    return true;
  }

 private:
  const std::size_t capacity_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Frame> frames_;
};

int g_queue_frames = 0;  ///< --queue-frames: overrides max_queued_frames

int run(dds::ServiceContext& ctx, VisionServiceConfig cfg) {
  if (g_queue_frames > 0) cfg.max_queued_frames = g_queue_frames;
  vision::Calibration calibration;
  vision::MarkerLayout markers;
  try {
    calibration = vision::load_calibration(cfg.calibration_file);
    if (!cfg.markers_file.empty()) markers = config::load_config_file<vision::MarkerLayout>(cfg.markers_file);
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 2;
  }
  std::unique_ptr<vision::PuckDetector> detector;
  std::string calibration_problem;
  if (calibration.table_pose) {
    detector = std::make_unique<vision::PuckDetector>(calibration, cfg.detector);
    spdlog::info("calibration {} ({}): camera at ({:.4f}, {:.4f}, {:.4f}) m", cfg.calibration_file,
                 calibration.method, calibration.table_pose->camera_position()[0],
                 calibration.table_pose->camera_position()[1], calibration.table_pose->camera_position()[2]);
  } else {
    calibration_problem = "waiting for frames to find the table pose from the markers";
    spdlog::info("calibration {} has no table pose: it will be found from the markers in the first {} frames",
                 cfg.calibration_file, cfg.calibration_frames);
  }

  auto writer = ctx.participant.create_writer(dds::topics::kPuckDetection);
  vision::Diagnostics diagnostics(600, 120.0);
  Mailbox mailbox(static_cast<std::size_t>(cfg.max_queued_frames));
  std::atomic<std::uint64_t> replaced{0}, unusable{0}, other_cameras{0};
  std::mutex last_problem_mutex;
  std::string last_problem;

  // Source: DDS frames ...
  std::unique_ptr<dds::Reader<msgs::CameraFrame>> reader;
  std::thread video_thread;
  if (cfg.source == "dds") {
    reader = ctx.participant.create_reader(dds::topics::kCameraFrame, [&](const msgs::CameraFrame& m) {
      if (m.camera_id().to_string() != cfg.camera_id) {
        ++other_cameras;
        return;
      }
      const int w = static_cast<int>(m.width()), h = static_cast<int>(m.height());
      if (w != calibration.intrinsics.width || h != calibration.intrinsics.height) {
        ++unusable;
        std::lock_guard<std::mutex> lock(last_problem_mutex);
        last_problem = "frame " + std::to_string(w) + "x" + std::to_string(h) + " does not match the calibration";
        return;
      }
      Frame f;
      // The DDS layer checked that data holds step x height bytes.
      const cv::Mat view(h, w, m.encoding() == "bgr8" ? CV_8UC3 : CV_8UC1,
                         const_cast<std::uint8_t*>(m.data().data()), m.step_bytes());
      if (m.encoding() == "bgr8") view.copyTo(f.bgr);
      else cv::cvtColor(view, f.bgr, cv::COLOR_GRAY2BGR);  // no colour: the detector will find nothing
      f.stamp_ns = m.header().stamp_ns();
      f.sequence = m.header().seq();
      if (mailbox.put(std::move(f))) ++replaced;
    });
  } else {
    // ... or a cv::VideoCapture device or file.
    video_thread = std::thread([&] {
      cv::VideoCapture cap;
      const bool opened = cfg.video.device ? cap.open(*cfg.video.device) : cap.open(cfg.video.path);
      if (!opened) {
        spdlog::error("cannot open video source {}", cfg.video.device ? std::to_string(*cfg.video.device) : cfg.video.path);
        ctx.shutdown.request();
        return;
      }
      const bool file = !cfg.video.device;
      const double fps = cap.get(cv::CAP_PROP_FPS) > 0 ? cap.get(cv::CAP_PROP_FPS) : 30.0;
      std::uint64_t seq = 0;
      const std::int64_t t0 = runtime::monotonic_ns();
      while (!ctx.shutdown.requested()) {
        Frame f;
        if (!cap.read(f.bgr) || f.bgr.empty()) {
          if (file && cfg.video.loop && cap.set(cv::CAP_PROP_POS_FRAMES, 0)) continue;
          spdlog::info("video source ended after {} frames", seq);
          break;
        }
        ++seq;
        f.sequence = seq;
        // Files: the stamp from the frame index; cameras: the read time minus half the exposure.
        f.stamp_ns = file ? static_cast<std::int64_t>((seq - 1) * 1e9 / fps)
                          : runtime::monotonic_ns() - static_cast<std::int64_t>(cfg.video.exposure_s * 0.5e9);
        if (file && cfg.video.realtime) {
          const std::int64_t due = t0 + f.stamp_ns;
          const std::int64_t now = runtime::monotonic_ns();
          if (due > now) std::this_thread::sleep_for(std::chrono::nanoseconds(due - now));
        }
        if (f.bgr.cols != calibration.intrinsics.width || f.bgr.rows != calibration.intrinsics.height) {
          ++unusable;
          continue;
        }
        if (mailbox.put(std::move(f))) ++replaced;
      }
    });
  }

  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, calibration_problem);
  std::vector<cv::Mat> calibration_frames;
  msgs::PuckDetection out;
  out.camera_id(cfg.camera_id);
  std::int64_t next_report = runtime::monotonic_ns() + runtime::s_to_ns(cfg.report_period_s);
  std::int64_t next_heartbeat = 0;
  Frame frame;
  while (!ctx.shutdown.requested()) {
    const bool got = mailbox.take(frame, std::chrono::milliseconds(100));
    const std::int64_t now = runtime::monotonic_ns();
    if (got && !detector) {
      // Start-up calibration from the markers.
      calibration_frames.push_back(frame.bgr.clone());
      if (static_cast<int>(calibration_frames.size()) >= cfg.calibration_frames) {
        try {
          const auto pose = vision::calibrate_table_pose_markers(calibration_frames, markers, calibration.intrinsics,
                                                                 cfg.max_reprojection_px);
          calibration.table_pose = pose.pose;
          calibration.pose_rms_px = pose.rms_px;
          calibration.pose_points = pose.points;
          calibration.method = "markers";
          detector = std::make_unique<vision::PuckDetector>(calibration, cfg.detector);
          const auto c = pose.pose.camera_position();
          spdlog::info("table pose from {} markers ({} points, RMS {:.3f} px): camera at ({:.4f}, {:.4f}, {:.4f}) m",
                       pose.marker_ids.size(), pose.points, pose.rms_px, c[0], c[1], c[2]);
          if (!cfg.calibration_output.empty()) vision::save_calibration(cfg.calibration_output, calibration);
          calibration_problem.clear();
        } catch (const vision::CalibrationError& e) {
          calibration_problem = e.what();
          spdlog::error("{} (trying again with the next frames)", e.what());
        }
        calibration_frames.clear();
      }
    }
    if (got && detector) {
      const vision::Detection d = detector->detect(frame.bgr, frame.stamp_ns);
      diagnostics.on_frame(frame.stamp_ns, frame.sequence, d.detected, d.full_frame, d.processing_ns);
      out.header().stamp_ns(frame.stamp_ns);
      out.frame_seq(frame.sequence);
      out.detected(d.detected);
      out.x_m(d.detected ? d.x : 0.0);
      out.y_m(d.detected ? d.y : 0.0);
      out.yaw_rad(d.yaw_valid ? d.yaw : 0.0);
      out.yaw_valid(d.yaw_valid);
      out.pixel_u(d.u);
      out.pixel_v(d.v);
      out.confidence(d.confidence);
      out.full_frame_search(d.full_frame);
      out.processing_ns(d.processing_ns);
      writer->write(out);
    }
    // Heartbeat detail (1 Hz) and the log report.
    if (now >= next_heartbeat) {
      next_heartbeat = now + 1'000'000'000;
      const auto s = diagnostics.snapshot();
      std::string detail = detector ? s.summary() : calibration_problem;
      const std::uint64_t bad = unusable.load() + (reader ? reader->counters().rejected.load() : 0);
      if (bad) detail += "; " + std::to_string(bad) + " unusable frames";
      if (replaced) detail += "; " + std::to_string(replaced.load()) + " frames skipped (processing behind)";
      const bool degraded = !detector || bad > 0 || (s.frames > 100 && s.detection_rate < cfg.min_detection_rate);
      ctx.heartbeat.set_state(degraded ? msgs::SERVICE_DEGRADED : msgs::SERVICE_RUNNING, detail);
    }
    if (now >= next_report) {
      next_report = now + runtime::s_to_ns(cfg.report_period_s);
      spdlog::info("{}", detector ? diagnostics.snapshot().summary() : calibration_problem);
      std::lock_guard<std::mutex> lock(last_problem_mutex);
      if (!last_problem.empty()) spdlog::warn("{} ({} unusable frames)", last_problem, unusable.load());
    }
  }
  if (video_thread.joinable()) video_thread.join();
  spdlog::info("final: {}; {} frames skipped (processing behind)", diagnostics.snapshot().summary(), replaced.load());
  return 0;
}

}  // namespace airhockey::vision_service

int main(int argc, char** argv) {
  namespace vs = airhockey::vision_service;
  return airhockey::dds::run_service<vs::VisionServiceConfig>(
      "vision", argc, argv,
      [](airhockey::dds::ServiceContext& ctx, const vs::VisionServiceConfig& cfg) { return vs::run(ctx, cfg); },
      [](CLI::App& app) {
        app.add_option("--queue-frames", vs::g_queue_frames, "frames waiting for processing (max_queued_frames)")
            ->check(CLI::Range(1, 64));
      });
}
