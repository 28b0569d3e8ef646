#pragma once
/// @file analysis.h
/// Metrics of the collision–rebound validation (seed 002, "VERIFICATION"), computed from sampled
/// signals of a run: the compression force of the contact device (N, > 0 when the mechanisms are
/// pressed together) and the relative approach velocity along the docking axis (m/s, A's z).
///
/// - Analytic natural frequency wn = sqrt(K (m1 + m2) / (m1 m2)).
/// - Unilateral contact (one bounce): the pulse is detected where the force exceeds a threshold;
///   its zero crossings are extrapolated from the two samples above the threshold at each edge,
///   giving the contact duration D and wnc = pi / D; R = -v_out/v_in with v_in/v_out the
///   velocities `settle_samples` before and after the pulse.
/// - Bilateral spring (continuous oscillation): wnc = pi / mean half period between the
///   interpolated zero crossings of the force; R = geometric mean ratio of
///   successive half-cycle peak magnitudes (growth > 1, decay < 1 per half cycle, i.e. per bounce).
/// e_f = |wn - wnc| / wn, e_r = |1 - R|.

#include <cstddef>
#include <string>
#include <vector>

namespace dockhil::validation {

struct Signals {
  double period_s = 1e-3;
  double t0_s = 0.0;                ///< time of sample 0
  std::vector<double> force_N;      ///< compression force per sample
  std::vector<double> velocity_mps; ///< relative velocity along the docking axis per sample
};

struct Metrics {
  bool ok = false;
  std::string error;  ///< why the metrics could not be computed (no contact, pulse not finished…)
  double wn_radps = 0.0;
  double wnc_radps = 0.0;
  double frequency_error = 0.0;
  double rebound = 0.0;
  double rebound_error = 0.0;
  double v_in_mps = 0.0;
  double v_out_mps = 0.0;
  double peak_force_N = 0.0;
  double contact_start_s = 0.0;
  double contact_duration_s = 0.0;  ///< unilateral: zero to zero; bilateral: mean period
  int cycles = 0;                   ///< bilateral: half cycles used
  /// Fit method only (analyseUnilateralFit): 95 % confidence half-widths from the residuals
  /// (0 when not computed).
  double wnc_ci95_radps = 0.0;
  double rebound_ci95 = 0.0;
  double noise_N = 0.0;             ///< fit: RMS of the force residuals
};

[[nodiscard]] double naturalFrequency(double stiffness_N_per_m, double m1_kg, double m2_kg);

/// `settle_samples`: how many samples before/after the pulse the velocities are taken.
[[nodiscard]] Metrics analyseUnilateral(const Signals& s, double threshold_N, double wn_radps,
                                        int settle_samples = 10);
[[nodiscard]] Metrics analyseBilateral(const Signals& s, double wn_radps, int skip_half_cycles = 1);

/// A unilateral contact measured so that it survives sensor noise: the pulse is located on a
/// smoothed force (not a threshold crossing of the raw one), the contact model
/// F(t) = A sin(wnc (t - t_on)) is fitted (Gauss-Newton) to every sample of the pulse above 30 %
/// of its peak, and v_in / v_out are the values at t_on and t_on + pi/wnc of straight lines
/// fitted to the velocity over `window_s` before and after the contact. Each of wnc and R comes
/// with a 95 % confidence half-width from its residuals. On a clean pulse it agrees with
/// analyseUnilateral to the pulse's departure from a half sine.
[[nodiscard]] Metrics analyseUnilateralFit(const Signals& s, double wn_radps, double window_s = 0.1);

/// The same metrics computed while the samples arrive, in constant memory: the daemon's run
/// summary of an arbitrarily long session. result() equals analyseUnilateral / analyseBilateral
/// on the same samples (same arithmetic; the unit test compares them). push() is real-time safe:
/// O(1), no allocation.
class ContactAnalyser {
 public:
  ContactAnalyser(bool unilateral, double period_s, double threshold_N, double wn_radps, int settle_samples = 10,
                  int skip_half_cycles = 1);
  /// Forgets every sample; the next one is sample 0 at t0_s.
  void reset(double t0_s);
  /// Appends sample n: compression force (N) and relative velocity along the docking axis (m/s).
  void push(double force_N, double velocity_mps) noexcept;
  [[nodiscard]] Metrics result() const;
  [[nodiscard]] std::size_t samples() const { return n_; }

 private:
  static constexpr std::size_t kRing = 64;  ///< > settle + debounce samples of history
  [[nodiscard]] double f(std::size_t k) const { return force_[k % kRing]; }
  [[nodiscard]] double v(std::size_t k) const { return velocity_[k % kRing]; }
  void pushUnilateral(std::size_t k);
  void pushBilateral(std::size_t k);

  bool unilateral_;
  double period_s_, threshold_N_, wn_radps_;
  std::size_t settle_, skip_;
  double t0_s_ = 0.0;
  std::size_t n_ = 0;
  double force_[kRing] = {}, velocity_[kRing] = {};
  // Unilateral: the first contact's edges (k1 onset, k2 end), the peak and the velocities.
  bool have_k1_ = false, have_k2_ = false, have_v_out_ = false;
  std::size_t k1_ = 0, k2_ = 0, above_run_ = 0, below_run_ = 0;
  double f1_ = 0.0, f2_ = 0.0, e1_ = 0.0, e2_ = 0.0, v_in_ = 0.0, v_out_ = 0.0;
  std::size_t k_peak_ = 0;
  double peak_[3] = {};  ///< samples k_peak - 1, k_peak, k_peak + 1
  bool peak_needs_next_ = false;
  // Bilateral: zero crossings and the closed half cycles' peaks.
  std::size_t zc_count_ = 0;
  double zc_skip_t_ = 0.0, zc_last_t_ = 0.0;
  std::size_t half_k_ = 0;
  double half_peak_ = 0.0, half_prev_ = 0.0;
  bool half_needs_next_ = false;
  double half_next_ = 0.0;
  std::size_t peaks_ = 0;
  double first_peak_ = 0.0, last_peak_ = 0.0, max_peak_ = 0.0;
  double v_first_ = 0.0, v_last_ = 0.0;
};

}  // namespace dockhil::validation
