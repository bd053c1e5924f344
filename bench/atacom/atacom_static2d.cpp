// 2D static environment (paper Fig. 4 / Fig. 7a): a velocity-controlled point with a circular
// obstacle and box bounds under a constant action, for linear vs exponential slack and several
// beta. Writes every trajectory as CSV and draws them as an SVG picture; prints a table.
//   atacom_static2d [--config configs/atacom/static2d.yaml] [--out DIR]
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "atacom/controller.hpp"
#include "config/config.hpp"

namespace ah = airhockey;
using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Static2dConfig {
  std::array<double, 4> arena{0.0, 4.0, 0.0, 3.0};
  std::array<double, 2> obstacle_center{2.0, 1.5};
  double obstacle_radius = 0.5;
  double start_x = 0.3;
  std::vector<double> start_y{1.0, 1.5, 2.0};
  std::array<double, 2> action{1.0, 0.0};
  double duration = 3.7;
  double rate_hz = 100.0;
  double lambda = 10.0;
  double slack_tolerance = 1e-6;
  std::vector<double> betas{0.3, 1.0, 3.0, 10.0};
  bool drift_clipping = true;
};

void read_config(ah::config::Node& n, Static2dConfig& c) {
  const ah::config::Range pos{1e-9, 1e9};
  n.optional("arena", c.arena).optional("obstacle_center", c.obstacle_center)
      .optional("obstacle_radius", c.obstacle_radius, pos).optional("start_x", c.start_x)
      .optional("start_y", c.start_y).optional("action", c.action).optional("duration", c.duration, pos)
      .optional("rate_hz", c.rate_hz, pos).optional("lambda", c.lambda, pos)
      .optional("slack_tolerance", c.slack_tolerance, pos).optional("betas", c.betas, pos)
      .optional("drift_clipping", c.drift_clipping);
}

int main(int argc, char** argv) {
  std::string config_path = "configs/atacom/static2d.yaml", out_dir = ".";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--config")) config_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--out")) out_dir = argv[i + 1];
    else {
      std::fprintf(stderr, "usage: %s [--config FILE] [--out DIR]\n", argv[0]);
      return 2;
    }
  }
  Static2dConfig cfg;
  try {
    cfg = ah::config::load_config_file<Static2dConfig>(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  const Eigen::Vector2d center(cfg.obstacle_center[0], cfg.obstacle_center[1]);
  const double r_o = cfg.obstacle_radius;
  const auto arena = cfg.arena;
  ah::atacom::ConstraintSet set(2);
  set.add_inequality("obstacle", 1, [center, r_o](const Eigen::Ref<const VectorXd>& s, const Eigen::Ref<const VectorXd>&,
                                                   Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    const Eigen::Vector2d d = s - center;
    const double n = d.norm();
    v[0] = r_o - n;
    j = -d.transpose() / n;
  });
  set.add_inequality("walls", 4, [arena](const Eigen::Ref<const VectorXd>& s, const Eigen::Ref<const VectorXd>&,
                                         Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v << arena[0] - s[0], s[0] - arena[1], arena[2] - s[1], s[1] - arena[3];
    j << -1, 0, 1, 0, 0, -1, 0, 1;
  });

  const double dt = 1.0 / cfg.rate_hz;
  const int steps = static_cast<int>(std::round(cfg.duration / dt));
  const VectorXd action = Eigen::Vector2d(cfg.action[0], cfg.action[1]);
  std::ofstream csv(out_dir + "/atacom_static2d.csv");
  csv << "slack,beta,start,t,x,y,k_max\n";
  struct Curve { std::string label; std::vector<std::vector<Eigen::Vector2d>> paths; };
  std::vector<Curve> curves;
  std::printf("2D static environment: constant action [%.1f, %.1f], %zu starts, %d steps at %.0f Hz\n",
              cfg.action[0], cfg.action[1], cfg.start_y.size(), steps, cfg.rate_hz);
  std::printf("%-12s %6s | %10s %12s %14s %14s\n", "slack", "beta", "max k [m]", "clearance", "mean speed x",
              "action kept");
  for (auto slack : {ah::atacom::SlackType::linear, ah::atacom::SlackType::exponential}) {
    for (double beta : cfg.betas) {
      ah::atacom::AtacomConfig ac;
      ac.slack = slack;
      ac.beta = beta;
      ac.lambda = cfg.lambda;
      ac.slack_tolerance = cfg.slack_tolerance;
      ac.drift_clipping = cfg.drift_clipping;
      ac.period = dt;
      ah::atacom::AtacomController ctl(std::make_shared<ah::atacom::VelocityControlledSystem>(2), set, ac);
      const char* name = slack == ah::atacom::SlackType::linear ? "linear" : "exponential";
      Curve curve{std::string(slack == ah::atacom::SlackType::linear ? "L" : "E") + " beta=" + std::to_string(beta).substr(0, 4), {}};
      double worst = -1e9, clearance = 1e9, progress = 0, kept = 0;
      for (std::size_t si = 0; si < cfg.start_y.size(); ++si) {
        VectorXd s = Eigen::Vector2d(cfg.start_x, cfg.start_y[si]), us(2);
        std::vector<Eigen::Vector2d> path{s};
        for (int i = 0; i < steps; ++i) {
          const auto r = ctl.step(s, action, us);
          kept += us.dot(action) / action.squaredNorm();
          s += dt * us;
          const VectorXd k = set.values(s);
          worst = std::max(worst, k.maxCoeff());
          clearance = std::min(clearance, (s - center).norm() - r_o);
          path.push_back(s);
          csv << name << ',' << beta << ',' << si << ',' << (i + 1) * dt << ',' << s[0] << ',' << s[1] << ','
              << r.max_constraint << '\n';
        }
        progress += (s[0] - cfg.start_x) / cfg.duration;
        curve.paths.push_back(path);
      }
      std::printf("%-12s %6.2f | %10.2e %12.4f %14.3f %14.3f\n", name, beta, worst, clearance,
                  progress / static_cast<double>(cfg.start_y.size()),
                  kept / static_cast<double>(steps * cfg.start_y.size()));
      curves.push_back(curve);
    }
  }
  // One SVG: a panel per setting (2 rows: linear, exponential), obstacle in grey.
  const int cols = static_cast<int>(cfg.betas.size());
  const double sc = 60.0, w = (arena[1] - arena[0]) * sc, h = (arena[3] - arena[2]) * sc;
  std::ofstream svg(out_dir + "/atacom_static2d.svg");
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << cols * (w + 20) << "' height='" << 2 * (h + 40) << "'>\n";
  for (std::size_t c = 0; c < curves.size(); ++c) {
    const double ox = static_cast<double>(c % static_cast<std::size_t>(cols)) * (w + 20) + 10;
    const double oy = static_cast<double>(c / static_cast<std::size_t>(cols)) * (h + 40) + 30;
    auto px = [&](const Eigen::Vector2d& p) {
      return std::to_string(ox + (p[0] - arena[0]) * sc) + "," + std::to_string(oy + (arena[3] - p[1]) * sc);
    };
    svg << "<rect x='" << ox << "' y='" << oy << "' width='" << w << "' height='" << h
        << "' fill='white' stroke='black'/>\n<text x='" << ox << "' y='" << oy - 8 << "' font-size='14'>"
        << curves[c].label << "</text>\n";
    svg << "<circle cx='" << ox + (center[0] - arena[0]) * sc << "' cy='" << oy + (arena[3] - center[1]) * sc
        << "' r='" << r_o * sc << "' fill='#bbbbbb'/>\n";
    for (const auto& path : curves[c].paths) {
      svg << "<polyline fill='none' stroke='#1f60c0' stroke-width='1.5' points='";
      for (std::size_t i = 0; i < path.size(); i += 2) svg << px(path[i]) << ' ';
      svg << "'/>\n";
    }
  }
  svg << "</svg>\n";
  std::printf("wrote %s/atacom_static2d.csv and %s/atacom_static2d.svg\n", out_dir.c_str(), out_dir.c_str());
  return 0;
}
