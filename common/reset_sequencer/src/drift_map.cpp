#include "reset_sequencer/drift_map.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

namespace airhockey::reset_sequencer {

void validate(const DriftMapConfig& c) {
  if (!(c.cell_m > 0.0) || !(c.half_length > 0.0) || !(c.half_width > 0.0) || !(c.window_s > 0.0) ||
      !(c.max_gap_s > 0.0) || !(c.max_residual_m > 0.0) || c.min_samples < 4 || c.min_fits < 1 ||
      c.max_fits < c.min_fits || c.min_placements < 1 || c.max_placements < c.min_placements)
    throw std::invalid_argument("drift map: sizes and times must be > 0, min_samples >= 4, 1 <= min_fits <= max_fits");
}

DriftMap::DriftMap(const DriftMapConfig& config) : config_(config) {
  validate(config_);
  nx_ = static_cast<int>(std::ceil(2.0 * config_.half_length / config_.cell_m));
  ny_ = static_cast<int>(std::ceil(2.0 * config_.half_width / config_.cell_m));
  cells_.assign(static_cast<std::size_t>(nx_ * ny_), Cell{});
  window_.reserve(512);
}

int DriftMap::index(double x, double y) const {
  if (!std::isfinite(x) || !std::isfinite(y) || std::abs(x) > config_.half_length || std::abs(y) > config_.half_width)
    return -1;
  const int i = std::min(nx_ - 1, static_cast<int>((x + config_.half_length) / config_.cell_m));
  const int j = std::min(ny_ - 1, static_cast<int>((y + config_.half_width) / config_.cell_m));
  return i * ny_ + j;
}

void DriftMap::break_track() {
  window_.clear();
  have_last_ = false;
}

void DriftMap::add(std::int64_t stamp_ns, double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) {
    break_track();
    return;
  }
  if (have_last_ && stamp_ns <= last_ns_) return;
  if (have_last_ && static_cast<double>(stamp_ns - last_ns_) * 1e-9 > config_.max_gap_s) window_.clear();
  have_last_ = true;
  last_ns_ = stamp_ns;
  if (window_.empty()) window_start_ns_ = stamp_ns;
  window_.push_back({static_cast<double>(stamp_ns - window_start_ns_) * 1e-9, x, y});
  if (window_.back().t >= config_.window_s) close_window();
}

void DriftMap::close_window() {
  const int n = static_cast<int>(window_.size());
  if (n < config_.min_samples) {
    ++dropped_;
    window_.clear();
    return;
  }
  // Least squares of p(t) = p0 + v (t - tm) + a/2 (t - tm)^2 per axis, tm the mean time.
  double tm = 0.0, xm = 0.0, ym = 0.0;
  for (const auto& s : window_) {
    tm += s.t;
    xm += s.x;
    ym += s.y;
  }
  tm /= n;
  xm /= n;
  ym /= n;
  Eigen::MatrixXd a(n, 3);
  Eigen::MatrixXd b(n, 2);
  for (int k = 0; k < n; ++k) {
    const double dt = window_[static_cast<std::size_t>(k)].t - tm;
    a(k, 0) = 1.0;
    a(k, 1) = dt;
    a(k, 2) = 0.5 * dt * dt;
    b(k, 0) = window_[static_cast<std::size_t>(k)].x;
    b(k, 1) = window_[static_cast<std::size_t>(k)].y;
  }
  window_.clear();
  const Eigen::MatrixXd coef = a.colPivHouseholderQr().solve(b);
  const double rms = std::sqrt((a * coef - b).squaredNorm() / n);
  const int c = index(xm, ym);
  if (!coef.allFinite() || rms > config_.max_residual_m || c < 0) {
    ++dropped_;
    return;
  }
  ++fitted_;
  ++revision_;
  Cell& cell = cells_[static_cast<std::size_t>(c)];
  if (cell.n < config_.max_fits) ++cell.n;
  const double w = 1.0 / cell.n;
  cell.ax += w * (coef(2, 0) - cell.ax);
  cell.ay += w * (coef(2, 1) - cell.ay);
}

bool DriftMap::acceleration(double x, double y, double& ax, double& ay) const {
  ax = ay = 0.0;
  const int c = index(x, y);
  if (c < 0) return false;
  const Cell& cell = cells_[static_cast<std::size_t>(c)];
  if (cell.n < config_.min_fits) return false;
  ax = cell.ax;
  ay = cell.ay;
  return true;
}

void DriftMap::add_placement(double release_x, double release_y, double seen_x, double seen_y) {
  const int c = index(release_x, release_y);
  if (c < 0 || !std::isfinite(seen_x) || !std::isfinite(seen_y)) return;
  Cell& cell = cells_[static_cast<std::size_t>(c)];
  ++revision_;
  if (cell.placed < config_.max_placements) ++cell.placed;
  const double w = 1.0 / cell.placed;
  cell.dx += w * ((seen_x - release_x) - cell.dx);
  cell.dy += w * ((seen_y - release_y) - cell.dy);
}

bool DriftMap::placement_offset(double x, double y, double& dx, double& dy) const {
  dx = dy = 0.0;
  const int c = index(x, y);
  if (c < 0) return false;
  const Cell& cell = cells_[static_cast<std::size_t>(c)];
  if (cell.placed < config_.min_placements) return false;
  dx = cell.dx;
  dy = cell.dy;
  return true;
}

int DriftMap::placements(double x, double y) const {
  const int c = index(x, y);
  return c < 0 ? 0 : cells_[static_cast<std::size_t>(c)].placed;
}

int DriftMap::fits(double x, double y) const {
  const int c = index(x, y);
  return c < 0 ? 0 : cells_[static_cast<std::size_t>(c)].n;
}

namespace {
constexpr const char* kTextHeader = "airhockey-drift-map 1";
}  // namespace

std::string DriftMap::to_text() const {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "%s cell_m %.17g half_length %.17g half_width %.17g\n", kTextHeader, config_.cell_m,
                config_.half_length, config_.half_width);
  out += line;
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    const Cell& c = cells_[i];
    if (c.n == 0 && c.placed == 0) continue;
    std::snprintf(line, sizeof line, "cell %zu %.17g %.17g %d %.17g %.17g %d\n", i, c.ax, c.ay, c.n, c.dx, c.dy, c.placed);
    out += line;
  }
  return out;
}

bool DriftMap::from_text(const std::string& text, std::string& why) {
  std::istringstream in(text);
  std::string header;
  if (!std::getline(in, header)) {
    why = "empty";
    return false;
  }
  std::istringstream h(header);
  std::string name, version, k1, k2, k3;
  double cell_m = 0.0, half_length = 0.0, half_width = 0.0;
  h >> name >> version >> k1 >> cell_m >> k2 >> half_length >> k3 >> half_width;
  if (h.fail() || name + " " + version != kTextHeader || k1 != "cell_m" || k2 != "half_length" || k3 != "half_width") {
    why = "not a drift map of this version (first line: '" + header.substr(0, 80) + "')";
    return false;
  }
  const auto same = [](double a, double b) { return std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(b)); };
  if (!same(cell_m, config_.cell_m) || !same(half_length, config_.half_length) || !same(half_width, config_.half_width)) {
    why = "another grid (cell_m " + std::to_string(cell_m) + ", half_length " + std::to_string(half_length) +
          ", half_width " + std::to_string(half_width) + ")";
    return false;
  }
  std::vector<Cell> cells(cells_.size());
  std::string line;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    std::istringstream l(line);
    std::string tag;
    long long index = -1;
    Cell c;
    const bool parsed = static_cast<bool>(l >> tag >> index >> c.ax >> c.ay >> c.n >> c.dx >> c.dy >> c.placed);
    std::string rest;
    const bool extra = parsed && static_cast<bool>(l >> rest);
    const auto finite = [](double v, double bound) { return std::isfinite(v) && std::abs(v) <= bound; };
    if (!parsed || tag != "cell" || extra || index < 0 || index >= static_cast<long long>(cells.size()) || c.n < 0 ||
        c.placed < 0 || !finite(c.ax, 10.0) || !finite(c.ay, 10.0) || !finite(c.dx, 1.0) || !finite(c.dy, 1.0)) {
      why = "line " + std::to_string(number) + " is not a valid cell: '" + line.substr(0, 120) + "'";
      return false;
    }
    c.n = std::min(c.n, config_.max_fits);
    c.placed = std::min(c.placed, config_.max_placements);
    cells[static_cast<std::size_t>(index)] = c;
  }
  cells_ = std::move(cells);
  ++revision_;
  return true;
}

}  // namespace airhockey::reset_sequencer
