#include "identify_cmd.h"

#include <algorithm>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "app_common.h"
#include "dockhil/validation/analysis.h"
#include "overlay_yaml.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/ident/identify.h"

namespace dockhil::app {
namespace {

constexpr int kExitOk = 0, kExitFit = 1, kExitUsage = 2, kExitRigFault = 4;

struct IdentifyCli {
  std::string config;
  std::vector<std::string> overrides;
  bool can = false;
  double connect_timeout_s = 10.0;
  std::string out = "identified.yaml";
  std::string json;
  std::string plot;
  bool quiet = false;
  bool amplitude_contact = false;  ///< --amplitude contact: the collision's own leg amplitude
  ident::IdentifyOptions opt;
};

double number(const std::string& flag, const std::string& text, double lo, double hi) {
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(x) || x < lo || x > hi)
    throw UsageError(flag + " needs a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], not '" + text + "'");
  return x;
}

IdentifyCli parse(int argc, char** argv) {
  IdentifyCli o;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) { return flagValue(i, argc, argv, flag); };
    if (rigFlag(a, i, argc, argv, o.config, o.overrides)) continue;
    auto& x = o.opt.excitation;
    if (a == "--backend") {
      const std::string b = value("--backend");
      if (b != "inprocess" && b != "can") throw UsageError("--backend must be inprocess or can, not '" + b + "'");
      o.can = b == "can";
    } else if (a == "--connect-timeout") {
      o.connect_timeout_s = parseSeconds("--connect-timeout", value("--connect-timeout"));
    } else if (a == "--out") {
      o.out = value("--out");
    } else if (a == "--json") {
      o.json = value("--json");
    } else if (a == "--plot") {
      o.plot = value("--plot");
    } else if (a == "--amplitude") {
      const std::string v = value("--amplitude");
      o.amplitude_contact = v == "contact";
      if (!o.amplitude_contact) {
        try {
          x.amplitude_m = number("--amplitude", v, 1e-6, 0.05);
        } catch (const UsageError&) {
          throw UsageError("--amplitude needs a leg excursion in m from 0.000001 to 0.05, or 'contact' (the "
                           "collision's own amplitude), not '" + v + "'");
        }
      }
    } else if (a == "--fmin") {
      x.f_min_hz = number("--fmin", value("--fmin"), 0.01, 500.0);
    } else if (a == "--fmax") {
      x.f_max_hz = number("--fmax", value("--fmax"), 0.1, 500.0);
    } else if (a == "--period") {
      x.period_s = number("--period", value("--period"), 0.1, 100.0);
    } else if (a == "--periods") {
      x.periods = static_cast<int>(number("--periods", value("--periods"), 2, 1000));
    } else if (a == "--lines") {
      x.lines = static_cast<int>(number("--lines", value("--lines"), 4, 1000));
    } else if (a == "--margin") {
      o.opt.margin = number("--margin", value("--margin"), 0.05, 1.0);
    } else if (a == "--order") {
      const std::string v = value("--order");
      if (v != "2" && v != "auto") throw UsageError("--order must be 2 or auto, not '" + v + "'");
      o.opt.max_order = v == "2" ? 2 : 4;
    } else if (a == "--legs") {
      const std::string v = value("--legs");
      x.legs.fill(false);
      for (char c : v) {
        if (c == ',') continue;
        if (c < '1' || c > '6') throw UsageError("--legs takes leg numbers 1..6 separated by commas, not '" + v + "'");
        x.legs[static_cast<std::size_t>(c - '1')] = true;
      }
    } else if (a == "--no-lost-motion") {
      o.opt.lost_motion = false;
    } else if (a == "--reversal-amplitude") {
      o.opt.reversal.amplitude_m = number("--reversal-amplitude", value("--reversal-amplitude"), 1e-5, 0.01);
    } else if (a == "--reversal-speeds") {
      const std::string v = value("--reversal-speeds");
      o.opt.reversal.speeds_mps.clear();
      std::size_t pos = 0;
      while (pos <= v.size()) {
        const std::size_t comma = std::min(v.find(',', pos), v.size());
        o.opt.reversal.speeds_mps.push_back(number("--reversal-speeds", v.substr(pos, comma - pos), 1e-5, 0.1));
        pos = comma + 1;
      }
      if (o.opt.reversal.speeds_mps.size() < 2)
        throw UsageError("--reversal-speeds needs two speeds or more, comma separated (m/s), not '" + v + "'");
    } else if (a == "--estimator") {
      const std::string v = value("--estimator");
      if (v == "auto") o.opt.estimator = ident::EstimatorChoice::kAuto;
      else if (v == "on") o.opt.estimator = ident::EstimatorChoice::kOn;
      else if (v == "off") o.opt.estimator = ident::EstimatorChoice::kOff;
      else throw UsageError("--estimator must be auto, on or off, not '" + v + "'");
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (a == "-h" || a == "--help") {
      std::fputs(identifyUsage(), stdout);
      std::exit(kExitOk);
    } else {
      throw UsageError("unknown option '" + a + "' for identify");
    }
  }
  if (o.opt.excitation.f_max_hz <= o.opt.excitation.f_min_hz) throw UsageError("--fmax must be above --fmin");
  return o;
}

void printResult(const ident::IdentifyResult& r) {
  std::printf("  excitation: peak %.3f mm, %.4f m/s (limit %.4g), %.3f m/s^2 (limit %.4g), %.1f m/s^3 (limit %.4g), "
              "gap >= %.2f mm\n",
              r.check.peak_offset_m * 1e3, r.check.peak_velocity_mps, r.check.velocity_limit_mps, r.check.peak_accel_mps2,
              r.check.accel_limit_mps2, r.check.peak_jerk_mps3, r.check.jerk_limit_mps3, r.check.min_gap_m * 1e3);
  std::printf("  %-4s %12s %10s %11s %8s %6s %10s %8s %9s\n", "leg", "wn Hz", "+-", "zeta", "+-", "delay", "ms +-",
              "nrmse", "order");
  for (std::size_t i = 0; i < 6; ++i) {
    if (!r.excited[i]) continue;
    const auto& f = r.fit[i];
    std::printf("  %-4zu %12.4f %10.4f %11.4f %8.4f %6.3f %10.3f %8.4f %4d", i + 1, f.wn_hz, f.wn_ci, f.zeta, f.zeta_ci,
                f.delay_s * 1e3, f.delay_ci * 1e3, f.nrmse, f.order);
    if (f.order == 4) std::printf("  (mode %.2f Hz, zeta_r %.3f)", f.wr_hz, f.zeta_r);
    std::printf("\n");
  }
  std::printf("  S(s) for the compensation: wn %.4f +- %.4f Hz, zeta %.4f +- %.4f, delay %.3f +- %.3f ms%s\n", r.wn_hz,
              r.wn_ci, r.zeta, r.zeta_ci, r.delay_s * 1e3, r.delay_ci * 1e3,
              r.order == 4 ? " (plus a structural mode, left out of S(s))" : "");
  if (r.force_noise_samples >= 2)
    std::printf("  F/T force noise at rest (tare, %d samples): %.4g N (1 sigma)%s\n", r.force_noise_samples,
                r.force_noise_N,
                r.estimator ? ": the predictor's estimator on (estimator_bandwidth_hz 30, target_frequency_hz 40)"
                : r.estimator_refused
                    ? ": the predictor's estimator called for, but not written: its 30 Hz needs a loop rate above 150 Hz"
                : r.estimator_configured_hz > 0.0 ? ": the configuration's estimator kept"
                : r.force_noise_samples < ident::kEstimatorMinSamples ? " (too few samples to decide on the estimator)"
                                                                      : "");
  else
    std::printf("  F/T force noise at rest: not measured (no tare samples)\n");
  if (!r.lost_motion_measured) return;
  if (r.delay_lag_matched)
    std::printf("  delay matched to the reversal test's steady lag L: %.3f +- %.3f ms (the multisine's fit alone: %.3f ms)\n",
                r.delay_s * 1e3, r.delay_ci * 1e3, r.delay_multisine_s * 1e3);
  std::printf("  reversal test (lost motion d, linear lag L, 95 %% intervals):\n");
  std::printf("  %-4s %10s %8s %10s %8s %9s %10s %9s\n", "leg", "d um", "+-", "L ms", "+-", "segments", "rms um", "delay ms");
  for (std::size_t i = 0; i < 6; ++i) {
    if (!r.excited[i]) continue;
    const auto& f = r.lost_motion[i];
    std::printf("  %-4zu %10.3f %8.3f %10.3f %8.3f %9d %10.3f %9.3f%s\n", i + 1, f.half_width_m * 1e6, f.half_width_ci_m * 1e6,
                f.lag_s * 1e3, f.lag_ci_s * 1e3, f.segments, f.residual_rms_m * 1e6, f.lag_matched_delay_s * 1e3,
                r.lost_motion_half_width_m[i] > 0.0 ? "" : "  (not significant: 0 for the compensation)");
  }
}

}  // namespace

const char* identifyUsage() {
  return "identify options (dockhil identify: the platform's leg response S(s), through the executive):\n"
         "  --config FILE, --set KEY=VALUE   The rig, as for validate.\n"
         "  --backend inprocess|can          In process (default) or over CAN (dockhil-vrig or the rig).\n"
         "  --connect-timeout S              can backend: seconds to wait for the rig (default 10).\n"
         "  --out FILE        The identified compensation block, a config that includes --config\n"
         "                    (default identified.yaml); use it with validate --config FILE.\n"
         "  --json FILE       Measured and fitted responses, per leg.\n"
         "  --plot FILE.png   Bode plot, measured vs fitted (tools/plot_bode.py, matplotlib).\n"
         "  --amplitude M     Peak leg excursion of the multisine (default 0.001 m). 'contact': the\n"
         "                    excursion of the scenario's collision, |v_approach| / wn (wn the\n"
         "                    analytic contact frequency): friction and backlash are nonlinear, and\n"
         "                    the fitted S(s) is then the one the contact motion sees.\n"
         "  --fmin HZ --fmax HZ --lines N --period S --periods N   The multisine (0.5, 70, 40, 2, 5).\n"
         "  --legs 1,2,...    Legs excited (default all six).\n"
         "  --margin X        Fraction of each drive limit the excitation may use (default 0.8).\n"
         "  --order 2|auto    Fit second order plus delay only, or add a resonance where the data\n"
         "                    asks for it (default auto).\n"
         "  --no-lost-motion  Skip the reversal test after the multisine (no compensation.lost_motion).\n"
         "  --reversal-amplitude M   Excursion each side of the start (default 0.0005 m).\n"
         "  --reversal-speeds V1,V2[,...]   Its constant speeds, m/s (default 0.001,0.003): the\n"
         "                    lost motion d per leg from the steady lag at two speeds or more.\n"
         "  --estimator auto|on|off   The predictor's noise shaping in the file written:\n"
         "                    compensation.estimator_bandwidth_hz 30 with target_frequency_hz 40.\n"
         "                    auto (default): when the F/T force noise measured at rest during the\n"
         "                    tare exceeds 0.05 N (1 sigma) and the configuration has no estimator;\n"
         "                    off writes none (one already configured stays).\n"
         "  --quiet           No progress bar.\n"
         "The excitation is checked against the stroke, workspace, contact gap and the leg velocity,\n"
         "acceleration and jerk limits before the session; one that would leave them is refused (exit 2).\n";
}

int runIdentifyCommand(int argc, char** argv) {
  IdentifyCli o = parse(argc, argv);
  LoadedRig loaded = loadRig(o.config, o.overrides);
  const config::RigConfig& cfg = loaded.cfg;
  printStartupNotes("dockhil identify", cfg, loaded.geometry, !o.can);
  if (o.amplitude_contact) {
    // The experiment's own figures (the spacecraft masses, the spring device's nominal stiffness,
    // the approach speed), not the platform's: the relative displacement amplitude of the bounce.
    const double wn = validation::naturalFrequency(cfg.plant.contact.stiffness_N_per_m, cfg.active.mass_kg,
                                                   cfg.passive.mass_kg);
    const double v = cfg.scenario.initial_twist_in_A.linear_mps.norm();
    if (!(v > 0.0) || !(wn > 0.0)) throw UsageError("--amplitude contact needs an approach speed (scenario.initial_twist_in_A.linear_mps, here " +
                                          std::to_string(v) + " m/s) and a contact stiffness");
    o.opt.excitation.amplitude_m = std::clamp(v / wn, 1e-6, 0.05);
  }
  std::atomic<double> progress{0.0};
  std::atomic<bool> done{false};
  o.opt.progress = &progress;
  std::thread bar;
  if (!o.quiet) {
    bar = std::thread([&] {
      int last = -1;
      while (!done.load()) {
        const int pct = static_cast<int>(100.0 * progress.load());
        if (pct != last) {
          std::fprintf(stderr, "\r  excitation [%-40s] %3d %%", std::string(static_cast<std::size_t>(pct * 40 / 100), '#').c_str(), pct);
          last = pct;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      if (last >= 0) std::fprintf(stderr, "\n");
    });
  }
  struct Join {
    std::atomic<bool>& d;
    std::thread& t;
    ~Join() {
      d = true;
      if (t.joinable()) t.join();
    }
  } join{done, bar};
  std::printf("dockhil identify: %s, %s backend, multisine %.3g..%.3g Hz, %d periods of %.3g s, peak %.3g mm\n",
              cfg.file.c_str(), o.can ? "can" : "in-process", o.opt.excitation.f_min_hz, o.opt.excitation.f_max_hz,
              o.opt.excitation.periods, o.opt.excitation.period_s, o.opt.excitation.amplitude_m * 1e3);
  std::fflush(stdout);
  // Refused before anything is connected, let alone moved.
  ident::ExcitationCheck pre;
  try {
    pre = ident::checkIdentification(cfg, *loaded.kin, o.opt);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (!pre.ok) {
    done = true;
    if (bar.joinable()) bar.join();
    std::fprintf(stderr, "dockhil identify: excitation refused before the session: %s\n", pre.why.c_str());
    return kExitUsage;
  }
  ident::IdentifyResult r;
  if (o.can) {
    if (!cfg.can.present) throw config::ConfigError(cfg.file + ": no can: section (needed for --backend can)");
    Buses buses = openBuses(cfg);
    hil::SocketWaiter waiter(buses.raw);
    hil::CanRigOptions ro;
    ro.connect_timeout_s = o.connect_timeout_s;
    hil::CanRig can_rig(cfg.can, buses.ports, waiter, ro);
    try {
      can_rig.configure();
    } catch (const rig::RigError& e) {
      done = true;
      std::fprintf(stderr, "dockhil identify --backend can: %s\n", e.what());
      return kExitRigFault;
    }
    try {
      r = ident::runIdentification(cfg, *loaded.kin, can_rig, o.opt);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  } else {
    try {
      r = ident::runIdentification(cfg, *loaded.kin, o.opt);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());  // an excitation spec that cannot be built (e.g. too few lines)
    }
  }
  done = true;
  if (bar.joinable()) bar.join();
  if (r.refused) {
    std::fprintf(stderr, "dockhil identify: %s\n", r.error.c_str());
    return kExitUsage;
  }
  if (r.rig_fault) {
    std::fprintf(stderr, "dockhil identify: the session stopped: %s\n", r.error.c_str());
    return kExitRigFault;
  }
  if (!r.ok) {
    std::fprintf(stderr, "dockhil identify: %s\n", r.error.c_str());
    return kExitFit;
  }
  printResult(r);
  const std::string base = std::filesystem::absolute(cfg.file).lexically_normal().string();
  {
    std::ofstream out(o.out);
    if (!(out << withOverrides(ident::compensationYaml(r, base), o.overrides)).flush()) throw std::runtime_error("cannot write --out file '" + o.out + "'");
    std::printf("  wrote %s (dockhil validate --config %s)\n", o.out.c_str(), o.out.c_str());
  }
  std::string json = o.json;
  if (json.empty() && !o.plot.empty()) json = o.plot + ".json";
  if (!json.empty()) {
    std::ofstream out(json);
    if (!(out << ident::toJson(r).dump(1) << "\n").flush()) throw std::runtime_error("cannot write --json file '" + json + "'");
    std::printf("  wrote %s\n", json.c_str());
  }
  if (!o.plot.empty()) {
    const std::string script = toolScript("DOCKHIL_PLOT_BODE", "plot_bode.py");
    if (script.empty()) {
      std::fprintf(stderr, "dockhil identify: tools/plot_bode.py not found (set DOCKHIL_PLOT_BODE); no plot\n");
      return kExitFit;
    }
    const std::string cmd = "/usr/bin/python3 " + shellQuoted(script) + " " + shellQuoted(json) + " " + shellQuoted(o.plot);
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "dockhil identify: the plot failed (%s)\n", cmd.c_str());
      return kExitFit;
    }
    std::printf("  wrote %s\n", o.plot.c_str());
  }
  return kExitOk;
}

}  // namespace dockhil::app
