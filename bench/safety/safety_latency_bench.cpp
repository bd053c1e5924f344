// safety_latency_bench: the time from an action's arrival in a real airhockey-safety process to
// the publication of its safe command, measured by the service on its own monotonic clock (DDS
// callback entry -> write() returned; ATACOM step timed separately). Starts the service and the
// test client (scenario bench: joint states at 1 kHz, one action per 20 ms), then prints the
// service's LATENCY line and the client's action -> command round trip over DDS.
//
//   safety_latency_bench [--actions N] [--domain D] [--security DIR]
// --security DIR: both secured (airhockey.participant.secure, the lab folder DIR made by
// deploy/security/make-pki.sh --test-identities): the cost of DDS Security on this path.
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "launcher/process.hpp"

int main(int argc, char** argv) {
  CLI::App app{"latency of airhockey-safety"};
  int actions = 2000, domain = 150;
  app.add_option("--actions", actions);
  app.add_option("--domain", domain);
  std::string security;
  app.add_option("--security", security, "DDS Security folder (make-pki.sh --test-identities)");
  CLI11_PARSE(app, argc, argv);
  std::vector<std::string> secure_args, secure_env;
  if (!security.empty()) {
    secure_args = {"--dds-participant", "airhockey.participant.secure"};
    secure_env = {"AIRHOCKEY_DDS_SECURITY_DIR=" + security};
  }
  using airhockey::launcher::Process;
  const std::string bin = AIRHOCKEY_BIN_DIR, src = AIRHOCKEY_SOURCE_DIR;
  const std::string log_s = "/tmp/safety_latency_bench_service.log", log_c = "/tmp/safety_latency_bench_client.log";
  std::remove(log_s.c_str());
  std::remove(log_c.c_str());
  std::vector<std::string> service_argv{bin + "/airhockey-safety", "--config", src + "/configs/safety/safety.yaml",
                                        "--domain", std::to_string(domain)};
  std::vector<std::string> client_argv{bin + "/airhockey-safety-client", "--scenario", "bench", "--bench-actions",
                                       std::to_string(actions), "--domain", std::to_string(domain)};
  service_argv.insert(service_argv.end(), secure_args.begin(), secure_args.end());
  client_argv.insert(client_argv.end(), secure_args.begin(), secure_args.end());
  Process service = Process::start(service_argv, log_s, secure_env);
  Process client = Process::start(client_argv, log_c, secure_env);
  const auto exit = client.wait_for(std::chrono::seconds(600));
  service.stop(std::chrono::seconds(10));
  auto grep = [](const std::string& file, const std::string& key) {
    std::FILE* f = std::fopen(file.c_str(), "r");
    char line[4096];
    std::string out;
    while (f && std::fgets(line, sizeof line, f))
      if (std::string(line).find(key) != std::string::npos) out = line;
    if (f) std::fclose(f);
    return out;
  };
  std::printf("service: %s", grep(log_s, "LATENCY").c_str());
  std::printf("client:  %s", grep(log_c, "RESULT").c_str());
  return exit && exit->success() ? 0 : 1;
}
