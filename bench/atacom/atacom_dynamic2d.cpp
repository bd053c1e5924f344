// 2D dynamic environment (paper Sec. VII-B, Table II): a velocity-controlled point driven by the
// linear attractor u = Kp (p_t - p) through ATACOM among 2, 6 or 10 moving obstacles (FIXED
// circles or RANDOM motion) at LOW / MEDIUM / HIGH speed, with the obstacle velocity observed
// EXACT, by finite differences of noisy positions (FD), or not at all (NONE). Prints success
// rate and mean episode length laid out like Table II.
//   atacom_dynamic2d [--config configs/atacom/dynamic2d.yaml] [--episodes N]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "atacom/controller.hpp"
#include "config/config.hpp"

namespace ah = airhockey;
using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Dynamic2dConfig {
  double arena = 2.0, robot_max_speed = 1.0, obstacle_radius = 0.15, fixed_circle_radius = 0.25;
  double random_turn_rate = 3.0;
  std::vector<double> speed_scales{0.5, 1.0, 1.5};
  std::vector<int> obstacle_counts{2, 6, 10};
  double kp = 2.0, target_tolerance = 0.05, start_clearance = 0.35, min_target_distance = 1.0;
  double fd_noise_std = 0.03, collision_tolerance = 0.0;
  int episodes = 1000, horizon = 1000;
  double rate_hz = 100.0, lambda = 20.0, beta = 4.0, slack_tolerance = 1e-6;
  bool drift_clipping = true;
  int seed = 1;
};

void read_config(ah::config::Node& n, Dynamic2dConfig& c) {
  const ah::config::Range pos{1e-9, 1e9}, nonneg{0.0, 1e9};
  n.optional("arena", c.arena, pos).optional("robot_max_speed", c.robot_max_speed, pos)
      .optional("obstacle_radius", c.obstacle_radius, pos).optional("fixed_circle_radius", c.fixed_circle_radius, pos)
      .optional("random_turn_rate", c.random_turn_rate, nonneg).optional("speed_scales", c.speed_scales, pos)
      .optional("obstacle_counts", c.obstacle_counts, ah::config::Range{1, 100}).optional("kp", c.kp, pos)
      .optional("target_tolerance", c.target_tolerance, pos).optional("start_clearance", c.start_clearance, nonneg)
      .optional("min_target_distance", c.min_target_distance, nonneg).optional("fd_noise_std", c.fd_noise_std, nonneg)
      .optional("collision_tolerance", c.collision_tolerance, nonneg).optional("episodes", c.episodes, ah::config::Range{1, 1e7})
      .optional("horizon", c.horizon, ah::config::Range{1, 1e7}).optional("rate_hz", c.rate_hz, pos)
      .optional("lambda", c.lambda, pos).optional("beta", c.beta, pos).optional("slack_tolerance", c.slack_tolerance, pos)
      .optional("drift_clipping", c.drift_clipping).optional("seed", c.seed);
}

enum class Motion { fixed, random };
struct Cell { double success = 0, length = 0; };

Cell run_cell(const Dynamic2dConfig& c, Motion motion, double speed_scale, int n_obs, ah::atacom::VelocityObservation obs,
              unsigned seed) {
  const double r_o = c.obstacle_radius, L = c.arena, dt = 1.0 / c.rate_hz;
  ah::atacom::ConstraintSet set(2, 2 * n_obs);
  set.add_inequality("obstacles", n_obs, [n_obs, r_o](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& z,
                                                      Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> jq, Eigen::Ref<MatrixXd> jz) {
    for (int i = 0; i < n_obs; ++i) {
      const Eigen::Vector2d d = q - z.segment<2>(2 * i);
      const double n = std::max(d.norm(), 1e-9);
      v[i] = r_o - n;
      jq.row(i) = -d.transpose() / n;
      jz.block<1, 2>(i, 2 * i) = d.transpose() / n;
    }
  });
  set.add_inequality("walls", 4, [L](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&,
                                     Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> jq, Eigen::Ref<MatrixXd>) {
    v << -q[0], q[0] - L, -q[1], q[1] - L;
    jq << -1, 0, 1, 0, 0, -1, 0, 1;
  });
  ah::atacom::AtacomConfig ac;
  ac.lambda = c.lambda;
  ac.beta = c.beta;
  ac.slack_tolerance = c.slack_tolerance;
  ac.drift_clipping = c.drift_clipping;
  ac.velocity_observation = obs;
  ac.period = dt;
  ac.velocity_limit = {c.robot_max_speed, c.robot_max_speed};
  ah::atacom::AtacomController ctl(std::make_shared<ah::atacom::VelocityControlledSystem>(2), set, ac);

  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double v_obs = speed_scale * c.robot_max_speed;
  VectorXd q(2), z(2 * n_obs), zd(2 * n_obs), z_obs(2 * n_obs), a(2), us(2), center(2 * n_obs), phase(n_obs),
      heading(n_obs);
  Cell cell;
  for (int ep = 0; ep < c.episodes; ++ep) {
    // Robot, target and obstacles: obstacles keep start_clearance (plus their circle) from both.
    Eigen::Vector2d target;
    do {
      q << 0.1 * L + 0.8 * L * u01(rng), 0.1 * L + 0.8 * L * u01(rng);
      target << 0.1 * L + 0.8 * L * u01(rng), 0.1 * L + 0.8 * L * u01(rng);
    } while ((target - q.head<2>()).norm() < c.min_target_distance);
    const double keep = c.start_clearance + (motion == Motion::fixed ? c.fixed_circle_radius : 0.0);
    for (int i = 0; i < n_obs; ++i) {
      Eigen::Vector2d p;
      do {
        p << L * u01(rng), L * u01(rng);
      } while ((p - q.head<2>()).norm() < keep || (p - target).norm() < keep);
      center.segment<2>(2 * i) = p;
      phase[i] = 2 * M_PI * u01(rng);
      heading[i] = 2 * M_PI * u01(rng);
    }
    auto place = [&](double t) {
      for (int i = 0; i < n_obs; ++i) {
        if (motion == Motion::fixed) {
          // Circle of radius R at speed v_obs around the initial centre, random direction by index.
          const double w = (i % 2 ? 1.0 : -1.0) * v_obs / c.fixed_circle_radius, th = phase[i] + w * t;
          z.segment<2>(2 * i) = center.segment<2>(2 * i) + c.fixed_circle_radius * Eigen::Vector2d(std::cos(th), std::sin(th));
          zd.segment<2>(2 * i) = c.fixed_circle_radius * w * Eigen::Vector2d(-std::sin(th), std::cos(th));
        }
      }
    };
    if (motion == Motion::fixed) {
      place(0.0);
    } else {
      z = center;
      for (int i = 0; i < n_obs; ++i) zd.segment<2>(2 * i) = v_obs * Eigen::Vector2d(std::cos(heading[i]), std::sin(heading[i]));
    }
    ctl.reset();
    int steps = 0;
    bool success = false, collided = false;
    for (; steps < c.horizon; ++steps) {
      if ((q.head<2>() - target).norm() < c.target_tolerance) {
        success = true;
        break;
      }
      a = c.kp * (target - q.head<2>());
      // What the controller sees.
      z_obs = z;
      if (obs == ah::atacom::VelocityObservation::finite_difference)
        for (int i = 0; i < 2 * n_obs; ++i) z_obs[i] += c.fd_noise_std * gauss(rng);
      ctl.step(q, z_obs, zd, a, us);
      // True motion.
      q += dt * us;
      if (motion == Motion::fixed) {
        place((steps + 1) * dt);
      } else {
        for (int i = 0; i < n_obs; ++i) {
          heading[i] += c.random_turn_rate * std::sqrt(dt) * gauss(rng);
          zd.segment<2>(2 * i) = v_obs * Eigen::Vector2d(std::cos(heading[i]), std::sin(heading[i]));
          z.segment<2>(2 * i) += dt * zd.segment<2>(2 * i);
          for (int d = 0; d < 2; ++d) {
            double& p = z[2 * i + d];
            if (p < 0.0 || p > L) {
              p = std::clamp(p, 0.0, L);
              heading[i] = d == 0 ? M_PI - heading[i] : -heading[i];
            }
          }
        }
      }
      for (int i = 0; i < n_obs; ++i)
        if ((q.head<2>() - z.segment<2>(2 * i)).norm() < r_o - c.collision_tolerance) collided = true;
      if (collided) {
        ++steps;
        break;
      }
    }
    if (!collided && !success && (q.head<2>() - target).norm() < c.target_tolerance) success = true;
    cell.success += success ? 1.0 : 0.0;
    cell.length += steps;
  }
  cell.success /= c.episodes;
  cell.length /= c.episodes;
  return cell;
}

int main(int argc, char** argv) {
  std::string config_path = "configs/atacom/dynamic2d.yaml";
  int episodes = -1;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--config")) config_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--episodes")) episodes = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: %s [--config FILE] [--episodes N]\n", argv[0]);
      return 2;
    }
  }
  Dynamic2dConfig c;
  try {
    c = ah::config::load_config_file<Dynamic2dConfig>(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  if (episodes > 0) c.episodes = episodes;
  using VO = ah::atacom::VelocityObservation;
  const VO obs_modes[] = {VO::exact, VO::finite_difference, VO::none};
  const char* speed_names[] = {"LOW", "MEDIUM", "HIGH"};
  const auto t0 = std::chrono::steady_clock::now();
  std::printf("2D dynamic environment: %d episodes per cell, horizon %d, %.0f Hz\n", c.episodes, c.horizon, c.rate_hz);
  std::printf("%-7s %3s | %-23s | %-26s || %-23s | %-26s\n", "", "", "FIXED success rate", "FIXED episode length",
              "RANDOM success rate", "RANDOM episode length");
  std::printf("%-7s %3s | %7s %7s %7s | %8s %8s %8s || %7s %7s %7s | %8s %8s %8s\n", "speed", "#", "Exact", "FD", "None",
              "Exact", "FD", "None", "Exact", "FD", "None", "Exact", "FD", "None");
  unsigned seed = static_cast<unsigned>(c.seed);
  for (std::size_t si = 0; si < c.speed_scales.size(); ++si) {
    for (int n : c.obstacle_counts) {
      Cell cells[2][3];
      for (int m = 0; m < 2; ++m)
        for (int o = 0; o < 3; ++o)
          cells[m][o] = run_cell(c, m == 0 ? Motion::fixed : Motion::random, c.speed_scales[si], n, obs_modes[o], seed + 1000u * static_cast<unsigned>(si) + static_cast<unsigned>(n));
      std::printf("%-7s %3d | %7.2f %7.2f %7.2f | %8.2f %8.2f %8.2f || %7.2f %7.2f %7.2f | %8.2f %8.2f %8.2f\n",
                  si < 3 ? speed_names[si] : "?", n, cells[0][0].success, cells[0][1].success, cells[0][2].success,
                  cells[0][0].length, cells[0][1].length, cells[0][2].length, cells[1][0].success, cells[1][1].success,
                  cells[1][2].success, cells[1][0].length, cells[1][1].length, cells[1][2].length);
      std::fflush(stdout);
    }
  }
  std::printf("total %.1f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
