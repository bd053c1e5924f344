// The campaign report: CSV reading, the figures, and the report folder (report.hpp).
#include "campaign_report/report.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <system_error>
#include <tuple>
#include <utility>

#include "runtime/durable_file.hpp"

namespace airhockey::campaign_report {
namespace {

namespace fs = std::filesystem;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
// A point this close below an inner cell edge [cell widths] counts as on it: decimal edges such
// as x = -0.5 m are not exact in binary and may land an ulp either side.
constexpr double kEdgeSlack = 1e-9;

// ---------------------------------------------------------------------------------------------
// Numbers as text, locale-independent (std::to_chars).

// Shortest round-trip form ("0.1", "1e-05", "nan").
std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
// `digits` significant digits ("3.21e-05", "-0.0123").
std::string sig(double v, int digits = 3) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, digits);
  return std::string(buf, r.ptr);
}
// `decimals` digits after the point ("0.50").
std::string fixed(double v, int decimals = 2) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  return std::string(buf, r.ptr);
}
std::string num(int v) { return std::to_string(v); }
// A value for a gnuplot data file: "?" (the missing marker) unless finite.
std::string dat(double v) { return std::isfinite(v) ? num(v) : "?"; }

// A rate for a table: "0.50", "-" when unknown (negative or nan).
std::string rate_text(double r) { return (std::isnan(r) || r < 0.0) ? "-" : fixed(r, 2); }
// A constraint value for a table: "-" when nan (no episodes).
std::string value_text(double v) { return std::isnan(v) ? "-" : sig(v, 3); }

// ---------------------------------------------------------------------------------------------
// CSV reading: columns by header name, every field checked, errors naming file and line.

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    fields.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return fields;
}

// The fields of one row, parsed by column name.
class Fields {
 public:
  Fields(const std::string& path, int line, const std::map<std::string, std::size_t>& columns,
         const std::vector<std::string>& fields)
      : path_(path), line_(line), columns_(columns), fields_(fields) {}

  [[noreturn]] void fail(const std::string& column, const std::string& what) const {
    throw std::runtime_error("campaign_report: " + path_ + " line " + std::to_string(line_) +
                             ": column " + column + ": " + what);
  }
  bool has(const std::string& column) const { return columns_.count(column) > 0; }
  const std::string& text(const std::string& column) const {
    const auto it = columns_.find(column);
    if (it == columns_.end()) throw std::logic_error("campaign_report: no column " + column);
    return fields_[it->second];
  }
  std::int64_t integer(const std::string& column, std::int64_t lo, std::int64_t hi) const {
    const std::string& s = text(column);
    std::int64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
      fail(column, "not an integer: '" + s + "'");
    if (v < lo || v > hi)
      fail(column, s + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return v;
  }
  int small(const std::string& column, int lo = 0, int hi = std::numeric_limits<int>::max()) const {
    return static_cast<int>(integer(column, lo, hi));
  }
  std::int64_t count(const std::string& column) const {
    return integer(column, 0, std::numeric_limits<std::int64_t>::max());
  }
  std::uint64_t unsigned_integer(const std::string& column) const {
    const std::string& s = text(column);
    std::uint64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
      fail(column, "not an unsigned integer: '" + s + "'");
    return v;
  }
  double real(const std::string& column) const {
    const std::string& s = text(column);
    double v = 0.0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
      fail(column, "not a number: '" + s + "'");
    return v;
  }

 private:
  const std::string& path_;
  int line_;
  const std::map<std::string, std::size_t>& columns_;
  const std::vector<std::string>& fields_;
};

// The rows of a CSV file with the required `columns`, each made by `make(Fields)`.
template <class Row, class Make>
std::vector<Row> read_table(const std::string& path, const std::vector<std::string>& columns,
                            Make make) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("campaign_report: cannot open " + path);
  const auto where = [&path](int line) {
    return "campaign_report: " + path + " line " + std::to_string(line) + ": ";
  };

  std::vector<Row> rows;
  std::map<std::string, std::size_t> index;  // column name -> field position
  std::size_t header_size = 0;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    const std::vector<std::string> fields = split(line);

    // The header: every required column once.
    if (header_size == 0) {
      header_size = fields.size();
      for (std::size_t i = 0; i < fields.size(); ++i)
        if (!index.emplace(fields[i], i).second)
          throw std::runtime_error(where(line_no) + "column " + fields[i] + " twice in the header");
      for (const std::string& c : columns)
        if (index.count(c) == 0)
          throw std::runtime_error(where(line_no) + "no column " + c + " in the header");
      continue;
    }

    // A last row without its newline was torn by a crash of the writer: not a completed row
    // (the coordinator's own reading of its files).
    if (in.eof()) break;
    if (fields.size() != header_size)
      throw std::runtime_error(where(line_no) + std::to_string(fields.size()) +
                               " fields, the header has " + std::to_string(header_size));
    rows.push_back(make(Fields(path, line_no, index, fields)));
  }
  if (in.bad()) throw std::runtime_error("campaign_report: cannot read " + path);
  return rows;
}

// ---------------------------------------------------------------------------------------------
// Files: written to NAME.tmp and renamed.

void write_atomically(const fs::path& path, const std::string& content) {
  runtime::write_file_durably(path.string(), content);
}

// A word for /bin/sh: single-quoted.
std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// ---------------------------------------------------------------------------------------------
// gnuplot: found and its terminal chosen once per process.

struct Gnuplot {
  bool available = false;
  std::string terminal;  // "pngcairo" or "png"
};

const Gnuplot& gnuplot() {
  static const Gnuplot g = [] {
    Gnuplot found;
    for (const char* terminal : {"pngcairo", "png"}) {
      const std::string probe = std::string("gnuplot -e \"set terminal ") + terminal +
                                "\" </dev/null >/dev/null 2>&1";
      if (std::system(probe.c_str()) == 0) {
        found.available = true;
        found.terminal = terminal;
        break;
      }
    }
    return found;
  }();
  return g;
}

// The terminal lines of a script: the probed terminal, pngcairo where there is no gnuplot here.
std::string terminal_lines(int width, int height) {
  const std::string size = " size " + num(width) + "," + num(height);
  const bool cairo = !gnuplot().available || gnuplot().terminal == "pngcairo";
  return std::string("set terminal ") + (cairo ? "pngcairo" : "png") + size +
         (cairo ? " font \"sans,11\"" : "") + "\nset termoption noenhanced\n";
}

// Runs `script` in `dir`, its picture to `png` (via png.tmp). Empty on success, else the reason.
std::string run_gnuplot(const fs::path& dir, const std::string& script, const std::string& png) {
  if (!gnuplot().available) return script + ": no gnuplot with a png terminal on PATH";
  const std::string tmp = png + ".tmp", log = script + ".log";
  const std::string command = "cd " + shell_quote(dir.string()) + " && gnuplot -e " +
                              shell_quote("out='" + tmp + "'") + " " + shell_quote(script) +
                              " </dev/null >" + shell_quote(log) + " 2>&1";
  const int status = std::system(command.c_str());

  // The last line of gnuplot's output, for the reason.
  std::string last, line;
  {
    std::ifstream in(dir / log);
    while (std::getline(in, line))
      if (!trim(line).empty()) last = trim(line);
  }
  std::error_code ec;
  fs::remove(dir / log, ec);

  const bool exited_ok = status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 0;
  bool written = fs::is_regular_file(dir / tmp, ec);
  if (written) {
    const auto size = fs::file_size(dir / tmp, ec);
    written = !ec && size > 0;
  }
  if (!exited_ok || !written) {
    fs::remove(dir / tmp, ec);
    const std::string why =
        !exited_ok ? (status != -1 && WIFEXITED(status)
                          ? "gnuplot failed (exit status " + num(WEXITSTATUS(status)) + ")"
                          : "gnuplot did not run to its end")
                   : "gnuplot wrote no picture";
    return script + ": " + why + (last.empty() ? "" : ": " + last);
  }
  fs::rename(dir / tmp, dir / png, ec);
  if (ec) return script + ": cannot rename " + tmp + " to " + png;
  return "";
}

// ---------------------------------------------------------------------------------------------
// The learning curve (paper Fig. 11): data blocks for gnuplot's `index`, then the script.

struct Picture {
  std::string dat, gp;  // file contents
};

Picture learning_curve(const CampaignFigures& f, const ReportOptions& o) {
  Picture p;
  p.dat = "# Learning curve of a fine-tuning campaign (campaign_report); '?' = unknown.\n";
  int next_index = 0, evaluations_index = -1, training_index = -1;
  bool any_truth = false;
  double x_max = 0.0;

  // Block: the evaluations.
  if (!f.evaluations.empty()) {
    evaluations_index = next_index++;
    p.dat += "# evaluation finetune_episodes success_rate success_rate_truth mean_puck_speed[m/s] "
             "max_constraint\n";
    for (const EvaluationRow& e : f.evaluations) {
      const bool truth = !std::isnan(e.success_rate_truth) && e.success_rate_truth >= 0.0;
      any_truth = any_truth || truth;
      x_max = std::max(x_max, static_cast<double>(e.finetune_episodes));
      p.dat += num(e.evaluation) + " " + num(e.finetune_episodes) + " " + dat(e.success_rate) + " " +
               (truth ? dat(e.success_rate_truth) : "?") + " " + dat(e.mean_puck_speed) + " " +
               dat(e.max_constraint) + "\n";
    }
  }
  // Block: the moving average of training success.
  if (!f.training.empty()) {
    if (next_index > 0) p.dat += "\n\n";
    training_index = next_index++;
    p.dat += "# finetune_episodes training_success_moving_average(" + num(o.training_window) +
             " episodes)\n";
    for (const TrainingPoint& t : f.training) {
      x_max = std::max(x_max, static_cast<double>(t.finetune_episodes));
      p.dat += num(t.finetune_episodes) + " " + num(t.success_average) + "\n";
    }
  }

  x_max = std::max(x_max, 10.0);
  const double pad = 0.02 * x_max;
  std::string& g = p.gp;
  g = "# Learning curve (paper Fig. 11) from learning_curve.dat: gnuplot learning_curve.gp\n"
      "if (!exists(\"out\")) out = \"learning_curve.png\"\n";
  g += terminal_lines(1200, 900);
  g += "set output out\ndat = \"learning_curve.dat\"\nset datafile missing \"?\"\n"
       "set grid\nset xlabel \"fine-tuning episodes\"\n"
       "set xrange [" + num(-pad) + ":" + num(x_max + pad) + "]\n";
  g += "set multiplot title \"Fine-tuning campaign: " + num(f.episodes) + " episodes, " +
       num(f.finetune.episodes) + " fine-tuning, " + num(static_cast<int>(f.evaluations.size())) +
       " evaluations\"\n";

  // Top: success rates.
  g += "\n# Success rate\nset origin 0, 0.38\nset size 1, 0.6\n"
       "set title \"Success rate against fine-tuning episodes\"\nset ylabel \"success rate\"\n"
       "set yrange [-0.02:1.25]\nset ytics 0, 0.2, 1\n"
       "set key inside top center horizontal maxrows 2 width 2\n";  // above y = 1: the key
  std::vector<std::string> clauses;
  if (evaluations_index >= 0) {
    const std::string idx = "dat index " + num(evaluations_index) + " using ";
    clauses.push_back(idx + "2:3 with linespoints lw 2 pt 7 ps 1.2 lc rgb \"#1f77b4\" "
                      "title \"evaluation success rate\"");
    if (any_truth)
      clauses.push_back(idx + "2:4 with linespoints lw 2 dt 3 pt 6 ps 1.2 lc rgb \"#2ca02c\" "
                        "title \"ground-truth success rate\"");
  }
  if (f.pretrained_success >= 0.0)
    clauses.push_back(num(f.pretrained_success) + " with lines dt 2 lw 2 lc rgb \"#1f77b4\" "
                      "title \"pre-trained policy (evaluation 0)\"");
  if (training_index >= 0)
    clauses.push_back("dat index " + num(training_index) + " using 1:2 with lines lw 1.5 "
                      "lc rgb \"#ff7f0e\" title \"training success, moving average of " +
                      num(o.training_window) + " episodes\"");
  const auto plot = [&g](const std::vector<std::string>& c) {
    if (c.empty()) {
      // Nothing yet: empty axes with a note (a constant below a fixed y range draws nothing).
      g += "set yrange [0:1]\nset label 1 \"no data yet\" at graph 0.5, 0.5 center\n"
           "plot -1 notitle\nunset label 1\n";
      return;
    }
    g += "plot ";
    for (std::size_t i = 0; i < c.size(); ++i) g += (i ? ", \\\n     " : "") + c[i];
    g += "\n";
  };
  plot(clauses);

  // Bottom left: mean puck speed; bottom right: largest constraint value, per evaluation.
  const std::string idx = "dat index " + num(evaluations_index) + " using ";
  g += "\n# Mean puck speed\nset origin 0, 0\nset size 0.5, 0.38\nunset key\nset ytics auto\n"
       "set title \"Mean puck speed per evaluation\"\nset ylabel \"mean puck speed [m/s]\"\n"
       "set yrange [0:*]\n";
  clauses.clear();
  if (evaluations_index >= 0)
    clauses.push_back(idx + "2:5 with linespoints lw 2 pt 7 lc rgb \"#9467bd\" notitle");
  plot(clauses);
  g += "\n# Largest constraint value\nset origin 0.5, 0\nset size 0.5, 0.38\n"
       "set title \"Largest constraint value per evaluation (dashed: tolerance " +
       sig(o.violation_tolerance) + ")\"\n"
       "set ylabel \"largest k(s) [rad or m]\"\nset yrange [*:*]\n";
  clauses.clear();
  if (evaluations_index >= 0) {
    clauses.push_back(idx + "2:6 with linespoints lw 2 pt 7 lc rgb \"#d62728\" notitle");
    clauses.push_back(num(o.violation_tolerance) + " with lines dt 2 lc rgb \"black\" notitle");
  }
  plot(clauses);
  g += "unset multiplot\n";
  return p;
}

// ---------------------------------------------------------------------------------------------
// Success by start region (paper Fig. 12): one data block per evaluation block, one panel each
// for the selected ones.

Picture success_by_region(const CampaignFigures& f, const ReportOptions& o) {
  Picture p;
  const double x0 = o.start_x_min, x1 = o.start_x_max, y0 = -o.start_y_max, y1 = o.start_y_max;

  // Data: a row per cell.
  p.dat = "# Success rate per puck start cell, one block per evaluation (campaign_report).\n"
          "# rate -1: no episode in the cell.\n";
  for (std::size_t b = 0; b < f.regions.size(); ++b) {
    const RegionGrid& r = f.regions[b];
    if (b > 0) p.dat += "\n\n";
    p.dat += "# evaluation " + num(r.evaluation) + ": ix iy x_lo x_hi y_lo y_hi x_c y_c episodes "
             "successes rate label count\n";
    for (int iy = 0; iy < r.cells_y; ++iy)
      for (int ix = 0; ix < r.cells_x; ++ix) {
        const std::size_t c = static_cast<std::size_t>(iy * r.cells_x + ix);
        const double xl = grid_edge(x0, x1, r.cells_x, ix), xh = grid_edge(x0, x1, r.cells_x, ix + 1);
        const double yl = grid_edge(y0, y1, r.cells_y, iy), yh = grid_edge(y0, y1, r.cells_y, iy + 1);
        const double rate = r.rate(ix, iy);
        p.dat += num(ix) + " " + num(iy) + " " + num(xl) + " " + num(xh) + " " + num(yl) + " " +
                 num(yh) + " " + num(0.5 * (xl + xh)) + " " + num(0.5 * (yl + yh)) + " " +
                 num(r.episodes[c]) + " " + num(r.successes[c]) + " " + num(rate) + " " +
                 (rate < 0.0 ? "-" : fixed(rate, 2)) + " " + num(r.successes[c]) + "/" +
                 num(r.episodes[c]) + "\n";
      }
  }

  // Layout in pixels: panels of the region's aspect, the colour box right of the last one.
  const std::vector<int> panels = select_panels(static_cast<int>(f.regions.size()));
  const int n = std::max<int>(1, static_cast<int>(panels.size()));
  const int pw = 260;
  const int ph = std::clamp(static_cast<int>(std::lround(pw * (y1 - y0) / (x1 - x0))), 150, 800);
  const int gap = 60, right = 120, top = 140, bottom = 70;
  const int used = 80 + n * pw + (n - 1) * gap + right;
  const int width = std::max(700, used), left = 80 + (width - used) / 2;  // centred
  const int height = top + ph + bottom;
  const auto sx = [width](int px) { return num(static_cast<double>(px) / width); };
  const auto sy = [height](int px) { return num(1.0 - static_cast<double>(px) / height); };

  std::string& g = p.gp;
  g = "# Success rate by puck start cell (paper Fig. 12) from success_by_region.dat:\n"
      "#   gnuplot success_by_region.gp\n"
      "if (!exists(\"out\")) out = \"success_by_region.png\"\n";
  g += terminal_lines(width, height);
  g += "set output out\ndat = \"success_by_region.dat\"\n"
       "set multiplot title \"Success rate by puck start cell\\nx in [" + sig(x0, 4) + ", " +
       sig(x1, 4) + "] m, |y| <= " + sig(o.start_y_max, 5) + " m, " + num(o.grid_x) + " x " +
       num(o.grid_y) + " cells; grey: no episode\"\n";
  g += "set xrange [" + num(x0) + ":" + num(x1) + "]\nset yrange [" + num(y0) + ":" + num(y1) + "]\n"
       "set cbrange [0:1]\nset palette defined (0 \"#d73027\", 0.5 \"#ffffbf\", 1 \"#1a9850\")\n"
       "set xlabel \"x [m] (towards the opponent)\"\nunset key\nset tics out nomirror\n"
       "set tmargin at screen " + sy(top) + "\nset bmargin at screen " + sy(top + ph) + "\n";
  // Tics at the cell edges.
  const auto tics = [](const char* axis, double lo, double hi, int cells) {
    std::string t = std::string("set ") + axis + "tics (";
    for (int k = 0; k <= cells; ++k)
      t += (k ? ", " : "") + std::string("\"") + fixed(grid_edge(lo, hi, cells, k), 2) + "\" " +
           num(grid_edge(lo, hi, cells, k));
    return t + ") font \",9\"\n";
  };
  g += tics("x", x0, x1, o.grid_x) + tics("y", y0, y1, o.grid_y);

  for (int k = 0; k < n; ++k) {
    const int l = left + k * (pw + gap);
    g += "\n# Panel " + num(k + 1) + "\nset lmargin at screen " + sx(l) + "\nset rmargin at screen " +
         sx(l + pw) + "\n";
    g += k == 0 ? "set ylabel \"y [m]\"\n" : "unset ylabel\n";
    if (k == n - 1)
      g += "set colorbox user origin screen " + sx(l + pw + 20) + ", " + sy(top + ph) +
           " size screen " + num(18.0 / width) + ", " + num(static_cast<double>(ph) / height) +
           "\nset cblabel \"success rate\"\n";
    else
      g += "unset colorbox\n";

    if (panels.empty()) {
      g += "set title \"no evaluation episodes yet\"\nplot " + num(y0 - 1.0) + " notitle\n";
      continue;
    }
    const RegionGrid& r = f.regions[static_cast<std::size_t>(panels[static_cast<std::size_t>(k)])];
    const std::string after = r.finetune_episodes >= 0
                                  ? "after " + num(r.finetune_episodes) + " fine-tuning episodes"
                                  : "incomplete block";
    const std::string rate =
        r.total > 0 ? fixed(static_cast<double>(r.total_successes) / r.total, 2) : std::string("-");
    g += "set title \"evaluation " + num(r.evaluation) + "\\n" + after + "\\nsuccess " + rate +
         " (" + num(r.total_successes) + "/" + num(r.total) + ")" +
         (r.outside > 0 ? ", " + num(r.outside) + " outside" : std::string()) + "\"\n";
    const std::string d = "dat index " + num(panels[static_cast<std::size_t>(k)]) + " using ";
    g += "plot " + d + "($9>0?$7:1/0):8:(($4-$3)/2):(($6-$5)/2):11 with boxxyerror "
         "fs solid 1.0 border lc rgb \"white\" lc palette, \\\n"
         "     " + d + "($9>0?1/0:$7):8:(($4-$3)/2):(($6-$5)/2) with boxxyerror "
         "fs solid 1.0 border lc rgb \"white\" lc rgb \"#d9d9d9\", \\\n"
         "     " + d + "7:8:(stringcolumn(12)) with labels offset 0,0.4 font \",12\", \\\n"
         "     " + d + "7:8:(stringcolumn(13)) with labels offset 0,-0.8 font \",8\"\n";
  }
  g += "unset multiplot\n";
  return p;
}

// ---------------------------------------------------------------------------------------------
// constraints.csv and report.md.

const char* const kGroupRows[kNumConstraintGroups] = {"0-13", "14-16", "17-18", "19-20"};

// A picture of the report and why it was not drawn (empty: drawn).
struct PictureStatus {
  std::string name, title, why;
};

std::string constraints_csv(const CampaignFigures& f, const ReportOptions& o) {
  std::string csv = "group,rows,largest,episodes_violating,episodes,tolerance,largest_row\n";
  for (int k = 0; k < kNumConstraintGroups; ++k) {
    const GroupFigures& g = f.groups[static_cast<std::size_t>(k)];
    csv += g.name + "," + kGroupRows[k] + "," + num(g.largest) + "," + num(g.episodes_violating) + "," +
           num(f.episodes) + "," + num(o.violation_tolerance) + ",\n";
  }
  csv += "all,0-20," + num(f.all.largest) + "," + num(f.all.episodes_violating) + "," +
         num(f.episodes) + "," + num(o.violation_tolerance) + "," +
         (f.episodes > 0 ? row_name(f.largest_row) : std::string()) + "\n";
  return csv;
}

// resets.csv: figure, value ("nan": not recorded), the episodes it is over.
std::string resets_csv(const CampaignFigures& f) {
  const ResetFigures& r = f.resets;
  std::string csv = "figure,value,episodes\n";
  const auto line = [&csv](const char* figure, double value, int episodes) {
    csv += std::string(figure) + "," + num(value) + "," + num(episodes) + "\n";
  };
  const auto count = [&](const char* figure, const char* per_1000, int n) {
    line(figure, r.episodes > 0 ? n : kNan, r.episodes);
    line(per_1000, r.per_1000(n), r.episodes);
  };
  line("episodes_not_recorded", r.not_recorded, f.episodes);
  line("reset_sim_s_median", r.sim_s_median, r.episodes);
  line("reset_sim_s_p95", r.sim_s_p95, r.episodes);
  line("reset_attempts_mean", r.attempts_mean, r.episodes);
  line("resets_more_than_one_attempt", r.episodes > 0 ? r.more_than_one_attempt : kNan, r.episodes);
  count("reset_fault_pauses", "reset_fault_pauses_per_1000", r.fault_pauses);
  count("reset_faults", "reset_faults_per_1000", r.faults);
  count("operator_calls", "operator_calls_per_1000", r.operator_calls);
  count("operator_calls_not_seen", "operator_calls_not_seen_per_1000", r.calls_not_seen);
  count("operator_calls_out_of_reach", "operator_calls_out_of_reach_per_1000", r.calls_out_of_reach);
  count("operator_calls_other", "operator_calls_other_per_1000", r.calls_other);
  line("resets_off_target", r.episodes > 0 ? r.off_target : kNan, r.episodes);
  line("start_error_m_median", r.start_error_median, r.start_error_episodes);
  line("start_error_m_p95", r.start_error_p95, r.start_error_episodes);
  return csv;
}

// The Resets section of report.md.
std::string resets_markdown(const CampaignFigures& f) {
  const ResetFigures& r = f.resets;
  std::string md = "\n## Resets (before each episode)\n\n";
  if (f.episodes == 0) return md + "No episode yet.\n";
  if (r.episodes == 0)
    return md + "Not recorded: the " + num(f.episodes) +
           " rows of episodes.csv have no reset figures (a file from before the reset columns).\n";
  const auto or_not = [](double v, const std::string& text) {
    return std::isnan(v) ? std::string("not recorded") : text;
  };
  const auto share = [&r](int n) { return num(n) + " (" + fixed(100.0 * n / r.episodes, 1) + " %)"; };
  md += "Episodes with reset figures: **" + num(r.episodes) + "** of " + num(f.episodes);
  if (r.not_recorded > 0) md += " (" + num(r.not_recorded) + " not recorded: rows from before the reset columns)";
  md += ". Median and p95 by nearest rank.\n\n";
  md += "| figure | value |\n|---|---:|\n";
  md += "| reset time, plant time: median / p95 [s] | " +
        or_not(r.sim_s_median, sig(r.sim_s_median, 3) + " / " + sig(r.sim_s_p95, 3)) + " |\n";
  md += "| pick-and-place attempts per reset: mean | " + fixed(r.attempts_mean, 2) + " |\n";
  md += "| resets with more than 1 attempt | " + share(r.more_than_one_attempt) + " |\n";
  md += "| resets that ended off target (the episode started where the puck was) | " + share(r.off_target) + " |\n";
  md += "| puck start error, distance of the recorded start from the plan: median / p95 [m] | " +
        or_not(r.start_error_median, sig(r.start_error_median, 3) + " / " + sig(r.start_error_p95, 3)) + " |\n";

  md += "\n| operator intervention | count | per 1000 episodes |\n|---|---:|---:|\n";
  const auto row = [&md, &r](const std::string& what, int n) {
    md += "| " + what + " | " + num(n) + " | " + fixed(r.per_1000(n), 1) + " |\n";
  };
  row("reset fault: the campaign paused until an EPISODE_CLEAR_FAULT", r.fault_pauses);
  row("operator call: puck not seen by the vision (off the table or in a goal)", r.calls_not_seen);
  row("operator call: puck outside the PA10's reach", r.calls_out_of_reach);
  if (r.calls_other > 0) row("operator call: reason not recorded", r.calls_other);
  row("all", r.fault_pauses + r.operator_calls);
  if (r.faults != r.fault_pauses)
    md += "\nFaults latched by the sequencer: " + num(r.faults) + " (pauses above: " + num(r.fault_pauses) +
          "; they differ where the campaign paused for a fault of an earlier request, or took a fault "
          "status within 2 s of a clear for the cleared one's).\n";
  md += "\nData: `resets.csv`.\n";
  return md;
}

std::string markdown(const std::string& run_dir, const CampaignFigures& f, const ReportOptions& o,
                     const std::vector<PictureStatus>& pictures) {
  std::string md = "# Fine-tuning campaign report\n\nRun folder: `" + run_dir + "`\n\n";

  // Episodes per phase.
  md += "## Episodes\n\n";
  if (f.episodes == 0) md += "No episode yet.\n";
  if (f.episodes > 0) md += "| phase | episodes | successes | success rate | aborted attempts |\n|---|---:|---:|---:|---:|\n";
  const auto phase_row = [&md](const char* name, const PhaseFigures& p) {
    md += std::string("| ") + name + " | " + num(p.episodes) + " | " + num(p.successes) + " | " +
          (p.episodes > 0 ? fixed(static_cast<double>(p.successes) / p.episodes, 2) : "-") + " | " +
          num(p.repeated) + " |\n";
  };
  if (f.episodes > 0) {
    phase_row("collect", f.collect);
    phase_row("finetune", f.finetune);
    phase_row("evaluate", f.evaluate);
    phase_row("all", {f.episodes, f.collect.successes + f.finetune.successes + f.evaluate.successes,
                      f.collect.repeated + f.finetune.repeated + f.evaluate.repeated});
  }
  if (!f.terminations.empty()) {
    md += "\nTerminations:";
    bool first = true;
    for (const auto& [word, count] : f.terminations) {
      md += std::string(first ? " " : ", ") + word + " " + num(count);
      first = false;
    }
    md += ".\n";
  }
  if (f.episodes > 0)
    md += "\nEpisode time: " + fixed(f.sim_s / 3600.0, 2) + " h simulated, " +
          fixed(f.wall_s / 3600.0, 2) + " h wall clock.\n";

  // Evaluations.
  md += "\n## Evaluations\n\n";
  if (f.evaluations.empty()) {
    md += "No completed evaluation yet.\n";
  } else {
    md += "| evaluation | fine-tuning episodes | episodes | success rate | ground truth | mean return "
          "| mean puck speed [m/s] | largest constraint | episodes with a violation |\n"
          "|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const EvaluationRow& e : f.evaluations)
      md += "| " + num(e.evaluation) + " | " + num(e.finetune_episodes) + " | " + num(e.episodes) +
            " | " + rate_text(e.success_rate) + " | " + rate_text(e.success_rate_truth) + " | " +
            sig(e.mean_return, 4) + " | " + fixed(e.mean_puck_speed, 2) + " | " +
            value_text(e.max_constraint) + " | " + num(e.violation_episodes) + " |\n";
    const EvaluationRow& last = f.evaluations.back();
    md += "\nLast evaluation (" + num(last.evaluation) + ", after " + num(last.finetune_episodes) +
          " fine-tuning episodes): success rate **" + rate_text(f.last_eval_success) + "**";
    if (f.pretrained_success >= 0.0)
      md += "; pre-trained policy (evaluation 0): " + rate_text(f.pretrained_success);
    md += ".\n";
  }
  for (const RegionGrid& r : f.regions)
    if (r.finetune_episodes < 0)
      md += "\nEvaluation " + num(r.evaluation) + " is incomplete: " + num(r.total) +
            " episodes so far, success rate " +
            fixed(static_cast<double>(r.total_successes) / r.total, 2) + ".\n";
  int outside = 0;
  for (const RegionGrid& r : f.regions) outside += r.outside;
  if (outside > 0)
    md += "\n" + num(outside) + " evaluation episodes started outside the start region (in no "
          "cell of the picture).\n";

  // Constraints of the whole campaign.
  md += "\n## Constraints (all episodes, violation: a value above " + sig(o.violation_tolerance) +
        ")\n\n";
  if (f.episodes == 0) {
    md += "No episode yet.\n";
  } else {
    md += "Largest constraint value: **" + value_text(f.all.largest) + "** (row " +
          row_name(f.largest_row) + "); episodes with a violation: **" +
          num(f.all.episodes_violating) + "** of " + num(f.episodes) + ".\n\n";
    md += "| group | rows | largest value [rad or m] | episodes with a violation |\n|---|---|---:|---:|\n";
    for (int k = 0; k < kNumConstraintGroups; ++k) {
      const GroupFigures& g = f.groups[static_cast<std::size_t>(k)];
      md += "| " + g.name + " | " + kGroupRows[k] + " | " + value_text(g.largest) + " | " +
            num(g.episodes_violating) + " |\n";
    }
  }
  md += "\nData: `constraints.csv`.\n";
  md += resets_markdown(f);
  {
    const ObservationFigures& seen = f.observation;
    md += "\n## What the services saw\n\n";
    md += "| figure | value |\n|---|---:|\n";
    md += "| world states with a stale puck (a prediction, no fresh detection) | " +
          (seen.world_states > 0 ? num(static_cast<double>(seen.stale_world_states)) + " of " +
                                    num(static_cast<double>(seen.world_states)) + " (" +
                                    fixed(100.0 * static_cast<double>(seen.stale_world_states) / static_cast<double>(seen.world_states), 1) + " %)"
                              : std::string("not recorded")) + " |\n";
    md += "| referee against the ground truth: false goals / false misses | " +
          (seen.judged_episodes > 0 ? num(seen.false_goals) + " / " + num(seen.false_misses) + " of " + num(seen.judged_episodes) +
                                       " episodes (" + fixed(100.0 * (seen.false_goals + seen.false_misses) / seen.judged_episodes, 1) + " % wrong)"
                                 : std::string("no ground truth")) + " |\n";
  }

  // Pictures: a link where the PNG was written, else why not.
  md += "\n## Pictures\n\n";
  for (const PictureStatus& p : pictures) {
    md += "**" + p.title + "**\n\n";
    if (p.why.empty())
      md += "![" + p.title + "](" + p.name + ".png)\n\n";
    else
      md += "`" + p.name + ".png` not drawn (" + p.why + "); data `" + p.name + ".dat`, script `" +
            p.name + ".gp`.\n\n";
  }
  const std::vector<int> panels = select_panels(static_cast<int>(f.regions.size()));
  if (panels.size() < f.regions.size()) {
    md += "The success-by-cell picture shows evaluations";
    for (std::size_t i = 0; i < panels.size(); ++i)
      md += (i ? ", " : " ") + num(f.regions[static_cast<std::size_t>(panels[i])].evaluation);
    md += " of " + num(static_cast<int>(f.regions.size())) + "; every one is in `success_by_region.dat`.\n";
  }
  return md;
}

void check(const ReportOptions& o) {
  if (!(o.start_x_min < o.start_x_max) || !(o.start_y_max > 0.0))
    throw std::invalid_argument("campaign_report: the start region is empty");
  if (o.grid_x < 1 || o.grid_y < 1) throw std::invalid_argument("campaign_report: grid without cells");
  if (o.training_window < 1) throw std::invalid_argument("campaign_report: training_window < 1");
}

// The cell along one axis (cell_of): -1 outside [lo, hi].
int cell_along(double v, double lo, double hi, int cells) {
  if (!(v >= lo && v <= hi)) return -1;
  const double t = (v - lo) / (hi - lo) * cells;
  return std::clamp(static_cast<int>(std::floor(t + kEdgeSlack)), 0, cells - 1);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Names.

const char* to_string(Phase phase) {
  switch (phase) {
    case Phase::kCollect: return "collect";
    case Phase::kFinetune: return "finetune";
    case Phase::kEvaluate: return "evaluate";
  }
  return "unknown";
}

std::optional<Phase> parse_phase(const std::string& text) {
  for (Phase p : {Phase::kCollect, Phase::kFinetune, Phase::kEvaluate})
    if (text == to_string(p)) return p;
  return std::nullopt;
}

std::string row_name(int row) {
  if (row >= 0 && row < 7) return "joint_upper[" + std::to_string(row) + "]";
  if (row >= 7 && row < 14) return "joint_lower[" + std::to_string(row - 7) + "]";
  static const char* names[] = {"mallet_x_min", "mallet_y_min", "mallet_y_max", "mallet_z_min",
                                "mallet_z_max", "wrist_z_min",  "elbow_z_min"};
  if (row >= 14 && row < kNumConstraintRows) return names[row - 14];
  return "unknown";
}

const char* group_name(int group) {
  static const char* names[] = {"joint_limits", "mallet_xy", "mallet_z", "links"};
  return (group >= 0 && group < kNumConstraintGroups) ? names[group] : "unknown";
}

int group_of_row(int row) {
  if (row < 0 || row >= kNumConstraintRows) return -1;
  if (row < 14) return 0;
  if (row < 17) return 1;
  if (row < 19) return 2;
  return 3;
}

double EpisodeRow::group_max(int group) const {
  switch (group) {
    case 0: return max_joint_limits;
    case 1: return max_mallet_xy;
    case 2: return max_mallet_z;
    case 3: return max_links;
    default: return kNan;
  }
}

double RegionGrid::rate(int ix, int iy) const {
  const std::size_t c = static_cast<std::size_t>(iy * cells_x + ix);
  return episodes[c] > 0 ? static_cast<double>(successes[c]) / episodes[c] : -1.0;
}

// ---------------------------------------------------------------------------------------------
// Reading.

std::vector<EpisodeRow> read_episodes(const std::string& path) {
  static const std::vector<std::string> columns = {
      "episode_id", "index", "phase", "block", "attempt", "puck_start_x", "puck_start_y", "steps",
      "termination", "success", "success_truth", "episode_return", "max_puck_speed",
      "max_constraint", "max_constraint_row", "violation_steps", "max_joint_limits",
      "max_mallet_xy", "max_mallet_z", "max_links", "sim_s", "wall_s", "replay_transitions",
      "critic_steps", "actor_steps", "alpha", "target_entropy", "critic_loss"};
  return read_table<EpisodeRow>(path, columns, [](const Fields& f) {
    EpisodeRow e;
    e.episode_id = f.unsigned_integer("episode_id");
    e.index = f.small("index");
    const auto phase = parse_phase(f.text("phase"));
    if (!phase) f.fail("phase", "unknown phase '" + f.text("phase") + "'");
    e.phase = *phase;
    e.block = f.small("block");
    e.attempt = f.small("attempt", 1);
    e.puck_start_x = f.real("puck_start_x");
    e.puck_start_y = f.real("puck_start_y");
    e.steps = f.small("steps");
    e.termination = f.text("termination");
    if (e.termination.empty()) f.fail("termination", "empty");
    e.success = f.small("success", 0, 1) == 1;
    e.success_truth = f.small("success_truth", -1, 1);
    e.episode_return = f.real("episode_return");
    e.max_puck_speed = f.real("max_puck_speed");
    e.max_constraint = f.real("max_constraint");
    e.max_constraint_row = f.small("max_constraint_row", -1, kNumConstraintRows - 1);
    e.violation_steps = f.count("violation_steps");
    e.max_joint_limits = f.real("max_joint_limits");
    e.max_mallet_xy = f.real("max_mallet_xy");
    e.max_mallet_z = f.real("max_mallet_z");
    e.max_links = f.real("max_links");
    e.sim_s = f.real("sim_s");
    e.wall_s = f.real("wall_s");
    e.replay_transitions = f.count("replay_transitions");
    e.critic_steps = f.count("critic_steps");
    e.actor_steps = f.count("actor_steps");
    e.alpha = f.real("alpha");
    e.target_entropy = f.real("target_entropy");
    e.critic_loss = f.real("critic_loss");
    // The reset figures: optional (files from before them have none).
    const auto real_or_nan = [&f](const char* c) { return f.has(c) ? f.real(c) : kNan; };
    const auto count_or_minus_1 = [&f](const char* c, int hi) { return f.has(c) ? f.small(c, -1, hi) : -1; };
    constexpr int kMax = std::numeric_limits<int>::max();
    e.plan_x = real_or_nan("plan_x");
    e.plan_y = real_or_nan("plan_y");
    e.puck_start_speed = real_or_nan("puck_start_speed");
    e.reset_sim_s = real_or_nan("reset_sim_s");
    e.reset_attempts = count_or_minus_1("reset_attempts", kMax);
    e.reset_operator_calls = count_or_minus_1("reset_operator_calls", kMax);
    e.reset_operator_calls_not_seen = count_or_minus_1("reset_operator_calls_not_seen", kMax);
    e.reset_operator_calls_out_of_reach = count_or_minus_1("reset_operator_calls_out_of_reach", kMax);
    e.reset_faults = count_or_minus_1("reset_faults", kMax);
    e.reset_fault_pauses = count_or_minus_1("reset_fault_pauses", kMax);
    e.reset_off_target = count_or_minus_1("reset_off_target", 1);
    e.puck_stale_steps = count_or_minus_1("puck_stale_steps", kMax);
    return e;
  });
}

std::vector<EvaluationRow> read_evaluations(const std::string& path) {
  static const std::vector<std::string> columns = {
      "evaluation", "finetune_episodes", "episodes", "success_rate", "success_rate_truth",
      "mean_return", "mean_puck_speed", "max_constraint", "violation_episodes"};
  return read_table<EvaluationRow>(path, columns, [](const Fields& f) {
    EvaluationRow e;
    e.evaluation = f.small("evaluation");
    e.finetune_episodes = f.small("finetune_episodes");
    e.episodes = f.small("episodes");
    e.success_rate = f.real("success_rate");
    e.success_rate_truth = f.real("success_rate_truth");
    e.mean_return = f.real("mean_return");
    e.mean_puck_speed = f.real("mean_puck_speed");
    e.max_constraint = f.real("max_constraint");
    e.violation_episodes = f.small("violation_episodes");
    return e;
  });
}

// ---------------------------------------------------------------------------------------------
// The grid.

double grid_edge(double lo, double hi, int cells, int k) {
  if (k <= 0) return lo;
  if (k >= cells) return hi;
  // A weighted mean rather than lo + k * step: exact at the ends and symmetric.
  return (lo * (cells - k) + hi * k) / cells;
}

std::optional<Cell> cell_of(double x, double y, const ReportOptions& o) {
  const int ix = cell_along(x, o.start_x_min, o.start_x_max, o.grid_x);
  const int iy = cell_along(y, -o.start_y_max, o.start_y_max, o.grid_y);
  if (ix < 0 || iy < 0) return std::nullopt;
  return Cell{ix, iy};
}

std::vector<int> select_panels(int n, int max_panels) {
  std::vector<int> picked;
  if (n <= 0 || max_panels <= 0) return picked;
  const int m = std::min(n, max_panels);
  if (m == 1) return {n - 1};
  for (int j = 0; j < m; ++j) picked.push_back((j * (n - 1) + (m - 1) / 2) / (m - 1));
  return picked;
}

// ---------------------------------------------------------------------------------------------
// The figures.

double percentile(std::vector<double> values, double q) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return std::isnan(v); }), values.end());
  if (values.empty()) return kNan;
  std::sort(values.begin(), values.end());
  // 1e-9: q n of a decimal q (0.95 * 20) may land an ulp above the integer rank.
  const double rank = std::ceil(q * static_cast<double>(values.size()) - 1e-9);
  const std::size_t i = rank < 1.0 ? 0 : static_cast<std::size_t>(rank) - 1;
  return values[std::min(i, values.size() - 1)];
}

double ResetFigures::per_1000(int count) const {
  return episodes > 0 ? 1000.0 * count / episodes : kNan;
}

namespace {
// The reset figures of the episodes whose rows have them.
ResetFigures reset_figures(const std::vector<EpisodeRow>& episodes) {
  ResetFigures r;
  std::vector<double> sim_s, errors;
  int attempts = 0;
  for (const EpisodeRow& e : episodes) {
    if (std::isfinite(e.plan_x) && std::isfinite(e.plan_y) && std::isfinite(e.puck_start_x) &&
        std::isfinite(e.puck_start_y))
      errors.push_back(std::hypot(e.puck_start_x - e.plan_x, e.puck_start_y - e.plan_y));
    if (e.reset_attempts < 0) {
      ++r.not_recorded;
      continue;
    }
    ++r.episodes;
    sim_s.push_back(e.reset_sim_s);
    attempts += e.reset_attempts;
    r.more_than_one_attempt += e.reset_attempts > 1 ? 1 : 0;
    r.fault_pauses += std::max(e.reset_fault_pauses, 0);
    r.faults += std::max(e.reset_faults, 0);
    r.operator_calls += std::max(e.reset_operator_calls, 0);
    r.calls_not_seen += std::max(e.reset_operator_calls_not_seen, 0);
    r.calls_out_of_reach += std::max(e.reset_operator_calls_out_of_reach, 0);
    r.off_target += e.reset_off_target == 1 ? 1 : 0;
  }
  r.calls_other = std::max(0, r.operator_calls - r.calls_not_seen - r.calls_out_of_reach);
  if (r.episodes > 0) r.attempts_mean = static_cast<double>(attempts) / r.episodes;
  r.sim_s_median = percentile(sim_s, 0.5);
  r.sim_s_p95 = percentile(sim_s, 0.95);
  r.start_error_episodes = static_cast<int>(errors.size());
  r.start_error_median = percentile(errors, 0.5);
  r.start_error_p95 = percentile(errors, 0.95);
  return r;
}
}  // namespace

CampaignFigures summarize(const std::vector<EpisodeRow>& episodes,
                          const std::vector<EvaluationRow>& evaluations, const ReportOptions& o) {
  check(o);
  CampaignFigures f;
  f.episodes = static_cast<int>(episodes.size());

  // Phases, terminations, time; constraint figures of every episode (nan values never count).
  f.all.name = "all";
  f.all.largest = kNan;
  for (int k = 0; k < kNumConstraintGroups; ++k) f.groups.push_back({group_name(k), kNan, 0});
  const auto update = [](GroupFigures& g, double v) {
    if (!std::isnan(v) && (std::isnan(g.largest) || v > g.largest)) {
      g.largest = v;
      return true;
    }
    return false;
  };
  for (const EpisodeRow& e : episodes) {
    PhaseFigures& p = e.phase == Phase::kCollect ? f.collect
                      : e.phase == Phase::kFinetune ? f.finetune : f.evaluate;
    ++p.episodes;
    p.successes += e.success ? 1 : 0;
    p.repeated += e.attempt - 1;
    ++f.terminations[e.termination];
    f.sim_s += e.sim_s;
    f.wall_s += e.wall_s;

    if (update(f.all, e.max_constraint)) f.largest_row = e.max_constraint_row;
    if (e.max_constraint > o.violation_tolerance) ++f.all.episodes_violating;
    for (int k = 0; k < kNumConstraintGroups; ++k) {
      GroupFigures& g = f.groups[static_cast<std::size_t>(k)];
      update(g, e.group_max(k));
      if (e.group_max(k) > o.violation_tolerance) ++g.episodes_violating;
    }
  }

  // Evaluations in order of their number.
  f.evaluations = evaluations;
  std::stable_sort(f.evaluations.begin(), f.evaluations.end(),
                   [](const EvaluationRow& a, const EvaluationRow& b) { return a.evaluation < b.evaluation; });
  for (const EvaluationRow& e : f.evaluations)
    if (e.evaluation == 0) {
      f.pretrained_success = e.success_rate;
      break;
    }
  if (!f.evaluations.empty()) f.last_eval_success = f.evaluations.back().success_rate;

  // Training success: trailing mean over the window, in fine-tuning order.
  std::vector<const EpisodeRow*> training;
  for (const EpisodeRow& e : episodes)
    if (e.phase == Phase::kFinetune) training.push_back(&e);
  std::stable_sort(training.begin(), training.end(),
                   [](const EpisodeRow* a, const EpisodeRow* b) { return a->block < b->block; });
  int in_window = 0;
  for (std::size_t i = 0; i < training.size(); ++i) {
    in_window += training[i]->success ? 1 : 0;
    const std::size_t w = static_cast<std::size_t>(o.training_window);
    if (i >= w) in_window -= training[i - w]->success ? 1 : 0;
    const std::size_t n = std::min(i + 1, w);
    f.training.push_back({training[i]->block, static_cast<double>(in_window) / static_cast<double>(n)});
  }

  // Success per start cell, per evaluation block.
  std::map<int, RegionGrid> regions;
  const std::size_t cells = static_cast<std::size_t>(o.grid_x * o.grid_y);
  for (const EpisodeRow& e : episodes) {
    if (e.phase != Phase::kEvaluate) continue;
    RegionGrid& r = regions[e.block];
    if (r.episodes.empty()) {
      r.evaluation = e.block;
      r.cells_x = o.grid_x;
      r.cells_y = o.grid_y;
      r.episodes.assign(cells, 0);
      r.successes.assign(cells, 0);
    }
    ++r.total;
    r.total_successes += e.success ? 1 : 0;
    const auto cell = cell_of(e.puck_start_x, e.puck_start_y, o);
    if (!cell) {
      ++r.outside;
      continue;
    }
    const std::size_t c = static_cast<std::size_t>(cell->iy * o.grid_x + cell->ix);
    ++r.episodes[c];
    r.successes[c] += e.success ? 1 : 0;
  }
  for (auto& [block, r] : regions) {
    for (const EvaluationRow& e : f.evaluations)
      if (e.evaluation == block) r.finetune_episodes = e.finetune_episodes;
    f.regions.push_back(std::move(r));
  }
  f.resets = reset_figures(episodes);
  for (const EpisodeRow& e : episodes) {
    ObservationFigures& seen = f.observation;
    if (e.puck_stale_steps >= 0) {
      ++seen.stale_episodes;
      seen.world_states += e.steps;
      seen.stale_world_states += e.puck_stale_steps;
    }
    if (e.success_truth >= 0) {
      ++seen.judged_episodes;
      seen.false_goals += e.success && e.success_truth == 0 ? 1 : 0;
      seen.false_misses += !e.success && e.success_truth == 1 ? 1 : 0;
    }
  }
  return f;
}

// ---------------------------------------------------------------------------------------------
// The report folder.

ReportSummary write_report(const std::string& run_dir, const ReportOptions& options) {
  check(options);
  const fs::path run(run_dir);
  std::error_code ec;
  if (!fs::is_directory(run, ec))
    throw std::runtime_error("campaign_report: no run folder " + run_dir);

  // The rows: a missing file has none.
  const fs::path episodes_csv = run / "episodes.csv", evaluations_csv = run / "evaluations.csv";
  const std::vector<EpisodeRow> episodes =
      fs::exists(episodes_csv, ec) ? read_episodes(episodes_csv.string()) : std::vector<EpisodeRow>{};
  const std::vector<EvaluationRow> evaluations = fs::exists(evaluations_csv, ec)
                                                     ? read_evaluations(evaluations_csv.string())
                                                     : std::vector<EvaluationRow>{};
  const CampaignFigures f = summarize(episodes, evaluations, options);

  const fs::path dir = run / "report";
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("campaign_report: cannot create " + dir.string() + ": " + ec.message());

  ReportSummary s;
  const auto write = [&s, &dir](const std::string& name, const std::string& content) {
    write_atomically(dir / name, content);
    s.files.push_back((dir / name).string());
  };

  // The two pictures: data, script, and (plot) the PNG; a stale PNG never outlives its data.
  std::vector<PictureStatus> pictures = {
      {"learning_curve", "Learning curve: success rate against fine-tuning episodes", ""},
      {"success_by_region", "Success rate by puck start cell, per evaluation", ""}};
  for (PictureStatus& picture : pictures) {
    const std::string& name = picture.name;
    const Picture p = name == "learning_curve" ? learning_curve(f, options) : success_by_region(f, options);
    write(name + ".dat", p.dat);
    write(name + ".gp", p.gp);
    fs::remove(dir / (name + ".png"), ec);
    std::string why = "plot = false";
    if (options.plot) {
      why = run_gnuplot(dir, name + ".gp", name + ".png");
      if (why.empty())
        s.files.push_back((dir / (name + ".png")).string());
      else
        s.plot_errors.push_back(why);
    }
    picture.why = why;
  }

  write("constraints.csv", constraints_csv(f, options));
  write("resets.csv", resets_csv(f));
  write("report.md", markdown(run_dir, f, options, pictures));
  s.markdown_path = (dir / "report.md").string();

  // The headline numbers.
  s.episodes = f.episodes;
  s.finetune_episodes = f.finetune.episodes;
  s.evaluations = static_cast<int>(f.evaluations.size());
  s.last_eval_success = f.last_eval_success;
  s.largest_constraint = f.all.largest;
  s.largest_row = f.largest_row;
  s.largest_row_name = row_name(f.largest_row);
  s.episodes_with_violation = f.all.episodes_violating;
  s.groups = f.groups;
  s.resets = f.resets;
  return s;
}

// ---------------------------------------------------------------------------------------------
// Comparing runs.

std::pair<double, double> wilson_interval(int successes, int trials, double z) {
  if (trials <= 0) return {kNan, kNan};
  const double n = trials, p = static_cast<double>(successes) / n, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z / (1 + z2 / n) * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

CompareSummary compare_runs(const std::vector<CompareCurve>& curves, const std::string& out_dir, bool use_truth,
                            bool plot) {
  CompareSummary s;
  if (curves.empty()) throw std::runtime_error("compare: no run");
  for (const CompareCurve& c : curves) {
    if (c.label.empty() || c.label.size() > 64 ||
        !std::all_of(c.label.begin(), c.label.end(), [](char ch) {
          return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.';
        }))
      throw std::runtime_error("compare: label '" + c.label + "': 1 to 64 letters, digits, '_', '-', '.'");
    if (c.run_dirs.empty()) throw std::runtime_error("compare: curve '" + c.label + "' has no run folder");
    // Every run's evaluations; the ground truth only if every row has it.
    std::vector<std::vector<EvaluationRow>> runs;
    bool truth = use_truth;
    for (const std::string& dir : c.run_dirs) {
      const fs::path file = fs::path(dir) / "evaluations.csv";
      std::error_code ec;
      if (!fs::exists(file, ec)) throw std::runtime_error("compare: " + file.string() + ": no such file");
      runs.push_back(read_evaluations(file.string()));
      for (const EvaluationRow& e : runs.back()) truth = truth && std::isfinite(e.success_rate_truth) && e.success_rate_truth >= 0;
    }
    CompareSeries series;
    series.label = c.label;
    series.truth = truth;
    std::map<int, ComparePoint> points;
    for (const auto& run : runs) {
      for (const EvaluationRow& e : run) {
        if (e.episodes <= 0) continue;
        const double rate = truth ? e.success_rate_truth : e.success_rate;
        ComparePoint& p = points[e.finetune_episodes];
        const bool first = p.runs == 0;
        p.finetune_episodes = e.finetune_episodes;
        ++p.runs;
        p.episodes += e.episodes;
        p.successes += static_cast<int>(std::lround(rate * e.episodes));
        p.min_run = first ? rate : std::min(p.min_run, rate);
        p.max_run = first ? rate : std::max(p.max_run, rate);
      }
    }
    for (auto& [episodes, p] : points) {
      p.rate = static_cast<double>(p.successes) / p.episodes;
      std::tie(p.low, p.high) = wilson_interval(p.successes, p.episodes);
      series.points.push_back(p);
    }
    s.series.push_back(std::move(series));
  }

  const fs::path dir(out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("compare: cannot create " + dir.string() + ": " + ec.message());
  const auto write = [&s, &dir](const std::string& name, const std::string& content) {
    write_atomically(dir / name, content);
    s.files.push_back((dir / name).string());
  };

  std::string csv = "label,measure,finetune_episodes,runs,episodes,successes,success_rate,wilson_low,wilson_high,"
                    "lowest_run,highest_run\n";
  std::string md = "# Comparison of " + num(static_cast<int>(curves.size())) +
                   " settings\n\nSuccess rate of the evaluations (successes / episodes, pooled over the runs of a "
                   "setting) with the 95 % Wilson interval; the lowest and highest single run.\n\n"
                   "| setting | measure | fine-tuning episodes | runs | episodes | success | 95 % interval | runs' range |\n"
                   "|---|---|---:|---:|---:|---:|---|---|\n";
  std::string d = "# airhockey campaign compare: one block per setting (gnuplot index)\n";
  double x_max = 10.0;
  for (std::size_t i = 0; i < s.series.size(); ++i) {
    const CompareSeries& c = s.series[i];
    const std::string measure = c.truth ? "ground_truth" : "referee";
    if (i > 0) d += "\n\n";
    d += "# " + c.label + " (" + measure + "): finetune_episodes rate low high\n";
    for (const ComparePoint& p : c.points) {
      csv += c.label + "," + measure + "," + num(p.finetune_episodes) + "," + num(p.runs) + "," + num(p.episodes) + "," +
             num(p.successes) + "," + num(p.rate) + "," + num(p.low) + "," + num(p.high) + "," + num(p.min_run) + "," +
             num(p.max_run) + "\n";
      md += "| " + c.label + " | " + (c.truth ? "ground truth" : "referee") + " | " + num(p.finetune_episodes) + " | " +
            num(p.runs) + " | " + num(p.episodes) + " | " + fixed(p.rate, 3) + " | " + fixed(p.low, 3) + " - " +
            fixed(p.high, 3) + " | " + fixed(p.min_run, 2) + " - " + fixed(p.max_run, 2) + " |\n";
      d += num(p.finetune_episodes) + " " + num(p.rate) + " " + num(p.low) + " " + num(p.high) + "\n";
      x_max = std::max(x_max, static_cast<double>(p.finetune_episodes));
    }
  }
  const double pad = 0.03 * x_max;
  std::string g = "# The compared learning curves from compare.dat: gnuplot compare.gp\n"
                  "if (!exists(\"out\")) out = \"compare.png\"\n";
  g += terminal_lines(1200, 800);
  g += "set output out\nset grid\nset key bottom left\nset xlabel \"fine-tuning episodes\"\n"
       "set ylabel \"evaluation success rate (95 % Wilson interval)\"\nset yrange [0:1.02]\n"
       "set xrange [" + num(-pad) + ":" + num(x_max + pad) + "]\nplot ";
  for (std::size_t i = 0; i < s.series.size(); ++i) {
    if (i > 0) g += ", \\\n     ";
    const double shift = (static_cast<double>(i) - 0.5 * static_cast<double>(s.series.size() - 1)) * 0.004 * x_max;
    g += "\"compare.dat\" index " + num(static_cast<int>(i)) + " using ($1+" + num(shift) +
         "):2:3:4 with yerrorlines lw 2 pt 7 title \"" + s.series[i].label +
         (s.series[i].truth ? "" : " (referee)") + "\"";
  }
  g += "\n";
  write("compare.csv", csv);
  write("compare.md", md + "\nData: `compare.csv`; picture: `compare.png` (`gnuplot compare.gp`).\n");
  write("compare.dat", d);
  write("compare.gp", g);
  fs::remove(dir / "compare.png", ec);
  if (plot) {
    const std::string why = run_gnuplot(dir, "compare.gp", "compare.png");
    if (why.empty())
      s.files.push_back((dir / "compare.png").string());
    else
      s.plot_errors.push_back(why);
  }
  return s;
}

}  // namespace airhockey::campaign_report
