// airhockey-operator (also `airhockey operator`): the lab operator's commands on the episode
// control topic, for what the campaign waits for a person to do.
//
//   airhockey operator clear-fault [--domain N] [--wait-s 10]
//       EPISODE_CLEAR_FAULT: the safety service leaves a latched fault (to idle, holding), the reset
//       sequencer clears its latched fault and restarts its request, and a paused coordinator goes
//       on. Do it once the cause is removed (the arm moved clear by hand, the puck put back).
//   airhockey operator home [--domain N] [--wait-s 10]
//       EPISODE_HOME: the safety service homes the iiwa (from idle).
//
// It waits until the episode control's readers are matched and their count is steady for 1 s (at
// most --wait-s), writes the command
// once (reliable), waits for the acknowledgments and says which readers it reached. Exit code 0;
// 2 if no reader was matched or the command was not acknowledged in time.
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>

#include "dds/service.hpp"
#include "runtime/time.hpp"

namespace airhockey::operator_tool {

struct OperatorConfig {
  std::optional<int> domain_id;
};

void read_config(config::Node& n, OperatorConfig& c) { n.optional("domain_id", c.domain_id, config::Range{0, 232}); }

std::string command;
double wait_s = 10.0;

int run(dds::ServiceContext& ctx, const OperatorConfig&) {
  auto writer = ctx.participant.create_writer(dds::topics::kEpisodeControl);
  const auto wait = std::chrono::milliseconds(static_cast<int>(wait_s * 1000));
  if (!writer->wait_for_readers(1, wait)) {
    std::fprintf(stderr, "airhockey operator: no reader of %s on domain %d within %.1f s\n",
                 dds::topics::kEpisodeControl.name, ctx.domain_id, wait_s);
    return 2;
  }
  // The other readers of the topic (safety, reset, coordinator; UDP-only participants discover
  // later than shared-memory ones) match over the next moments: write once their count has not
  // changed for a second (or at the deadline). The topic is volatile: a reader matched after the
  // write would not get it.
  {
    const auto deadline = std::chrono::steady_clock::now() + wait;
    std::size_t count = writer->matched_readers();
    auto stable_since = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() < deadline &&
           std::chrono::steady_clock::now() - stable_since < std::chrono::seconds(1)) {
      if (ctx.shutdown.wait_for(std::chrono::milliseconds(50))) return 130;
      const std::size_t now_count = writer->matched_readers();
      if (now_count != count) {
        count = now_count;
        stable_since = std::chrono::steady_clock::now();
      }
    }
  }
  msgs::EpisodeControl m;
  m.header().stamp_ns(0);  // the operator does not know the plant clock (lock-step); commands carry none
  m.command(command == "home" ? msgs::EPISODE_HOME : msgs::EPISODE_CLEAR_FAULT);
  if (!writer->write(m)) {
    std::fprintf(stderr, "airhockey operator: the write failed\n");
    return 2;
  }
  const bool acked = writer->wait_for_acknowledgments(wait);
  std::printf("airhockey operator: %s sent on domain %d to %zu readers%s\n",
              command == "home" ? "EPISODE_HOME" : "EPISODE_CLEAR_FAULT", ctx.domain_id, writer->matched_readers(),
              acked ? ", acknowledged" : ", NOT acknowledged by all in time");
  return acked ? 0 : 2;
}

}  // namespace airhockey::operator_tool

int main(int argc, char** argv) {
  using namespace airhockey::operator_tool;
  return airhockey::dds::run_service<OperatorConfig>(
      "operator", argc, argv, run,
      [](CLI::App& app) {
        app.add_option("command", command, "clear-fault | home")->required()->check(CLI::IsMember({"clear-fault", "home"}));
        app.add_option("--wait-s", wait_s, "wait this long for readers and acknowledgments")->check(CLI::Range(0.1, 60.0));
      },
      /*config_required=*/false);
}
