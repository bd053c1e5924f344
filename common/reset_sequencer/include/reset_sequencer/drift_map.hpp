#pragma once
// Where a free puck drifts: a grid over the table of the puck's net acceleration (air flow,
// table tilt, friction and damping together), measured on line from the puck estimates while
// nothing touches the puck. The reset sequencer places a puck upstream of a target where the
// table does not hold it, and predicts where a slowly moving puck will be when the PA10 arrives.
//
// Measurement: the samples of one free track (stamp, position) are split into windows of
// window_s; a least-squares parabola per axis over each window gives one acceleration, filed under
// the window's mean position. A window with a gap, too few samples or a poor fit (a bounce, a
// contact) is dropped. Each cell keeps a running mean over its last max_fits fits.
// Units: metres, seconds, m/s^2; positions in the TABLE frame; stamps int64 ns. No I/O; never
// throws after construction.
#include <cstdint>
#include <string>
#include <vector>

namespace airhockey::reset_sequencer {

struct DriftMapConfig {
  double cell_m = 0.1;           ///< grid cell size [m]
  double half_length = 1.0;      ///< the grid covers |x| <= half_length, |y| <= half_width [m]
  double half_width = 0.52;
  double window_s = 1.0;         ///< one acceleration per this much free track [s]
  int min_samples = 20;          ///< per window
  double max_gap_s = 0.1;        ///< a longer gap between samples ends the window [s]
  double max_residual_m = 0.004; ///< RMS residual of the parabola beyond this: dropped [m]
  int min_fits = 3;              ///< a cell is known after this many fits
  int max_fits = 50;             ///< running mean over about this many fits (then forgetting)
  int min_placements = 2;        ///< a cell's placement offset is used after this many
  int max_placements = 10;       ///< running mean over about this many placements
};

/// Throws std::invalid_argument for a non-positive size or count.
void validate(const DriftMapConfig& c);

class DriftMap {
 public:
  explicit DriftMap(const DriftMapConfig& config = {});

  /// A sample of a free puck (nothing touches it). Older or equal stamps are ignored.
  void add(std::int64_t stamp_ns, double x, double y);
  /// The track is not free any more (contact, the PA10, a lost estimate): the window restarts.
  void break_track();

  /// The net acceleration of a free puck at (x, y) [m/s^2]; false (and 0) where the cell is not
  /// known yet (fewer than min_fits) or outside the grid.
  bool acceleration(double x, double y, double& ax, double& ay) const;
  /// Fits in the cell of (x, y) (0 outside the grid).
  int fits(double x, double y) const;

  /// A placement: the puck released at rest at (release_x, release_y) was seen at (seen_x, seen_y)
  /// a fixed time later (when the PA10 had retracted). Filed under the release point's cell.
  void add_placement(double release_x, double release_y, double seen_x, double seen_y);
  /// The mean displacement of a puck released in the cell of (x, y) [m]; false (and 0) until the
  /// cell has min_placements of them.
  bool placement_offset(double x, double y, double& dx, double& dy) const;
  int placements(double x, double y) const;
  /// Windows fitted / dropped so far.
  std::uint64_t windows_fitted() const { return fitted_; }
  std::uint64_t windows_dropped() const { return dropped_; }
  const DriftMapConfig& config() const { return config_; }

  /// What the map has learned (each cell's accelerations, placement offsets and their counts), as
  /// text: a header line with the version and the grid, then one line per cell that has anything.
  /// The open track is not part of it. Changes with every fit and placement (revision()).
  std::string to_text() const;
  /// Replaces what the map has learned with `text` from to_text() of a map with the same grid
  /// (cell_m, half_length, half_width). False, with the reason in `why` and the map unchanged, for
  /// anything else: another version or grid, a malformed line, a cell index outside the grid, a
  /// count below 0 or a non-finite value, an acceleration above 10 m/s^2, an offset above 1 m.
  bool from_text(const std::string& text, std::string& why);
  /// Counts every fit and placement: what to_text() holds changed when this did.
  std::uint64_t revision() const { return revision_; }

 private:
  struct Cell {
    double ax = 0.0, ay = 0.0;
    int n = 0;
    double dx = 0.0, dy = 0.0;  // placement offset
    int placed = 0;
  };
  struct Sample {
    double t, x, y;  // t [s] from the window's first sample
  };
  int index(double x, double y) const;
  void close_window();

  DriftMapConfig config_;
  int nx_ = 0, ny_ = 0;
  std::vector<Cell> cells_;
  std::vector<Sample> window_;
  std::int64_t window_start_ns_ = 0, last_ns_ = 0;
  bool have_last_ = false;
  std::uint64_t fitted_ = 0, dropped_ = 0;
  std::uint64_t revision_ = 0;
};

}  // namespace airhockey::reset_sequencer
