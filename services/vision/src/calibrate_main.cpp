// airhockey-vision-calibrate: camera calibration files for airhockey-vision (no DDS).
//
//   airhockey-vision-calibrate intrinsics --board BOARD.yaml --images a.png b.png ...
//       [--max-rms 1.0] --out intrinsics.yaml
//   airhockey-vision-calibrate table --intrinsics FILE --markers MARKERS.yaml --images f.png ...
//       [--max-rms 1.0] --out calibration.yaml
//   airhockey-vision-calibrate table-points --intrinsics FILE --points POINTS.yaml
//       [--max-rms 1.0] --out calibration.yaml
//   airhockey-vision-calibrate render-sim --camera configs/sim/camera.yaml --out frame.png
//
// intrinsics: chessboard or ChArUco board images (BOARD.yaml: vision::BoardConfig keys).
// table: the table pose from the ArUco markers of MARKERS.yaml (vision::MarkerLayout) in the
// images, with the intrinsics of FILE (any calibration file; its pose, if any, is replaced).
// table-points: the pose from measured correspondences, POINTS.yaml:
//   points: [{table: [x, y, z], pixel: [u, v]}, ...]      (table frame [m], distorted pixels)
// render-sim: a frame of the emulated camera (puck at rest at (-0.5, 0)), to try the above
// without a camera.
// Exit codes: 0 written, 2 bad arguments or files, 3 calibration refused (the message says why).
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "camera_model/camera_model.hpp"
#include "config/config.hpp"
#include "vision/calibration.hpp"

namespace airhockey::vision {
namespace {

struct Correspondence {
  std::array<double, 3> table{0, 0, 0};
  std::array<double, 2> pixel{0, 0};
};
struct PointsFile {
  std::vector<Correspondence> points;
};
void read_config(config::Node& n, Correspondence& c) {
  n.required("table", c.table, config::Range{-10.0, 10.0});
  n.required("pixel", c.pixel, config::Range{-1e5, 1e5});
}
void read_config(config::Node& n, PointsFile& c) { n.required("points", c.points); }

std::vector<cv::Mat> read_images(const std::vector<std::string>& paths) {
  std::vector<cv::Mat> images;
  for (const auto& p : paths) {
    cv::Mat im = cv::imread(p, cv::IMREAD_COLOR);
    if (im.empty()) throw std::runtime_error("cannot read image " + p);
    images.push_back(im);
  }
  return images;
}

void print_pose(const PoseResult& r) {
  const auto c = r.pose.camera_position();
  const auto rpy = r.pose.camera_rpy();
  std::printf("table pose from %d points: RMS %.3f px, largest %.3f px\n", r.points, r.rms_px, r.max_px);
  std::printf("camera centre in the table frame (%.4f, %.4f, %.4f) m, rpy (%.5f, %.5f, %.5f) rad\n", c[0], c[1], c[2],
              rpy[0], rpy[1], rpy[2]);
}

}  // namespace
}  // namespace airhockey::vision

int main(int argc, char** argv) {
  using namespace airhockey;
  using namespace airhockey::vision;
  CLI::App app{"Camera calibration files for airhockey-vision"};
  app.require_subcommand(1);
  std::string board_file, intrinsics_file, markers_file, points_file, camera_file, out;
  std::vector<std::string> images;
  double max_rms = 1.0;

  auto* intr = app.add_subcommand("intrinsics", "intrinsics and distortion from board images");
  intr->add_option("--board", board_file, "board description (YAML)")->required();
  intr->add_option("--images", images, "board images")->required();
  intr->add_option("--max-rms", max_rms, "refuse above this RMS reprojection error [px]");
  intr->add_option("--out", out, "calibration file to write")->required();

  auto* table = app.add_subcommand("table", "table pose from the ArUco markers in view");
  table->add_option("--intrinsics", intrinsics_file, "calibration file with the intrinsics")->required();
  table->add_option("--markers", markers_file, "marker layout (YAML)")->required();
  table->add_option("--images", images, "frames of the table")->required();
  table->add_option("--max-rms", max_rms, "refuse above this RMS reprojection error [px]");
  table->add_option("--out", out, "calibration file to write")->required();

  auto* points = app.add_subcommand("table-points", "table pose from measured correspondences");
  points->add_option("--intrinsics", intrinsics_file, "calibration file with the intrinsics")->required();
  points->add_option("--points", points_file, "correspondences (YAML)")->required();
  points->add_option("--max-rms", max_rms, "refuse above this RMS reprojection error [px]");
  points->add_option("--out", out, "calibration file to write")->required();

  auto* render = app.add_subcommand("render-sim", "a frame of the emulated camera");
  render->add_option("--camera", camera_file, "camera_model configuration (configs/sim/camera.yaml)")->required();
  render->add_option("--out", out, "PNG to write")->required();

  CLI11_PARSE(app, argc, argv);
  try {
    if (*intr) {
      const auto board = config::load_config_file<BoardConfig>(board_file);
      const auto r = calibrate_intrinsics(read_images(images), board, max_rms);
      Calibration c;
      c.intrinsics = r.intrinsics;
      c.intrinsics_rms_px = r.rms_px;
      c.method = board.type;
      save_calibration(out, c);
      std::printf("intrinsics from %d of %zu images (%d corners): RMS %.3f px; fx %.3f fy %.3f cx %.3f cy %.3f\n",
                  r.views_used, images.size(), r.points_used, r.rms_px, c.intrinsics.fx, c.intrinsics.fy,
                  c.intrinsics.cx, c.intrinsics.cy);
    } else if (*table || *points) {
      Calibration c = load_calibration(intrinsics_file);
      PoseResult r;
      if (*table) {
        const auto layout = config::load_config_file<MarkerLayout>(markers_file);
        r = calibrate_table_pose_markers(read_images(images), layout, c.intrinsics, max_rms);
        c.method = "markers";
      } else {
        const auto file = config::load_config_file<PointsFile>(points_file);
        std::vector<cv::Point3d> obj;
        std::vector<cv::Point2d> px;
        for (const auto& p : file.points) {
          obj.emplace_back(p.table[0], p.table[1], p.table[2]);
          px.emplace_back(p.pixel[0], p.pixel[1]);
        }
        r = calibrate_table_pose_points(obj, px, c.intrinsics, max_rms);
        c.method = "points";
      }
      c.table_pose = r.pose;
      c.pose_rms_px = r.rms_px;
      c.pose_points = r.points;
      save_calibration(out, c);
      print_pose(r);
    } else if (*render) {
      camera_model::CameraModel camera(camera_model::load_camera_config(camera_file));
      cv::Mat img;
      camera_model::SceneState s;
      s.puck_x = -0.5;
      camera.render(s, 0, img);
      if (!cv::imwrite(out, img)) throw std::runtime_error("cannot write " + out);
    }
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
