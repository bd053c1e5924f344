// The health monitor's Prometheus endpoint on a running set: the simulator (real time),
// the safety service and airhockey-health with metrics_listen_address (port 0: any free port,
// logged); this test publishes a campaign status as the coordinator would. A scrape over HTTP
// holds every service as up and running, the joint-state rate, the safety service's figures and
// the campaign's progress. Every process is stopped and /dev/shm is left clean.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <regex>

#include "dds/participant.hpp"
#include "launcher/shm_cleanup.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;

// GET /metrics from 127.0.0.1:port; the response body, or "" on failure.
std::string scrape(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string out;
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    const std::string req = "GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n";
    if (write(fd, req.data(), req.size()) == static_cast<ssize_t>(req.size())) {
      char buf[65536];
      ssize_t n;
      while ((n = read(fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
    }
  }
  close(fd);
  const auto body = out.find("\r\n\r\n");
  return body == std::string::npos ? "" : out.substr(body + 4);
}

// The value of the first metric line matching `pattern` (a regex of the name and labels), or NaN.
double metric(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex("\n" + pattern + " ([^\n]+)\n"))) return std::nan("");
  return std::stod(m[1].str());
}

TEST(HealthMetrics, AScrapeOfARunningSetHoldsServicesTopicsSafetyAndCampaign) {
  const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string src(source);
  const auto shm_before = testing::shm_files();
  const std::string dir = testing::make_temp_dir();
  const int domain_id = testing::unique_domain();
  ASSERT_GE(domain_id, 0);
  const std::string domain = std::to_string(domain_id);
  std::ofstream(dir + "/health.yaml") << "monitor:\n  lost_after_s: 3.5\nreport_period_s: 10.0\n"
                                      << "metrics_listen_address: \"127.0.0.1:0\"\n";

  auto sim = testing::start_logged(
      {testing::bin("airhockey-simulator"), "--config", src + "/configs/sim/service.yaml", "--domain", domain}, dir,
      "simulator");
  auto safety = testing::start_logged(
      {testing::bin("airhockey-safety"), "--config", src + "/configs/safety/safety.yaml", "--domain", domain}, dir, "safety");
  auto health = testing::start_logged({testing::bin("airhockey-health"), "--config", dir + "/health.yaml", "--domain", domain},
                                      dir, "health");
  ASSERT_TRUE(health.wait_for_output("metrics: http://", 20s)) << health.output();
  std::smatch m;
  const std::string log = health.output();
  ASSERT_TRUE(std::regex_search(log, m, std::regex("\\(port ([0-9]+)\\)"))) << log;
  const int port = std::stoi(m[1].str());
  ASSERT_GT(port, 0);

  // The coordinator's campaign status (latched).
  dds::ParticipantOptions opts;
  opts.domain_id = domain_id;
  opts.profiles_file = src + "/configs/dds/profiles.xml";
  opts.service_name = "metrics_test";
  auto participant = std::make_unique<dds::Participant>(opts);
  auto campaign_writer = participant->create_writer(dds::topics::kCampaignStatus);
  msgs::CampaignStatus status;
  status.header().stamp_ns(1);
  status.campaign_id("metrics_check");
  status.phase(msgs::CAMPAIGN_FINETUNE);
  status.episodes_done(123);
  status.episodes_total(1600);
  status.recent_success_rate(0.25);
  status.last_eval_success_rate(0.5);
  ASSERT_TRUE(campaign_writer->write(status));

  // Scrape until every service is up and running with a known joint-state rate (heartbeats: 1 Hz).
  std::string text;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < deadline) {
    text = "\n" + scrape(port);
    bool ready = metric(text, "airhockey_topic_rate_hz\\{topic=\"airhockey/robot/joint_state\"\\}") > 0 &&
                 !std::isnan(metric(text, "airhockey_safety_max_constraint_value")) &&
                 !std::isnan(metric(text, "airhockey_campaign_episodes_done\\{campaign=\"metrics_check\"\\}"));
    for (const char* s : {"simulator", "safety", "health"})
      ready = ready && metric(text, std::string("airhockey_service_state\\{service=\"") + s + "\"[^}]*\\}") == 1.0;
    if (ready) break;
    std::this_thread::sleep_for(500ms);
  }
  std::cout << text << std::flush;
  for (const char* s : {"simulator", "safety", "health"}) {
    EXPECT_EQ(metric(text, std::string("airhockey_service_up\\{service=\"") + s + "\"[^}]*\\}"), 1.0) << s;
    EXPECT_EQ(metric(text, std::string("airhockey_service_state\\{service=\"") + s + "\"[^}]*\\}"), 1.0) << s;
    EXPECT_GT(metric(text, std::string("airhockey_service_uptime_seconds\\{service=\"") + s + "\"[^}]*\\}"), 0.0) << s;
  }
  const double rate = metric(text, "airhockey_topic_rate_hz\\{topic=\"airhockey/robot/joint_state\"\\}");
  EXPECT_GT(rate, 800.0);
  EXPECT_LT(rate, 1200.0);
  EXPECT_EQ(metric(text, "airhockey_topic_writers\\{topic=\"airhockey/robot/joint_state\"\\}"), 1.0);
  EXPECT_EQ(metric(text, "airhockey_topic_rejected\\{topic=\"airhockey/robot/joint_state\"\\}"), 0.0);
  // The safety service idles at home: its largest constraint value is negative (inside every bound).
  EXPECT_LT(metric(text, "airhockey_safety_max_constraint_value"), 0.0);
  EXPECT_LT(metric(text, "airhockey_safety_largest_constraint_value"), 0.0);
  EXPECT_EQ(metric(text, "airhockey_safety_violations_total"), 0.0);
  EXPECT_EQ(metric(text, "airhockey_safety_guard\\{guard=\"malformed_action\"\\}"), 0.0);
  EXPECT_EQ(metric(text, "airhockey_campaign_episodes_done\\{campaign=\"metrics_check\"\\}"), 123.0);
  EXPECT_EQ(metric(text, "airhockey_campaign_episodes_total\\{campaign=\"metrics_check\"\\}"), 1600.0);
  EXPECT_EQ(metric(text, "airhockey_campaign_phase\\{campaign=\"metrics_check\"\\}"),
            static_cast<double>(msgs::CAMPAIGN_FINETUNE));
  EXPECT_EQ(metric(text, "airhockey_campaign_last_eval_success_rate\\{campaign=\"metrics_check\"\\}"), 0.5);

  campaign_writer.reset();
  participant.reset();
  for (auto* p : {&health, &safety, &sim}) {
    kill(p->process.pid(), SIGTERM);
    const auto exit = p->process.wait_for(20s);
    ASSERT_TRUE(exit.has_value()) << p->output();
    EXPECT_TRUE(exit->success()) << p->output();
  }
  EXPECT_TRUE(scrape(port).empty()) << "the endpoint is gone with the monitor";
  launcher::remove_lockless_ports(domain_id);
  EXPECT_TRUE(testing::shm_files_left(shm_before).empty());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
