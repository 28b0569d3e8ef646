#pragma once
/// @file loop_timing.h
/// The loop's statistics: fixed-bin histograms of the per-tick wake-up latency (actual wake-up
/// minus deadline) and compute time with p50/p99/max, and the figures the loop runner reports
/// (exec/loop_runner.h). Everything is preallocated; record() and percentile() are real-time
/// safe.

#include <array>
#include <cstdint>

namespace dockhil::exec {

/// Fixed-bin histogram of durations in µs: bins of 1 µs up to kBins µs, then one overflow bin;
/// the maximum is kept exactly.
class DurationHistogram {
 public:
  static constexpr int kBins = 2000;
  void record(double us);
  void reset();
  /// Value (µs, bin upper edge) below which fraction q of the samples lie; 0 when empty.
  [[nodiscard]] double percentile(double q) const;
  [[nodiscard]] double max() const { return max_us_; }
  [[nodiscard]] std::uint64_t count() const { return count_; }
  [[nodiscard]] const std::array<std::uint32_t, kBins + 1>& bins() const { return bins_; }

 private:
  std::array<std::uint32_t, kBins + 1> bins_{};
  std::uint64_t count_ = 0;
  double max_us_ = 0.0;
};

/// Summary figures of the loop (what telemetry publishes).
struct LoopFigures {
  double latency_p50_us = 0.0, latency_p99_us = 0.0, latency_max_us = 0.0;
  double compute_p50_us = 0.0, compute_p99_us = 0.0, compute_max_us = 0.0;
  std::uint64_t ticks = 0;
  std::uint64_t overruns = 0;          ///< ticks whose deadline had passed before the wait
  std::uint64_t skipped_periods = 0;   ///< deadlines skipped to catch up
  int consecutive_overruns = 0;
};

}  // namespace dockhil::exec
