// dockhil: command-line entry point. Thin: parses arguments and calls the libraries.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <memory>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app_common.h"
#include "command_sender.h"
#include "calibrate_cmd.h"
#include "identify_cmd.h"
#include "scenario_cmd.h"
#include "dockhil/config/rig_config.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/io/can_port.h"
#include "dockhil/validation/validation_run.h"

namespace {

constexpr int kExitPassed = 0;
constexpr int kExitFailedThresholds = 1;
constexpr int kExitUsage = 2;
constexpr int kExitInternal = 3;
constexpr int kExitRigFault = 4;

const char* kUsage =
    "Usage: dockhil <command> [options]\n"
    "\n"
    "Commands:\n"
    "  validate    Run the seed-002 collision-rebound validation in simulated time:\n"
    "              dynamics -> compensation -> Stewart IK -> plant -> F/T sensor -> dynamics.\n"
    "  command     Send an operator command to dockhild over LCM:\n"
    "              dockhil command arm|start|stop|reset|tare --key FILE --rig-id ID\n"
    "              [--sender NAME] [--url URL] [--channel NAME] [--counter N]\n"
    "              [--counter-file FILE] [--repeat N] [--corrupt-mac]\n"
    "              (HMAC-SHA256 under the key file, bound to the rig id and the channel;\n"
    "              counter: the counter file's last + 1, default file\n"
    "              ~/.local/state/dockhil/command-counter).\n"
    "  identify    Measure the platform's leg response S(s) on the rig (bounded multisine through the\n"
    "              executive) and write the identified compensation block (dockhil identify --help).\n"
    "  calibrate   Repeat the collision-rebound run and adjust the compensation (delay, kp) until\n"
    "              e_r and e_f meet their targets (dockhil calibrate --help).\n"
    "  version     Print the version.\n"
    "\n"
    "validate options:\n"
    "  --config FILE      Rig configuration (default: see below).\n"
    "  --set KEY=VALUE    Override one configuration key, e.g. --set compensation.kp=0.8\n"
    "                     (repeatable; the key must exist in the file).\n"
    "  --sweep            Run the grid validation.sweep.modes x validation.sweep.kp and print a table.\n"
    "  --repeat N         Run N times with sensor seeds seed, seed+1, ...: mean, spread and the\n"
    "                     worst case of e_f and e_r (in process); a run that stops counts as\n"
    "                     failed. One more run without sensor noise: how many runs' 95 %\n"
    "                     intervals (validation.metrics: fit) hold its R and wnc.\n"
    "  --json FILE        Write the result (a list of results with --sweep) as JSON.\n"
    "  --no-series        Leave the per-tick signals out of the JSON.\n"
    "  --backend B        inprocess (default): the plant model in this process.\n"
    "                     can: close the loop over SocketCAN through the virtual rig\n"
    "                     (dockhil-vrig on the config's can.buses, clock lockstep): CiA 402 boot\n"
    "                     of the six drives, F/T stream, one SYNC round per tick. Reproduces the\n"
    "                     in-process result; see docs/vcan.md.\n"
    "  --connect-timeout S  can backend: seconds to wait for the virtual rig (default 10).\n"
    "  --can-log FILE     can backend: record every CAN frame sent and received, candump log\n"
    "                     format (docs/can.md); a path that cannot be opened is exit 2.\n"
    "  -h, --help         This text.\n"
    "\n"
    "Exit status: 0 passed, 1 ran but missed a threshold, 2 bad usage or configuration,\n"
    "3 internal error (e.g. a CAN interface that does not exist), 4 the run stopped on a rig\n"
    "fault (drive EMCY, heartbeat loss, stale sensor, ...; the message names it).\n";

struct Options {
  std::string config;  ///< "" = the default lookup (app::resolveConfig)
  std::vector<std::string> overrides;
  std::string json;
  bool sweep = false;
  long repeat = 0;
  bool series = true;
  bool can = false;
  double connect_timeout_s = 10.0;
  std::string can_log;  ///< "" = no CAN record
};

using dockhil::app::UsageError;

Options parseValidate(int argc, char** argv) {
  Options o;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) { return dockhil::app::flagValue(i, argc, argv, flag); };
    if (dockhil::app::rigFlag(a, i, argc, argv, o.config, o.overrides)) {
      continue;
    } else if (a == "--json") {
      o.json = value("--json");
    } else if (a == "--sweep") {
      o.sweep = true;
    } else if (a == "--repeat") {
      o.repeat = dockhil::app::parseWholeNumber("--repeat", value("--repeat"), 2, 100000, " of runs");
    } else if (a == "--no-series") {
      o.series = false;
    } else if (a == "--backend") {
      const std::string b = value("--backend");
      if (b != "inprocess" && b != "can") throw UsageError("--backend must be inprocess or can, not '" + b + "'");
      o.can = b == "can";
    } else if (a == "--can-log") {
      o.can_log = value("--can-log");
      if (o.can_log.empty()) throw UsageError("--can-log needs a file name");
    } else if (a == "--connect-timeout") {
      o.connect_timeout_s = dockhil::app::parseSeconds("--connect-timeout", value("--connect-timeout"));
    } else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      std::fputs(dockhil::app::defaultConfigHelp("  ").c_str(), stdout);
      std::exit(kExitPassed);
    } else {
      throw UsageError("unknown option '" + a + "' for validate");
    }
  }
  return o;
}

void printResult(const dockhil::validation::RunResult& r, const dockhil::config::RigConfig& cfg) {
  const auto& m = r.metrics;
  std::printf("dockhil validate: %s (%s contact, compensation %s, kp %.3g, horizon %.3f ms, %.0f Hz loop)\n",
              cfg.scenario.name.c_str(),
              cfg.plant.contact.mode == dockhil::model::ContactMode::kUnilateral ? "unilateral" : "bilateral",
              r.mode.c_str(), r.kp, r.prediction_horizon_s * 1e3, cfg.rate_hz);
  if (!m.ok) {
    std::printf("  FAILED: %s\n", r.failure.c_str());
    return;
  }
  std::printf("  analytic wn          %.6f rad/s (%.4f Hz)\n", m.wn_radps, m.wn_radps / (2 * M_PI));
  std::printf("  replicated wnc       %.6f rad/s (%.4f Hz)", m.wnc_radps, m.wnc_radps / (2 * M_PI));
  if (m.wnc_ci95_radps > 0.0) std::printf("  +- %.4f (95 %%, fit; force noise %.3f N)", m.wnc_ci95_radps, m.noise_N);
  std::printf("\n");
  std::printf("  frequency error e_f  %.4f %%  (limit %.2f %%)\n", 100 * m.frequency_error,
              100 * cfg.validation.max_frequency_error);
  std::printf("  rebound R            %.6f", m.rebound);
  if (m.rebound_ci95 > 0.0) std::printf(" +- %.6f (95 %%)", m.rebound_ci95);
  std::printf("  (v_in %.6f m/s, v_out %.6f m/s)\n", m.v_in_mps, m.v_out_mps);
  std::printf("  rebound error e_r    %.4f %%  (limit %.2f %%)\n", 100 * m.rebound_error,
              100 * cfg.validation.max_rebound_error);
  std::printf("  peak force           %.3f N\n", m.peak_force_N);
  std::printf("  contact duration     %.3f ms%s\n", 1e3 * m.contact_duration_s,
              cfg.plant.contact.mode == dockhil::model::ContactMode::kBilateral ? " (period)" : "");
  if (!r.failure.empty()) std::printf("  stopped: %s\n", r.failure.c_str());
  std::printf("  result               %s\n", r.passed ? "PASS" : "FAIL");
}

/// N runs over the sensor noise seeds: the spread of the metrics and their worst case.
int runRepeat(const Options& o, const dockhil::config::RigConfig& cfg, const dockhil::model::StewartKinematics& kin,
              dockhil::app::OutputFile& json_out) {
  using namespace dockhil;
  std::vector<double> ef, er, r, wnc, ci_r, ci_w;
  nlohmann::json runs = nlohmann::json::array();
  long failed = 0;
  for (long i = 0; i < o.repeat; ++i) {
    config::RigConfig c = cfg;
    c.plant.sensor.seed = cfg.plant.sensor.seed + static_cast<std::uint64_t>(i);
    const auto res = validation::runValidation(c, kin, false);
    runs.push_back(validation::toJsonValue(res, c, false));
    // A run that stopped (a safety fault) failed even when its partial records gave metrics.
    if (!res.metrics.ok || !res.failure.empty()) {
      ++failed;
      std::printf("  seed %llu: %s\n", static_cast<unsigned long long>(c.plant.sensor.seed), res.failure.c_str());
      continue;
    }
    ef.push_back(res.metrics.frequency_error);
    er.push_back(res.metrics.rebound_error);
    r.push_back(res.metrics.rebound);
    wnc.push_back(res.metrics.wnc_radps);
    ci_r.push_back(res.metrics.rebound_ci95);
    ci_w.push_back(res.metrics.wnc_ci95_radps);
  }
  // The same run without sensor noise: is each noisy run's 95 % interval around it?
  config::RigConfig quiet = cfg;
  quiet.plant.sensor.noise_force_N = 0.0;
  quiet.plant.sensor.noise_torque_Nm = 0.0;
  const auto ref = validation::runValidation(quiet, kin, false);
  const bool ref_ok = ref.metrics.ok && ref.failure.empty();
  long r_inside = 0, w_inside = 0;
  for (std::size_t i = 0; ref_ok && i < r.size(); ++i) {
    if (std::abs(r[i] - ref.metrics.rebound) <= ci_r[i]) ++r_inside;
    if (std::abs(wnc[i] - ref.metrics.wnc_radps) <= ci_w[i]) ++w_inside;
  }
  const auto stats = [](const std::vector<double>& v, double& mean, double& sd, double& worst) {
    mean = sd = worst = 0.0;
    if (v.empty()) return;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    for (double x : v) sd += (x - mean) * (x - mean);
    sd = v.size() > 1 ? std::sqrt(sd / static_cast<double>(v.size() - 1)) : 0.0;
    worst = *std::max_element(v.begin(), v.end());
  };
  double m_ef, s_ef, w_ef, m_er, s_er, w_er, m_r, s_r, w_r, m_w, s_w, w_w;
  stats(ef, m_ef, s_ef, w_ef);
  stats(er, m_er, s_er, w_er);
  stats(r, m_r, s_r, w_r);
  stats(wnc, m_w, s_w, w_w);
  std::printf("dockhil validate --repeat %ld (%s metrics, sensor noise %.3g N): %zu measured, %ld failed\n", o.repeat,
              cfg.validation.metrics_fit ? "fit" : "edges", cfg.plant.sensor.noise_force_N, ef.size(), failed);
  std::printf("  R     mean %.6f  sd %.6f\n  wnc   mean %.6f rad/s  sd %.6f\n", m_r, s_r, m_w, s_w);
  std::printf("  e_f   mean %.4f %%  sd %.4f %%  worst %.4f %%\n", 100 * m_ef, 100 * s_ef, 100 * w_ef);
  std::printf("  e_r   mean %.4f %%  sd %.4f %%  worst %.4f %%\n", 100 * m_er, 100 * s_er, 100 * w_er);
  if (ref_ok) {
    std::printf("  noise-free run: R %.6f, wnc %.6f rad/s (e_r %.4f %%, e_f %.4f %%); inside the run's 95 %% interval: "
                "R %ld/%zu, wnc %ld/%zu\n",
                ref.metrics.rebound, ref.metrics.wnc_radps, 100 * ref.metrics.rebound_error,
                100 * ref.metrics.frequency_error, r_inside, r.size(), w_inside, wnc.size());
  } else {
    std::printf("  noise-free run: %s\n", ref.failure.empty() ? "no metrics" : ref.failure.c_str());
  }
  const bool passed = failed == 0 && w_ef <= cfg.validation.max_frequency_error && w_er <= cfg.validation.max_rebound_error;
  std::printf("  result (the worst case against the thresholds)  %s\n", passed ? "PASS" : "FAIL");
  if (!o.json.empty()) {
    json_out.write(nlohmann::json{{"runs", runs},
                          {"frequency_error", {{"mean", m_ef}, {"sd", s_ef}, {"worst", w_ef}}},
                          {"rebound_error", {{"mean", m_er}, {"sd", s_er}, {"worst", w_er}}},
                          {"rebound", {{"mean", m_r}, {"sd", s_r}}},
                          {"wnc_radps", {{"mean", m_w}, {"sd", s_w}}},
                          {"failed", failed},
                          {"noise_free",
                           {{"ok", ref_ok},
                            {"rebound", ref.metrics.rebound},
                            {"wnc_radps", ref.metrics.wnc_radps},
                            {"rebound_error", ref.metrics.rebound_error},
                            {"frequency_error", ref.metrics.frequency_error},
                            {"failure", ref.failure}}},
                          {"inside_ci95", {{"rebound", r_inside}, {"wnc_radps", w_inside}, {"of", r.size()}}}}
                       .dump(2) +
                   "\n");
    json_out.commit();
  }
  return passed ? kExitPassed : kExitFailedThresholds;
}

int runValidate(const Options& o) {
  using namespace dockhil;
  // The output file is opened before the run: a path that cannot be written is a usage error
  // (exit 2), not a failure after the run. Written whole or not at all (app::OutputFile).
  dockhil::app::OutputFile json_out(o.json, "--json");
  json_out.open();
  dockhil::app::LoadedRig loaded = dockhil::app::loadRig(o.config, o.overrides);
  config::RigConfig& cfg = loaded.cfg;
  // Once, before any run (--repeat and --sweep run the one configuration many times).
  dockhil::app::printStartupNotes("dockhil validate", cfg, loaded.geometry, !o.can);
  const model::StewartKinematics& kin = *loaded.kin;

  std::string json;
  bool all_passed = true;
  if (!o.can_log.empty() && !o.can) throw UsageError("--can-log records the CAN backend only (add --backend can)");
  if (o.can) {
    if (o.sweep) throw UsageError("--sweep runs in process only (drop --backend can)");
    if (!cfg.can.present) throw config::ConfigError(cfg.file + ": no can: section (needed for --backend can)");
    // The record is opened (a bad path refused, exit 2) before the buses.
    std::unique_ptr<io::CanRecorder> can_record = dockhil::app::openCanRecord(o.can_log, "--can-log");
    dockhil::app::Buses buses = dockhil::app::openBuses(cfg);
    if (can_record) {
      dockhil::app::recordBuses(*can_record, buses);
      can_record->start();
    }
    // Stopped (and reported) on every way out of this block.
    struct RecordEnd {
      io::CanRecorder* r;
      ~RecordEnd() {
        if (r == nullptr) return;
        r->stop();
        dockhil::app::reportCanRecord(*r, "dockhil validate", false);
      }
    } record_end{can_record.get()};
    hil::SocketWaiter waiter(buses.raw);
    hil::CanRigOptions ro;
    ro.connect_timeout_s = o.connect_timeout_s;
    ro.master_clock = hil::steadySeconds;  // free clock: CANopen timeouts in wall time
    hil::CanRig can_rig(cfg.can, buses.ports, waiter, ro);
    try {
      can_rig.configure();
    } catch (const rig::RigError& e) {
      std::fprintf(stderr, "dockhil validate --backend can: %s\n", e.what());
      return kExitRigFault;
    }
    const auto r = validation::runValidation(cfg, kin, can_rig, o.series && !o.json.empty());
    std::printf("dockhil validate --backend can: boot to Operation Enabled in %.3f s, %llu SYNC rounds, "
                "%llu F/T samples (%llu malformed, %llu counter errors), %llu unknown frames\n",
                can_rig.stats().boot_s, static_cast<unsigned long long>(can_rig.stats().acks),
                static_cast<unsigned long long>(can_rig.sensor().stats().samples),
                static_cast<unsigned long long>(can_rig.sensor().stats().malformed_frames),
                static_cast<unsigned long long>(can_rig.sensor().stats().counter_mismatches),
                static_cast<unsigned long long>(can_rig.stats().unknown_frames));
    printResult(r, cfg);
    json = validation::toJson(r, cfg, o.series);
    json_out.write(json);
    json_out.commit();
    if (r.rig_fault) return kExitRigFault;
    return r.passed ? kExitPassed : kExitFailedThresholds;
  }
  if (o.repeat > 0) {
    if (o.sweep) throw UsageError("--repeat and --sweep do not go together");
    return runRepeat(o, cfg, kin, json_out);
  }
  if (!o.sweep) {
    const auto r = validation::runValidation(cfg, kin, o.series && !o.json.empty());
    printResult(r, cfg);
    all_passed = r.passed;
    json = validation::toJson(r, cfg, o.series);
  } else {
    const auto& v = cfg.validation;
    std::printf("dockhil validate --sweep: %s, wn = %.4f rad/s\n", cfg.scenario.name.c_str(),
                validation::naturalFrequency(cfg.plant.contact.stiffness_N_per_m, cfg.active.mass_kg,
                                             cfg.passive.mass_kg));
    std::printf("%-13s %5s %9s %9s %9s %9s %10s %9s  %s\n", "mode", "kp", "wnc/wn", "sqrt(kp)", "ratio", "e_f %",
                "R", "e_r %", "result");
    nlohmann::json all = nlohmann::json::array();
    for (const auto mode : v.sweep_modes) {
      for (const double kp : v.sweep_kp) {
        config::RigConfig c = cfg;
        c.compensation.mode = mode;
        c.compensation.kp = kp;
        const auto r = validation::runValidation(c, kin, false);
        const auto& m = r.metrics;
        if (m.ok) {
          const double ratio = m.wnc_radps / m.wn_radps;
          // At kp != 1 the frequency is meant to move: judge the sqrt(kp) scaling (2 %) and R.
          const bool scales = std::abs(ratio / std::sqrt(kp) - 1.0) <= 0.02 && m.rebound_error <= v.max_rebound_error;
          const char* verdict = kp == 1.0 ? (r.passed ? "PASS" : "FAIL") : (scales ? "PASS (sqrt kp)" : "FAIL (sqrt kp)");
          std::printf("%-13s %5.2f %9.5f %9.5f %9.5f %9.3f %10.5f %9.3f  %s\n", r.mode.c_str(), kp, ratio,
                      std::sqrt(kp), ratio / std::sqrt(kp), 100 * m.frequency_error, m.rebound,
                      100 * m.rebound_error, verdict);
        } else {
          std::printf("%-13s %5.2f  %s\n", r.mode.c_str(), kp, r.failure.c_str());
        }
        all.push_back(validation::toJsonValue(r, c, false));
      }
    }
    json = all.dump(2) + "\n";
    std::printf("(ratio = (wnc/wn)/sqrt(kp): 1 when the replicated frequency scales as sqrt(kp). At kp = 1\n"
                " the e_f/e_r thresholds apply; at kp != 1 'PASS (sqrt kp)' means ratio within 2 %% and e_r\n"
                " within its threshold.)\n");
  }
  json_out.write(json);
  json_out.commit();
  return all_passed ? kExitPassed : kExitFailedThresholds;
}

int runCommand(int argc, char** argv) {
  dockhil::app::CommandRequest r;
  if (argc < 3) throw UsageError("command needs a word: arm, start, stop, reset or tare");
  r.command = argv[2];
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) { return dockhil::app::flagValue(i, argc, argv, flag); };
    if (a == "--key") {
      r.key_file = value("--key");
    } else if (a == "--rig-id") {
      r.rig_id = value("--rig-id");
    } else if (a == "--counter-file") {
      r.counter_file = value("--counter-file");
    } else if (a == "--sender") {
      r.sender = value("--sender");
    } else if (a == "--url") {
      r.url = value("--url");
    } else if (a == "--channel") {
      r.channel = value("--channel");
    } else if (a == "--counter") {
      r.counter = std::stoll(value("--counter"));
    } else if (a == "--repeat") {
      r.repeat = std::stoi(value("--repeat"));
    } else if (a == "--corrupt-mac") {
      r.corrupt_mac = true;
    } else {
      throw UsageError("unknown option '" + a + "' for command");
    }
  }
  if (r.key_file.empty()) throw UsageError("command needs --key FILE");
  return dockhil::app::sendCommand(r);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return kExitUsage;
  }
  const std::string cmd = argv[1];
  try {
    if (cmd == "-h" || cmd == "--help" || cmd == "help") {
      std::fputs(kUsage, stdout);
      std::fputs(dockhil::app::kScenarioUsage, stdout);
      std::fputs(dockhil::app::defaultConfigHelp("  ").c_str(), stdout);
      return kExitPassed;
    }
    if (cmd == "version" || cmd == "--version") {
      std::printf("dockhil %s\n", DOCKHIL_VERSION);
      return kExitPassed;
    }
    if (cmd == "validate") return runValidate(parseValidate(argc, argv));
    if (cmd == "command") return runCommand(argc, argv);
    if (cmd == "identify") return dockhil::app::runIdentifyCommand(argc, argv);
    if (cmd == "calibrate") return dockhil::app::runCalibrateCommand(argc, argv);
    if (cmd == "scenario") return dockhil::app::runScenarioCommand(argc, argv);
    std::fprintf(stderr, "dockhil: unknown command '%s'\n\n%s", cmd.c_str(), kUsage);
    return kExitUsage;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "dockhil: %s\n(see dockhil --help)\n", e.what());
    return kExitUsage;
  } catch (const dockhil::config::ConfigError& e) {
    std::fprintf(stderr, "dockhil: configuration error: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dockhil: error: %s\n", e.what());
    return kExitInternal;
  }
}
