#include "dockhil/validation/calibrate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <Eigen/Dense>

#include "common/text_format.h"
#include "dockhil/model/lost_motion.h"

namespace dockhil::validation {
namespace {

/// One step: o.repeats runs of the experiment with `delay` and `kp`; with repeats, run k of them
/// on sensor.seed + first_run + k (the search's run index).
CalibrationStep runOnce(const config::RigConfig& cfg, const model::StewartKinematics& kin, int it,
                        std::uint64_t first_run, double delay, double kp, const CalibrateOptions& o,
                        const std::function<RunResult(const config::RigConfig&, const model::StewartKinematics&)>* run = nullptr) {
  if (run == nullptr) run = &o.run;
  config::RigConfig c = cfg;
  c.compensation.transport_delay_s = delay;
  c.transport_delay_auto = false;
  c.compensation.kp = kp;
  const int n = std::max(1, o.repeats);
  CalibrationStep s;
  s.iteration = it;
  s.transport_delay_s = delay;
  s.kp = kp;
  s.repeats = n;
  s.pooled_runs = n;
  s.ok = true;
  for (int k = 0; k < n; ++k) {
    // One run: the configuration's seed (as before repeats); N runs: every run of the search the
    // next seed (the single-case search's iteration it: runs (it - 1) N .. it N - 1).
    if (n > 1) c.plant.sensor.seed = cfg.plant.sensor.seed + first_run + static_cast<std::uint64_t>(k);
    const RunResult r = *run ? (*run)(c, kin) : runValidation(c, kin, false);
    s.run_seed.push_back(c.plant.sensor.seed);
    if (!(r.metrics.ok && !r.rig_fault)) {
      s.ok = false;
      s.failure = r.failure.empty() ? "no metrics" : r.failure;
      if (n > 1) s.failure = "repeat " + std::to_string(k + 1) + " (sensor.seed " + std::to_string(c.plant.sensor.seed) + "): " + s.failure;
      if (!r.metrics.ok) return s;
    }
    if (n == 1 && r.metrics.ok) {  // exactly the run's own figures
      s.rebound = r.metrics.rebound;
      s.rebound_error = r.metrics.rebound_error;
      s.frequency_error = r.metrics.frequency_error;
      s.wnc_over_wn = r.metrics.wnc_radps / r.metrics.wn_radps;
    }
    s.run_rebound.push_back(r.metrics.rebound);
    s.run_wnc_over_wn.push_back(r.metrics.wnc_radps / r.metrics.wn_radps);
    if (!s.ok) return s;
  }
  if (n > 1) {
    const auto meanSe = [n](const std::vector<double>& v, double& mean, double& se) {
      mean = 0.0;
      for (double x : v) mean += x;
      mean /= n;
      double ss = 0.0;
      for (double x : v) ss += (x - mean) * (x - mean);
      se = std::sqrt(ss / (n - 1) / n);
    };
    meanSe(s.run_rebound, s.rebound, s.rebound_se);
    meanSe(s.run_wnc_over_wn, s.wnc_over_wn, s.wnc_over_wn_se);
    s.rebound_error = std::abs(s.rebound - 1.0);
    s.frequency_error = std::abs(s.wnc_over_wn - 1.0);
  }
  return s;
}

/// The runs should differ from seed to seed: the plant model's F/T noise (sensor.noise_*) is on,
/// or, on a rig (over CAN, the real one), identify measured noise there. In process the plant's
/// noise is only sensor.noise_*: a file's measured_force_noise_N with the plant's noise set to 0
/// (a noise-free calibration of a noisy identification) gives identical runs rightly.
bool recordsNoise(const config::RigConfig& cfg, bool in_process) {
  return cfg.plant.sensor.noise_force_N > 0.0 || cfg.plant.sensor.noise_torque_Nm > 0.0 ||
         (!in_process && cfg.measured_force_noise_N > 0.0);
}

double score(const CalibrationStep& s, const CalibrateOptions& o) {
  if (!s.ok) return 1e300;
  return std::max(s.rebound_error / o.target_rebound_error, s.frequency_error / o.target_frequency_error);
}

}  // namespace

std::string identicalRepeatsError(const std::vector<double>& run_rebound, const std::vector<double>& run_wnc_over_wn,
                                  const config::RigConfig& cfg, bool in_process) {
  if (run_rebound.size() < 2 || run_wnc_over_wn.size() != run_rebound.size() || !recordsNoise(cfg, in_process)) return {};
  for (std::size_t k = 1; k < run_rebound.size(); ++k)
    if (run_rebound[k] != run_rebound[0] || run_wnc_over_wn[k] != run_wnc_over_wn[0]) return {};
  char buf[768];
  std::snprintf(buf, sizeof buf,
                "the %zu repeats of an evaluation came out bit-identical (R %.9f, wnc/wn %.9f in every run) although the "
                "configuration records F/T noise (sensor.noise_force_N %g N, sensor.noise_torque_Nm %g N m, "
                "compensation.measured_force_noise_N %g N): the runs ignore their seed, so the pooled spread and the "
                "standard errors would be 0, a precision the search does not have (or the noise is far below the sensor's "
                "quantum, sensor.quantum_force_N, and never reaches the metrics). Over CAN start the rig with "
                "`dockhil-vrig --session-seeds` (each session on the next sensor.seed; a real rig repeats the physical "
                "run), or calibrate with --repeats 1",
                run_rebound.size(), run_rebound[0], run_wnc_over_wn[0], cfg.plant.sensor.noise_force_N,
                cfg.plant.sensor.noise_torque_Nm, cfg.measured_force_noise_N);
  return buf;
}

double jointDifferenceStep(double widened, double value, double scale) {
  const double cap = kJointMaxStepFraction * std::abs(value) / scale;
  return std::max(1.0, std::min(widened, cap));
}

double shrinkResidual(double e, double se) { return std::copysign(std::max(0.0, std::abs(e) - se), e); }

double jointTrialAllowance(const std::vector<double>& cur, const std::vector<double>& trial, const std::vector<double>& se) {
  double v = 0.0;
  for (std::size_t j = 0; j < cur.size(); ++j) {
    const double sum = cur[j] + trial[j];
    v += 2.0 * sum * sum * se[j] * se[j];
  }
  return kJointTrialRefuseZ * std::sqrt(v);
}

double jointTrialAllowance(const std::vector<double>& cur, const std::vector<double>& trial, const std::vector<double>& se_cur,
                           const std::vector<double>& se_trial) {
  double v = 0.0;
  for (std::size_t j = 0; j < cur.size(); ++j) {
    const double sum = cur[j] + trial[j];
    v += sum * sum * (se_cur[j] * se_cur[j] + se_trial[j] * se_trial[j]);
  }
  return kJointTrialRefuseZ * std::sqrt(v);
}

int defaultCalibrationRepeats(const config::RigConfig& cfg) {
  return cfg.measured_force_noise_N > kCalibrationNoiseThresholdN ? kNoisyCalibrationRepeats : 1;
}

CalibrationResult calibrate(const config::RigConfig& cfg, const model::StewartKinematics& kin, const CalibrateOptions& o,
                            const std::function<void(const CalibrationStep&)>& report) {
  CalibrationResult res;
  const double d0 = cfg.compensation.transport_delay_s;
  const double lo = std::max(0.0, d0 - o.max_delay_change_s), hi = d0 + o.max_delay_change_s;
  double delay = d0, kp = cfg.compensation.kp;
  // Secant on f(delay) = R - 1 with the previous point; the first step uses dR/dtau = -40 /s
  // (the reference rig's slope: -0.5 ms gives R + 0.02).
  double prev_d = 0.0, prev_f = 0.0;
  bool have_prev = false;
  // superseded[i]: step i's point was evaluated again and pooled into a later step (which
  // carries all of the point's runs): step i no longer competes for the best.
  std::vector<char> superseded;
  std::size_t pt_step = 0;  // the step that carries the present point's runs
  auto consider = [&](const CalibrationStep& s, bool pooled_with_previous) {
    if (pooled_with_previous) {
      superseded[pt_step] = 1;
      pt_step = res.steps.size();
      res.steps.push_back(s);
      superseded.push_back(0);
      if (report) report(s);
      // The best among the steps still standing (the point's earlier, less precise means do not).
      bool have = false;
      for (std::size_t i = 0; i < res.steps.size(); ++i)
        if (!superseded[i] && (!have || score(res.steps[i], o) < score(res.best, o))) {
          res.best = res.steps[i];
          have = true;
        }
      return;
    }
    res.steps.push_back(s);
    superseded.push_back(0);
    if (report) report(s);
    if (res.steps.size() == 1 || score(s, o) < score(res.best, o)) res.best = s;
  };
  // With repeats: the runs' spread pooled over the iterations so far (the noise's spread does
  // not depend on the parameters; four runs alone estimate it to +- 40 %): the sums of squares
  // of the points left behind (each about its own mean) and their degrees of freedom, and every
  // run at the present point (adaptive repeats: a held point's runs are pooled into one mean).
  double ss_r = 0.0, ss_w = 0.0;
  int dof = 0;
  std::vector<double> pt_r, pt_w;  // every run at the present point, pt_delay / pt_kp
  double pt_delay = 0.0, pt_kp = 0.0;
  const auto sumSq = [](const std::vector<double>& v, double mean, double start) {
    for (double x : v) start += (x - mean) * (x - mean);
    return start;
  };
  for (int it = 1; it <= o.max_iterations; ++it) {
    CalibrationStep s = runOnce(cfg, kin, it, static_cast<std::uint64_t>(it - 1) * static_cast<std::uint64_t>(std::max(1, o.repeats)),
                                delay, kp, o);
    bool pooled = false;
    if (s.ok && s.repeats > 1) {
      if (std::string e = identicalRepeatsError(s.run_rebound, s.run_wnc_over_wn, cfg, !o.run); !e.empty()) {
        consider(s, false);
        res.error = "iteration " + std::to_string(it) + ": " + e;
        return res;
      }
      // The same point as the last evaluated one (bit-equal parameters; a failed iteration in
      // between pools nothing): its runs join the point's. Otherwise the point before is left
      // behind: its sums of squares about its mean go to the pool.
      pooled = o.pool_held_points && !pt_r.empty() && s.transport_delay_s == pt_delay && s.kp == pt_kp;
      if (!pooled && !pt_r.empty()) {
        const double n_pt = static_cast<double>(pt_r.size());
        double m_r = 0.0, m_w = 0.0;
        for (std::size_t k = 0; k < pt_r.size(); ++k) {
          m_r += pt_r[k];
          m_w += pt_w[k];
        }
        ss_r = sumSq(pt_r, m_r / n_pt, ss_r);
        ss_w = sumSq(pt_w, m_w / n_pt, ss_w);
        dof += static_cast<int>(pt_r.size()) - 1;
      }
      if (!pooled) {
        pt_r.clear();
        pt_w.clear();
        pt_delay = s.transport_delay_s;
        pt_kp = s.kp;
        pt_step = res.steps.size();  // this step, once considered
      }
      pt_r.insert(pt_r.end(), s.run_rebound.begin(), s.run_rebound.end());
      pt_w.insert(pt_w.end(), s.run_wnc_over_wn.begin(), s.run_wnc_over_wn.end());
      const int n_pt = static_cast<int>(pt_r.size());
      if (pooled) {  // the means of every run at the point (one point alone: runOnce's own means)
        double m_r = 0.0, m_w = 0.0;
        for (int k = 0; k < n_pt; ++k) {
          m_r += pt_r[static_cast<std::size_t>(k)];
          m_w += pt_w[static_cast<std::size_t>(k)];
        }
        s.rebound = m_r / n_pt;
        s.wnc_over_wn = m_w / n_pt;
        s.rebound_error = std::abs(s.rebound - 1.0);
        s.frequency_error = std::abs(s.wnc_over_wn - 1.0);
        s.pooled_runs = n_pt;
      }
      const int dof_now = dof + n_pt - 1;
      s.rebound_se = std::sqrt(sumSq(pt_r, s.rebound, ss_r) / dof_now / n_pt);
      s.wnc_over_wn_se = std::sqrt(sumSq(pt_w, s.wnc_over_wn, ss_w) / dof_now / n_pt);
    }
    consider(s, pooled);
    const int dof_now = pt_r.empty() ? dof : dof + static_cast<int>(pt_r.size()) - 1;
    if (!s.ok) {
      if (it == 1) {
        res.error = "the first run failed: " + s.failure;
        return res;
      }
      // Step back half way towards the best run.
      delay = 0.5 * (delay + res.best.transport_delay_s);
      kp = res.best.kp;
      have_prev = false;
      continue;
    }
    if (s.rebound_error <= o.target_rebound_error && (!o.adjust_kp || s.frequency_error <= o.target_frequency_error)) {
      res.converged = true;
      break;
    }
    // With repeats: a target the mean misses by less than its standard error cannot be told
    // from the noise; adjusting for it would fit the repeats' noise. Such a term is held, and the
    // search stops when both are.
    // The stop waits for a pooled spread of kMinNoiseStopDof degrees of freedom (the terms are
    // held before that: the next iterations repeat the same parameters, and the pool grows).
    const bool noisy = s.repeats > 1;
    const bool r_done = noisy && (s.rebound_error <= o.target_rebound_error || s.rebound_error <= s.rebound_se);
    const bool f_done = noisy && (!o.adjust_kp || s.frequency_error <= o.target_frequency_error ||
                                  s.frequency_error <= s.wnc_over_wn_se);
    if (r_done && f_done && dof_now >= kMinNoiseStopDof) {
      res.noise_limited = true;
      break;
    }
    const double f = s.rebound - 1.0;
    double slope = -40.0;
    if (have_prev && std::abs(delay - prev_d) > 1e-7) {
      const double sec = (f - prev_f) / (delay - prev_d);
      // Keep the physical sign; with repeats only a change of R larger than the noise of the
      // difference of two means (2 sqrt(2) standard errors) is a slope.
      if (sec < 0.0 && std::isfinite(sec) && (!noisy || std::abs(f - prev_f) > 2.0 * std::sqrt(2.0) * s.rebound_se))
        slope = sec;
    }
    prev_d = delay;
    prev_f = f;
    have_prev = true;
    double next = r_done ? delay : delay - f / slope;
    next = std::clamp(next, lo, hi);
    // wnc ~ sqrt(kp): kp (wn / wnc)^2 puts wnc on wn, bounded to +-20 % per step.
    if (o.adjust_kp && !f_done && s.frequency_error > o.target_frequency_error && s.wnc_over_wn > 0.0) {
      kp *= std::clamp(1.0 / (s.wnc_over_wn * s.wnc_over_wn), 0.8, 1.2);
      have_prev = false;  // a new kp moves R too: the secant restarts from the default slope
    }
    delay = next;
  }
  res.transport_delay_s = res.best.transport_delay_s;
  res.kp = res.best.kp;
  return res;
}

std::string calibrationYaml(const CalibrationResult& r, const config::RigConfig& cfg, const std::string& base_config) {
  std::size_t runs = 0;
  for (const auto& s : r.steps) runs += s.run_seed.size();
  const int n = r.best.repeats;
  std::string repeats;
  if (n > 1)
    repeats = common::formatText("# Each iteration the mean of %d runs (new sensor noise each%s): R +- %.6f, wnc/wn +- %.6f (standard errors)%s.\n",
                  n, r.best.pooled_runs > n ? (", the step written held: " + std::to_string(r.best.pooled_runs) + " runs at its parameters").c_str() : "",
                  r.best.rebound_se, r.best.wnc_over_wn_se,
                  r.noise_limited ? "; stopped where the remaining adjustment was below the standard error" : "");
  return common::formatText(
                "# The compensation as `dockhil calibrate` left it: %zu runs of the collision-rebound\n"
                "# experiment, best e_r %.4f %%, e_f %.4f %% (R %.6f), %s.\n"
                "%s"
                "# Started from %s: transport delay %.4f ms, kp %.4f.\n"
                "# dockhil-calibrate: runs %zu, targets_met %s\n"
                "include: %s\n"
                "compensation:\n"
                "  transport_delay_s: %.7f\n"
                "  kp: %.6f\n",
                runs, 100 * r.best.rebound_error, 100 * r.best.frequency_error, r.best.rebound,
                r.converged ? "targets met" : "targets NOT met", repeats.c_str(), cfg.file.c_str(), cfg.compensation.transport_delay_s * 1e3,
                cfg.compensation.kp, runs, r.converged ? "yes" : "no", base_config.c_str(), r.transport_delay_s, r.kp);
}

namespace {

struct JointParams {
  double delay_s, fp_hz, zeta, kp;
  double transition;  ///< the lost-motion stage's transition_s
  double& at(int k) { return k == 0 ? delay_s : k == 1 ? fp_hz : k == 2 ? zeta : k == 3 ? kp : transition; }
};
constexpr int kJointParams = 5;

/// The runs' spread of one case pooled over the joint search (repeats): the sums of squares
/// about each evaluation's means and their degrees of freedom.
struct CasePool {
  double ss_r = 0.0, ss_w = 0.0;
  int dof = 0;
  [[nodiscard]] double seR(int n) const { return dof > 0 ? std::sqrt(ss_r / dof / n) : 0.0; }
  [[nodiscard]] double seW(int n) const { return dof > 0 ? std::sqrt(ss_w / dof / n) : 0.0; }
};

/// Every case once at x (o.repeats runs each). With repeats, the runs of case i on its
/// sensor.seed + next_run + k (next_run advanced by the runs made), their spread added to
/// pools[i], and the step's standard errors the pooled ones.
JointStep evaluateJoint(const std::vector<CalibrationCase>& cases, const CalibrateOptions& o, int it,
                        const JointParams& x, std::uint64_t& next_run, std::vector<CasePool>& pools) {
  JointStep j;
  j.iteration = it;
  j.transport_delay_s = x.delay_s;
  j.platform_frequency_hz = x.fp_hz;
  j.platform_damping_ratio = x.zeta;
  j.kp = x.kp;
  j.lost_motion_transition = x.transition;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    config::RigConfig c = *cases[i].cfg;
    c.compensation.platform.natural_frequency_hz = x.fp_hz;
    c.compensation.platform.damping_ratio = x.zeta;
    CalibrationStep s;
    bool valid = x.delay_s >= 0.0 && x.fp_hz > 0.0 && x.zeta > 0.0 && x.kp > 0.0 &&
                 x.fp_hz < 0.2 / c.period_s;  // the compensator's own validity range
    if (valid && o.tune_transition && c.lost_motion.any()) {
      // The stage's own bounds as the loader checks them: at least two loop periods, at most 1 s,
      // and its reversal peaks within half of the legs' limits.
      c.lost_motion.transition_s = x.transition;
      valid = x.transition >= 2.0 * c.period_s && x.transition <= 1.0;
      if (valid) {
        const model::LostMotionInverse lm(c.lost_motion);
        valid = lm.peakJerk() <= 0.5 * c.executive.safety.leg_jerk_mps3 &&
                lm.peakAcceleration() <= 0.5 * c.executive.safety.leg_accel_mps2;
      }
    }
    if (valid) {
      if (o.run_case) {
        const std::function<RunResult(const config::RigConfig&, const model::StewartKinematics&)> run =
            [&o, i](const config::RigConfig& rc, const model::StewartKinematics& k) { return o.run_case(rc, k, i); };
        s = runOnce(c, *cases[i].kin, it, next_run, x.delay_s, x.kp, o, &run);
      } else {
        s = runOnce(c, *cases[i].kin, it, next_run, x.delay_s, x.kp, o);
      }
      next_run += s.run_seed.size();
      if (s.ok && s.repeats > 1) {
        CasePool& p = pools[i];
        for (std::size_t k = 0; k < s.run_rebound.size(); ++k) {
          p.ss_r += (s.run_rebound[k] - s.rebound) * (s.run_rebound[k] - s.rebound);
          p.ss_w += (s.run_wnc_over_wn[k] - s.wnc_over_wn) * (s.run_wnc_over_wn[k] - s.wnc_over_wn);
        }
        p.dof += s.repeats - 1;
        s.rebound_se = p.seR(s.repeats);
        s.wnc_over_wn_se = p.seW(s.repeats);
      }
    } else {
      s.iteration = it;
      s.transport_delay_s = x.delay_s;
      s.failure = "parameters outside the valid range";
    }
    j.cases.push_back(s);
    j.worst = std::max(j.worst, s.ok ? score(s, o) : 1e300);
  }
  return j;
}

/// A step's residuals in target units, (R - 1)/target_er and (wnc/wn - 1)/target_ef per case (a
/// failed case 1e3 each), and their sum of squares in `cost`. With standard errors (se_r[i],
/// se_w[i] > 0: repeats) each is first moved towards 0 by its standard error, 0 within it.
Eigen::VectorXd jointResiduals(const JointStep& j, const CalibrateOptions& o, const std::vector<double>* se_r,
                               const std::vector<double>* se_w, double& cost) {
  Eigen::VectorXd r(static_cast<Eigen::Index>(2 * j.cases.size()));
  cost = 0.0;
  for (std::size_t i = 0; i < j.cases.size(); ++i) {
    const CalibrationStep& s = j.cases[i];
    double er = s.rebound - 1.0, ef = s.wnc_over_wn - 1.0;
    if (se_r != nullptr) er = shrinkResidual(er, (*se_r)[i]);
    if (se_w != nullptr) ef = shrinkResidual(ef, (*se_w)[i]);
    const double re = s.ok ? er / o.target_rebound_error : 1e3;
    const double fe = s.ok ? ef / o.target_frequency_error : 1e3;
    r[static_cast<Eigen::Index>(2 * i)] = re;
    r[static_cast<Eigen::Index>(2 * i + 1)] = fe;
    cost += re * re + fe * fe;
  }
  return r;
}

}  // namespace

namespace {
/// calibrateJoint: an evaluation's repeats were bit-identical on a noisy configuration.
struct IdenticalRepeats {
  std::string what;
};
}  // namespace

JointCalibrationResult calibrateJoint(const std::vector<CalibrationCase>& cases, const CalibrateOptions& options,
                                      const std::function<void(const JointStep&)>& report) {
  const CalibrateOptions& o = options;
  const int n_rep = std::max(1, o.repeats);
  const bool noisy = n_rep > 1;
  JointCalibrationResult res;
  if (cases.empty()) {
    res.error = "no cases";
    return res;
  }
  const auto& c0 = cases.front().cfg->compensation;
  const config::RigConfig& cfg0 = *cases.front().cfg;
  JointParams x{c0.transport_delay_s, c0.platform.natural_frequency_hz, c0.platform.damping_ratio, c0.kp,
                cfg0.lost_motion.transition_s};
  // Parameter scales (finite-difference steps and the LM metric): 0.05 ms, 0.05 Hz, 0.005, 0.001,
  // and the lost-motion transition's 0.5 ms.
  const double scale[kJointParams] = {5e-5, 0.05, 0.005, 0.001, 5e-4};
  std::vector<int> active = {0, 1, 2};
  if (o.adjust_kp) active.push_back(3);
  if (o.tune_transition && cfg0.lost_motion.any()) active.push_back(4);
  const int n_par = static_cast<int>(active.size());
  res.tuned_transition = active.back() == 4;
  const auto shifted = [&](const JointParams& p, int k, double d) {
    JointParams q = p;
    q.at(active[static_cast<std::size_t>(k)]) += d * scale[active[static_cast<std::size_t>(k)]];
    return q;
  };
  int evals = 0;
  std::uint64_t next_run = 0;  // with repeats: the search's next run (its seed offset)
  std::vector<CasePool> pools(cases.size());
  std::vector<double> se_r(cases.size(), 0.0), se_w(cases.size(), 0.0);
  const auto eval = [&](int it, const JointParams& p) {
    const std::uint64_t before = next_run;  // the runs made, not those asked for (a case out of
    JointStep j = evaluateJoint(cases, o, it, p, next_run, pools);  // range runs none, a failed one stops early)
    res.runs += static_cast<int>(next_run - before);
    for (std::size_t i = 0; i < cases.size(); ++i) {
      se_r[i] = pools[i].seR(n_rep);
      se_w[i] = pools[i].seW(n_rep);
      const CalibrationStep& s = j.cases[i];
      if (noisy && s.ok)
        if (std::string e = identicalRepeatsError(s.run_rebound, s.run_wnc_over_wn, *cases[i].cfg, !o.run && !o.run_case);
            !e.empty())
          throw IdenticalRepeats{"case " + std::to_string(i + 1) + " (" + cases[i].name + "), evaluation " + std::to_string(it) +
                                 ": " + e};
    }
    return j;
  };
  // The residuals as measured, and (with repeats) shrunk by the present standard errors: the LM
  // steps use the shrunk ones; the Jacobian and the trials' comparison the measured ones.
  double cost_unused = 0.0;
  const auto raw = [&](const JointStep& j, double& cost) { return jointResiduals(j, o, nullptr, nullptr, cost); };
  const auto shrunk = [&](const JointStep& j) {
    double unused = 0.0;
    return noisy ? jointResiduals(j, o, &se_r, &se_w, unused) : jointResiduals(j, o, nullptr, nullptr, unused);
  };
  // With repeats: every case's pool has kMinNoiseStopDof degrees of freedom, and every case's mean
  // is within each target or within its standard error.
  // With extend_close_trials the standard errors are each step's own (its point's pooled runs).
  const bool extend = noisy && o.extend_close_trials;
  const auto held = [&](const JointStep& j) {
    for (std::size_t i = 0; i < j.cases.size(); ++i) {
      const CalibrationStep& s = j.cases[i];
      const double ser = extend ? s.rebound_se : se_r[i], sew = extend ? s.wnc_over_wn_se : se_w[i];
      if (!s.ok || pools[i].dof < kMinNoiseStopDof || std::abs(s.rebound - 1.0) > std::max(o.target_rebound_error, ser) ||
          std::abs(s.wnc_over_wn - 1.0) > std::max(o.target_frequency_error, sew))
        return false;
    }
    return true;
  };
  // extend_close_trials: every run at the present point and at the trial, per case (the same
  // parameters, the same case), and the step's means and standard errors of them.
  struct PointRuns {
    std::vector<double> r, w;
  };
  std::vector<PointRuns> cur_pt(cases.size()), trial_pt(cases.size());
  const auto collect = [&](const JointStep& j, std::vector<PointRuns>& pt, bool append) {
    for (std::size_t i = 0; i < cases.size(); ++i) {
      if (!append) pt[i] = PointRuns{};
      if (!j.cases[i].ok) continue;
      pt[i].r.insert(pt[i].r.end(), j.cases[i].run_rebound.begin(), j.cases[i].run_rebound.end());
      pt[i].w.insert(pt[i].w.end(), j.cases[i].run_wnc_over_wn.begin(), j.cases[i].run_wnc_over_wn.end());
    }
  };
  const auto applyPooled = [&](JointStep& j, const std::vector<PointRuns>& pt) {
    j.worst = 0.0;
    for (std::size_t i = 0; i < cases.size(); ++i) {
      CalibrationStep& c = j.cases[i];
      if (!c.ok || pt[i].r.empty()) {
        j.worst = 1e300;
        continue;
      }
      const int n = static_cast<int>(pt[i].r.size());
      double mr = 0.0, mw = 0.0;
      for (int k = 0; k < n; ++k) {
        mr += pt[i].r[static_cast<std::size_t>(k)];
        mw += pt[i].w[static_cast<std::size_t>(k)];
      }
      c.rebound = mr / n;
      c.wnc_over_wn = mw / n;
      c.rebound_error = std::abs(c.rebound - 1.0);
      c.frequency_error = std::abs(c.wnc_over_wn - 1.0);
      c.pooled_runs = n;
      c.rebound_se = pools[i].seR(n);  // s_p / sqrt(n), the spread pooled as it stands
      c.wnc_over_wn_se = pools[i].seW(n);
      j.worst = std::max(j.worst, score(c, o));
    }
    double cost = 0.0;
    jointResiduals(j, o, nullptr, nullptr, cost);
    j.cost = cost;
  };
  const auto pointSe = [&](const JointStep& j) {  // in target units, per residual
    std::vector<double> se(2 * cases.size());
    for (std::size_t i = 0; i < cases.size(); ++i) {
      se[2 * i] = j.cases[i].rebound_se / o.target_rebound_error;
      se[2 * i + 1] = j.cases[i].wnc_over_wn_se / o.target_frequency_error;
    }
    return se;
  };
  const auto shrunkAt = [&](const JointStep& j) {  // shrunk by the step's own standard errors
    std::vector<double> sr(cases.size()), sw(cases.size());
    for (std::size_t i = 0; i < cases.size(); ++i) {
      sr[i] = j.cases[i].rebound_se;
      sw[i] = j.cases[i].wnc_over_wn_se;
    }
    double unused = 0.0;
    return jointResiduals(j, o, &sr, &sw, unused);
  };
  const auto minRuns = [](const std::vector<PointRuns>& pt) {
    std::size_t m = SIZE_MAX;
    for (const auto& p : pt) m = std::min(m, p.r.size());
    return m;
  };
  const auto maxRuns = [](const std::vector<PointRuns>& pt) {
    std::size_t m = 0;
    for (const auto& p : pt) m = std::max(m, p.r.size());
    return m;
  };
  const auto reselectBest = [&]() {
    res.best = res.steps.front();
    for (const JointStep& j : res.steps)
      if (j.worst < res.best.worst) res.best = j;
  };
  try {
    JointStep cur = eval(++evals, x);
    double cur_cost = 0.0;
    Eigen::VectorXd r_raw = raw(cur, cur_cost);
    Eigen::VectorXd r = noisy ? shrunk(cur) : r_raw;
    cur.cost = cur_cost;
    if (extend) collect(cur, cur_pt, false);
    res.steps.push_back(cur);
    if (report) report(cur);
    res.best = cur;
    if (cur.worst >= 1e300) {
      res.error = "the first runs failed";
      for (const auto& s : cur.cases)
        if (!s.ok) res.error += ": " + s.failure;
      return res;
    }
    // With repeats the damping never falls below 1 (kJointNoisyLambdaMin): the directions the cases
    // hardly tell apart (delay against S(s)'s phase) have small curvature, and there a step is the
    // noise's; with lambda 1 each is at most half its Gauss-Newton length along a parameter.
    double lambda = noisy ? kJointNoisyLambdaMin : 1e-2;
    Eigen::MatrixXd J_sum = Eigen::MatrixXd::Zero(r.size(), n_par);  // repeats: the estimates' sum
    int j_count = 0;
    // The residuals' standard errors in target units, as the comparison of a trial needs them.
    const auto residualSe = [&]() {
      std::vector<double> se(2 * cases.size());
      for (std::size_t i = 0; i < cases.size(); ++i) {
        se[2 * i] = se_r[i] / o.target_rebound_error;
        se[2 * i + 1] = se_w[i] / o.target_frequency_error;
      }
      return se;
    };
    res.stop = JointStop::kIterationLimit;
    for (int it = 1; it <= o.max_iterations && cur.worst > 1.0; ++it) {
      res.iterations = it;
      if (extend) {  // the present point's standard errors from the pool as it stands
        applyPooled(cur, cur_pt);
        res.steps.back() = cur;
        reselectBest();
        r_raw = raw(cur, cost_unused);
      }
      if (noisy && held(cur)) {  // what remains is below what the repeats resolve
        res.stop = JointStop::kNoiseHeld;
        break;
      }
      // With repeats the finite-difference steps are widened so that a column is a slope (see
      // kJointNoisyStepPerSe), each capped at a fraction of its parameter (jointDifferenceStep);
      // without, the noise-free steps.
      double h_wide = 1.0;
      if (noisy)
        for (std::size_t i = 0; i < cases.size(); ++i)
          h_wide = std::max({h_wide, kJointNoisyStepPerSe * se_r[i] / o.target_rebound_error,
                             kJointNoisyStepPerSe * se_w[i] / o.target_frequency_error});
      Eigen::MatrixXd J(r.size(), n_par);
      for (int k = 0; k < n_par; ++k) {
        const int pk = active[static_cast<std::size_t>(k)];
        const double h = noisy ? jointDifferenceStep(h_wide, x.at(pk), scale[pk]) : 1.0;
        // Forward difference; a case that faults there (its residual 1e3 is no slope) -> backward,
        // then half steps; none usable: the parameter is held this iteration (a zero column).
        J.col(k).setZero();
        for (const double d : {1.0, -1.0, 0.5, -0.5}) {
          const JointStep jk = eval(evals, shifted(x, k, d * h));
          if (jk.worst >= 1e300) continue;
          J.col(k) = (raw(jk, cost_unused) - r_raw) / (d * h);  // per unit of scale[k]
          break;
        }
      }
      if (noisy) {  // the mean of the iterations' estimates: the slopes hardly move, the noise averages
        J_sum += J;
        ++j_count;
        J = J_sum / j_count;
      }
      const Eigen::MatrixXd A = J.transpose() * J;
      if (extend) {  // the Jacobian's runs are in the pool now too
        applyPooled(cur, cur_pt);
        res.steps.back() = cur;
        reselectBest();
      }
      if (noisy) r = extend ? shrunkAt(cur) : shrunk(cur);  // the residuals shrunk by the standard errors as they stand now
      const Eigen::VectorXd g = J.transpose() * r;
      bool accepted = false;
      for (int tries = 0; tries < kJointMaxTrials && !accepted; ++tries) {
        Eigen::MatrixXd M = A;
        for (int k = 0; k < n_par; ++k) M(k, k) += lambda * std::max(A(k, k), 1e-9);
        const Eigen::VectorXd step = M.ldlt().solve(-g);
        JointParams trial = x;
        for (int k = 0; k < n_par; ++k) trial = shifted(trial, k, step[k]);
        // Stay within the start's delay window.
        trial.delay_s = std::clamp(trial.delay_s, std::max(0.0, c0.transport_delay_s - o.max_delay_change_s),
                                   c0.transport_delay_s + o.max_delay_change_s);
        JointStep t = eval(++evals, trial);
        double t_cost = 0.0;
        const Eigen::VectorXd rt_raw = raw(t, t_cost);
        t.cost = t_cost;
        Eigen::VectorXd rt_raw_pooled;  // extend_close_trials: the trial's residuals of its pooled means
        // With repeats both costs are noisy: a trial is refused only when its measured cost exceeds
        // the present step's by more than jointTrialAllowance (a trial truly no better is refused at
        // the one-sided level kJointTrialRefuseZ; the standard errors those of the pools now, the
        // trial's runs in them). Without, when it is not lower.
        bool take = false;
        if (t.worst < 1e300 && extend) {
          // extend_close_trials: while the decision is within one standard deviation of the cost
          // difference from its threshold, N more runs at the present point and at the trial, each
          // pooled into its point's means (at most kJointCloseTrialMaxRepeats N runs a case and
          // point); then decided as below on the pooled means and their own standard errors.
          collect(t, trial_pt, false);
          bool cur_grew = false;
          for (;;) {
            applyPooled(cur, cur_pt);
            applyPooled(t, trial_pt);
            double c_cost = 0.0, tt_cost = 0.0;
            const Eigen::VectorXd rc = raw(cur, c_cost), rt = raw(t, tt_cost);
            const std::vector<double> cv(rc.data(), rc.data() + rc.size()), tv(rt.data(), rt.data() + rt.size());
            // Both points at their N runs (nothing pooled yet): the equal-se form, as without the option.
            const bool equal_n = minRuns(cur_pt) == static_cast<std::size_t>(n_rep) &&
                                 minRuns(trial_pt) == static_cast<std::size_t>(n_rep) && maxRuns(cur_pt) == minRuns(cur_pt) &&
                                 maxRuns(trial_pt) == minRuns(trial_pt);
            const double allow = equal_n ? jointTrialAllowance(cv, tv, residualSe()) : jointTrialAllowance(cv, tv, pointSe(cur), pointSe(t));
            const double diff = t.cost - cur.cost;
            const std::size_t cap = static_cast<std::size_t>(kJointCloseTrialMaxRepeats * n_rep);
            if (std::abs(diff - allow) >= allow / kJointTrialRefuseZ || minRuns(cur_pt) >= cap || minRuns(trial_pt) >= cap) {
              take = diff < allow;
              break;
            }
            const JointStep ec = eval(evals, x), et = eval(evals, trial);
            ++res.extended_decisions;
            if (et.worst >= 1e300) break;  // the trial faulted on its extra runs: refused
            if (ec.worst < 1e300) {
              collect(ec, cur_pt, true);
              cur_grew = true;
            }
            collect(et, trial_pt, true);
          }
          if (cur_grew) {  // the present step's record carries every run at it
            applyPooled(cur, cur_pt);
            res.steps.back() = cur;
            if (report) report(cur);
            reselectBest();
          }
          if (take) {
            applyPooled(t, trial_pt);
            cur_pt = trial_pt;
            double unused = 0.0;
            rt_raw_pooled = raw(t, unused);
          }
        } else if (t.worst < 1e300) {  // never a trial where a case faulted
          if (noisy) {
            const std::vector<double> cv(r_raw.data(), r_raw.data() + r_raw.size());
            const std::vector<double> tv(rt_raw.data(), rt_raw.data() + rt_raw.size());
            take = t.cost - cur.cost < jointTrialAllowance(cv, tv, residualSe());
          } else {
            take = t.cost < cur.cost;
          }
        }
        if (take) {
          accepted = true;
          x = trial;
          r_raw = extend ? rt_raw_pooled : rt_raw;
          r = extend ? shrunkAt(t) : noisy ? shrunk(t) : rt_raw;
          cur = t;
          lambda = std::max(lambda / 3.0, noisy ? kJointNoisyLambdaMin : 1e-6);
          res.steps.push_back(cur);
          if (report) report(cur);
          if (extend)
            reselectBest();
          else if (cur.worst < res.best.worst)
            res.best = cur;
        } else {
          ++res.refused_trials;
          lambda *= 4.0;
        }
      }
      if (!accepted) {  // no descent left
        res.stop = JointStop::kNoDescent;
        break;
      }
    }
  } catch (const IdenticalRepeats& e) {
    res.error = e.what;
    res.stop = JointStop::kError;
    return res;
  }
  res.converged = res.best.worst <= 1.0;
  if (res.converged) res.stop = JointStop::kTargetsMet;  // the step written, as converged says
  // Of the step written (the best), not of the last one: the two differ when the search ended on
  // its iteration limit or on no descent after a better step.
  res.noise_limited = noisy && !res.converged && held(res.best);
  return res;
}

std::string jointStopText(const JointCalibrationResult& r) {
  const std::string at = r.iterations == 0 ? "at the start" : "at iteration " + std::to_string(r.iterations);
  switch (r.stop) {
    case JointStop::kTargetsMet:
      return "every case met both targets " + at;
    case JointStop::kNoiseHeld:
      return "each of the present step's remaining errors was below its standard error " + at;
    case JointStop::kNoDescent:
      return "no descent: all " + std::to_string(kJointMaxTrials) + " trial steps from the present step " + at +
             " were refused (none lowered the cost by enough, or a case faulted), the damping raised each time";
    case JointStop::kIterationLimit:
      return "the iteration limit: " + std::to_string(r.iterations) + " iterations made (dockhil calibrate --iterations)";
    case JointStop::kError:
      break;
  }
  return "an error: " + (r.error.empty() ? std::string("unknown") : r.error);
}

std::string jointCalibrationYaml(const JointCalibrationResult& r, const config::RigConfig& cfg,
                                 const std::vector<CalibrationCase>& cases, const std::string& base_config) {
  std::string text = "# The compensation as `dockhil calibrate` left it, jointly over " + std::to_string(cases.size()) +
                     " cases (" + std::to_string(r.steps.size()) + " accepted steps), " +
                     (r.converged ? "targets met" : "targets NOT met") + ":\n" +
                     "# dockhil-calibrate: runs " + std::to_string(r.runs) + ", targets_met " + (r.converged ? "yes" : "no") + "\n" +
                     "# The search stopped: " + jointStopText(r) + ".\n";
  const int n = r.best.cases.empty() ? 1 : r.best.cases.front().repeats;
  if (n > 1) {
    text += common::formatText("# Each case's evaluation the mean of %d runs (new sensor noise each), +- its standard error%s.\n", n,
                  r.noise_limited ? "; every remaining error of the step written below its standard error" : "");
    text += "# The step written: the accepted one whose worst mean error was lowest, chosen on noisy means\n"
            "# (its figures read better than a fresh set of runs at it would; dockhil validate --repeat checks them).\n";
  }
  for (std::size_t i = 0; i < cases.size() && i < r.best.cases.size(); ++i) {
    const auto& s = r.best.cases[i];
    if (n > 1)
      text += common::formatText("#   %s: R %.6f +- %.6f, e_r %.4f %%, e_f %.4f +- %.4f %%%s\n", cases[i].name.c_str(),
                    s.rebound, s.rebound_se, 100 * s.rebound_error, 100 * s.frequency_error, 100 * s.wnc_over_wn_se,
                    s.pooled_runs > n ? (" (the mean of " + std::to_string(s.pooled_runs) + " runs at the step)").c_str() : "");
    else
      text += common::formatText("#   %s: R %.6f, e_r %.4f %%, e_f %.4f %%\n", cases[i].name.c_str(), s.rebound,
                    100 * s.rebound_error, 100 * s.frequency_error);
  }
  text += common::formatText(
                "# Started from %s: transport delay %.4f ms, S(s) %.4f Hz, zeta %.4f.\n"
                "include: %s\n"
                "compensation:\n"
                "  transport_delay_s: %.7f\n"
                "  kp: %.6f\n"
                "  platform:\n"
                "    natural_frequency_hz: %.6f\n"
                "    damping_ratio: %.6f\n"
                "    delay_s: %.7f\n",
                cfg.file.c_str(), cfg.compensation.transport_delay_s * 1e3, cfg.compensation.platform.natural_frequency_hz,
                cfg.compensation.platform.damping_ratio, base_config.c_str(), r.best.transport_delay_s, r.best.kp,
                r.best.platform_frequency_hz, r.best.platform_damping_ratio, cfg.compensation.platform.delay_s);
  if (r.tuned_transition) text += common::formatText("  lost_motion:\n    transition_s: %.17g\n", r.best.lost_motion_transition);
  return text;
}

}  // namespace dockhil::validation
