#include "dockhil/telemetry/publisher.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "dockhil_lcm/event_t.hpp"
#include "dockhil_lcm/loop_stats_t.hpp"
#include "dockhil_lcm/platform_t.hpp"
#include "dockhil_lcm/spacecraft_state_t.hpp"
#include "dockhil_lcm/state_t.hpp"
#include "dockhil_lcm/wrench_t.hpp"

namespace dockhil::telemetry {

const char* channelSuffix(Channel channel) noexcept {
  switch (channel) {
    case Channel::kState: return "STATE";
    case Channel::kSpacecraft: return "SPACECRAFT";
    case Channel::kWrench: return "WRENCH";
    case Channel::kPlatform: return "PLATFORM";
    case Channel::kLoop: return "LOOP";
    case Channel::kEvent: return "EVENT";
    case Channel::kCommand: return "COMMAND";
  }
  return "?";
}

namespace {

constexpr std::size_t idx(Channel c) { return static_cast<std::size_t>(c); }

constexpr int kHistBins = dockhil_lcm::loop_stats_t::HIST_BINS;
constexpr double kHistBinWidthUs = dockhil_lcm::loop_stats_t::HIST_BIN_WIDTH_US;

bool isPowerOfTwo(std::size_t n) { return n != 0 && (n & (n - 1)) == 0; }

const PublisherConfig& checked(const PublisherConfig& c) {
  const auto nonNegative = [](std::int64_t v, const char* name) {
    if (v < 0) {
      throw std::invalid_argument(std::string("telemetry: ") + name + ": expected 0 (off) or N >= 1, got " +
                                  std::to_string(v));
    }
  };
  nonNegative(c.state_every, "state_every");
  nonNegative(c.spacecraft_every, "spacecraft_every");
  nonNegative(c.wrench_every, "wrench_every");
  nonNegative(c.platform_every, "platform_every");
  nonNegative(c.loop_every, "loop_every");
  if (!isPowerOfTwo(c.sample_ring_capacity)) {
    throw std::invalid_argument("telemetry: sample_ring_capacity: expected a power of two, got " +
                                std::to_string(c.sample_ring_capacity));
  }
  if (!isPowerOfTwo(c.event_ring_capacity)) {
    throw std::invalid_argument("telemetry: event_ring_capacity: expected a power of two, got " +
                                std::to_string(c.event_ring_capacity));
  }
  if (c.channel_prefix.empty()) throw std::invalid_argument("telemetry: channel_prefix: must not be empty");
  if (c.idle_sleep.count() <= 0) throw std::invalid_argument("telemetry: idle_sleep: must be > 0");
  if (c.log_flush_every.count() <= 0) throw std::invalid_argument("telemetry: log_flush_every: must be > 0");
  return c;
}

template <std::size_t N>
void copyArray(double (&dst)[N], const std::array<double, N>& src) {
  std::copy(src.begin(), src.end(), dst);
}

int histBin(double value_us) {
  if (!(value_us > 0.0)) return 0;  // negative, zero and NaN
  const double b = std::floor(value_us / kHistBinWidthUs);
  return b >= kHistBins - 1 ? kHistBins - 1 : static_cast<int>(b);
}

/// Nearest-rank percentile (value at rank ceil(p·n)); reorders `v`.
double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0.0;
  auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
  rank = std::clamp<std::size_t>(rank, 1, v.size());
  auto nth = v.begin() + static_cast<std::ptrdiff_t>(rank - 1);
  std::nth_element(v.begin(), nth, v.end());
  return *nth;
}

/// Per-channel decimation: due at the first tick at or after each multiple of `every`.
struct Schedule {
  std::int64_t every = 1;
  std::int64_t next_due = 0;

  bool due(std::int64_t tick) {
    if (every <= 0 || tick < next_due) return false;
    next_due = (tick / every + 1) * every;
    return true;
  }
};

}  // namespace

struct Publisher::Impl {
  Impl(const PublisherConfig& config, lcm::LCM* external) {
    if (external == nullptr) {
      owned = std::make_unique<lcm::LCM>(config.lcm_url);
      if (!owned->good()) {
        throw std::runtime_error("telemetry: cannot open LCM URL '" + config.lcm_url + "'");
      }
      lcm = owned.get();
    } else {
      if (!external->good()) throw std::runtime_error("telemetry: the given LCM instance is not good()");
      lcm = external;
    }
    for (std::size_t c = 0; c < kPublishedChannels; ++c) {
      channels[c] = config.channel_prefix + channelSuffix(static_cast<Channel>(c));
    }
    schedule[idx(Channel::kState)].every = config.state_every;
    schedule[idx(Channel::kSpacecraft)].every = config.spacecraft_every;
    schedule[idx(Channel::kWrench)].every = config.wrench_every;
    schedule[idx(Channel::kPlatform)].every = config.platform_every;
    schedule[idx(Channel::kLoop)].every = config.loop_every;
    const auto window = static_cast<std::size_t>(std::max<std::int64_t>(config.loop_every, 1));
    latency_window.reserve(window + config.sample_ring_capacity);
    compute_window.reserve(window + config.sample_ring_capacity);
    buffer.resize(4096);
    for (std::size_t c = 0; c < kPublishedChannels; ++c) log_events[c].channel = channels[c];
    log_path = config.log_path;
    if (!log_path.empty()) openLog("w");
  }

  // ---- the complete log file (publisher thread only) ----------------------------------------

  void openLog(const char* mode) {
    errno = 0;
    auto file = std::make_unique<lcm::LogFile>(log_path, mode);
    if (!file->good()) {
      const int err = errno;
      throw std::runtime_error("telemetry: cannot open the log file '" + log_path + "' for writing" +
                               (err != 0 ? std::string(": ") + std::strerror(err) : std::string()));
    }
    log = std::move(file);
    log_failing = false;
  }

  void ensureLogOpen() {
    if (!log_path.empty() && !log) openLog("a");
  }

  void writeLog(std::size_t c, int size, std::int64_t utime_us) {
    lcm::LogEvent& ev = log_events[c];
    ev.timestamp = utime_us;
    ev.datalen = size;
    ev.data = buffer.data();
    errno = 0;
    if (log->writeEvent(&ev) == 0) {
      ++log_pending[c];
    } else {
      noteLogFailure(errno);
    }
  }

  void noteLogFailure(int err) {
    if (log_failed == 0) log_failed_errno = err;
    ++log_failed;
  }

  /// Flushes the log and settles the accounting: the messages written since the previous flush
  /// are `logged` if everything went through, otherwise all of them count as possibly missing.
  void flushLog() {
    if (!log) return;
    std::uint64_t pending = 0;
    for (const auto p : log_pending) pending += p;
    if (pending == 0 && log_failed == 0) return;
    std::FILE* f = log->getFilePtr();
    errno = 0;
    const bool flushed = std::fflush(f) == 0;
    const int flush_errno = errno;
    const bool ok = flushed && std::ferror(f) == 0 && log_failed == 0;
    if (ok) {
      for (std::size_t c = 0; c < kPublishedChannels; ++c) {
        logged[c].fetch_add(log_pending[c], std::memory_order_relaxed);
      }
      log_failing = false;
    } else {
      const std::uint64_t lost = pending + log_failed;
      log_errors.fetch_add(lost, std::memory_order_relaxed);
      lost_since_open += lost;
      const int err = log_failed > 0 ? log_failed_errno : flush_errno;
      if (!log_failing) {  // once per episode of failures; the total is reported at the close
        std::fprintf(stderr, "dockhil telemetry: writing the log file '%s' failed: %s (%llu messages may be missing)\n",
                     log_path.c_str(), err != 0 ? std::strerror(err) : "I/O error",
                     static_cast<unsigned long long>(lost));
      }
      log_failing = true;
      std::clearerr(f);
    }
    log_pending.fill(0);
    log_failed = 0;
  }

  void closeLog() {
    if (!log) return;
    flushLog();
    if (lost_since_open > 0) {
      std::fprintf(stderr, "dockhil telemetry: log file '%s' closed incomplete: %llu messages may be missing\n",
                   log_path.c_str(), static_cast<unsigned long long>(lost_since_open));
    }
    log.reset();
    lost_since_open = 0;
  }

  template <typename Msg>
  void publish(Channel channel, Msg& msg) {
    const std::size_t c = idx(channel);
    msg.seq = static_cast<std::int64_t>(published[c].load(std::memory_order_relaxed));
    const int size = msg.getEncodedSize();
    if (buffer.size() < static_cast<std::size_t>(size)) buffer.resize(static_cast<std::size_t>(size));
    const bool encoded = msg.encode(buffer.data(), 0, size) == size;
    if (!encoded || lcm->publish(channels[c], buffer.data(), static_cast<unsigned>(size)) != 0) {
      publish_errors.fetch_add(1, std::memory_order_relaxed);
    }
    if (log) {
      if (encoded) {
        writeLog(c, size, msg.utime);
      } else {
        noteLogFailure(0);  // nothing valid to write: missing from the log too
      }
    }
    // The seq advances even on failure so that a receiver sees the loss as a gap.
    published[c].fetch_add(1, std::memory_order_relaxed);
  }

  void handleEvent(const TelemetryEvent& e) {
    event.utime = e.utime_us;
    event.tick = e.tick;
    event.t_s = e.t_s;
    event.severity = static_cast<std::int8_t>(e.severity);
    event.code.assign(textView(e.code));
    event.text.assign(textView(e.text));
    event.state.assign(textView(e.state));
    const std::size_t n = std::min<std::size_t>(e.n_values, kMaxEventValues);
    event.n = static_cast<std::int32_t>(n);
    event.values.assign(e.values.begin(), e.values.begin() + static_cast<std::ptrdiff_t>(n));
    publish(Channel::kEvent, event);
  }

  void handleSample(const TelemetrySample& s, std::uint64_t samples_dropped, std::uint64_t events_dropped) {
    if (have_last_tick && s.tick < last_tick) {
      // A new run restarted the tick count: restart the schedules with it.
      for (auto& sch : schedule) sch.next_due = 0;
      latency_window.clear();
      compute_window.clear();
      latency_hist.fill(0);
      compute_hist.fill(0);
    }
    have_last_tick = true;
    last_tick = s.tick;

    const bool state_changed = !have_state || textView(s.state.name) != state.state ||
                               textView(s.state.fault_cause) != state.fault_cause || s.state.armed != state.armed;
    if (schedule[idx(Channel::kState)].due(s.tick) ||
        (state_changed && schedule[idx(Channel::kState)].every > 0)) {
      fillState(s);
      publish(Channel::kState, state);
    }
    if (schedule[idx(Channel::kSpacecraft)].due(s.tick)) {
      fillSpacecraft(s);
      publish(Channel::kSpacecraft, spacecraft);
    }
    if (schedule[idx(Channel::kWrench)].due(s.tick)) {
      fillWrench(s);
      publish(Channel::kWrench, wrench);
    }
    if (schedule[idx(Channel::kPlatform)].due(s.tick)) {
      fillPlatform(s);
      publish(Channel::kPlatform, platform);
    }
    if (schedule[idx(Channel::kLoop)].every > 0) {
      latency_window.push_back(s.loop.wakeup_latency_us);
      compute_window.push_back(s.loop.compute_us);
      ++latency_hist[static_cast<std::size_t>(histBin(s.loop.wakeup_latency_us))];
      ++compute_hist[static_cast<std::size_t>(histBin(s.loop.compute_us))];
      if (schedule[idx(Channel::kLoop)].due(s.tick)) {
        fillLoop(s, samples_dropped, events_dropped);
        publish(Channel::kLoop, loop);
        latency_window.clear();
        compute_window.clear();
        latency_hist.fill(0);
        compute_hist.fill(0);
      }
    }
  }

  void fillState(const TelemetrySample& s) {
    have_state = true;
    state.utime = s.utime_us;
    state.tick = s.tick;
    state.t_s = s.t_s;
    state.state.assign(textView(s.state.name));
    state.fault_cause.assign(textView(s.state.fault_cause));
    state.armed = s.state.armed;
    state.run_time_s = s.state.run_time_s;
  }

  void fillSpacecraft(const TelemetrySample& s) {
    auto& m = spacecraft;
    const auto& d = s.spacecraft;
    m.utime = s.utime_us;
    m.tick = s.tick;
    m.t_s = d.t_s;
    copyArray(m.active_position_m, d.active.position_m);
    copyArray(m.active_velocity_mps, d.active.velocity_mps);
    copyArray(m.active_attitude_wxyz, d.active.attitude_wxyz);
    copyArray(m.active_body_rate_radps, d.active.body_rate_radps);
    copyArray(m.passive_position_m, d.passive.position_m);
    copyArray(m.passive_velocity_mps, d.passive.velocity_mps);
    copyArray(m.passive_attitude_wxyz, d.passive.attitude_wxyz);
    copyArray(m.passive_body_rate_radps, d.passive.body_rate_radps);
    copyArray(m.rel_position_m, d.rel_position_m);
    copyArray(m.rel_quat_wxyz, d.rel_quat_wxyz);
    copyArray(m.rel_linear_mps, d.rel_linear_mps);
    copyArray(m.rel_angular_radps, d.rel_angular_radps);
  }

  void fillWrench(const TelemetrySample& s) {
    auto& m = wrench;
    const auto& d = s.wrench;
    m.utime = s.utime_us;
    m.tick = s.tick;
    m.t_s = s.t_s;
    copyArray(m.raw_force_N, d.raw_force_N);
    copyArray(m.raw_torque_Nm, d.raw_torque_Nm);
    copyArray(m.force_N, d.force_N);
    copyArray(m.torque_Nm, d.torque_Nm);
    m.sensor_counter = d.sensor_counter;
    m.status = d.status;
    m.stale = d.stale;
    m.saturated = d.saturated;
  }

  void fillPlatform(const TelemetrySample& s) {
    auto& m = platform;
    const auto& d = s.platform;
    m.utime = s.utime_us;
    m.tick = s.tick;
    m.t_s = s.t_s;
    copyArray(m.cmd_position_m, d.cmd_position_m);
    copyArray(m.cmd_quat_wxyz, d.cmd_quat_wxyz);
    copyArray(m.comp_position_m, d.comp_position_m);
    copyArray(m.comp_quat_wxyz, d.comp_quat_wxyz);
    copyArray(m.leg_target_m, d.leg_target_m);
    copyArray(m.leg_actual_m, d.leg_actual_m);
    for (std::size_t i = 0; i < 6; ++i) m.statusword[i] = d.statusword[i];
  }

  void fillLoop(const TelemetrySample& s, std::uint64_t samples_dropped, std::uint64_t events_dropped) {
    auto& m = loop;
    m.utime = s.utime_us;
    m.tick = s.tick;
    m.t_s = s.t_s;
    m.period_s = s.loop.period_s;
    m.window_ticks = static_cast<std::int32_t>(latency_window.size());
    m.latency_max_us = latency_window.empty() ? 0.0 : *std::max_element(latency_window.begin(), latency_window.end());
    m.compute_max_us = compute_window.empty() ? 0.0 : *std::max_element(compute_window.begin(), compute_window.end());
    m.latency_p50_us = percentile(latency_window, 0.50);
    m.latency_p99_us = percentile(latency_window, 0.99);
    m.compute_p50_us = percentile(compute_window, 0.50);
    m.compute_p99_us = percentile(compute_window, 0.99);
    std::copy(latency_hist.begin(), latency_hist.end(), m.latency_hist);
    std::copy(compute_hist.begin(), compute_hist.end(), m.compute_hist);
    m.overruns = s.loop.overruns;
    m.consecutive_overruns = s.loop.consecutive_overruns;
    m.ticks = s.loop.ticks;
    m.telemetry_dropped = static_cast<std::int64_t>(samples_dropped);
    m.events_dropped = static_cast<std::int64_t>(events_dropped);
  }

  std::unique_ptr<lcm::LCM> owned;
  lcm::LCM* lcm = nullptr;
  std::array<std::string, kPublishedChannels> channels;
  std::array<Schedule, kPublishedChannels> schedule{};
  std::array<std::atomic<std::uint64_t>, kPublishedChannels> published{};
  std::atomic<std::uint64_t> publish_errors{0};
  std::vector<std::uint8_t> buffer;

  std::string log_path;
  std::unique_ptr<lcm::LogFile> log;                        // open while logging; null otherwise
  std::array<lcm::LogEvent, kPublishedChannels> log_events{};  // channel names set once
  std::array<std::uint64_t, kPublishedChannels> log_pending{};  // written since the last flush
  std::uint64_t log_failed = 0;                             // failed writes since the last flush
  int log_failed_errno = 0;
  bool log_failing = false;                                 // the last flush failed (report once)
  std::uint64_t lost_since_open = 0;
  std::array<std::atomic<std::uint64_t>, kPublishedChannels> logged{};
  std::atomic<std::uint64_t> log_errors{0};

  bool have_last_tick = false;
  std::int64_t last_tick = 0;
  bool have_state = false;

  std::vector<double> latency_window, compute_window;
  std::array<std::int32_t, kHistBins> latency_hist{}, compute_hist{};

  // Reused message objects: their strings and vectors keep their capacity.
  dockhil_lcm::state_t state{};
  dockhil_lcm::spacecraft_state_t spacecraft{};
  dockhil_lcm::wrench_t wrench{};
  dockhil_lcm::platform_t platform{};
  dockhil_lcm::loop_stats_t loop{};
  dockhil_lcm::event_t event{};
};

Publisher::Publisher(PublisherConfig config)
    : config_(checked(config)),
      samples_(config_.sample_ring_capacity),
      events_(config_.event_ring_capacity),
      impl_(std::make_unique<Impl>(config_, nullptr)) {}

Publisher::Publisher(PublisherConfig config, lcm::LCM& lcm)
    : config_(checked(config)),
      samples_(config_.sample_ring_capacity),
      events_(config_.event_ring_capacity),
      impl_(std::make_unique<Impl>(config_, &lcm)) {}

Publisher::~Publisher() {
  try {
    stop();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dockhil telemetry: %s\n", e.what());
  }
}

bool Publisher::submit(const TelemetrySample& sample) noexcept { return samples_.push(sample); }

bool Publisher::submitEvent(const TelemetryEvent& event) noexcept { return events_.push(event); }

bool Publisher::submitEvent(std::int64_t utime_us, std::int64_t tick, Severity severity, std::string_view code,
                            std::string_view text, std::string_view state,
                            std::span<const double> values) noexcept {
  return submitEvent(utime_us, tick, std::numeric_limits<double>::quiet_NaN(), severity, code, text, state, values);
}

bool Publisher::submitEvent(std::int64_t utime_us, std::int64_t tick, double t_s, Severity severity,
                            std::string_view code, std::string_view text, std::string_view state,
                            std::span<const double> values) noexcept {
  TelemetryEvent e;
  e.utime_us = utime_us;
  e.tick = tick;
  e.t_s = t_s;
  e.severity = severity;
  copyText(e.code, code);
  copyText(e.text, text);
  copyText(e.state, state);
  const std::size_t n = std::min(values.size(), kMaxEventValues);
  for (std::size_t i = 0; i < n; ++i) e.values[i] = values[i];
  e.n_values = static_cast<std::uint32_t>(n);
  return events_.push(e);
}

std::size_t Publisher::drain() {
  std::size_t n = 0;
  // Events first: they are the rarer and more important records.
  TelemetryEvent event;
  while (events_.pop(event)) {
    impl_->handleEvent(event);
    ++n;
  }
  // Bounded per pass, so that events submitted meanwhile are not held back for long.
  TelemetrySample sample;
  const std::size_t batch = samples_.capacity();
  for (std::size_t i = 0; i < batch && samples_.pop(sample); ++i) {
    impl_->handleSample(sample, samples_.dropped(), events_.dropped());
    ++n;
  }
  return n;
}

std::size_t Publisher::processPending() {
  if (running()) throw std::logic_error("telemetry: processPending() while the publisher thread runs");
  impl_->ensureLogOpen();
  std::size_t total = 0;
  for (std::size_t n = drain(); n > 0; n = drain()) total += n;
  impl_->flushLog();
  return total;
}

void Publisher::run() noexcept {
  char failure[256] = "unknown exception (not a std::exception)";
  try {
    runLoop();
    return;
  } catch (const std::exception& e) {
    std::snprintf(failure, sizeof failure, "%s", e.what());
  } catch (...) {
  }
  std::fprintf(stderr, "dockhil telemetry: the publisher thread stopped: %s\n", failure);
  if (config_.on_thread_failure) config_.on_thread_failure(failure);
}

void Publisher::runLoop() {
  auto last_flush = std::chrono::steady_clock::now();
  for (;;) {
    const bool stopping = stop_requested_.load(std::memory_order_acquire);
    std::size_t n = 0;
    try {
      n = drain();
    } catch (const std::exception& e) {
      // Not real-time and not fatal for the loop: report, count and keep publishing.
      impl_->publish_errors.fetch_add(1, std::memory_order_relaxed);
      std::fprintf(stderr, "dockhil telemetry: %s\n", e.what());
    } catch (...) {
      impl_->publish_errors.fetch_add(1, std::memory_order_relaxed);
      std::fprintf(stderr, "dockhil telemetry: unknown exception (not a std::exception) while publishing\n");
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - last_flush >= config_.log_flush_every) {
      impl_->flushLog();
      last_flush = now;
    }
    if (n == 0) {
      if (stopping) return;  // everything submitted before stop() has been published
      std::this_thread::sleep_for(config_.idle_sleep);
    }
  }
}

void Publisher::start() {
  if (running()) return;
  impl_->ensureLogOpen();
  stop_requested_.store(false, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
}

void Publisher::stop() {
  if (running()) {
    stop_requested_.store(true, std::memory_order_release);
    thread_.join();
  }
  impl_->closeLog();  // the thread has ended: this thread owns the log now
}

PublisherStats Publisher::stats() const noexcept {
  PublisherStats s;
  s.samples_submitted = samples_.pushed();
  s.samples_dropped = samples_.dropped();
  s.events_submitted = events_.pushed();
  s.events_dropped = events_.dropped();
  for (std::size_t c = 0; c < kPublishedChannels; ++c) {
    s.published[c] = impl_->published[c].load(std::memory_order_relaxed);
  }
  s.publish_errors = impl_->publish_errors.load(std::memory_order_relaxed);
  for (std::size_t c = 0; c < kPublishedChannels; ++c) {
    s.logged[c] = impl_->logged[c].load(std::memory_order_relaxed);
  }
  s.log_errors = impl_->log_errors.load(std::memory_order_relaxed);
  return s;
}

std::string Publisher::channelName(Channel channel) const { return config_.channel_prefix + channelSuffix(channel); }

}  // namespace dockhil::telemetry
