// airhockey-campaign (also `airhockey campaign`): run and inspect fine-tuning campaigns.
//
//   airhockey campaign run CAMPAIGN.yaml [--run-dir DIR] [--domain N] [--launch MANIFEST] [--timeout-s S]
//                          [--dds-security DIR]   (every service secured: docs/deployment.md)
//       starts every service of the campaign's launch manifest (default configs/launch/campaign.yaml:
//       simulator in lock-step, vision, estimator, safety, reset, learner, coordinator), each a
//       separate process under the launcher's supervision (restart on failure), with the simulator
//       on the campaign's profile, the learner's state in RUN/learner and the logs in RUN/logs (a
//       lock-step simulator and `frame_sync: true`, the default, in the campaign file: the vision processes every
//       frame, --queue-frames 8, and the estimator holds each world state until its frame is
//       detected, --frame-sync-age from the profile);
//       prints the coordinator's progress lines; when the coordinator reports the campaign done,
//       stops everything and prints where the report is. Run it again on the same folder to resume.
//   airhockey campaign report RUN [--no-plot]
//       (re)writes RUN/report from RUN/episodes.csv and RUN/evaluations.csv.
//   airhockey campaign compare LABEL=RUN[,RUN...] ... [--out DIR] [--referee] [--no-plot]
//       the evaluations of several runs on one picture: per setting (its runs, seeds, pooled) and
//       number of fine-tuning episodes the success rate with its 95 % Wilson interval (DIR/compare.md,
//       .csv, .png; default DIR: compare).
//   airhockey campaign referee RUN [--goal-confirm-steps N] [--horizon 150]
//       replays the referee traces RUN/referee/*.csv (`referee_traces: all` keeps every episode's)
//       through the estimated-puck referee and counts its verdicts against their ground truth.
//   The campaign's live status: `airhockey status` (the campaign status topic).
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include <CLI/CLI.hpp>
#include <yaml-cpp/yaml.h>

#include "campaign/campaign.hpp"
#include "campaign_report/report.hpp"
#include "launcher/shm_cleanup.hpp"
#include "launcher/supervisor.hpp"
#include "runtime/service_options.hpp"
#include "runtime/shutdown.hpp"
#include "runtime/time.hpp"

namespace {

using namespace airhockey;
namespace fs = std::filesystem;

void say(const std::string& line) { std::cout << "[campaign] " << line << std::endl; }

// Resident set size of a process [KiB] (/proc/<pid>/status VmRSS); -1 if unknown.
long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      long v = -1;
      in >> v;
      return v;
    }
    std::string rest;
    std::getline(in, rest);
  }
  return -1;
}

fs::path from_root(const std::string& p) {
  const fs::path path(p);
  return path.is_relative() ? fs::path(runtime::source_dir()) / path : path;
}

// The simulator's service config with the campaign's profile, its folders made absolute.
std::string write_simulator_config(const fs::path& original, const std::string& profile, const fs::path& out_dir) {
  YAML::Node n = YAML::LoadFile(original.string());
  n["profile"] = profile;
  const fs::path base = original.parent_path();
  const std::string config_dir = n["config_dir"] ? n["config_dir"].as<std::string>() : ".";
  n["config_dir"] = fs::absolute(base / config_dir).lexically_normal().string();
  if (n["constraints_file"]) n["constraints_file"] = fs::absolute(base / n["constraints_file"].as<std::string>()).lexically_normal().string();
  const fs::path out = out_dir / "simulator.yaml";
  YAML::Emitter e;
  e << n;
  std::ofstream(out) << "# written by airhockey campaign run from " << original.string() << " (profile " << profile
                     << ")\n" << e.c_str() << "\n";
  return out.string();
}

// A lock-step simulator with its camera on: the age of the newest frame the camera has delivered
// when the joint state of a control tick is published (estimator::FrameSyncConfig): half the
// exposure + the camera latency - the joint-state latency + the camera period, from the written
// simulator config's profile and camera files (defaults as in physics/profile.hpp and
// camera_model.hpp). Otherwise none: no frame synchronisation.
std::optional<double> lock_step_frame_age_s(const fs::path& simulator_config) {
  const YAML::Node sim = YAML::LoadFile(simulator_config.string());
  if (!sim["clock"] || !sim["clock"]["mode"] || sim["clock"]["mode"].as<std::string>() != "lock_step") return std::nullopt;
  if (sim["camera"] && sim["camera"]["enabled"] && !sim["camera"]["enabled"].as<bool>()) return std::nullopt;
  const fs::path dir = sim["config_dir"].as<std::string>();
  const YAML::Node profile = YAML::LoadFile((dir / (sim["profile"].as<std::string>() + ".yaml")).string());
  const YAML::Node camera = YAML::LoadFile((dir / "camera.yaml").string());
  const auto value = [](const YAML::Node& n, const char* key, double fallback) {
    return n && n[key] ? n[key].as<double>() : fallback;
  };
  const double rate_hz = value(camera, "rate_hz", 120.0);
  const double exposure_s = value(camera, "exposure_s", 0.004);
  const double camera_latency_s = value(profile["sensors"], "camera_latency_s", 0.0);
  const double joint_latency_s = value(profile["sensors"], "joint_state_latency_s", 0.0);
  return std::max(0.0, exposure_s / 2 + camera_latency_s - joint_latency_s + 1.0 / rate_hz);
}

int run_campaign(const std::string& campaign_file, std::string run_dir, std::optional<int> domain, std::string launch,
                 double timeout_s, double memory_period_s, const std::string& dds_security) {
  runtime::ShutdownSignal shutdown;
  campaign::CampaignConfig cfg;
  launcher::Manifest manifest;
  try {
    cfg = campaign::load_campaign_config(campaign_file);
    if (launch.empty()) launch = cfg.launch.empty() ? "configs/launch/campaign.yaml" : cfg.launch;
    manifest = launcher::load_manifest(from_root(launch).string());
  } catch (const config::ConfigError& e) {
    std::cerr << "configuration error: " << e.what() << "\n";
    return 2;
  }
  if (run_dir.empty()) run_dir = "runs/" + cfg.name;
  const fs::path run = fs::absolute(run_dir);
  fs::create_directories(run / "configs");
  const std::string campaign_abs = fs::absolute(campaign_file).string();
  bool have_coordinator = false;
  std::optional<double> frame_age_s;
  for (auto& s : manifest.services) {
    if (s.executable == "airhockey-simulator" && !s.config.empty()) {
      s.config = write_simulator_config(from_root(s.config), cfg.profile, run / "configs");
      try {
        frame_age_s = lock_step_frame_age_s(s.config);
      } catch (const YAML::Exception& e) {
        std::cerr << s.config << ": cannot read the camera timing: " << e.what() << "\n";
        return 2;
      }
    }
  }
  // Lock-step: every camera frame is detected before the world state of its tick goes out
  // (estimator::FrameSyncConfig), as a camera pipeline that keeps up in real time gives.
  if (frame_age_s && cfg.frame_sync) {
    for (auto& s : manifest.services) {
      if (s.executable == "airhockey-vision") s.args.insert(s.args.end(), {"--queue-frames", "8"});
      if (s.executable == "airhockey-estimator")
        s.args.insert(s.args.end(), {"--frame-sync-age", std::to_string(*frame_age_s)});
    }
  }
  for (auto& s : manifest.services) {
    if (s.executable == "airhockey-learner") {
      s.args.insert(s.args.end(), {"--state-dir", (run / "learner").string()});
      if (cfg.warmup_transitions)
        s.args.insert(s.args.end(), {"--warmup-transitions", std::to_string(*cfg.warmup_transitions)});
    }
    if (s.executable == "airhockey-reset") s.args.insert(s.args.end(), {"--state-dir", (run / "reset").string()});
    if (s.executable == "airhockey-coordinator") {
      s.args.insert(s.args.end(), {"--campaign", campaign_abs, "--run-dir", run.string()});
      have_coordinator = true;
    }
  }
  if (!have_coordinator) {
    std::cerr << launch << ": the manifest has no airhockey-coordinator entry\n";
    return 2;
  }
  manifest.log_dir = (run / "logs").string();
  launcher::SupervisorOptions options;
  options.host = runtime::host_name();
  options.config_root = runtime::source_dir();
  if (!dds_security.empty()) options.dds_security_dir = fs::absolute(dds_security).string();
  if (domain) {
    options.extra_args = {"--domain", std::to_string(*domain)};
    options.extra_env = {"AIRHOCKEY_DOMAIN_ID=" + std::to_string(*domain)};
  }
  say("campaign '" + cfg.name + "' (" + cfg.profile + " profile) in " + run.string() + ", services of " + launch +
      ", logs in " + manifest.log_dir);
  launcher::Supervisor supervisor(manifest, options, [](const std::string& l) { say(l); });
  try {
    supervisor.start_all();
  } catch (const std::exception& e) {
    say(std::string("cannot start: ") + e.what());
    return 1;
  }
  // Follow the coordinator's log: its progress lines are the operator's view.
  const std::string coordinator_log = supervisor.log_file("coordinator");
  // From its end now: a resumed campaign's log already holds the earlier lines.
  std::streamoff offset = 0;
  {
    std::error_code ec;
    const auto size = fs::file_size(coordinator_log, ec);
    if (!ec) offset = static_cast<std::streamoff>(size);
  }
  const auto follow = [&] {
    std::ifstream in(coordinator_log);
    if (!in) return;
    in.seekg(offset);
    std::string line;
    while (std::getline(in, line)) {
      if (in.eof()) break;  // a partial line: read it next time
      offset = in.tellg();
      if (line.rfind("[campaign", 0) == 0) std::cout << line << std::endl;
    }
  };
  const std::int64_t start = runtime::monotonic_ns();
  int exit_code = 0;
  bool done = false;
  // Every service's resident memory, every memory_period_s: RUN/memory.csv (is it flat?).
  const std::string memory_csv = (run / "memory.csv").string();
  std::vector<std::string> names;
  for (const auto& s : supervisor.status()) names.push_back(s.name);
  if (!fs::exists(memory_csv)) {
    std::ofstream m(memory_csv);
    m << "wall_s";
    for (const auto& n : names) m << "," << n << "_rss_kib";
    m << "\n";
  }
  std::int64_t next_memory = start;
  while (!shutdown.wait_for(std::chrono::milliseconds(200))) {
    supervisor.poll();
    follow();
    if (runtime::monotonic_ns() >= next_memory) {
      next_memory += runtime::s_to_ns(memory_period_s);
      std::ofstream m(memory_csv, std::ios::app);
      m << runtime::ns_to_s(runtime::monotonic_ns() - start);
      for (const auto& s : supervisor.status()) m << "," << (s.running ? rss_kib(s.pid) : -1);
      m << "\n";
    }
    for (const auto& s : supervisor.status())
      if (s.name == "coordinator" && !s.running && s.last_exit && s.last_exit->success() && s.gave_up) done = true;
    if (done) break;
    for (const auto& s : supervisor.status())
      if (s.gave_up && s.last_exit && !s.last_exit->success()) {
        say("service " + s.name + " failed for good (" + s.last_exit->describe() + "); stopping the campaign");
        exit_code = 4;
      }
    if (exit_code) break;
    if (timeout_s > 0 && runtime::ns_to_s(runtime::monotonic_ns() - start) > timeout_s) {
      say("--timeout-s reached; stopping (run again to resume)");
      exit_code = 5;
      break;
    }
  }
  follow();
  supervisor.stop_all();
  int domain_id = 0;
  try {
    runtime::ServiceOptions resolved;
    resolved.domain_id = domain;
    domain_id = runtime::resolve_domain_id(resolved);
  } catch (const std::exception&) {
  }
  // Only what is safe beside other hosts' campaigns and tests on this machine: the domain's port
  // files without a lock (`fastdds shm clean` was seen to take live participants' lock files).
  // The services that may be SIGKILLed run UDP-only (configs/launch/campaign.yaml).
  launcher::remove_lockless_ports(domain_id);
  if (done) {
    say("campaign done in " + std::to_string(static_cast<int>(runtime::ns_to_s(runtime::monotonic_ns() - start))) +
        " s; report: " + (run / "report" / "report.md").string());
    return 0;
  }
  if (!exit_code && shutdown.requested()) say("stopped; run the same command again to resume");
  return exit_code ? exit_code : 130;
}

int report(const std::string& run_dir, bool plot) {
  try {
    const campaign::RunFolder folder(run_dir);
    campaign_report::ReportOptions o;
    o.plot = plot;
    const auto s = campaign_report::write_report(run_dir, o);
    std::cout << "report: " << s.markdown_path << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "report: " << e.what() << "\n";
    return 1;
  }
}

// `airhockey campaign compare`: CURVE is LABEL=DIR[,DIR...] (seeds pooled) or DIR (labelled with
// its folder's name).
int compare(const std::vector<std::string>& curves_text, const std::string& out, bool referee, bool plot) {
  std::vector<campaign_report::CompareCurve> curves;
  for (const std::string& text : curves_text) {
    campaign_report::CompareCurve c;
    std::string dirs = text;
    if (const auto eq = text.find('='); eq != std::string::npos) {
      c.label = text.substr(0, eq);
      dirs = text.substr(eq + 1);
    }
    std::size_t start = 0;
    while (start <= dirs.size()) {
      const std::size_t comma = dirs.find(',', start);
      const std::string d = dirs.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (!d.empty()) c.run_dirs.push_back(d);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (c.label.empty() && !c.run_dirs.empty()) c.label = fs::path(c.run_dirs.front()).lexically_normal().filename().string();
    curves.push_back(std::move(c));
  }
  try {
    const auto s = campaign_report::compare_runs(curves, out, !referee, plot);
    for (const auto& series : s.series) {
      std::cout << series.label << " (" << (series.truth ? "ground truth" : "referee") << "):";
      for (const auto& p : series.points) {
        char buf[96];
        std::snprintf(buf, sizeof(buf), "  %d: %.3f [%.3f, %.3f] (%d runs, %d episodes)", p.finetune_episodes, p.rate,
                      p.low, p.high, p.runs, p.episodes);
        std::cout << buf;
      }
      std::cout << "\n";
    }
    for (const auto& why : s.plot_errors) std::cerr << "compare: no picture: " << why << "\n";
    std::cout << "table: " << (fs::path(out) / "compare.md").string() << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "compare: " << e.what() << "\n";
    return 1;
  }
}

// Replays RUN/referee/*.csv through the referee of RUN/configs' campaign file (or the defaults),
// with goal_confirm_steps replaced when given, against each trace's ground truth.
int referee_check(const std::string& run_dir, std::optional<int> confirm_steps, int horizon_steps) {
  namespace ht = hitting_task;
  ht::EstimatedRefereeConfig config;
  if (confirm_steps) config.goal_confirm_steps = *confirm_steps;
  const fs::path folder = fs::path(run_dir) / "referee";
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  if (ec || files.empty()) {
    std::cerr << "referee: no traces in " << folder.string() << "\n";
    return 1;
  }
  std::sort(files.begin(), files.end());
  int goals = 0, recorded_wrong = 0, false_goals = 0, false_misses = 0, undecided = 0;
  for (const auto& f : files) {
    try {
      const auto rows = campaign::read_referee_trace(f.string());
      if (rows.empty()) continue;
      const bool recorded = std::any_of(rows.begin(), rows.end(), [](const campaign::RefereeTraceRow& r) {
        return r.kind == "world" && r.verdict == "success";
      });
      const campaign::RefereeReplay replay = campaign::replay_referee(rows, config, horizon_steps);
      const ht::Termination t = replay.termination;
      const std::uint32_t step = replay.final_step;
      // The plant's goal up to 0.5 s after the episode's last world state, at the horizon up to it
      // (the coordinator's truth_window_s); the recorded verdict against a goal at any time.
      const bool truth = campaign::trace_truth_goal(rows, replay.final_stamp_ns,
                                                    t == ht::Termination::kHorizon ? 0 : 500'000'000);
      const bool recorded_truth = campaign::trace_truth_goal(rows);
      const bool success = t == ht::Termination::kSuccess;
      goals += truth ? 1 : 0;
      recorded_wrong += recorded != recorded_truth ? 1 : 0;
      if (success && !truth) ++false_goals;
      if (!success && truth) ++false_misses;
      if (step == 0) ++undecided;
      if (success != truth)
        std::cout << f.filename().string() << ": " << ht::to_string(t) << " at step " << step << ", ground truth "
                  << (truth ? "goal" : "no goal") << "\n";
    } catch (const std::exception& e) {
      std::cerr << "referee: " << e.what() << "\n";
      return 1;
    }
  }
  std::cout << files.size() << " traces (" << goals << " goals): the recorded verdicts " << recorded_wrong
            << " wrong; goal_confirm_steps " << config.goal_confirm_steps << ": " << false_goals << " false goals, "
            << false_misses << " false misses (" << undecided << " traces ended before a verdict)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Run and inspect fine-tuning campaigns"};
  app.require_subcommand(1);
  std::string campaign_file, run_dir, launch, report_dir;
  std::optional<int> domain;
  double timeout_s = 0, memory_period_s = 30.0;
  std::string dds_security;
  bool no_plot = false;
  auto* run = app.add_subcommand("run", "run (or resume) a campaign against the services of its launch manifest");
  run->add_option("campaign", campaign_file, "campaign file (YAML)")->required()->check(CLI::ExistingFile);
  run->add_option("--run-dir", run_dir, "the campaign's folder (default runs/<name>; resumed if it exists)");
  run->add_option("-d,--domain", domain, "DDS domain id for every service")->check(CLI::Range(0, 232));
  run->add_option("--launch", launch, "launch manifest (default: the campaign file's, else configs/launch/campaign.yaml)");
  run->add_option("--timeout-s", timeout_s, "stop after this long (0: until done); the folder resumes");
  run->add_option("--dds-security", dds_security,
                  "DDS Security folder (deploy/security/make-pki.sh): every service secured")
      ->check(CLI::ExistingDirectory);
  run->add_option("--memory-period-s", memory_period_s, "every service's resident memory into RUN/memory.csv this often")
      ->check(CLI::Range(0.5, 3600.0));
  auto* rep = app.add_subcommand("report", "write RUN/report from the campaign folder's CSV files");
  rep->add_option("run", report_dir, "campaign folder")->required()->check(CLI::ExistingDirectory);
  rep->add_flag("--no-plot", no_plot, "data and gnuplot scripts only, no PNG");
  auto* ref = app.add_subcommand("referee", "replay RUN/referee/*.csv through the estimated-puck referee");
  std::string referee_dir;
  std::optional<int> confirm_steps;
  int horizon_steps = 150;
  ref->add_option("run", referee_dir, "campaign folder")->required()->check(CLI::ExistingDirectory);
  ref->add_option("--goal-confirm-steps", confirm_steps, "the referee's goal_confirm_steps (default: its default)")
      ->check(CLI::Range(0, 1000));
  ref->add_option("--horizon", horizon_steps, "the episodes' horizon [steps]")->check(CLI::Range(2, 100000));
  auto* cmp = app.add_subcommand("compare", "the evaluations of several runs (or seeds of a setting) on one picture");
  std::vector<std::string> compare_curves;
  std::string compare_out = "compare";
  bool compare_referee = false;
  cmp->add_option("curves", compare_curves, "LABEL=RUN[,RUN...] (runs of one setting pooled) or RUN")->required();
  cmp->add_option("--out", compare_out, "folder for compare.csv, compare.md and compare.png (default: compare)");
  cmp->add_flag("--referee", compare_referee, "the referee's success rates even where the ground truth is known");
  cmp->add_flag("--no-plot", no_plot, "no PNG");
  CLI11_PARSE(app, argc, argv);
  if (*cmp) return compare(compare_curves, compare_out, compare_referee, !no_plot);
  if (*ref) return referee_check(referee_dir, confirm_steps, horizon_steps);
  if (*run) return run_campaign(campaign_file, run_dir, domain, launch, timeout_s, memory_period_s, dds_security);
  return report(report_dir, !no_plot);
}
