#pragma once
/// @file publisher.h
/// LCM telemetry of the real-time executive (docs/telemetry.md).
///
/// The real-time loop fills one plain, fixed-size TelemetrySample per tick and hands it to
/// Publisher::submit(); events go through Publisher::submitEvent(). Both copy into preallocated
/// single-producer single-consumer rings and never block, lock or allocate: when a ring is full
/// the item is dropped and counted. A publisher thread (not real-time; start()/stop()) drains
/// the rings, applies the per-channel decimation, numbers the messages per channel (seq) and
/// publishes the dockhil_lcm types (lcmtypes/*.lcm) on `<prefix><CHANNEL>`.
///
/// With PublisherConfig::log_path set, the publisher thread also writes every message it
/// publishes, on every channel, to its own LCM log file (lcm::LogFile): same channel name, same
/// encoded bytes, the message's utime as the event timestamp. That log is complete by
/// construction (no network between the publisher and the file), unlike a listener's
/// (lcm-logger) on a lossy transport. The log is written only from the publisher thread (or
/// processPending()), never from submit().
///
/// Threading: submit() and submitEvent() from one producer thread each (normally both from the
/// loop thread); start(), stop(), processPending() and the destructor from a control thread;
/// stats() from any thread.
///
/// Time: the records' `utime_us` is the wall clock (CLOCK_REALTIME, µs since the epoch) of the
/// tick's wake-up and `t_s` the executive's time of the tick, both stamped by the loop
/// (records.h); the publisher reads no clock for the data.

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <thread>

#include "dockhil/telemetry/records.h"
#include "dockhil/telemetry/spsc_ring.h"

namespace lcm {
class LCM;
}

namespace dockhil::telemetry {

/// The channels. kCommand is received by the daemon, never published here; its name is
/// provided so that both ends agree on it.
enum class Channel : std::uint8_t { kState, kSpacecraft, kWrench, kPlatform, kLoop, kEvent, kCommand };
inline constexpr std::size_t kPublishedChannels = 6;  ///< kState … kEvent

/// Channel name without the prefix: "STATE", "SPACECRAFT", "WRENCH", "PLATFORM", "LOOP",
/// "EVENT", "COMMAND".
[[nodiscard]] const char* channelSuffix(Channel channel) noexcept;

/// Publisher settings; checked by the Publisher constructor (std::invalid_argument naming the
/// field).
struct PublisherConfig {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";  ///< "memq://" for in-process tests
  std::string channel_prefix = "DOCKHIL_";                   ///< channel = prefix + suffix

  /// Decimation: publish on a channel at the first received tick at or after each multiple of
  /// N (N = 1: every tick). 0 switches the channel off. Events are never decimated.
  std::int64_t state_every = 100;      ///< plus at once on a change of state, fault or armed
  std::int64_t spacecraft_every = 10;
  std::int64_t wrench_every = 1;
  std::int64_t platform_every = 1;
  std::int64_t loop_every = 1000;      ///< also the window of the loop statistics

  std::size_t sample_ring_capacity = 1024;  ///< power of two; ticks buffered before drops
  std::size_t event_ring_capacity = 256;    ///< power of two
  std::chrono::microseconds idle_sleep{1000};  ///< publisher thread's sleep when both rings are empty

  /// Complete LCM log file written beside the publication ("" = none). Relative paths are
  /// relative to the working directory. Created (truncated) by the constructor; closed by
  /// stop() and reopened for appending by the next start() or processPending().
  std::string log_path{};
  /// The publisher thread flushes the log at least this often while it runs (and always in
  /// stop() and at the end of processPending()): what a crash can lose.
  std::chrono::milliseconds log_flush_every{100};

  /// Called on the publisher thread, with the reason, when the thread ends because of an
  /// exception outside a drain (an exception inside one is counted in publish_errors and
  /// publishing goes on). The thread has stopped publishing when it is called: the owner should
  /// stop what feeds it (dockhild quick-stops the executive). Must not throw. Optional.
  std::function<void(const char* what)> on_thread_failure{};
};

/// Counters since construction.
struct PublisherStats {
  std::uint64_t samples_submitted = 0;  ///< accepted by submit()
  std::uint64_t samples_dropped = 0;    ///< refused by submit(): ring full
  std::uint64_t events_submitted = 0;
  std::uint64_t events_dropped = 0;
  std::array<std::uint64_t, kPublishedChannels> published{};  ///< messages per channel (by Channel)
  std::uint64_t publish_errors = 0;     ///< lcm publish() failures (the seq still advances)
  /// Messages per channel (by Channel) confirmed in the log file: written and flushed without
  /// error. Lags the writes by at most one flush while the thread runs; exact after stop() or
  /// processPending(). Equals `published` when the log is complete.
  std::array<std::uint64_t, kPublishedChannels> logged{};
  /// Messages that may be missing from the log file: failed writes, and every message written
  /// since the previous flush when a flush fails (stop() flushes before it closes). Failures are reported on stderr
  /// with the path and the system's reason (once per run of failures, and the total when the
  /// log is closed). 0 when the log is complete.
  std::uint64_t log_errors = 0;
};

/// See the file comment.
class Publisher {
 public:
  /// Opens its own LCM instance on config.lcm_url; throws std::runtime_error naming the URL if
  /// LCM cannot be initialised or naming config.log_path if the log cannot be created,
  /// std::invalid_argument on a bad config. Allocates the rings.
  explicit Publisher(PublisherConfig config);
  /// Publishes through `lcm` (not owned; must outlive the publisher); config.lcm_url is ignored.
  /// With a "memq://" instance the test subscribes on the same object. Throws as above.
  Publisher(PublisherConfig config, lcm::LCM& lcm);
  ~Publisher();  ///< stop()s: publishes what is pending, closes the log

  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  /// Hands one tick's telemetry to the publisher; false if the ring was full (dropped, counted).
  /// Real-time safe: copies into a preallocated slot; no allocation, lock or system call.
  bool submit(const TelemetrySample& sample) noexcept;

  /// Hands one event to the publisher; false if the event ring was full (dropped, counted).
  /// Real-time safe.
  bool submitEvent(const TelemetryEvent& event) noexcept;

  /// Builds the TelemetryEvent in place (texts truncated to their sizes, at most
  /// kMaxEventValues values) and submits it. `utime_us` wall clock of the tick (µs since the
  /// epoch), `t_s` the executive's time of the tick. Real-time safe.
  bool submitEvent(std::int64_t utime_us, std::int64_t tick, double t_s, Severity severity, std::string_view code,
                   std::string_view text, std::string_view state,
                   std::span<const double> values = {}) noexcept;
  /// As above without the executive time (event_t.t_s is NaN: unknown). For callers that do
  /// not have it yet; prefer the form with t_s or submitEvent(const TelemetryEvent&).
  bool submitEvent(std::int64_t utime_us, std::int64_t tick, Severity severity, std::string_view code,
                   std::string_view text, std::string_view state,
                   std::span<const double> values = {}) noexcept;

  /// Starts the publisher thread (normal priority); reopens the log (append) if stop() closed
  /// it, std::runtime_error naming the path if that fails. No-op if running.
  void start();
  /// Stops the thread after it has published (and logged) everything already submitted, then
  /// flushes and closes the log file, counting any failure in log_errors. Without a running
  /// thread only the log is closed.
  void stop();
  [[nodiscard]] bool running() const noexcept { return thread_.joinable(); }

  /// Does the publisher thread's work once, on the calling thread: drains both rings,
  /// publishes, logs and flushes the log. Returns the number of samples and events consumed.
  /// For tests and single-thread use; throws std::logic_error while the thread runs.
  std::size_t processPending();

  /// Snapshot of the counters. Any thread.
  [[nodiscard]] PublisherStats stats() const noexcept;

  /// Full channel name, e.g. "DOCKHIL_WRENCH".
  [[nodiscard]] std::string channelName(Channel channel) const;
  [[nodiscard]] const PublisherConfig& config() const noexcept { return config_; }

 private:
  struct Impl;  // consumer side: LCM, message buffers, decimation, loop statistics

  std::size_t drain();
  void run() noexcept;  ///< the thread: runLoop(), and what escapes it to on_thread_failure
  void runLoop();

  PublisherConfig config_;
  SpscRing<TelemetrySample> samples_;
  SpscRing<TelemetryEvent> events_;
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  std::atomic<bool> stop_requested_{false};
};

}  // namespace dockhil::telemetry
