#pragma once
/// @file loop_timing.h
/// The loop's statistics: fixed-size histograms of the per-tick wake-up latency (actual wake-up
/// minus deadline) and compute time with p50/p99/max, and the figures the loop runner reports
/// (exec/loop_runner.h). Everything is preallocated; record() and percentile() are real-time
/// safe.

#include <array>
#include <cstdint>

namespace dockhil::exec {

/// Histogram of durations in µs, fixed size (no allocation): 1 µs bins below kLinearUs, then
/// kSubBins bins an octave up to kTopUs (each under 1/kSubBins = 0.8 % of its value wide), then
/// one overflow bin. A percentile is the upper edge of the bin that holds it, never above the
/// exact maximum: within 1 µs below kLinearUs, within 0.8 % up to kTopUs (134 s), and the maximum
/// itself beyond. A 100 Hz loop's 10 ms period, or a stalled guest's 70 ms tick, reads as what it
/// was, not as the maximum of the run.
class DurationHistogram {
 public:
  static constexpr int kLinearUs = 2048;   ///< 1 µs bins below this (2^11 µs)
  static constexpr int kSubBins = 128;     ///< bins per octave above kLinearUs
  static constexpr int kOctaves = 16;      ///< octaves 2^11 .. 2^27 µs
  static constexpr double kTopUs = static_cast<double>(kLinearUs) * (1 << kOctaves);  ///< 2^27 µs, 134.2 s
  static constexpr int kBins = kLinearUs + kOctaves * kSubBins;  ///< bins below kTopUs (overflow: one more)
  void record(double us);
  void reset();
  /// Upper edge (µs) of the bin holding the ceil(q n)-th smallest sample, at most max(); 0 when
  /// empty.
  [[nodiscard]] double percentile(double q) const;
  [[nodiscard]] double max() const { return max_us_; }
  [[nodiscard]] std::uint64_t count() const { return count_; }
  [[nodiscard]] const std::array<std::uint32_t, kBins + 1>& bins() const { return bins_; }
  /// The bin a duration falls in, and a bin's upper edge (µs; +inf for the overflow bin).
  [[nodiscard]] static int binOf(double us);
  [[nodiscard]] static double upperEdgeUs(int bin);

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
