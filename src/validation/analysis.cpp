#include "dockhil/validation/analysis.h"

#include <algorithm>
#include <cmath>

namespace dockhil::validation {

double naturalFrequency(double stiffness_N_per_m, double m1_kg, double m2_kg) {
  return std::sqrt(stiffness_N_per_m * (m1_kg + m2_kg) / (m1_kg * m2_kg));
}

namespace {

// Peak b of a sampled pulse refined by a parabola through it and its neighbours a and c.
double refinedPeak(double a, double b, double c) {
  const double den = a - 2.0 * b + c;
  if (den >= 0.0) return b;
  const double d = 0.5 * (a - c) / den;
  return b - 0.25 * (a - c) * d;
}

double refinedPeak(const std::vector<double>& x, std::size_t k) {
  if (k == 0 || k + 1 >= x.size()) return x[k];
  return refinedPeak(x[k - 1], x[k], x[k + 1]);
}

double crossingFraction(double a, double b) { return (a == b) ? 0.0 : a / (a - b); }

double onsetTime(double t0, std::size_t k1, double T, double f1, double f2) {
  return t0 + static_cast<double>(k1) * T - (f2 > f1 ? f1 * T / (f2 - f1) : 0.0);
}
double endTime(double t0, std::size_t k2, double T, double e1, double e2) {
  return t0 + static_cast<double>(k2 - 1) * T + (e2 > e1 ? e1 * T / (e2 - e1) : 0.0);
}

// Time at which the signal crosses `level` between samples k-1 and k (linear interpolation).
double crossing(const Signals& s, std::size_t k, double level) {
  const double frac = crossingFraction(s.force_N[k - 1] - level, s.force_N[k] - level);
  return s.t0_s + (static_cast<double>(k - 1) + frac) * s.period_s;
}

void finishErrors(Metrics& m) {
  m.frequency_error = std::abs(m.wn_radps - m.wnc_radps) / m.wn_radps;
  m.rebound_error = std::abs(1.0 - m.rebound);
  m.ok = true;
}

}  // namespace

Metrics analyseUnilateral(const Signals& s, double threshold_N, double wn_radps, int settle_samples) {
  Metrics m;
  m.wn_radps = wn_radps;
  const std::size_t n = s.force_N.size();
  const auto settle = static_cast<std::size_t>(std::max(settle_samples, 1));
  if (s.velocity_mps.size() != n) {
    m.error = "force and velocity signals differ in length";
    return m;
  }
  // Debounced edges: noise may cross the threshold for a sample or two, a contact does not.
  constexpr std::size_t kDebounce = 4;
  auto run = [&](std::size_t k, bool above) {
    for (std::size_t j = k; j < std::min(n, k + kDebounce); ++j) {
      if ((s.force_N[j] > threshold_N) != above) return false;
    }
    return true;
  };
  std::size_t k1 = 0;
  while (k1 < n && !run(k1, true)) ++k1;
  if (k1 == n) {
    m.error = "no contact: the compression force never exceeded the threshold";
    return m;
  }
  if (k1 < settle + 1) {
    m.error = "contact began before the approach velocity could be measured";
    return m;
  }
  std::size_t k2 = k1;
  while (k2 < n && !run(k2, false)) ++k2;
  if (k2 + settle >= n) {
    m.error = "the contact did not end (or ended too close to the end of the run)";
    return m;
  }
  const auto peak_it = std::max_element(s.force_N.begin() + static_cast<long>(k1), s.force_N.begin() + static_cast<long>(k2));
  m.peak_force_N = refinedPeak(s.force_N, static_cast<std::size_t>(peak_it - s.force_N.begin()));
  if (k2 - k1 < 4) {
    m.error = "the contact pulse is shorter than four samples";
    return m;
  }
  // The pulse's edges are straight near zero force (sin x ~ x), so each zero crossing is found by
  // extrapolating the first (last) two samples above the threshold; interpolating across the kink
  // at the onset would bias the duration by up to a sample.
  const double T = s.period_s;
  const double f1 = s.force_N[k1], f2 = s.force_N[k1 + 1];
  const double e1 = s.force_N[k2 - 1], e2 = s.force_N[k2 - 2];
  const double t_on = onsetTime(s.t0_s, k1, T, f1, f2);
  const double t_off = endTime(s.t0_s, k2, T, e1, e2);
  m.contact_start_s = t_on;
  m.contact_duration_s = t_off - t_on;
  m.wnc_radps = M_PI / m.contact_duration_s;
  m.v_in_mps = s.velocity_mps[k1 - settle];
  m.v_out_mps = s.velocity_mps[k2 + settle];
  if (!(m.v_in_mps < 0.0)) {
    m.error = "the mechanisms were not approaching before the contact (v_in >= 0)";
    return m;
  }
  m.rebound = -m.v_out_mps / m.v_in_mps;
  finishErrors(m);
  return m;
}

Metrics analyseBilateral(const Signals& s, double wn_radps, int skip_half_cycles) {
  Metrics m;
  m.wn_radps = wn_radps;
  const std::size_t n = s.force_N.size();
  if (n < 8) {
    m.error = "signal too short";
    return m;
  }
  // The spring force oscillates about zero (the free length); no mean is removed, since a growing
  // or decaying oscillation has a non-zero mean over a finite window.
  const std::vector<double>& x = s.force_N;
  std::vector<double> zc;
  std::vector<std::size_t> zc_index;
  for (std::size_t k = 1; k < n; ++k) {
    if ((x[k - 1] < 0.0 && x[k] >= 0.0) || (x[k - 1] > 0.0 && x[k] <= 0.0)) {
      zc.push_back(crossing(s, k, 0.0));
      zc_index.push_back(k);
    }
  }
  const auto skip = static_cast<std::size_t>(std::max(skip_half_cycles, 0));
  if (zc.size() < skip + 3) {
    m.error = "fewer than two full oscillation cycles in the run";
    return m;
  }
  std::vector<double> ax(x.size());
  std::transform(x.begin(), x.end(), ax.begin(), [](double v) { return std::abs(v); });
  std::vector<double> peaks;
  for (std::size_t i = skip; i + 1 < zc.size(); ++i) {
    double p = 0.0;
    std::size_t kp = zc_index[i];
    for (std::size_t k = zc_index[i]; k < zc_index[i + 1]; ++k) {
      if (std::abs(x[k]) > p) {
        p = std::abs(x[k]);
        kp = k;
      }
    }
    peaks.push_back(refinedPeak(ax, kp));
  }
  const double half_period = (zc.back() - zc[skip]) / static_cast<double>(zc.size() - 1 - skip);
  m.cycles = static_cast<int>(zc.size() - 1 - skip);
  m.contact_start_s = zc[skip];
  m.contact_duration_s = 2.0 * half_period;
  m.wnc_radps = M_PI / half_period;
  m.peak_force_N = *std::max_element(peaks.begin(), peaks.end());
  m.rebound = std::pow(peaks.back() / peaks.front(), 1.0 / static_cast<double>(peaks.size() - 1));
  m.v_in_mps = s.velocity_mps.front();
  m.v_out_mps = s.velocity_mps.back();
  finishErrors(m);
  return m;
}

// ---------------------------------------------------------------------------------------------
namespace {

/// Least-squares line y = a + b (t - tc) over samples [k0, k1); its value at t and the standard
/// error of that value. False when fewer than 3 samples.
bool lineAt(const Signals& s, std::size_t k0, std::size_t k1, double t, double& value, double& se) {
  if (k1 <= k0 + 2 || k1 > s.velocity_mps.size()) return false;
  const double n = static_cast<double>(k1 - k0);
  double st = 0.0, sy = 0.0;
  for (std::size_t k = k0; k < k1; ++k) {
    st += s.t0_s + static_cast<double>(k) * s.period_s;
    sy += s.velocity_mps[k];
  }
  const double tm = st / n, ym = sy / n;
  double stt = 0.0, sty = 0.0;
  for (std::size_t k = k0; k < k1; ++k) {
    const double dt = s.t0_s + static_cast<double>(k) * s.period_s - tm;
    stt += dt * dt;
    sty += dt * (s.velocity_mps[k] - ym);
  }
  const double b = stt > 0.0 ? sty / stt : 0.0;
  double rss = 0.0;
  for (std::size_t k = k0; k < k1; ++k) {
    const double dt = s.t0_s + static_cast<double>(k) * s.period_s - tm;
    const double r = s.velocity_mps[k] - (ym + b * dt);
    rss += r * r;
  }
  const double sigma2 = rss / (n - 2.0);
  value = ym + b * (t - tm);
  se = std::sqrt(sigma2 * (1.0 / n + (t - tm) * (t - tm) / std::max(stt, 1e-300)));
  return true;
}

}  // namespace

Metrics analyseUnilateralFit(const Signals& s, double wn_radps, double window_s) {
  Metrics m;
  m.wn_radps = wn_radps;
  const std::size_t n = s.force_N.size();
  const double T = s.period_s;
  if (s.velocity_mps.size() != n || n < 16) {
    m.error = n < 16 ? "signal too short" : "force and velocity signals differ in length";
    return m;
  }
  // 1. Locate the pulse on a 9-sample moving average: its peak, and the samples above 30 % of it.
  constexpr std::size_t kHalf = 4;
  std::vector<double> smooth(n, 0.0);
  double acc = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    acc += s.force_N[k];
    if (k >= 2 * kHalf + 1) acc -= s.force_N[k - 2 * kHalf - 1];
    if (k >= 2 * kHalf) smooth[k - kHalf] = acc / static_cast<double>(2 * kHalf + 1);
  }
  const auto kp = static_cast<std::size_t>(std::max_element(smooth.begin(), smooth.end()) - smooth.begin());
  const double peak = smooth[kp];
  std::size_t ka = kp, kb = kp;
  while (ka > 0 && smooth[ka - 1] > 0.3 * peak) --ka;
  while (kb + 1 < n && smooth[kb + 1] > 0.3 * peak) ++kb;
  // Noise of the force outside any contact (the first samples) tells whether a pulse is there.
  double noise2 = 0.0;
  const std::size_t nq = std::min<std::size_t>(ka > 20 ? ka - 10 : 0, 200);
  for (std::size_t k = 0; k < nq; ++k) noise2 += s.force_N[k] * s.force_N[k];
  const double noise = nq > 0 ? std::sqrt(noise2 / static_cast<double>(nq)) : 0.0;
  if (!(peak > 0.0) || kb - ka < 6 || peak < 10.0 * noise / 3.0) {
    m.error = "no contact pulse found above the noise";
    return m;
  }
  if (ka < 3 || kb + 3 >= n) {
    m.error = "the contact pulse touches the start or the end of the run";
    return m;
  }
  // 2. Gauss-Newton on A sin(w (t - t0)) over the raw samples ka..kb (all of them inside the pulse).
  const double frac = 1.0 - 2.0 * std::asin(0.3) / M_PI;  // share of a half sine above 30 % of its peak
  double w = M_PI * frac / (static_cast<double>(kb - ka) * T);
  double A = peak;
  double t0 = s.t0_s + 0.5 * static_cast<double>(ka + kb) * T - 0.5 * M_PI / w;
  double cov_ww = 0.0, rss = 0.0;
  const std::size_t np = kb - ka + 1;
  for (int it = 0; it < 50; ++it) {
    double JtJ[3][3] = {}, Jtr[3] = {};
    rss = 0.0;
    for (std::size_t k = ka; k <= kb; ++k) {
      const double t = s.t0_s + static_cast<double>(k) * T;
      const double ph = w * (t - t0), sn = std::sin(ph), cs = std::cos(ph);
      const double r = s.force_N[k] - A * sn;
      const double J[3] = {sn, A * cs * (t - t0), -A * w * cs};  // d(model)/d(A, w, t0)
      for (int a = 0; a < 3; ++a) {
        Jtr[a] += J[a] * r;
        for (int b = 0; b < 3; ++b) JtJ[a][b] += J[a] * J[b];
      }
      rss += r * r;
    }
    // Solve JtJ d = Jtr (3x3, Cramer).
    const auto det3 = [](const double M[3][3]) {
      return M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
             M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
    };
    const double D = det3(JtJ);
    if (!(std::abs(D) > 0.0)) break;
    double d[3];
    for (int c = 0; c < 3; ++c) {
      double Mc[3][3];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) Mc[a][b] = b == c ? Jtr[a] : JtJ[a][b];
      d[c] = det3(Mc) / D;
    }
    // The (w, w) element of JtJ's inverse, for the confidence interval.
    cov_ww = (JtJ[0][0] * JtJ[2][2] - JtJ[0][2] * JtJ[2][0]) / D;
    A += d[0];
    w += d[1];
    t0 += d[2];
    if (std::abs(d[1]) < 1e-12 * std::abs(w) && std::abs(d[2]) < 1e-12) break;
  }
  const double sigma2 = rss / static_cast<double>(np > 3 ? np - 3 : 1);
  if (!(w > 0.0) || !std::isfinite(t0)) {
    m.error = "the contact model fit did not converge";
    return m;
  }
  m.noise_N = std::sqrt(sigma2);
  m.wnc_radps = w;
  m.wnc_ci95_radps = 1.96 * std::sqrt(std::max(sigma2 * cov_ww, 0.0));
  m.peak_force_N = A;
  m.contact_start_s = t0;
  m.contact_duration_s = M_PI / w;
  // 3. Velocities: lines over window_s before the contact and after it, 5 periods clear of it.
  const double t_off = t0 + M_PI / w;
  const auto index = [&](double t) {
    return static_cast<std::size_t>(std::clamp((t - s.t0_s) / T, 0.0, static_cast<double>(n)));
  };
  const std::size_t b1 = index(t0 - 5.0 * T), b0 = index(t0 - 5.0 * T - window_s);
  const std::size_t a0 = index(t_off + 5.0 * T) + 1, a1 = index(t_off + 5.0 * T + window_s) + 1;
  double se_in = 0.0, se_out = 0.0;
  if (!lineAt(s, b0, b1, t0, m.v_in_mps, se_in) || !lineAt(s, a0, std::min(a1, n), t_off, m.v_out_mps, se_out)) {
    m.error = "not enough samples before or after the contact for the velocities";
    return m;
  }
  if (!(m.v_in_mps < 0.0)) {
    m.error = "the mechanisms were not approaching before the contact (v_in >= 0)";
    return m;
  }
  m.rebound = -m.v_out_mps / m.v_in_mps;
  // The velocities are the simulated bodies': the force noise enters them through the dynamics,
  // as a random walk of the noise impulse, sigma T sqrt(n) / mu in velocity after n samples, where
  // mu = impulse / change of velocity is the contact's effective mass (from the pulse itself). R
  // is a ratio of velocities of opposite signs: the walk over the window before the contact moves
  // both (by (1 + R)), the walk from there to the window after moves v_out alone. The lines' own
  // standard errors are added (they dominate for a measured velocity).
  const double impulse = 2.0 * A / w;
  const double dv = std::abs(m.v_out_mps - m.v_in_mps);
  double walk_pre = 0.0, walk_span = 0.0;
  if (dv > 0.0) {
    const double step = std::sqrt(sigma2) * T / (impulse / dv);
    walk_pre = step * std::sqrt(window_s / T);
    walk_span = step * std::sqrt((M_PI / w + window_s) / T);
  }
  const double vin2 = m.v_in_mps * m.v_in_mps;
  const double var_R = ((1.0 + m.rebound) * (1.0 + m.rebound) * (walk_pre * walk_pre + se_in * se_in) +
                        walk_span * walk_span + se_out * se_out) / vin2;
  const double rel = std::sqrt(var_R) / std::max(std::abs(m.rebound), 1e-300);
  m.rebound_ci95 = 1.96 * std::abs(m.rebound) * rel;
  finishErrors(m);
  return m;
}

// ---------------------------------------------------------------------------------------------
ContactAnalyser::ContactAnalyser(bool unilateral, double period_s, double threshold_N, double wn_radps,
                                 int settle_samples, int skip_half_cycles)
    : unilateral_(unilateral),
      period_s_(period_s),
      threshold_N_(threshold_N),
      wn_radps_(wn_radps),
      settle_(static_cast<std::size_t>(std::max(settle_samples, 1))),
      skip_(static_cast<std::size_t>(std::max(skip_half_cycles, 0))) {}

void ContactAnalyser::reset(double t0_s) {
  const ContactAnalyser fresh(unilateral_, period_s_, threshold_N_, wn_radps_, static_cast<int>(settle_),
                              static_cast<int>(skip_));
  *this = fresh;
  t0_s_ = t0_s;
}

void ContactAnalyser::push(double force_N, double velocity_mps) noexcept {
  const std::size_t k = n_++;
  force_[k % kRing] = force_N;
  velocity_[k % kRing] = velocity_mps;
  if (k == 0) v_first_ = velocity_mps;
  v_last_ = velocity_mps;
  if (unilateral_) {
    pushUnilateral(k);
  } else {
    pushBilateral(k);
  }
}

void ContactAnalyser::pushUnilateral(std::size_t k) {
  // The debounced edges of analyseUnilateral: the first four samples in a row above the
  // threshold start the contact at the first of them; from there, four in a row not above end it.
  constexpr std::size_t kDebounce = 4;
  const bool above = f(k) > threshold_N_;
  if (!have_k1_) {
    above_run_ = above ? above_run_ + 1 : 0;
    if (above_run_ < kDebounce) return;
    have_k1_ = true;
    k1_ = k - (kDebounce - 1);
    f1_ = f(k1_);
    f2_ = f(k1_ + 1);
    if (k1_ >= settle_) v_in_ = v(k1_ - settle_);
    // The peak so far over k1 .. k (the first maximum, as std::max_element).
    k_peak_ = k1_;
    for (std::size_t j = k1_ + 1; j <= k; ++j)
      if (f(j) > f(k_peak_)) k_peak_ = j;
    peak_[0] = k_peak_ > 0 ? f(k_peak_ - 1) : 0.0;
    peak_[1] = f(k_peak_);
    peak_needs_next_ = k_peak_ == k;
    if (!peak_needs_next_) peak_[2] = f(k_peak_ + 1);
    below_run_ = 0;
    return;
  }
  if (!have_k2_) {
    if (peak_needs_next_ && k == k_peak_ + 1) {
      peak_[2] = f(k);
      peak_needs_next_ = false;
    }
    if (f(k) > peak_[1]) {  // the peak may be older than the ring: compare with its stored value
      k_peak_ = k;
      peak_[0] = f(k - 1);
      peak_[1] = f(k);
      peak_needs_next_ = true;
    }
    below_run_ = above ? 0 : below_run_ + 1;
    if (below_run_ < kDebounce) return;
    have_k2_ = true;
    k2_ = k - (kDebounce - 1);
    e1_ = f(k2_ - 1);
    e2_ = f(k2_ - 2);
    return;
  }
  if (peak_needs_next_ && k == k_peak_ + 1) {
    peak_[2] = f(k);
    peak_needs_next_ = false;
  }
  if (!have_v_out_ && k == k2_ + settle_) {
    v_out_ = v(k);
    have_v_out_ = true;
  }
}

void ContactAnalyser::pushBilateral(std::size_t k) {
  const double ak = std::abs(f(k));
  if (k >= 1) {
    const double a = f(k - 1), b = f(k);
    if ((a < 0.0 && b >= 0.0) || (a > 0.0 && b <= 0.0)) {
      // The half cycle that began at the previous crossing ends here: its refined peak.
      if (zc_count_ >= 1) {
        const double next = half_needs_next_ ? ak : half_next_;
        const double peak = refinedPeak(half_prev_, half_peak_, next);
        if (zc_count_ - 1 >= skip_) {
          if (peaks_ == 0) first_peak_ = peak;
          last_peak_ = peak;
          max_peak_ = peaks_ == 0 ? peak : std::max(max_peak_, peak);
          ++peaks_;
        }
      }
      const double t = t0_s_ + (static_cast<double>(k - 1) + crossingFraction(a, b)) * period_s_;
      if (zc_count_ == skip_) zc_skip_t_ = t;
      zc_last_t_ = t;
      ++zc_count_;
      half_k_ = k;
      half_peak_ = 0.0;
      half_prev_ = std::abs(a);
      half_needs_next_ = true;
    }
  }
  if (zc_count_ == 0) return;  // before the first crossing: no half cycle yet
  if (half_needs_next_ && k == half_k_ + 1) {
    half_next_ = ak;
    half_needs_next_ = false;
  }
  if (ak > half_peak_) {
    half_peak_ = ak;
    half_k_ = k;
    half_prev_ = std::abs(f(k - 1));
    half_needs_next_ = true;
  }
}

Metrics ContactAnalyser::result() const {
  Metrics m;
  m.wn_radps = wn_radps_;
  const double T = period_s_;
  if (unilateral_) {
    if (!have_k1_) {
      // A pulse still rising at the end of the run (fewer than four samples), or none.
      if (above_run_ == 0) {
        m.error = "no contact: the compression force never exceeded the threshold";
        return m;
      }
      m.error = n_ - above_run_ < settle_ + 1 ? "contact began before the approach velocity could be measured"
                                              : "the contact did not end (or ended too close to the end of the run)";
      return m;
    }
    if (k1_ < settle_ + 1) {
      m.error = "contact began before the approach velocity could be measured";
      return m;
    }
    if (!have_k2_ || !have_v_out_) {
      m.error = "the contact did not end (or ended too close to the end of the run)";
      return m;
    }
    const bool has_next = k_peak_ + 1 < n_;
    m.peak_force_N = k_peak_ == 0 || !has_next ? peak_[1] : refinedPeak(peak_[0], peak_[1], peak_[2]);
    if (k2_ - k1_ < 4) {
      m.error = "the contact pulse is shorter than four samples";
      return m;
    }
    const double t_on = onsetTime(t0_s_, k1_, T, f1_, f2_);
    const double t_off = endTime(t0_s_, k2_, T, e1_, e2_);
    m.contact_start_s = t_on;
    m.contact_duration_s = t_off - t_on;
    m.wnc_radps = M_PI / m.contact_duration_s;
    m.v_in_mps = v_in_;
    m.v_out_mps = v_out_;
    if (!(m.v_in_mps < 0.0)) {
      m.error = "the mechanisms were not approaching before the contact (v_in >= 0)";
      return m;
    }
    m.rebound = -m.v_out_mps / m.v_in_mps;
    finishErrors(m);
    return m;
  }
  if (n_ < 8) {
    m.error = "signal too short";
    return m;
  }
  if (zc_count_ < skip_ + 3) {
    m.error = "fewer than two full oscillation cycles in the run";
    return m;
  }
  const double half_period = (zc_last_t_ - zc_skip_t_) / static_cast<double>(zc_count_ - 1 - skip_);
  m.cycles = static_cast<int>(zc_count_ - 1 - skip_);
  m.contact_start_s = zc_skip_t_;
  m.contact_duration_s = 2.0 * half_period;
  m.wnc_radps = M_PI / half_period;
  m.peak_force_N = max_peak_;
  m.rebound = std::pow(last_peak_ / first_peak_, 1.0 / static_cast<double>(peaks_ - 1));
  m.v_in_mps = v_first_;
  m.v_out_mps = v_last_;
  finishErrors(m);
  return m;
}

}  // namespace dockhil::validation
