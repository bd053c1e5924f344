// airhockey-dds-peer: a test process that publishes or receives the sample messages of one
// topic over DDS with the shipped QoS profiles, and reports what it saw.
//
//   airhockey-dds-peer --role pub --topic NAME --count N [--rate-hz R] [--wait-readers K] [--linger-s S]
//                      [--ack-every W] [--ack-timeout-s A]
//   airhockey-dds-peer --role sub --topic NAME --count N [--timeout-s T] [--latest-only]
//
// The subscriber checks that every sample equals the one the publisher built for its sequence
// number, counts lost and malformed ones, measures the receive rate, prints one line
//   RESULT received=<n> valid=<n> invalid=<n> lost=<n> duplicates=<n> rate_hz=<r> first_seq=<s> last_seq=<s>
// and exits 0 if it received `count` valid samples (or, with --latest-only, exactly the last).
//
// The publisher prints
//   PUBLISHED count=<n> written=<n> failed=<n> first_failed=<k> ack_timeouts=<n> seconds=<s>
// and exits 0 if every write was accepted. With --ack-every W it waits, after every W writes,
// until the readers acknowledged them (at most --ack-timeout-s): a window of W samples in flight,
// so that a reliable keep-all writer's history (command: 2000 samples) never fills and no write
// has to wait out max_blocking_time because the reader was not scheduled. A write refused by DDS
// is reported on stderr with its index and the writer's matched readers.
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <set>
#include <thread>
#include <type_traits>

#include <CLI/CLI.hpp>

#include "dds/heartbeat.hpp"
#include "dds/participant.hpp"
#include "runtime/service_options.hpp"
#include "runtime/shutdown.hpp"
#include "runtime/time.hpp"
#include "sample_messages.hpp"

namespace airhockey {
namespace {

struct Args {
  std::string role;
  std::string topic;
  std::uint64_t count = 100;
  double rate_hz = 0.0;
  std::size_t wait_readers = 1;
  double wait_readers_s = 20.0;
  double linger_s = 0.0;
  double timeout_s = 20.0;
  bool latest_only = false;
  std::uint64_t ack_every = 0;
  double ack_timeout_s = 60.0;
};

template <typename Msg>
int publish(dds::Participant& participant, const dds::TopicSpec<Msg>& spec, const Args& args,
            runtime::ShutdownSignal& shutdown) {
  auto writer = participant.create_writer(spec);
  if (args.wait_readers > 0 &&
      !writer->wait_for_readers(args.wait_readers, std::chrono::milliseconds(static_cast<int>(args.wait_readers_s * 1000)))) {
    std::cerr << "no reader matched within " << args.wait_readers_s << " s\n";
    return 1;
  }
  // Matching is seen by the writer first; give the reader a moment to match back.
  if (args.wait_readers > 0) std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::int64_t period_ns = args.rate_hz > 0 ? static_cast<std::int64_t>(1e9 / args.rate_hz) : 0;
  const auto ack_timeout = std::chrono::milliseconds(static_cast<std::int64_t>(args.ack_timeout_s * 1000));
  const std::int64_t start_ns = runtime::monotonic_ns();
  std::int64_t next = start_ns;
  std::uint64_t written = 0, failed = 0, first_failed = 0, ack_timeouts = 0;
  for (std::uint64_t k = 0; k < args.count && !shutdown.requested(); ++k) {
    Msg msg = dds::testing::make_sample<Msg>(k);
    ++written;
    if (!writer->write(msg)) {
      if (failed == 0) {
        first_failed = k;
        std::cerr << "write " << k << " refused by DDS (" << writer->matched_readers() << " matched readers)\n";
      }
      ++failed;
    }
    if (args.ack_every > 0 && (k + 1) % args.ack_every == 0 && !writer->wait_for_acknowledgments(ack_timeout)) {
      ++ack_timeouts;
      std::cerr << "samples up to " << k << " not acknowledged within " << args.ack_timeout_s << " s\n";
    }
    if (period_ns > 0) {
      next += period_ns;
      // Sleep most of the way, then spin: a steady rate on a loaded machine.
      while (true) {
        const std::int64_t left = next - runtime::monotonic_ns();
        if (left <= 0) break;
        if (left > 200'000) std::this_thread::sleep_for(std::chrono::nanoseconds(left - 150'000));
      }
    }
  }
  if (!writer->wait_for_acknowledgments(ack_timeout)) ++ack_timeouts;
  std::cout << "PUBLISHED count=" << args.count << " written=" << written << " failed=" << failed
            << " first_failed=" << first_failed << " ack_timeouts=" << ack_timeouts
            << " seconds=" << runtime::ns_to_s(runtime::monotonic_ns() - start_ns) << std::endl;
  if (args.linger_s > 0) shutdown.wait_for(std::chrono::milliseconds(static_cast<int>(args.linger_s * 1000)));
  return failed == 0 && written == args.count ? 0 : 1;
}

template <typename Msg>
int subscribe(dds::Participant& participant, const dds::TopicSpec<Msg>& spec, const Args& args,
              runtime::ShutdownSignal& shutdown) {
  std::mutex mutex;
  std::uint64_t received = 0, valid = 0, invalid = 0, duplicates = 0, first_seq = 0, last_seq = 0;
  std::int64_t first_ns = 0, last_ns = 0;
  std::set<std::uint64_t> seen;
  auto reader = participant.create_reader(spec, [&](const Msg& msg) {
    // Every peer also sends its own heartbeat; only the sample instance ("safety") is the test's.
    if constexpr (std::is_same_v<Msg, msgs::Heartbeat>) {
      if (msg.service() != dds::testing::make_sample<msgs::Heartbeat>(0).service()) return;
    }
    std::lock_guard<std::mutex> lock(mutex);
    const std::int64_t now = runtime::monotonic_ns();
    if (received == 0) first_ns = now;
    last_ns = now;
    ++received;
    const std::uint64_t seq = msg.header().seq();
    Msg expected = dds::testing::make_sample<Msg>(seq - 1);
    expected.header().seq(seq);
    expected.header().source(msg.header().source());
    if (expected == msg) ++valid;
    else ++invalid;
    if (!seen.insert(seq).second) ++duplicates;
    if (first_seq == 0) first_seq = seq;
    last_seq = std::max(last_seq, seq);
  });
  std::cout << "READY" << std::endl;
  const std::int64_t deadline = runtime::monotonic_ns() + runtime::s_to_ns(args.timeout_s);
  const std::uint64_t wanted = args.latest_only ? 1 : args.count;
  while (!shutdown.requested() && runtime::monotonic_ns() < deadline) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!args.latest_only && valid >= wanted) break;
      // A latched sample arrives right after discovery; wait 1 s more to catch any extra.
      if (args.latest_only && received > 0 && runtime::monotonic_ns() - first_ns > runtime::s_to_ns(1.0)) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::lock_guard<std::mutex> lock(mutex);
  const double span_s = runtime::ns_to_s(last_ns - first_ns);
  const double rate = span_s > 0 && received > 1 ? static_cast<double>(received - 1) / span_s : 0.0;
  const std::uint64_t lost = args.latest_only ? 0 : (args.count > valid ? args.count - valid : 0);
  std::printf("RESULT received=%llu valid=%llu invalid=%llu lost=%llu duplicates=%llu rate_hz=%.1f first_seq=%llu last_seq=%llu rejected=%llu\n",
              static_cast<unsigned long long>(received), static_cast<unsigned long long>(valid),
              static_cast<unsigned long long>(invalid), static_cast<unsigned long long>(lost),
              static_cast<unsigned long long>(duplicates), rate, static_cast<unsigned long long>(first_seq),
              static_cast<unsigned long long>(last_seq),
              static_cast<unsigned long long>(reader->counters().rejected.load()));
  std::fflush(stdout);
  if (args.latest_only) return (valid == 1 && last_seq == args.count) ? 0 : 1;
  return valid >= args.count && invalid == 0 ? 0 : 1;
}

}  // namespace

int peer_main(int argc, char** argv) {
  runtime::ShutdownSignal shutdown;
  Args args;
  runtime::ServiceOptions options;
  CLI::App app{"DDS test peer"};
  runtime::add_service_options(app, options, false);
  app.add_option("--role", args.role)->required()->check(CLI::IsMember({"pub", "sub"}));
  app.add_option("--topic", args.topic)->required();
  app.add_option("--count", args.count);
  app.add_option("--rate-hz", args.rate_hz);
  app.add_option("--wait-readers", args.wait_readers);
  app.add_option("--wait-readers-s", args.wait_readers_s, "how long to wait for them (default 20 s)");
  app.add_option("--linger-s", args.linger_s);
  app.add_option("--timeout-s", args.timeout_s);
  app.add_flag("--latest-only", args.latest_only);
  app.add_option("--ack-every", args.ack_every);
  app.add_option("--ack-timeout-s", args.ack_timeout_s);
  CLI11_PARSE(app, argc, argv);

  dds::ParticipantOptions participant_options;
  participant_options.domain_id = runtime::resolve_domain_id(options);
  participant_options.profiles_file = runtime::resolve_dds_profiles(options);
  participant_options.participant_profile = options.dds_participant_profile;
  participant_options.service_name = "dds_peer_" + args.role;
  participant_options.security_dir = options.dds_security_dir;
  participant_options.security_identity = options.dds_identity;
  dds::Participant participant(participant_options);
  dds::HeartbeatPublisher heartbeat(participant, runtime::host_name());
  heartbeat.set_state(msgs::SERVICE_RUNNING, args.role + " " + args.topic);
  int code = -1;
  dds::for_each_topic([&](const auto& spec) {
    if (args.topic != spec.name) return;
    code = args.role == "pub" ? publish(participant, spec, args, shutdown) : subscribe(participant, spec, args, shutdown);
  });
  if (code == -1) {
    std::cerr << "unknown topic " << args.topic << "\n";
    return 2;
  }
  return code;
}

}  // namespace airhockey

int main(int argc, char** argv) { return airhockey::peer_main(argc, argv); }
