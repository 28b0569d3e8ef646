#pragma once
/// @file records.h
/// The plain records of one executive tick and of one event: the one record type from the
/// real-time tick to the wire (the publisher turns them into the dockhil_lcm messages). Plain,
/// fixed-size, trivially copyable data; no LCM dependency.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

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

/// View of a NUL-terminated fixed text (up to N characters if no NUL).
template <std::size_t N>
[[nodiscard]] std::string_view textView(const std::array<char, N>& text) noexcept {
  std::size_t n = 0;
  while (n < N && text[n] != '\0') ++n;
  return {text.data(), n};
}

/// Daemon state (→ state_t on <prefix>STATE).
struct StateSample {
  std::array<char, kStateNameSize> name{};          ///< e.g. "running"
  std::array<char, kFaultCauseSize> fault_cause{};  ///< latched fault with values; empty if none
  bool armed = false;
  double run_time_s = 0.0;                          ///< since the loop's first tick
};

/// One rigid spacecraft (frames in lcmtypes/spacecraft_state_t.lcm).
struct BodySample {
  std::array<double, 3> position_m{};          ///< CoM in I
  std::array<double, 3> velocity_mps{};        ///< CoM velocity in I
  std::array<double, 4> attitude_wxyz{1, 0, 0, 0};  ///< body → I, unit quaternion w,x,y,z
  std::array<double, 3> body_rate_radps{};     ///< angular velocity relative to I, in the body frame
};

/// Both spacecraft and P relative to A (→ spacecraft_state_t on <prefix>SPACECRAFT).
struct SpacecraftSample {
  double t_s = 0.0;                            ///< dynamics time of the state
  BodySample active;                           ///< spacecraft 1 (B1)
  BodySample passive;                          ///< spacecraft 2 (B2)
  std::array<double, 3> rel_position_m{};      ///< origin of P in A
  std::array<double, 4> rel_quat_wxyz{1, 0, 0, 0};  ///< P → A
  std::array<double, 3> rel_linear_mps{};      ///< derivative of rel_position_m taken in A, in A
  std::array<double, 3> rel_angular_radps{};   ///< angular velocity of P relative to A, in A
};

/// F/T reading and contact wrench (→ wrench_t on <prefix>WRENCH).
struct WrenchSample {
  std::array<double, 3> raw_force_N{};     ///< S frame, calibrated, bias not removed
  std::array<double, 3> raw_torque_Nm{};   ///< about S's origin
  std::array<double, 3> force_N{};         ///< A frame, about A's origin, bias removed
  std::array<double, 3> torque_Nm{};
  std::int64_t sensor_counter = 0;         ///< the sensor's sample counter
  std::uint8_t status = 0;                 ///< the sensor's status byte
  bool stale = false;                      ///< no new sample this tick (previous one held)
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

/// Timing of this tick (aggregated by the publisher into loop_stats_t on <prefix>LOOP).
struct LoopSample {
  double period_s = 1e-3;               ///< nominal period
  double wakeup_latency_us = 0.0;       ///< wake-up time minus the absolute deadline
  double compute_us = 0.0;              ///< wake-up to the end of this tick's work
  std::int64_t overruns = 0;            ///< missed deadlines since the loop started
  std::int64_t consecutive_overruns = 0;
  std::int64_t ticks = 0;               ///< ticks executed since the loop started
};

/// Everything one tick publishes. Plain data (trivially copyable, 928 bytes on x86-64).
struct TelemetrySample {
  std::int64_t utime_us = 0;  ///< CLOCK_MONOTONIC of the tick, µs
  std::int64_t tick = 0;      ///< loop tick index
  double t_s = 0.0;           ///< executive time of the tick, s
  StateSample state;
  SpacecraftSample spacecraft;
  WrenchSample wrench;
  PlatformSample platform;
  LoopSample loop;
};

/// Event severity (event_t.severity).
enum class Severity : std::int8_t { kInfo = 0, kWarning = 1, kFault = 2 };

/// One event (→ event_t on <prefix>EVENT). Plain data.
struct TelemetryEvent {
  std::int64_t utime_us = 0;                  ///< CLOCK_MONOTONIC, µs
  std::int64_t tick = 0;
  double t_s = 0.0;                           ///< executive time of the tick, s
  Severity severity = Severity::kInfo;
  std::array<char, kEventCodeSize> code{};    ///< machine-readable, e.g. "force_limit"
  std::array<char, kEventTextSize> text{};    ///< cause with its values
  std::array<char, kStateNameSize> state{};   ///< daemon state name at the event
  std::uint32_t n_values = 0;                 ///< valid entries of values (≤ kMaxEventValues)
  std::array<double, kMaxEventValues> values{};
};

}  // namespace dockhil::telemetry
