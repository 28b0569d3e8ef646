#include "dockhil/ident/identify.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <optional>
#include <vector>

#include "common/text_format.h"
#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_runner.h"
#include "dockhil/model/lost_motion.h"
#include "dockhil/sim/plant_rig.h"

namespace dockhil::ident {
namespace {

/// Records the targets sent and the lengths reported, from the first running tick on.
class Recorder final : public exec::TelemetrySink {
 public:
  explicit Recorder(std::size_t capacity) {
    for (auto& v : u_) v.reserve(capacity);
    for (auto& v : y_) v.reserve(capacity);
    running_.reserve(capacity);
  }
  void onTick(const telemetry::TelemetrySample& r) noexcept override {
    const bool running = telemetry::textView(r.state.name) == "running";
    if (!started_ && !running) return;
    started_ = true;
    if (running_.size() == running_.capacity()) return;  // never reallocate in the loop
    running_.push_back(running);
    for (std::size_t i = 0; i < 6; ++i) {
      u_[i].push_back(r.platform.leg_target_m[i]);
      y_[i].push_back(r.platform.leg_actual_m[i]);
    }
  }
  void onEvent(const telemetry::TelemetryEvent& /*e*/) noexcept override {}
  std::array<std::vector<double>, 6> u_, y_;
  std::vector<bool> running_;
  bool started_ = false;
};

/// Progress for the caller: the fraction of the excitation done.
class Progress final : public exec::TickObserver {
 public:
  Progress(std::atomic<double>* out, double duration) : out_(out), duration_(duration) {}
  void afterTick(const exec::Executive& ex) noexcept override {
    if (out_ == nullptr) return;
    const auto& s = ex.summary();
    if (ex.state() == exec::State::kRunning && s.run_started_s >= 0.0) {
      out_->store(std::clamp((ex.time() - s.run_started_s) / duration_, 0.0, 1.0), std::memory_order_relaxed);
    } else if (ex.state() == exec::State::kStopping || ex.state() == exec::State::kDone) {
      if (s.run_started_s >= 0.0) out_->store(1.0, std::memory_order_relaxed);
    }
  }

 private:
  std::atomic<double>* out_;
  double duration_;
};

config::RigConfig sessionConfig(const config::RigConfig& cfg, double duration_s) {
  config::RigConfig c = config::unattendedSession(cfg, duration_s);
  c.executive.telemetry.log_file.clear();
  return c;
}

/// The legs' start: what the executive holds before a run (the scenario's start pose).
model::LegVector startLegs(const config::RigConfig& cfg, const model::StewartKinematics& kin) {
  return kin.inverse(config::scenarioStartPose(cfg, kin));
}

/// The spec with a whole number of loop periods per multisine period.
ExcitationSpec sessionSpec(const config::RigConfig& cfg, const IdentifyOptions& options) {
  ExcitationSpec spec = options.excitation;
  spec.period_s = static_cast<double>(std::lround(spec.period_s / cfg.period_s)) * cfg.period_s;
  return spec;
}

/// The reversal test on the multisine's legs.
ReversalSpec reversalSpec(const IdentifyOptions& options) {
  ReversalSpec r = options.reversal;
  r.legs = options.excitation.legs;
  return r;
}

/// The S(s) delay from the reversal test: the multisine's fit sees Coulomb friction and play as
/// extra lag and damping (their describing function at its amplitude), the steady ramps separate
/// them out (d) and leave the linear lag L. A second-order S(s) with ZOH lags a ramp by
/// tau + 2 zeta / wn + T / 2 (plus 2 zeta_r / wr for a mode): per leg the delay that makes this
/// equal to L, keeping the multisine's wn and zeta (the shape), then the mean with the mode's lag
/// added as before. The multisine's own delay stays in res.delay_multisine_s.
void lagMatchedDelay(IdentifyResult& res, const std::array<bool, 6>& legs) {
  res.delay_multisine_s = res.delay_s;
  double sum = 0.0, var = 0.0, dmin = 1e300, dmax = -1e300;
  int n = 0;
  std::array<double, 6> d{};
  for (std::size_t leg = 0; leg < 6; ++leg) {
    if (!legs[leg]) continue;
    const LegFit& f = res.fit[leg];
    const LostMotionFit& m = res.lost_motion[leg];
    const double wn = 2.0 * M_PI * f.wn_hz, mode = f.order == 4 ? 2.0 * f.zeta_r / (2.0 * M_PI * f.wr_hz) : 0.0;
    d[leg] = m.lag_s - 2.0 * f.zeta / wn - 0.5 * res.period_s;  // tau + mode lag
    const double ci2 = m.lag_ci_s * m.lag_ci_s + std::pow(2.0 / wn * f.zeta_ci, 2) +
                       std::pow(2.0 * f.zeta / (wn * f.wn_hz) * f.wn_ci, 2);
    res.lost_motion[leg].lag_matched_delay_s = d[leg] - mode;
    sum += d[leg];
    var += ci2;
    dmin = std::min(dmin, d[leg]);
    dmax = std::max(dmax, d[leg]);
    ++n;
  }
  res.delay_s = sum / n;
  double spread2 = 0.0;
  for (std::size_t leg = 0; leg < 6; ++leg)
    if (legs[leg]) spread2 += std::pow(d[leg] - res.delay_s, 2);
  const double sem = n > 1 ? 1.96 / std::sqrt(double(n) * (n - 1)) : 0.0;
  res.delay_ci = std::sqrt(var / (double(n) * n) + sem * sem * spread2);
  res.delay_spread = dmax - dmin;
  res.delay_lag_matched = true;
}

}  // namespace

ExcitationCheck checkIdentification(const config::RigConfig& cfg, const model::StewartKinematics& kin,
                                    const IdentifyOptions& options) {
  const model::LegVector start = startLegs(cfg, kin);
  const Multisine x(sessionSpec(cfg, options), start);
  if (!options.lost_motion) return checkExcitation(x, cfg, kin, options.margin);
  const Reversal rv(reversalSpec(options), start, &x);
  return checkExcitation(rv, start, cfg, kin, options.margin);
}

IdentifyResult runIdentification(const config::RigConfig& cfg, const model::StewartKinematics& kin, rig::RigInterface& rig,
                                 const IdentifyOptions& options) {
  IdentifyResult res;
  res.period_s = cfg.period_s;
  const model::LegVector start = startLegs(cfg, kin);
  const ExcitationSpec spec = sessionSpec(cfg, options);
  const double T = cfg.period_s;
  const auto spp = static_cast<int>(std::lround(spec.period_s / T));
  Multisine x(spec, start);
  std::optional<Reversal> rv;
  if (options.lost_motion) rv.emplace(reversalSpec(options), start, &x);
  const exec::LegTrajectory& traj = rv ? static_cast<const exec::LegTrajectory&>(*rv) : x;
  res.check = checkExcitation(traj, start, cfg, kin, options.margin);
  for (std::size_t i = 0; i < 6; ++i) res.excited[i] = spec.legs[i];
  if (!res.check.ok) {
    res.refused = true;
    res.error = "excitation refused before the session: " + res.check.why;
    return res;
  }
  const config::RigConfig c = sessionConfig(cfg, traj.duration());
  const auto ticks = static_cast<std::size_t>(std::ceil(traj.duration() / T)) + 64;
  Recorder rec(ticks);
  exec::ExecutiveOptions eo;
  eo.skip_homing_at_start = true;
  eo.energy_stop = false;
  eo.trajectory = &traj;
  exec::Executive ex(c, kin, rig, &rec, eo);
  exec::SystemClock clock;
  Progress progress(options.progress, traj.duration());
  exec::RunnerOptions ro;
  ro.observer = &progress;
  ro.exit_on_fault = true;
  ro.fault_hold_s = 0.0;
  ro.max_time_s = c.validation.tare_s + traj.duration() + 120.0;
  exec::LoopRunner runner(ex, rig, clock, ro);
  const exec::RunEnd end = runner.run();
  res.final_state = exec::toString(ex.state());
  if (end != exec::RunEnd::kDone || ex.state() == exec::State::kFault) {
    res.rig_fault = true;
    res.error = ex.state() == exec::State::kFault ? std::string(ex.fault().text)
                                                  : std::string("the session did not end in done (") + exec::toString(end) + ")";
    if (end == exec::RunEnd::kClockLost && ex.fault().text[0] == '\0') res.error = rig.why();
    return res;
  }
  // Sample n of the run: the target sent at tick n, the length the drive reported at the next
  // tick (sampled at the SYNC that latched the target: rig::RigInput::leg_actual_m).
  const auto first = static_cast<std::size_t>(spp);  // the transient period is dropped
  const std::size_t need = first + static_cast<std::size_t>(spp) * static_cast<std::size_t>(spec.periods) + 1;
  if (rec.running_.size() < need) {
    res.error = "the run recorded " + std::to_string(rec.running_.size()) + " ticks, fewer than the " +
                std::to_string(need) + " the excitation needs";
    return res;
  }
  // The force noise at rest: the executive's own tare samples (every fresh sample of the stream
  // restarted at connect, as the bias is taken from), RunSummary::tare_force_noise_N.
  res.force_noise_samples = ex.summary().tare_samples;
  res.force_noise_N = ex.summary().tare_force_noise_N;
  res.estimator_configured_hz = cfg.compensation.estimator_bandwidth_hz;
  const bool configured = cfg.compensation.estimator_bandwidth_hz > 0.0;  // kept as it is (an include or --set)
  switch (options.estimator) {
    case EstimatorChoice::kOn: res.estimator = !configured; break;
    case EstimatorChoice::kOff: res.estimator = false; break;
    case EstimatorChoice::kAuto:
      res.estimator = res.force_noise_samples >= kEstimatorMinSamples && res.force_noise_N > kEstimatorNoiseThresholdN &&
                      !configured;
      break;
  }
  // The estimator's bandwidth must lie below a fifth of the loop rate (the loader's range for
  // compensation.estimator_bandwidth_hz): a file that would not load is not written.
  if (res.estimator && !(kEstimatorBandwidthHz < 0.2 * cfg.rate_hz)) {
    res.estimator = false;
    res.estimator_refused = true;
  }
  const auto& prior = cfg.compensation.platform;  // the compensator's current S(s): a start, never the plant's
  int n_fit = 0, n_res = 0;
  double swn = 0, sz = 0, sd = 0, sr = 0, cwn = 0, cz = 0, cdl = 0;
  double wmin = 1e300, wmax = -1e300, zmin = 1e300, zmax = -1e300, dmin = 1e300, dmax = -1e300;
  for (std::size_t leg = 0; leg < 6; ++leg) {
    if (!spec.legs[leg]) continue;
    std::vector<double> u, y;
    for (std::size_t k = first; k + 1 < need; ++k) {
      u.push_back(rec.u_[leg][k] - start[static_cast<int>(leg)]);
      y.push_back(rec.y_[leg][k + 1] - start[static_cast<int>(leg)]);
    }
    res.frf[leg] = estimateFrf(u, y, T, spp, spec.periods, x.frequencies());
    res.fit[leg] = fitLegResponse(res.frf[leg], T, prior.natural_frequency_hz, prior.damping_ratio, prior.delay_s,
                                  options.max_order);
    const LegFit& f = res.fit[leg];
    if (!f.ok) {
      res.error = "leg " + std::to_string(leg + 1) + ": " + f.error;
      return res;
    }
    ++n_fit;
    swn += f.wn_hz;
    sz += f.zeta;
    // S(s) is second order: a structural mode well above the band acts on the contact's
    // frequencies as its low-frequency phase, -2 zeta_r w / wr, i.e. a delay of 2 zeta_r / wr.
    const double mode_delay = f.order == 4 ? 2.0 * f.zeta_r / (2.0 * M_PI * f.wr_hz) : 0.0;
    sd += f.delay_s + mode_delay;
    cwn += f.wn_ci * f.wn_ci;
    cz += f.zeta_ci * f.zeta_ci;
    cdl += f.delay_ci * f.delay_ci;
    wmin = std::min(wmin, f.wn_hz);
    wmax = std::max(wmax, f.wn_hz);
    zmin = std::min(zmin, f.zeta);
    zmax = std::max(zmax, f.zeta);
    dmin = std::min(dmin, f.delay_s + mode_delay);
    dmax = std::max(dmax, f.delay_s + mode_delay);
    if (f.order == 4) {
      ++n_res;
      sr += f.wr_hz;
    }
  }
  const double n = n_fit;
  res.wn_hz = swn / n;
  res.zeta = sz / n;
  res.delay_s = sd / n;
  res.wn_spread = wmax - wmin;
  res.zeta_spread = zmax - zmin;
  res.delay_spread = dmax - dmin;
  // Interval of the mean: the fits' own (averaged) and the legs' spread as a sample of the rig.
  double vwn = 0, vz = 0, vd = 0;
  for (std::size_t leg = 0; leg < 6; ++leg) {
    if (!spec.legs[leg]) continue;
    vwn += std::pow(res.fit[leg].wn_hz - res.wn_hz, 2);
    vz += std::pow(res.fit[leg].zeta - res.zeta, 2);
    const LegFit& f = res.fit[leg];
    vd += std::pow(f.delay_s + (f.order == 4 ? 2.0 * f.zeta_r / (2.0 * M_PI * f.wr_hz) : 0.0) - res.delay_s, 2);
  }
  const double sem = n > 1 ? 1.96 / std::sqrt(n * (n - 1)) : 0.0;
  res.wn_ci = std::sqrt(cwn / (n * n) + std::pow(sem, 2) * vwn);
  res.zeta_ci = std::sqrt(cz / (n * n) + std::pow(sem, 2) * vz);
  res.delay_ci = std::sqrt(cdl / (n * n) + std::pow(sem, 2) * vd);
  res.order = 2 * n_res > n_fit ? 4 : 2;
  res.resonance_hz = n_res > 0 ? sr / n_res : 0.0;
  if (rv) {
    const std::vector<CruiseWindow> windows = rv->windows(T);
    for (std::size_t leg = 0; leg < 6; ++leg) {
      if (!spec.legs[leg]) continue;
      LostMotionFit& f = res.lost_motion[leg];
      f = fitLostMotion(rec.u_[leg], rec.y_[leg], windows, rv->pattern(static_cast<int>(leg)));
      if (!f.ok) {
        res.error = "leg " + std::to_string(leg + 1) + ", reversal test: " + f.error;
        return res;
      }
      // The encoder's resolution as the record shows it: the smallest step of the reported length.
      double quantum = 1e300;
      for (std::size_t k = 1; k < rec.y_[leg].size(); ++k) {
        const double dy = std::abs(rec.y_[leg][k] - rec.y_[leg][k - 1]);
        if (dy > 1e-12) quantum = std::min(quantum, dy);
      }
      // Only a lost motion the data shows: one whose interval includes 0 or that is below the
      // encoder's resolution (a leg without friction or play: the quantisation's bias) gives none.
      res.lost_motion_half_width_m[leg] =
          f.half_width_m - f.half_width_ci_m > 0.0 && f.half_width_m > quantum ? f.half_width_m : 0.0;
      // What compensation.lost_motion can take (its loader's bound): never write a file it refuses.
      if (res.lost_motion_half_width_m[leg] > model::kMaxLostMotionHalfWidth_m) {
        char msg[300];
        std::snprintf(msg, sizeof msg,
                      "leg %zu, reversal test: lost motion d = %.4g m (+- %.2g) beyond compensation.lost_motion."
                      "half_width_m's bound %.4g m: not a friction and play the stage compensates (check the leg "
                      "and its record); nothing written",
                      leg + 1, f.half_width_m, f.half_width_ci_m, model::kMaxLostMotionHalfWidth_m);
        res.error = msg;
        return res;
      }
    }
    res.lost_motion_measured = true;
    lagMatchedDelay(res, spec.legs);
  }
  res.ok = true;
  return res;
}

IdentifyResult runIdentification(const config::RigConfig& cfg, const model::StewartKinematics& kin,
                                 const IdentifyOptions& options) {
  sim::PlantRigParams p;
  p.plant = cfg.plant;
  p.period_s = cfg.period_s;
  p.stale_after_periods = cfg.can.present ? cfg.can.sensor.stale_after_periods : io::FtProtocolConfig{}.stale_after_periods;
  sim::PlantRig rig(p, kin, config::scenarioStartPose(cfg, kin));
  rig.configure();
  return runIdentification(cfg, kin, rig, options);
}

std::string compensationYaml(const IdentifyResult& r, const std::string& base_config) {
  char buf[2048];
  const std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
  std::string legs;
  for (std::size_t i = 0; i < 6; ++i) {
    if (!r.excited[i]) continue;
    const LegFit& f = r.fit[i];
    char line[256];
    std::snprintf(line, sizeof line, "#   leg %zu: wn %.4f Hz, zeta %.4f, delay %.3f ms, gain %.4f%s (nrmse %.4f)\n", i + 1,
                  f.wn_hz, f.zeta, f.delay_s * 1e3, f.gain, f.order == 4 ? ", resonance" : "", f.nrmse);
    legs += line;
    if (f.order == 4) {
      std::snprintf(line, sizeof line, "#          resonance %.2f Hz, zeta_r %.4f\n", f.wr_hz, f.zeta_r);
      legs += line;
    }
  }
  std::snprintf(buf, sizeof buf,
                "# The platform's response S(s) as `dockhil identify` measured it (%s), the mean of the\n"
                "# legs' fits with 95 %% half-widths (a leg's structural mode adds its low-frequency lag\n"
                "# 2 zeta_r / wr to the delay). Use: dockhil validate --config THIS_FILE\n"
                "#   wn %.4f +- %.4f Hz, zeta %.4f +- %.4f, delay %.3f +- %.3f ms\n"
                "#   spread over the legs: wn %.4f Hz, zeta %.4f, delay %.3f ms%s\n",
                date, r.wn_hz, r.wn_ci, r.zeta, r.zeta_ci, r.delay_s * 1e3, r.delay_ci * 1e3, r.wn_spread,
                r.zeta_spread, r.delay_spread * 1e3,
                r.order == 4 ? "\n#   a structural resonance above the band (not part of S(s)); see the legs" : "");
  std::string out = buf;
  out += legs;
  out += common::formatText(
                "include: %s\n"
                "compensation:\n"
                "  platform:\n"
                "    natural_frequency_hz: %.6f\n"
                "    damping_ratio: %.6f\n"
                "    delay_s: %.7f\n",
                base_config.c_str(), r.wn_hz, r.zeta, r.delay_s);
  if (r.estimator) {
    std::snprintf(buf, sizeof buf,
                  "  estimator_bandwidth_hz: %.6g\n"
                  "  target_frequency_hz: %.6g\n",
                  kEstimatorBandwidthHz, kEstimatorTargetFrequencyHz);
    out += buf;
  }
  if (r.force_noise_samples >= 2) {
    // Machine-readable: `dockhil calibrate` repeats each iteration's run when it is noisy.
    std::snprintf(buf, sizeof buf, "  measured_force_noise_N: %.6g\n", r.force_noise_N);
    out += buf;
  }
  if (r.lost_motion_measured) {
    std::string comment = "  # lost motion (reversal test): per leg d +- 95 %, linear lag L +- 95 %\n";
    std::string list;
    for (std::size_t i = 0; i < 6; ++i) {
      const LostMotionFit& f = r.lost_motion[i];
      char line[256];
      if (r.excited[i]) {
        std::snprintf(line, sizeof line, "  #   leg %zu: d %.3f +- %.3f um, L %.3f +- %.3f ms (%d segments, rms %.3f um)\n", i + 1,
                      f.half_width_m * 1e6, f.half_width_ci_m * 1e6, f.lag_s * 1e3, f.lag_ci_s * 1e3, f.segments,
                      f.residual_rms_m * 1e6);
        comment += line;
      }
      std::snprintf(line, sizeof line, "%s%.4e", i == 0 ? "" : ", ", r.lost_motion_half_width_m[i]);
      list += line;
    }
    out += "  lost_motion:\n" + comment + "    half_width_m: [" + list + "]\n";
    if (r.delay_lag_matched) {
      std::snprintf(buf, sizeof buf,
                    "# delay_s above: matched to the reversal test's steady lag (the multisine's fit alone: %.3f ms,\n"
                    "# which takes the friction's lag for the platform's)\n",
                    r.delay_multisine_s * 1e3);
      out += buf;
    }
  }
  // Column-0 comments: identify's --set overlay keeps only those.
  if (r.force_noise_samples >= 2) {
    std::snprintf(buf, sizeof buf, "# F/T force noise at rest (the tare, %d samples): %.4g N (1 sigma, rms of the axes)%s\n",
                  r.force_noise_samples, r.force_noise_N,
                  r.estimator ? ": estimator_bandwidth_hz and target_frequency_hz above are the predictor's noise\n"
                                "# shaping for a noisy sensor (docs/identification.md, \"Sensor noise\")"
                  : r.estimator_configured_hz > 0.0 ? "; the configuration's estimator kept"
                                                    : "");
    out += buf;
  }
  return out;
}

nlohmann::json toJson(const IdentifyResult& r) {
  nlohmann::json legs = nlohmann::json::array();
  for (std::size_t i = 0; i < 6; ++i) {
    if (!r.excited[i] || !r.fit[i].ok) continue;
    const LegFit& f = r.fit[i];
    const Frf& m = r.frf[i];
    std::vector<double> re, im, sig, fre, fim;
    for (std::size_t k = 0; k < m.f_hz.size(); ++k) {
      re.push_back(m.g[k].real());
      im.push_back(m.g[k].imag());
      sig.push_back(m.sigma[k]);
    }
    std::vector<double> ff;
    for (double f_hz = m.f_hz.front(); f_hz <= m.f_hz.back() * 1.0001; f_hz *= 1.02) {
      ff.push_back(f_hz);
      const auto h = modelResponse(f, f_hz, r.period_s);
      fre.push_back(h.real());
      fim.push_back(h.imag());
    }
    legs.push_back({{"leg", i + 1},
                    {"f_hz", m.f_hz},
                    {"re", re},
                    {"im", im},
                    {"sigma", sig},
                    {"fit_f_hz", ff},
                    {"fit_re", fre},
                    {"fit_im", fim},
                    {"order", f.order},
                    {"wn_hz", f.wn_hz},
                    {"wn_ci", f.wn_ci},
                    {"zeta", f.zeta},
                    {"zeta_ci", f.zeta_ci},
                    {"delay_s", f.delay_s},
                    {"delay_ci", f.delay_ci},
                    {"gain", f.gain},
                    {"wr_hz", f.wr_hz},
                    {"zeta_r", f.zeta_r},
                    {"nrmse", f.nrmse},
                    {"chi2_reduced", f.chi2_reduced}});
  }
  nlohmann::json lm = nlohmann::json::array();
  for (std::size_t i = 0; i < 6; ++i) {
    if (!r.lost_motion_measured || !r.excited[i]) continue;
    const LostMotionFit& f = r.lost_motion[i];
    lm.push_back({{"leg", i + 1},
                  {"half_width_m", f.half_width_m},
                  {"half_width_ci_m", f.half_width_ci_m},
                  {"lag_s", f.lag_s},
                  {"lag_ci_s", f.lag_ci_s},
                  {"segments", f.segments},
                  {"residual_rms_m", f.residual_rms_m},
                  {"compensation_half_width_m", r.lost_motion_half_width_m[i]},
                  {"lag_matched_delay_s", f.lag_matched_delay_s}});
  }
  return {{"ok", r.ok},
          {"error", r.error},
          {"lost_motion", lm},
          {"delay_multisine_s", r.delay_lag_matched ? r.delay_multisine_s : r.delay_s},
          {"period_s", r.period_s},
          {"wn_hz", r.wn_hz},
          {"wn_ci", r.wn_ci},
          {"zeta", r.zeta},
          {"zeta_ci", r.zeta_ci},
          {"delay_s", r.delay_s},
          {"delay_ci", r.delay_ci},
          {"order", r.order},
          {"resonance_hz", r.resonance_hz},
          {"force_noise_N", r.force_noise_N},
          {"force_noise_samples", r.force_noise_samples},
          {"estimator", r.estimator},
          {"estimator_refused", r.estimator_refused},
          {"excitation",
           {{"peak_offset_m", r.check.peak_offset_m},
            {"peak_velocity_mps", r.check.peak_velocity_mps},
            {"peak_accel_mps2", r.check.peak_accel_mps2},
            {"peak_jerk_mps3", r.check.peak_jerk_mps3},
            {"min_gap_m", r.check.min_gap_m}}},
          {"legs", legs}};
}

}  // namespace dockhil::ident
