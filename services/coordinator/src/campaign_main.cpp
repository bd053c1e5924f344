// airhockey-campaign (also `airhockey campaign`): run and inspect fine-tuning campaigns.
//
//   airhockey campaign run CAMPAIGN.yaml [--run-dir DIR] [--domain N] [--launch MANIFEST] [--timeout-s S]
//                          [--dds-security DIR]   (every service secured: docs/deployment.md)
//       starts every service of the campaign's launch manifest (default configs/launch/campaign.yaml:
//       simulator in lock-step, vision, estimator, safety, reset, learner, coordinator), each a
//       separate process under the launcher's supervision (restart on failure), with the simulator
//       on the campaign's profile, the learner's state in RUN/learner and the logs in RUN/logs;
//       prints the coordinator's progress lines; when the coordinator reports the campaign done,
//       stops everything and prints where the report is. Run it again on the same folder to resume.
//   airhockey campaign report RUN [--no-plot]
//       (re)writes RUN/report from RUN/episodes.csv and RUN/evaluations.csv.
//   The campaign's live status: `airhockey status` (the campaign status topic).
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>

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
  for (auto& s : manifest.services) {
    if (s.executable == "airhockey-simulator" && !s.config.empty())
      s.config = write_simulator_config(from_root(s.config), cfg.profile, run / "configs");
    if (s.executable == "airhockey-learner") s.args.insert(s.args.end(), {"--state-dir", (run / "learner").string()});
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
  CLI11_PARSE(app, argc, argv);
  if (*run) return run_campaign(campaign_file, run_dir, domain, launch, timeout_s, memory_period_s, dds_security);
  return report(report_dir, !no_plot);
}
