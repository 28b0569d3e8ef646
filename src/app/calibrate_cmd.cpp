#include "calibrate_cmd.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "app_common.h"
#include "overlay_yaml.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/validation/calibrate.h"

namespace dockhil::app {
namespace {

constexpr int kExitRigFault = 4;

/// --backend can: each run a new master session over the configuration's buses (fresh sockets,
/// the lockstep handshake, the drives booted by NMT), as `dockhil validate --backend can` runs
/// one. A rig that does not answer throws rig::RigError.
/// With `cases` (a joint calibration): the session first asks the rig for the run's case by the
/// fingerprint of its rig-side parameters and stops unless the rig confirms it (io/rig_case.h);
/// `cases` names each fingerprint for the messages.
validation::RunResult runOverCan(const config::RigConfig& cfg, const model::StewartKinematics& kin,
                                 double connect_timeout_s,
                                 const std::vector<std::pair<std::uint32_t, std::string>>* cases = nullptr,
                                 std::size_t case_index = 0) {
  Buses buses = openBuses(cfg);
  hil::SocketWaiter waiter(buses.raw);
  hil::CanRigOptions ro;
  ro.connect_timeout_s = connect_timeout_s;
  if (cases != nullptr) {
    ro.rig_case = true;
    // The case's fingerprint (with repeats the run's sensor.seed is the case's plus the run's
    // offset: the rig, dockhil-vrig --session-seeds, seeds its sessions itself).
    ro.rig_case_fingerprint = (*cases)[case_index].first;
    ro.rig_case_name = (*cases)[case_index].second;
  }
  ro.master_clock = hil::steadySeconds;  // free clock: CANopen timeouts in wall time (as validate)
  hil::CanRig can_rig(cfg.can, buses.ports, waiter, ro);
  can_rig.configure();
  validation::RunResult r = validation::runValidation(cfg, kin, can_rig, false);
  std::printf("       over CAN: boot to Operation Enabled in %.3f s, %llu SYNC rounds, %llu F/T samples\n",
              can_rig.stats().boot_s, static_cast<unsigned long long>(can_rig.stats().acks),
              static_cast<unsigned long long>(can_rig.sensor().stats().samples));
  return r;
}

double percent(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(x) || !(x > 0.0) || x > 100.0)
    throw UsageError(flag + " needs a percentage in (0, 100], not '" + text + "'");
  return x / 100.0;
}

int runJoint(const std::string& config, const std::vector<std::string>& overrides,
             const std::vector<std::string>& case_specs, const LoadedRig& base, validation::CalibrateOptions o,
             const std::string& out, bool can, double connect_timeout_s, bool repeats_given) {
  std::vector<LoadedRig> rigs;
  std::vector<validation::CalibrationCase> cases;
  rigs.reserve(case_specs.size());
  cases.push_back({"start", &base.cfg, base.kin.get()});
  for (const std::string& spec : case_specs) {
    std::vector<std::string> ov = overrides;
    for (const std::string& kv : splitCase(spec)) ov.push_back(kv);
    try {
      rigs.push_back(loadRig(config, ov));
    } catch (const config::ConfigError& e) {
      // Name the --case the key came from (the reader names it as a --set).
      throw config::ConfigError("--case '" + spec + "': " + e.what());
    }
  }
  for (std::size_t i = 0; i < rigs.size(); ++i) {
    cases.push_back({case_specs[i], &rigs[i].cfg, rigs[i].kin.get()});
    printStartupNotes("dockhil calibrate", rigs[i].cfg, rigs[i].geometry, !can, "--case '" + case_specs[i] + "'");
  }
  const config::RigConfig& cfg = base.cfg;
  // Over CAN each case's rig-side parameters are the rig's: every session asks the rig for its
  // case and goes on only when the rig confirms it (a virtual rig from its --case list).
  std::vector<std::pair<std::uint32_t, std::string>> rig_cases;
  for (const auto& c : cases) rig_cases.emplace_back(config::rigCaseFingerprint(*c.cfg), c.name);
  if (can) {
    // The rig tells cases apart by fingerprint only: two different rigs under one would confirm
    // each other's case.
    std::vector<std::string> keys;
    for (const auto& c : cases) keys.push_back(config::rigCaseKey(*c.cfg));
    if (const auto hit = config::rigCaseCollision(keys))
      throw UsageError("--case '" + cases[hit->first].name + "' and --case '" + cases[hit->second].name +
                       "' drive different rigs under one rig fingerprint (FNV-1a collision); the rig could not "
                       "tell them apart over CAN: change one of them");
    o.run = nullptr;
    o.run_case = [connect_timeout_s, &rig_cases](const config::RigConfig& c, const model::StewartKinematics& kin,
                                                 std::size_t i) { return runOverCan(c, kin, connect_timeout_s, &rig_cases, i); };
  }
  std::printf("dockhil calibrate: %s, %s backend, jointly over %zu cases, targets e_r <= %.3f %%, e_f <= %.3f %%, start: transport "
              "delay %.4f ms, S(s) %.4f Hz, zeta %.4f\n",
              cfg.file.c_str(), can ? "can" : "in-process", cases.size(), 100 * o.target_rebound_error, 100 * o.target_frequency_error,
              cfg.compensation.transport_delay_s * 1e3, cfg.compensation.platform.natural_frequency_hz,
              cfg.compensation.platform.damping_ratio);
  for (std::size_t i = 0; i < cases.size(); ++i)
    std::printf("  case %zu: %s (rig fingerprint 0x%08x)\n", i + 1, cases[i].name.c_str(),
                static_cast<unsigned>(rig_cases[i].first));
  if (o.repeats > 1)
    std::printf("  %d runs per case and evaluation (%s), the search's k-th run on its case's sensor.seed + k: each case's "
                "mean R and wnc +- their standard errors (e_r %% +- se / e_f %% +- se)\n",
                o.repeats,
                repeats_given ? "--repeats"
                              : ("the recorded F/T noise " + std::to_string(cfg.measured_force_noise_N) + " N > 0.05 N").c_str());
  if (o.tune_transition && !cfg.lost_motion.any())
    std::printf("  --tune-transition: %s has no lost-motion stage (every half width 0): nothing to tune\n", cfg.file.c_str());
  std::printf("  %4s %10s %9s %8s %8s %s per case: e_r %% / e_f %%\n", "run", "delay ms", "fp Hz", "zeta", "kp",
              o.tune_transition ? "  tr ms  " : "");
  std::fflush(stdout);
  validation::JointCalibrationResult res;
  try {
  res = validation::calibrateJoint(cases, o, [&o](const validation::JointStep& j) {
    std::printf("  %4d %10.4f %9.4f %8.5f %8.5f ", j.iteration, j.transport_delay_s * 1e3, j.platform_frequency_hz,
                j.platform_damping_ratio, j.kp);
    if (o.tune_transition) std::printf("%8.3f ", j.lost_motion_transition * 1e3);
    for (const auto& s : j.cases) {
      if (s.ok && s.repeats > 1)
        std::printf(" %.3f+-%.3f/%.3f+-%.3f", 100 * s.rebound_error, 100 * s.rebound_se, 100 * s.frequency_error,
                    100 * s.wnc_over_wn_se);
      else if (s.ok)
        std::printf(" %.3f/%.3f", 100 * s.rebound_error, 100 * s.frequency_error);
      else
        std::printf(" failed(%s)", s.failure.c_str());
      if (s.ok && s.pooled_runs > s.repeats) std::printf("[%d runs]", s.pooled_runs);  // --extend-close-trials
    }
    std::printf("\n");
    std::fflush(stdout);
  });
  } catch (const rig::RigError& e) {
    std::fprintf(stderr, "dockhil calibrate --backend can: %s\n", e.what());
    return kExitRigFault;
  }
  if (!res.error.empty()) {
    std::fprintf(stderr, "dockhil calibrate: %s\n", res.error.c_str());
    return 4;  // a hard error (the runs failed), not "targets not met"
  }
  if (o.repeats > 1)
    std::printf("  %d runs; trial steps: %zu accepted, %d refused (measured cost above the present step's by more than "
                "%.0f standard deviations of the difference, or a case faulted)\n",
                res.runs, res.steps.size() - 1, res.refused_trials, validation::kJointTrialRefuseZ);
  if (o.extend_close_trials)
    std::printf("  --extend-close-trials: %d close decisions had %d more runs per case at the present step and the trial\n",
                res.extended_decisions, o.repeats);
  if (res.noise_limited)
    std::printf("  the step kept: every case's remaining error is below the standard error of its mean of %d runs; more "
                "--repeats resolve smaller errors\n",
                o.repeats);
  std::printf("  stopped: %s\n", validation::jointStopText(res).c_str());
  std::printf("  %s: transport delay %.4f ms, S(s) %.4f Hz, zeta %.5f, kp %.5f (worst case at %.2f x its target%s)\n",
              res.converged        ? "targets met"
              : res.noise_limited ? "targets NOT met by the means, within their standard errors (best kept)"
                                  : "targets NOT met (best run kept)", res.best.transport_delay_s * 1e3,
              res.best.platform_frequency_hz, res.best.platform_damping_ratio, res.best.kp, res.best.worst,
              o.repeats > 1 ? ", of the means" : "");
  std::ofstream f(out);
  if (!(f << withOverrides(validation::jointCalibrationYaml(
                               res, cfg, cases, std::filesystem::absolute(cfg.file).lexically_normal().string()),
                           overrides))
           .flush())
    throw std::runtime_error("cannot write --out file '" + out + "'");
  std::printf("  wrote %s (dockhil validate --config %s)\n", out.c_str(), out.c_str());
  return res.converged ? 0 : 1;
}

}  // namespace

const char* calibrateUsage() {
  return "calibrate options (dockhil calibrate: repeat the collision-rebound run and adjust the\n"
         "compensation's transport delay and kp until e_r and e_f meet their targets):\n"
         "  --config FILE, --set KEY=VALUE   Start from this rig (e.g. what identify wrote).\n"
         "  --backend inprocess|can          Each run in process (default) or over CAN: a new\n"
         "                       master session per run against dockhil-vrig (which restarts at\n"
         "                       the start pose) or the real rig and its spring device.\n"
         "  --connect-timeout S  can backend: seconds to wait for the rig in each run (default 10).\n"
         "  --out FILE           The calibrated compensation, a config including --config\n"
         "                       (default calibrated.yaml).\n"
         "  --target-er PCT      e_r target (default 0.1).\n"
         "  --target-ef PCT      e_f target (default 0.2).\n"
         "  --iterations N       At most N iterations (default 12; one run each, or --repeats).\n"
         "  --no-kp              Adjust the delay only.\n"
         "  --repeats N          Run the experiment N times per iteration (1 to 100): the\n"
         "                       iteration's e_r and e_f are those of the mean R and wnc over the\n"
         "                       N runs, reported with their standard errors, and the search stops\n"
         "                       when the targets are met by the mean or what remains to adjust is\n"
         "                       below the standard error (once the runs' spread is pooled over 8\n"
         "                       degrees of freedom). Repeats that come out bit-identical on a\n"
         "                       configuration that records F/T noise are an error (exit 4): over\n"
         "                       CAN start dockhil-vrig with --session-seeds. In process each run\n"
         "                       has the next sensor.seed (the search's k-th run sensor.seed + k);\n"
         "                       over CAN each is a new session (the real rig repeats the\n"
         "                       physical run).\n"
         "                       Default: 4 when the configuration records a noisy F/T sensor\n"
         "                       (compensation.measured_force_noise_N above 0.05 N, as identify\n"
         "                       writes it), else 1 (one run per iteration on sensor.seed).\n"
         "                       With --case: every case's evaluation (the Jacobian's too) the\n"
         "                       mean of N runs, the search's k-th run on its case's sensor.seed\n"
         "                       + k; a residual within its standard error is held, the\n"
         "                       finite-difference steps widen with the noise (at most a tenth\n"
         "                       of each parameter), a trial is refused when its cost exceeds the\n"
         "                       present step's by more than 2 sd of the difference, and the\n"
         "                       search stops when every case's error is within its target or its\n"
         "                       standard error (over CAN: dockhil-vrig --session-seeds).\n"
         "  --pool-held          EXPERIMENTAL (single case, with repeats): an iteration at the\n"
         "                       parameters of the one before (both terms held) pools its runs\n"
         "                       with that point's into one mean. Measured: it did not help\n"
         "                       (docs/identification.md); off by default.\n"
         "  --extend-close-trials  EXPERIMENTAL (with --case and repeats): a trial whose decision\n"
         "                       is close gets N more runs, and the present step too, each pooled\n"
         "                       into its point's means, before it is decided. Off by default.\n"
         "  --tune-transition    With --case: tune the lost-motion stage's transition too\n"
         "                       (compensation.lost_motion.transition_s), one value for all\n"
         "                       cases, within the loader's bounds (2 loop periods, half the\n"
         "                       leg acceleration and jerk limits).\n"
         "  --case KEY=VALUE[;KEY=VALUE...]  Calibrate jointly over the start's rig and this case\n"
         "                       (repeatable; e.g. --case spacecraft.passive.mass_kg=150): the\n"
         "                       transport delay and S(s)'s frequency and damping shared by all\n"
         "                       cases, and one kp unless --no-kp (Levenberg-Marquardt), until\n"
         "                       every case meets both targets. --backend can: each session asks\n"
         "                       the rig for its case by the fingerprint of the case's rig-side\n"
         "                       keys (contact device, actuators, F/T sensor) and runs only when\n"
         "                       the rig confirms it (dockhil-vrig --case with the same cases).\n"
         "Exit status: 0 targets met, 1 targets not met (the best run written), 2 bad input or\n"
         "configuration, 3 internal, 4 the first runs failed (a fault: nothing calibrated, nothing\n"
         "written) or the rig did not answer (can backend).\n";
}

int runCalibrateCommand(int argc, char** argv) {
  std::string config, out = "calibrated.yaml";
  std::vector<std::string> overrides;
  std::vector<std::string> case_specs;
  validation::CalibrateOptions o;
  bool can = false;
  double connect_timeout_s = 10.0;
  int repeats = 0;  // 0: the default (follows the recorded F/T noise)
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) { return flagValue(i, argc, argv, flag); };
    if (rigFlag(a, i, argc, argv, config, overrides)) continue;
    if (a == "--backend") {
      const std::string b = value("--backend");
      if (b != "inprocess" && b != "can") throw UsageError("--backend must be inprocess or can, not '" + b + "'");
      can = b == "can";
    } else if (a == "--connect-timeout") {
      connect_timeout_s = parseSeconds("--connect-timeout", value("--connect-timeout"));
    } else if (a == "--out") {
      out = value("--out");
    } else if (a == "--target-er") {
      o.target_rebound_error = percent("--target-er", value("--target-er"));
    } else if (a == "--target-ef") {
      o.target_frequency_error = percent("--target-ef", value("--target-ef"));
    } else if (a == "--iterations") {
      o.max_iterations = static_cast<int>(parseWholeNumber("--iterations", value("--iterations"), 1, 200));
    } else if (a == "--repeats") {
      repeats = static_cast<int>(parseWholeNumber("--repeats", value("--repeats"), 1, 100));
    } else if (a == "--case") {
      case_specs.push_back(value("--case"));
      if (case_specs.back().find('=') == std::string::npos)
        throw UsageError("--case needs KEY=VALUE[;KEY=VALUE...], not '" + case_specs.back() + "'");
    } else if (a == "--no-kp") {
      o.adjust_kp = false;
    } else if (a == "--tune-transition") {
      o.tune_transition = true;
    } else if (a == "--pool-held") {
      o.pool_held_points = true;
    } else if (a == "--extend-close-trials") {
      o.extend_close_trials = true;
    } else if (a == "-h" || a == "--help") {
      std::fputs(calibrateUsage(), stdout);
      std::exit(0);
    } else {
      throw UsageError("unknown option '" + a + "' for calibrate");
    }
  }
  if (o.tune_transition && case_specs.empty())
    throw UsageError("--tune-transition needs --case (it tunes one transition over several cases)");
  if (o.pool_held_points && !case_specs.empty())
    throw UsageError("--pool-held is for the single-case search: the joint search (--case) evaluates a point again only "
                     "with --extend-close-trials, which pools those runs itself");
  if (o.extend_close_trials && case_specs.empty())
    throw UsageError("--extend-close-trials needs --case (the single-case search has no trial steps)");
  LoadedRig loaded = loadRig(config, overrides);
  const config::RigConfig& cfg = loaded.cfg;
  printStartupNotes("dockhil calibrate", cfg, loaded.geometry, !can);
  o.repeats = repeats > 0 ? repeats : validation::defaultCalibrationRepeats(cfg);
  if (o.extend_close_trials && o.repeats < 2)
    throw UsageError("--extend-close-trials adds repeats at close decisions: it needs repeats (--repeats N > 1, or a "
                     "configuration whose recorded F/T noise sets 4), not " + std::to_string(o.repeats));
  if (o.pool_held_points && o.repeats < 2)
    throw UsageError("--pool-held pools the repeats of a held point: it needs repeats (--repeats N > 1, or a configuration "
                     "whose recorded F/T noise sets 4), not " + std::to_string(o.repeats));
  if (can) {
    if (!cfg.can.present) throw config::ConfigError(cfg.file + ": no can: section (needed for --backend can)");
    o.run = [connect_timeout_s](const config::RigConfig& c, const model::StewartKinematics& kin) {
      return runOverCan(c, kin, connect_timeout_s);
    };
  }
  if (!case_specs.empty())
    return runJoint(config, overrides, case_specs, loaded, o, out, can, connect_timeout_s, repeats > 0);
  std::printf("dockhil calibrate: %s, %s backend, targets e_r <= %.3f %%, e_f <= %.3f %%, start: transport delay %.4f ms, kp %.4f\n",
              cfg.file.c_str(), can ? "can" : "in-process", 100 * o.target_rebound_error, 100 * o.target_frequency_error,
              cfg.compensation.transport_delay_s * 1e3, cfg.compensation.kp);
  if (o.repeats > 1) {
    std::printf("  %d runs per iteration (%s), each on the next sensor.seed from %llu: the mean R and wnc +- their standard "
                "errors\n",
                o.repeats,
                repeats > 0 ? "--repeats"
                            : ("the recorded F/T noise " + std::to_string(cfg.measured_force_noise_N) + " N > 0.05 N").c_str(),
                static_cast<unsigned long long>(cfg.plant.sensor.seed));
    std::printf("  %4s %12s %9s %10s %9s %19s %19s\n", "it", "delay ms", "kp", "mean R", "+- se", "e_r % +- se", "e_f % +- se");
  } else {
    std::printf("  %4s %12s %9s %10s %9s %9s\n", "run", "delay ms", "kp", "R", "e_r %", "e_f %");
  }
  std::fflush(stdout);
  validation::CalibrationResult res;
  int reported = 0;
  try {
    res = validation::calibrate(cfg, *loaded.kin, o, [&reported](const validation::CalibrationStep& s) {
      reported += static_cast<int>(s.run_seed.size());
      if (s.ok && s.repeats > 1) {
        std::printf("  %4d %12.4f %9.5f %10.6f %9.6f %9.4f +- %6.4f %9.4f +- %6.4f", s.iteration, s.transport_delay_s * 1e3,
                    s.kp, s.rebound, s.rebound_se, 100 * s.rebound_error, 100 * s.rebound_se, 100 * s.frequency_error,
                    100 * s.wnc_over_wn_se);
        // A held point evaluated again: the means are over all its runs (adaptive repeats).
        if (s.pooled_runs > s.repeats) std::printf("   held: the mean of %d runs at these parameters", s.pooled_runs);
        std::printf("\n");
      } else if (s.ok) {
        std::printf("  %4d %12.4f %9.5f %10.6f %9.4f %9.4f\n", s.iteration, s.transport_delay_s * 1e3, s.kp, s.rebound,
                    100 * s.rebound_error, 100 * s.frequency_error);
      } else {
        std::printf("  %4d %12.4f %9.5f  failed: %s\n", s.iteration, s.transport_delay_s * 1e3, s.kp, s.failure.c_str());
      }
      std::fflush(stdout);
    });
  } catch (const rig::RigError& e) {
    std::fprintf(stderr, "dockhil calibrate --backend can: run %d: %s\n", reported + 1, e.what());
    return kExitRigFault;
  }
  if (!res.error.empty()) {
    std::fprintf(stderr, "dockhil calibrate: %s\n", res.error.c_str());
    return 4;  // a hard error (the runs failed), not "targets not met"
  }
  if (res.noise_limited)
    std::printf("  stopped: what remains to adjust is below the standard error of the mean of %d runs (R %.6f +- %.6f, "
                "wnc/wn %.6f +- %.6f); more --repeats resolve smaller errors\n",
                res.steps.back().pooled_runs, res.steps.back().rebound, res.steps.back().rebound_se, res.steps.back().wnc_over_wn,
                res.steps.back().wnc_over_wn_se);
  std::printf("  %s: transport delay %.4f ms, kp %.5f (e_r %.4f %%, e_f %.4f %%%s)\n",
              res.converged ? "targets met" : res.noise_limited ? "targets NOT met by the mean, within its standard error (best kept)"
                                                                : "targets NOT met (best run kept)",
              res.transport_delay_s * 1e3, res.kp, 100 * res.best.rebound_error, 100 * res.best.frequency_error,
              res.best.repeats > 1 ? ", of the mean" : "");
  if (res.best.repeats > 1)
    std::printf("  the mean of %d runs: R %.6f +- %.6f, wnc/wn %.6f +- %.6f (standard errors): the rig's own error is known to "
                "that\n",
                res.best.pooled_runs, res.best.rebound, res.best.rebound_se, res.best.wnc_over_wn, res.best.wnc_over_wn_se);
  std::ofstream f(out);
  if (!(f << withOverrides(validation::calibrationYaml(res, cfg, std::filesystem::absolute(cfg.file).lexically_normal().string()),
                          overrides))
           .flush())
    throw std::runtime_error("cannot write --out file '" + out + "'");
  std::printf("  wrote %s (dockhil validate --config %s)\n", out.c_str(), out.c_str());
  return res.converged ? 0 : 1;
}

}  // namespace dockhil::app
