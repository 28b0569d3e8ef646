#pragma once
/// @file records.h
/// The plain telemetry records of one executive tick: the one record type from the real-time
/// tick to the wire. The executive fills a TelemetrySample (and, when something happens, a
/// TelemetryEvent) in place each tick and hands it to telemetry::Publisher::submit(); the
/// publisher turns it into the dockhil_lcm messages (lcmtypes/*.lcm, docs/telemetry.md).
///
/// Header-only, no LCM dependency (CMake target dockhil::records): anything may fill or read
/// these records without linking LCM. All types are trivially copyable, fixed-size plain data;
/// copyText() and textView() are real-time safe (no allocation, lock or system call).
///
/// Time, in every record:
///   - `utime_us`: WALL-CLOCK time (CLOCK_REALTIME, µs since the Unix epoch) of the tick's
///     wake-up, stamped by the loop. It relates the record to the outside world (other logs,
///     the operator's clock); it may step when the system clock is set.
///   - `t_s`: the executive's time of the tick, s (simulated time in lockstep runs, the loop's
///     own clock on the rig). Use it for physics and plots.
///   - `tick`: the loop tick index (0 at the first tick of a run, +1 per tick).
/// Units SI unless the name says otherwise; frames as documented per field.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <type_traits>

namespace dockhil::telemetry {

/// Fixed text sizes, including the terminating NUL (longer text is truncated).
inline constexpr std::size_t kStateNameSize = 32;
inline constexpr std::size_t kFaultCauseSize = 160;
inline constexpr std::size_t kEventCodeSize = 32;
inline constexpr std::size_t kEventTextSize = 192;
/// Values carried by one event at most (more are cut).
inline constexpr std::size_t kMaxEventValues = 8;

/// Copies `src` into `dst`, truncated to N-1 characters and NUL-terminated. Real-time safe.
template <std::size_t N>
void copyText(std::array<char, N>& dst, std::string_view src) noexcept {
  static_assert(N > 0);
  const std::size_t n = src.size() < N - 1 ? src.size() : N - 1;
  for (std::size_t i = 0; i < n; ++i) dst[i] = src[i];
  dst[n] = '\0';
}

/// View of a NUL-terminated fixed text (up to N characters if no NUL). Real-time safe.
template <std::size_t N>
[[nodiscard]] std::string_view textView(const std::array<char, N>& text) noexcept {
  std::size_t n = 0;
  while (n < N && text[n] != '\0') ++n;
  return {text.data(), n};
}

/// Executive state (→ state_t on <prefix>STATE).
struct StateSample {
  std::array<char, kStateNameSize> name{};          ///< e.g. "running"
  /// The executive's latched fault, as text with its values (e.g. "force_limit: Fz = 812.0 N
  /// beyond 800.0 N (t = 1.234 s)"); empty while no fault is latched.
  std::array<char, kFaultCauseSize> fault_cause{};
  bool armed = false;                               ///< the drives may move the platform
  double run_time_s = 0.0;                          ///< since the loop's first tick
};

/// One rigid spacecraft (frames in lcmtypes/spacecraft_state_t.lcm).
struct BodySample {
  std::array<double, 3> position_m{};               ///< CoM in I
  std::array<double, 3> velocity_mps{};             ///< CoM velocity in I
  std::array<double, 4> attitude_wxyz{1, 0, 0, 0};  ///< body → I, unit quaternion w,x,y,z
  std::array<double, 3> body_rate_radps{};          ///< angular velocity relative to I, in the body frame
};

/// Both spacecraft and P relative to A (→ spacecraft_state_t on <prefix>SPACECRAFT).
struct SpacecraftSample {
  double t_s = 0.0;                                 ///< dynamics time the state belongs to, s
  BodySample active;                                ///< spacecraft 1 (B1)
  BodySample passive;                               ///< spacecraft 2 (B2)
  std::array<double, 3> rel_position_m{};           ///< origin of P in A
  std::array<double, 4> rel_quat_wxyz{1, 0, 0, 0};  ///< P → A
  std::array<double, 3> rel_linear_mps{};           ///< derivative of rel_position_m taken in A, in A
  std::array<double, 3> rel_angular_radps{};        ///< angular velocity of P relative to A, in A
};

/// F/T reading and contact wrench (→ wrench_t on <prefix>WRENCH).
struct WrenchSample {
  std::array<double, 3> raw_force_N{};     ///< S frame, calibrated, bias not removed
  std::array<double, 3> raw_torque_Nm{};   ///< about S's origin
  std::array<double, 3> force_N{};         ///< A frame, about A's origin, bias removed
  std::array<double, 3> torque_Nm{};
  std::int64_t sensor_counter = 0;         ///< the sensor's sample counter
  std::uint8_t status = 0;                 ///< the sensor's status byte
  bool stale = false;                      ///< the sample is invalid or older than the supervisor's stale_after periods (a held sample within them is not stale)
  bool saturated = false;                  ///< an axis at its measuring range
};

/// Platform command and drive feedback (→ platform_t on <prefix>PLATFORM). Poses top_in_base.
struct PlatformSample {
  std::array<double, 3> cmd_position_m{};           ///< before compensation
  std::array<double, 4> cmd_quat_wxyz{1, 0, 0, 0};
  std::array<double, 3> comp_position_m{};          ///< after prediction + D(s): what is commanded
  std::array<double, 4> comp_quat_wxyz{1, 0, 0, 0};
  std::array<double, 6> leg_target_m{};             ///< leg lengths sent to the drives
  std::array<double, 6> leg_actual_m{};             ///< leg lengths reported by the drives
  std::array<std::uint16_t, 6> statusword{};        ///< CiA 402 0x6041 per drive
};

/// Timing of THIS tick. wakeup_latency_us and compute_us are per-tick values (this tick's own
/// measurement), NOT running statistics: the publisher builds the window statistics of
/// loop_stats_t (percentiles, maximum, histograms over the ticks since its previous message on
/// <prefix>LOOP) from them. The counters are totals since the loop started.
struct LoopSample {
  double period_s = 1e-3;               ///< nominal period, s
  double wakeup_latency_us = 0.0;       ///< this tick's wake-up time minus its absolute deadline, µs
  double compute_us = 0.0;              ///< this tick's compute: wake-up to the end of its work, µs
  std::int64_t overruns = 0;            ///< missed deadlines since the loop started
  std::int64_t consecutive_overruns = 0;  ///< current run of back-to-back overruns
  std::int64_t ticks = 0;               ///< ticks executed since the loop started (this one included)
};

/// Everything one tick publishes; filled in place by the executive each tick. Plain data.
struct TelemetrySample {
  std::int64_t utime_us = 0;  ///< wall clock (CLOCK_REALTIME) at the tick's wake-up, µs since the epoch
  std::int64_t tick = 0;      ///< loop tick index
  double t_s = 0.0;           ///< the executive's (possibly simulated) time of the tick, s
  StateSample state;
  SpacecraftSample spacecraft;
  WrenchSample wrench;
  PlatformSample platform;
  LoopSample loop;
};

/// Event severity (event_t.severity).
enum class Severity : std::int8_t { kInfo = 0, kWarning = 1, kFault = 2 };

/// One event (→ event_t on <prefix>EVENT); filled by the executive. Plain data.
struct TelemetryEvent {
  std::int64_t utime_us = 0;                  ///< wall clock (CLOCK_REALTIME) of the tick, µs since the epoch
  std::int64_t tick = 0;                      ///< loop tick index of the tick the event happened in
  double t_s = 0.0;                           ///< the executive's time of that tick, s
  Severity severity = Severity::kInfo;
  std::array<char, kEventCodeSize> code{};    ///< machine-readable, e.g. "force_limit"
  std::array<char, kEventTextSize> text{};    ///< cause with its values
  std::array<char, kStateNameSize> state{};   ///< executive state name at the event
  std::uint32_t n_values = 0;                 ///< valid entries of values (≤ kMaxEventValues)
  std::array<double, kMaxEventValues> values{};  ///< the numbers behind the event (e.g. measured, limit), SI
};

static_assert(std::is_trivially_copyable_v<TelemetrySample>, "TelemetrySample must stay plain data");
static_assert(std::is_trivially_copyable_v<TelemetryEvent>, "TelemetryEvent must stay plain data");

}  // namespace dockhil::telemetry
