// The topic tools against running processes: a 1 kHz joint-state writer and a reader
// (airhockey-dds-peer) on a test domain;
//  - `airhockey topics` lists the topic with its type, QoS class, one writer and one reader, each
//    with its service and host (from the heartbeats), and the heartbeat topic with both writers;
//  - `airhockey hz joint_state` measures about 1000 Hz with next to nothing lost (by seq);
//  - `airhockey echo joint_state` prints JSON lines of the chosen fields (seq increasing) and
//    YAML documents of every field;
//  - an unknown topic is refused (exit 2).
// Every process is stopped and /dev/shm is left clean.
#include <gtest/gtest.h>

#include <unistd.h>

#include <regex>

#include "launcher/shm_cleanup.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;

TEST(TopicTools, TopicsListsEndpointsWithHostsAndHzMeasuresTheRate) {
  const auto shm_before = testing::shm_files();
  const std::string dir = testing::make_temp_dir();
  const int domain_id = testing::unique_domain();
  ASSERT_GE(domain_id, 0);
  const std::string domain = std::to_string(domain_id);
  char host[256] = {};
  ASSERT_EQ(gethostname(host, sizeof host - 1), 0);

  auto pub = testing::start_logged({testing::bin("airhockey-dds-peer"), "--role", "pub", "--topic",
                                    "airhockey/robot/joint_state", "--count", "100000000", "--rate-hz", "1000",
                                    "--wait-readers", "0", "--domain", domain},
                                   dir, "pub");
  auto sub = testing::start_logged({testing::bin("airhockey-dds-peer"), "--role", "sub", "--topic",
                                    "airhockey/robot/joint_state", "--count", "100000000", "--timeout-s", "120",
                                    "--domain", domain},
                                   dir, "sub");
  ASSERT_TRUE(sub.wait_for_output("READY", 20s)) << sub.output();
  std::this_thread::sleep_for(2s);

  auto topics = testing::start_logged({testing::bin("airhockey"), "topics", "--domain", domain, "--listen-s", "3"}, dir,
                                      "topics");
  const auto topics_exit = topics.process.wait_for(30s);
  ASSERT_TRUE(topics_exit.has_value());
  const std::string table = topics.output();
  std::cout << table << std::flush;
  EXPECT_TRUE(topics_exit->success()) << table;
  EXPECT_TRUE(std::regex_search(table, std::regex("airhockey/robot/joint_state +airhockey::msgs::JointState +sensor_stream +1 +1\n")))
      << table;
  EXPECT_NE(table.find("    writer dds_peer_pub@" + std::string(host) + "\n"), std::string::npos) << table;
  EXPECT_NE(table.find("    reader dds_peer_sub@" + std::string(host) + "\n"), std::string::npos) << table;
  EXPECT_TRUE(std::regex_search(table, std::regex("airhockey/ops/heartbeat +airhockey::msgs::Heartbeat +latched_state +2 ")))
      << table;
  EXPECT_EQ(table.find("topics@"), std::string::npos) << "its own participant is left out";

  auto hz = testing::start_logged({testing::bin("airhockey"), "hz", "joint_state", "--domain", domain, "--duration-s", "4"},
                                  dir, "hz");
  const auto hz_exit = hz.process.wait_for(30s);
  ASSERT_TRUE(hz_exit.has_value());
  const std::string hz_out = hz.output();
  std::cout << hz_out << std::flush;
  EXPECT_TRUE(hz_exit->success()) << hz_out;
  EXPECT_NE(hz_out.find("rate "), std::string::npos) << "a line per period";
  EXPECT_NE(hz_out.find("RESULT topic=airhockey/robot/joint_state "), std::string::npos) << hz_out;
  const double samples = testing::result_value(hz_out, "samples");
  EXPECT_GE(samples, 2500.0) << "about 4 s of a 1 kHz stream";
  const double rate = testing::result_value(hz_out, "rate_hz");
  EXPECT_GT(rate, 900.0);
  EXPECT_LT(rate, 1100.0);
  EXPECT_LE(testing::result_value(hz_out, "lost"), 0.02 * samples);
  EXPECT_EQ(testing::result_value(hz_out, "writers"), 1.0);
  EXPECT_EQ(testing::result_value(hz_out, "rejected"), 0.0);
  EXPECT_GT(testing::result_value(hz_out, "jitter_ms"), 0.0) << "a measured spread, not a constant";

  // `airhockey echo`: JSON lines with the chosen fields, then a YAML document of every field.
  auto echo = testing::start_logged({testing::bin("airhockey"), "echo", "joint_state", "--domain", domain, "--count", "3",
                                     "--format", "json", "--fields", "header.seq,position_rad,no_such_field"},
                                    dir, "echo_json");
  const auto echo_exit = echo.process.wait_for(30s);
  ASSERT_TRUE(echo_exit.has_value());
  const std::string echo_out = echo.output();
  std::cout << echo_out << std::flush;
  EXPECT_TRUE(echo_exit->success()) << echo_out;
  const std::regex json_line("\\{\"header\\.seq\":([0-9]+),\"position_rad\":\\[(-?[0-9.e+-]+,){6}-?[0-9.e+-]+\\]\\}\n");
  std::vector<unsigned long long> seqs;
  for (auto it = std::sregex_iterator(echo_out.begin(), echo_out.end(), json_line); it != std::sregex_iterator(); ++it)
    seqs.push_back(std::stoull((*it)[1].str()));
  ASSERT_EQ(seqs.size(), 3u) << "three JSON lines with the two fields (the unknown one left out):\n" << echo_out;
  EXPECT_LT(seqs[0], seqs[1]);
  EXPECT_LT(seqs[1], seqs[2]);
  auto yaml = testing::start_logged({testing::bin("airhockey"), "echo", "joint_state", "--domain", domain, "--count", "1"},
                                    dir, "echo_yaml");
  const auto yaml_exit = yaml.process.wait_for(30s);
  ASSERT_TRUE(yaml_exit.has_value());
  const std::string yaml_out = yaml.output();
  EXPECT_TRUE(yaml_exit->success()) << yaml_out;
  for (const char* part : {"header:\n  stamp_ns: ", "\n  seq: ", "\n  source: \"dds_peer_pub\"\n", "\nposition_rad: [",
                           "\nvelocity_rad_s: [", "\n---\n"})
    EXPECT_NE(yaml_out.find(part), std::string::npos) << "missing " << part << " in\n" << yaml_out;

  auto bad = testing::start_logged({testing::bin("airhockey"), "hz", "no_such_topic", "--domain", domain}, dir, "bad");
  const auto bad_exit = bad.process.wait_for(30s);
  ASSERT_TRUE(bad_exit.has_value());
  EXPECT_EQ(bad_exit->code, 2) << bad.output();
  EXPECT_NE(bad.output().find("no topic 'no_such_topic'"), std::string::npos) << bad.output();

  pub.process.stop(5s);
  sub.process.stop(5s);
  launcher::remove_lockless_ports(domain_id);
  const std::set<std::string> left = testing::shm_files_left(shm_before);
  std::string names;
  for (const auto& f : left) names += f + " ";
  EXPECT_TRUE(left.empty()) << "left in /dev/shm: " << names;
  std::filesystem::remove_all(dir);
}

// The statistics switch (docs/monitoring.md): a service with the participant profile
// airhockey.participant.statistics publishes Fast DDS's statistics topics, which `airhockey
// topics` lists with that service's participant; with the default profile it publishes none.
TEST(TopicTools, TheStatisticsProfilePublishesFastDdsStatisticsTopics) {
  const auto shm_before = testing::shm_files();
  const std::string dir = testing::make_temp_dir();
  const int domain_id = testing::unique_domain();
  ASSERT_GE(domain_id, 0);
  const std::string domain = std::to_string(domain_id);
  auto list_topics = [&](const std::string& name) {
    auto topics = testing::start_logged({testing::bin("airhockey"), "topics", "--domain", domain, "--listen-s", "3"}, dir,
                                        name);
    const auto exit = topics.process.wait_for(30s);
    EXPECT_TRUE(exit.has_value());
    return topics.output();
  };
  // The health monitor: a light service with the common command line (--name, --dds-participant).
  const std::string src = std::getenv("AIRHOCKEY_SOURCE_DIR") ? std::getenv("AIRHOCKEY_SOURCE_DIR") : ".";
  auto start_pub = [&](const std::string& name, const std::vector<std::string>& extra) {
    std::vector<std::string> args{testing::bin("airhockey-health"), "--config", src + "/configs/health.yaml",
                                  "--domain", domain, "--name", name};
    args.insert(args.end(), extra.begin(), extra.end());
    return testing::start_logged(args, dir, name);
  };
  const std::vector<std::string> expected = {"_fastdds_statistics_history2history_latency",
                                             "_fastdds_statistics_network_latency",
                                             "_fastdds_statistics_publication_throughput",
                                             "_fastdds_statistics_rtps_sent",
                                             "_fastdds_statistics_discovered_entity",
                                             "_fastdds_statistics_physical_data"};
  {
    auto plain = start_pub("plain_pub", {});
    ASSERT_TRUE(plain.wait_for_output("started on domain", 20s)) << plain.output();
    const std::string table = list_topics("topics_plain");
    EXPECT_NE(table.find("    writer plain_pub@"), std::string::npos) << table;
    EXPECT_EQ(table.find("_fastdds_statistics_"), std::string::npos) << "statistics without the switch:\n" << table;
    plain.process.stop(5s);
  }
  {
    auto stats = start_pub("stats_pub", {"--dds-participant", "airhockey.participant.statistics"});
    ASSERT_TRUE(stats.wait_for_output("started on domain", 20s)) << stats.output();
    const std::string table = list_topics("topics_stats");
    std::cout << table << std::flush;
    for (const auto& topic : expected) {
      const auto at = table.find(topic + " ");
      ASSERT_NE(at, std::string::npos) << topic << " missing:\n" << table;
      EXPECT_NE(table.find("    writer stats_pub@", at), std::string::npos) << topic << " has no writer of stats_pub";
    }
    stats.process.stop(5s);
  }
  launcher::remove_lockless_ports(domain_id);
  EXPECT_TRUE(testing::shm_files_left(shm_before).empty());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
