#pragma once
// The DDS layer every service uses: one Participant per process, created from the XML profiles,
// and typed Writer / Reader endpoints created from a TopicSpec (name + QoS class).
//
// Writers fill header.seq and header.source; the caller sets header.stamp_ns. Readers check
// every sample with the topic's validator before handing it on, and count what they reject.
// Every endpoint's counters are exposed for the service's heartbeat.
#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <thread>
#include <type_traits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "dds/topics.hpp"
#include "dds/validation.hpp"

namespace airhockey::dds {

/// Traffic counters of one endpoint, shared with the heartbeat.
struct EndpointCounters {
  std::string topic;
  bool is_writer = false;
  std::atomic<std::uint64_t> messages{0};  ///< written, or accepted
  std::atomic<std::uint64_t> rejected{0};  ///< failed validation (readers) or failed writes
  std::atomic<std::uint64_t> seq_gaps{0};  ///< readers: samples missing by header.seq
  std::atomic<std::uint64_t> stalls{0};    ///< readers: stalls found (and the reader re-created)
  /// readers: monotonic time of the newest accepted sample [ns]; -1 none yet
  std::atomic<std::int64_t> last_sample_ns{-1};
};

struct ParticipantOptions {
  int domain_id = 0;
  std::string profiles_file;                    ///< Fast DDS XML; must exist
  std::string participant_profile = "airhockey.participant";
  std::string service_name;                     ///< header.source of everything written
  /// DDS Security (only with a profile that names the builtin plugins, e.g.
  /// airhockey.participant.secure): the security folder that deploy/security/make-pki.sh made
  /// (empty: $AIRHOCKEY_DDS_SECURITY_DIR), and the identity whose certificate and permissions
  /// this participant uses (empty: $AIRHOCKEY_DDS_IDENTITY, else the identity that lists
  /// service_name in dds/access.hpp, else service_name).
  std::string security_dir;
  std::string security_identity;
  /// Discovery callbacks (on_participant_discovery, on_publisher_discovery, ...) from the start:
  /// a listener set after creation would miss what was discovered before. Not owned. With
  /// discovery through servers, a participant with a listener is a SUPER_CLIENT instead of a
  /// CLIENT: a server tells a CLIENT only of the endpoints of the topics it uses itself, and the
  /// listener is there to hear of every endpoint (airhockey topics on the lab network).
  fastdds::dds::DomainParticipantListener* listener = nullptr;
};

/// Thrown when a DDS entity cannot be created (bad profile, bad domain id, ...).
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

template <typename Msg>
class Writer;
template <typename Msg>
class Reader;

class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  template <typename Msg>
  std::unique_ptr<Writer<Msg>> create_writer(const TopicSpec<Msg>& spec) {
    auto counters = register_counters(spec.name, true);
    auto* writer = create_raw_writer(spec.name, MessageTraits<Msg>::type_name,
                                     std::make_unique<typename MessageTraits<Msg>::PubSubType>(), spec.qos);
    return std::unique_ptr<Writer<Msg>>(new Writer<Msg>(this, writer, counters, options_.service_name));
  }

  /// A reader; with `on_message`, every valid sample is delivered on a DDS thread, otherwise
  /// the owner calls take() / wait_for_data().
  template <typename Msg>
  std::unique_ptr<Reader<Msg>> create_reader(const TopicSpec<Msg>& spec,
                                             std::common_type_t<std::function<void(const Msg&)>> on_message = {},
                                             std::common_type_t<Validator<Msg>> validator = default_validator<Msg>()) {
    auto counters = register_counters(spec.name, false);
    auto reader = std::unique_ptr<Reader<Msg>>(new Reader<Msg>(this, counters, std::move(validator), std::move(on_message)));
    const std::string name = spec.name;
    const QosClass qos = spec.qos;
    auto* listener = reader->listener();
    reader->factory_ = [this, name, qos, listener] {
      return create_raw_reader(name, MessageTraits<Msg>::type_name,
                               std::make_unique<typename MessageTraits<Msg>::PubSubType>(), qos, listener);
    };
    reader->reader_ = reader->factory_();
    return reader;
  }

  /// Snapshot of every endpoint's counters (for the heartbeat).
  std::vector<std::shared_ptr<const EndpointCounters>> counters() const;

  const ParticipantOptions& options() const { return options_; }
  /// Empty, or why the UDP sockets are smaller than the profile asks: Linux caps SO_RCVBUF and
  /// SO_SNDBUF at net.core.rmem_max / wmem_max without an error (deploy/sysctl/).
  const std::string& socket_buffer_shortfall() const { return socket_buffer_shortfall_; }
  fastdds::dds::DomainParticipant* native() const { return participant_; }

  /// Removes an endpoint (the Writer/Reader destructors call this).
  void delete_writer(fastdds::dds::DataWriter* writer);
  void delete_reader(fastdds::dds::DataReader* reader);

 private:
  std::shared_ptr<EndpointCounters> register_counters(const std::string& topic, bool is_writer);
  fastdds::dds::DataWriter* create_raw_writer(const std::string& topic, const std::string& type_name,
                                              std::unique_ptr<fastdds::dds::TopicDataType> type, QosClass qos);
  fastdds::dds::DataReader* create_raw_reader(const std::string& topic, const std::string& type_name,
                                              std::unique_ptr<fastdds::dds::TopicDataType> type, QosClass qos,
                                              fastdds::dds::DataReaderListener* listener);
  fastdds::dds::Topic* topic_for(const std::string& topic, const std::string& type_name,
                                 std::unique_ptr<fastdds::dds::TopicDataType> type);

  ParticipantOptions options_;
  std::string socket_buffer_shortfall_;
  fastdds::dds::DomainParticipant* participant_ = nullptr;
  fastdds::dds::Publisher* publisher_ = nullptr;
  fastdds::dds::Subscriber* subscriber_ = nullptr;
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<EndpointCounters>> counters_;
};

// Endpoints must be destroyed before the Participant that created them.
template <typename Msg>
class Writer {
 public:
  ~Writer() { owner_->delete_writer(writer_); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  /// Fills header.seq and header.source, then writes. False if DDS refused (counted).
  bool write(Msg& msg) {
    msg.header().seq(++seq_);
    msg.header().source(source_);
    if (writer_->write(&msg)) {
      counters_->messages.fetch_add(1, std::memory_order_relaxed);
      return true;
    }
    counters_->rejected.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  /// Number of matched readers.
  std::size_t matched_readers() const {
    fastdds::dds::PublicationMatchedStatus status;
    writer_->get_publication_matched_status(status);
    return static_cast<std::size_t>(status.current_count);
  }
  /// Waits until at least n readers are matched; false on timeout.
  bool wait_for_readers(std::size_t n, std::chrono::milliseconds timeout) const;
  /// Waits until every written sample was acknowledged by all reliable readers.
  bool wait_for_acknowledgments(std::chrono::milliseconds timeout) {
    return writer_->wait_for_acknowledgments(
               fastrtps::Duration_t(static_cast<double>(timeout.count()) * 1e-3)) ==
           fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  const EndpointCounters& counters() const { return *counters_; }

 private:
  friend class Participant;
  Writer(Participant* owner, fastdds::dds::DataWriter* writer, std::shared_ptr<EndpointCounters> counters,
         std::string source)
      : owner_(owner), writer_(writer), counters_(std::move(counters)), source_(std::move(source)) {}
  Participant* owner_;
  fastdds::dds::DataWriter* writer_;
  std::shared_ptr<EndpointCounters> counters_;
  std::string source_;
  std::uint64_t seq_ = 0;
};

template <typename Msg>
bool Writer<Msg>::wait_for_readers(std::size_t n, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (matched_readers() < n) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

template <typename Msg>
class Reader {
 public:
  using Callback = std::function<void(const Msg&)>;
  ~Reader() {
    if (reader_) owner_->delete_reader(reader_);
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// Takes the next valid sample, if any; invalid ones are counted and skipped.
  bool take(Msg& out) {
    fastdds::dds::SampleInfo info;
    return take(out, info);
  }
  bool take(Msg& out, fastdds::dds::SampleInfo& info) { return take_from(reader_, out, info); }
  /// Waits until an unread sample is available; false on timeout.
  bool wait_for_data(std::chrono::milliseconds timeout) {
    return reader_->wait_for_unread_message(fastrtps::Duration_t(static_cast<double>(timeout.count()) * 1e-3));
  }
  std::size_t matched_writers() const {
    fastdds::dds::SubscriptionMatchedStatus status;
    reader_->get_subscription_matched_status(status);
    return static_cast<std::size_t>(status.current_count);
  }
  const EndpointCounters& counters() const { return *counters_; }
  /// Monotonic time of the newest accepted sample [ns] (CLOCK_MONOTONIC); -1 before the first.
  std::int64_t last_sample_ns() const { return counters_->last_sample_ns.load(std::memory_order_relaxed); }

  /// Replaces the DataReader by a new one on the same topic, QoS and listener: a fresh match with
  /// every writer, the recovery of a stream that stopped delivering while its writer went on
  /// (dds/stream_watch.hpp). The old one goes first (a sample written meanwhile is lost, none is
  /// delivered twice); counters, validator and callback carry over. Call it from one thread, not
  /// from this reader's callback nor beside take(). Throws DdsError if the new one cannot be made.
  void recreate() {
    owner_->delete_reader(reader_);
    reader_ = nullptr;
    deaf_after_.store(-1, std::memory_order_relaxed);
    reader_ = factory_();
  }

  /// Counts a stall of this reader's stream (EndpointCounters::stalls; dds/stream_watch.hpp).
  void count_stall() { counters_->stalls.fetch_add(1, std::memory_order_relaxed); }

  /// Fault injection for the tests of that recovery: after `n` more accepted samples this
  /// DataReader takes and discards everything (uncounted), as a stalled stream delivers nothing;
  /// recreate() ends it.
  void stop_accepting_after(std::int64_t n) { deaf_after_.store(n, std::memory_order_relaxed); }

  /// The newest header.seq accepted from each writer (by header.source, the writer's service
  /// name), its count of samples written when it wrote it.
  std::map<std::string, std::uint64_t> last_seqs() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_seq_;
  }
  static constexpr std::uint64_t kRestartSeqDrop = 1000;

  /// The last reason a sample was rejected (empty if none).
  std::string last_rejection() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_rejection_;
  }

 private:
  friend class Participant;
  class Listener : public fastdds::dds::DataReaderListener {
   public:
    explicit Listener(Reader* owner) : owner_(owner) {}
    // May run before create_datareader returns (intra-process delivery): use `reader`.
    void on_data_available(fastdds::dds::DataReader* reader) override {
      if (owner_->callback_) owner_->drain(reader);
    }
    // A sample DDS itself refused (the reader's resource limits: instances, samples) is counted
    // as rejected, with the reason, like one that fails validation.
    void on_sample_rejected(fastdds::dds::DataReader*, const fastdds::dds::SampleRejectedStatus& status) override {
      owner_->refused(status);
    }

   private:
    Reader* owner_;
  };

  Reader(Participant* owner, std::shared_ptr<EndpointCounters> counters, Validator<Msg> validator, Callback callback)
      : owner_(owner),
        counters_(std::move(counters)), validator_(std::move(validator)), callback_(std::move(callback)) {
    listener_ = std::make_unique<Listener>(this);
  }
  fastdds::dds::DataReaderListener* listener() { return listener_.get(); }

  bool accept(const Msg& msg) {
    std::string why;
    if (validator_ && !validator_(msg, why)) {
      counters_->rejected.fetch_add(1, std::memory_order_relaxed);
      std::lock_guard<std::mutex> lock(mutex_);
      last_rejection_ = why;
      return false;
    }
    const std::uint64_t seq = msg.header().seq();
    const std::string source = msg.header().source().to_string();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& last = last_seq_[source];
      if (last != 0 && seq > last + 1) counters_->seq_gaps.fetch_add(seq - last - 1, std::memory_order_relaxed);
      // Far below the newest: the writer restarted (its count began again), not a late sample.
      if (seq > last || seq + kRestartSeqDrop < last) last = seq;
    }
    counters_->messages.fetch_add(1, std::memory_order_relaxed);
    counters_->last_sample_ns.store(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch()).count(),
                                    std::memory_order_relaxed);
    return true;
  }
  void refused(const fastdds::dds::SampleRejectedStatus& status) {
    counters_->rejected.fetch_add(status.total_count_change, std::memory_order_relaxed);
    const char* reason = status.last_reason == fastdds::dds::REJECTED_BY_INSTANCES_LIMIT ? "the reader's max_instances"
                         : status.last_reason == fastdds::dds::REJECTED_BY_SAMPLES_LIMIT ? "the reader's max_samples"
                         : status.last_reason == fastdds::dds::REJECTED_BY_SAMPLES_PER_INSTANCE_LIMIT
                             ? "the reader's max_samples_per_instance"
                             : "a reader resource limit";
    std::lock_guard<std::mutex> lock(mutex_);
    last_rejection_ = std::string("refused by DDS: ") + reason + " is reached (the topic's QoS profile)";
  }
  bool take_from(fastdds::dds::DataReader* reader, Msg& out, fastdds::dds::SampleInfo& info) {
    while (reader->take_next_sample(&out, &info) == fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;  // instance state changes carry no data
      const std::int64_t deaf = deaf_after_.load(std::memory_order_relaxed);
      if (deaf == 0) continue;  // stop_accepting_after: discarded
      if (accept(out)) {
        if (deaf > 0) deaf_after_.store(deaf - 1, std::memory_order_relaxed);
        return true;
      }
    }
    return false;
  }
  // Listener callbacks may come from more than one DDS thread; one drains at a time.
  void drain(fastdds::dds::DataReader* reader) {
    std::lock_guard<std::mutex> lock(drain_mutex_);
    fastdds::dds::SampleInfo info;
    while (take_from(reader, sample_, info)) callback_(sample_);
  }

  Participant* owner_;
  fastdds::dds::DataReader* reader_ = nullptr;
  std::function<fastdds::dds::DataReader*()> factory_;  // a new DataReader of this topic (recreate)
  std::atomic<std::int64_t> deaf_after_{-1};             // stop_accepting_after; -1: off
  std::shared_ptr<EndpointCounters> counters_;
  Validator<Msg> validator_;
  Callback callback_;
  std::unique_ptr<Listener> listener_;
  std::mutex drain_mutex_;
  Msg sample_;
  mutable std::mutex mutex_;
  std::string last_rejection_;
  std::map<std::string, std::uint64_t> last_seq_;
};

}  // namespace airhockey::dds
