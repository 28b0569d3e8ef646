// dockhil: command-line entry point. Thin: parses arguments and calls the libraries.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <memory>
#include <iostream>
#include <string>
#include <vector>

#include "app_common.h"
#include "command_sender.h"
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
    "  version     Print the version.\n"
    "\n"
    "validate options:\n"
    "  --config FILE      Rig configuration (default: see below).\n"
    "  --set KEY=VALUE    Override one configuration key, e.g. --set compensation.kp=0.8\n"
    "                     (repeatable; the key must exist in the file).\n"
    "  --sweep            Run the grid validation.sweep.modes x validation.sweep.kp and print a table.\n"
    "  --json FILE        Write the result (a list of results with --sweep) as JSON.\n"
    "  --no-series        Leave the per-tick signals out of the JSON.\n"
    "  --backend B        inprocess (default): the plant model in this process.\n"
    "                     can: close the loop over SocketCAN through the virtual rig\n"
    "                     (dockhil-vrig on the config's can.buses, clock lockstep): CiA 402 boot\n"
    "                     of the six drives, F/T stream, one SYNC round per tick. Reproduces the\n"
    "                     in-process result; see docs/vcan.md.\n"
    "  --connect-timeout S  can backend: seconds to wait for the virtual rig (default 10).\n"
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
  bool series = true;
  bool can = false;
  double connect_timeout_s = 10.0;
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
    } else if (a == "--no-series") {
      o.series = false;
    } else if (a == "--backend") {
      const std::string b = value("--backend");
      if (b != "inprocess" && b != "can") throw UsageError("--backend must be inprocess or can, not '" + b + "'");
      o.can = b == "can";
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
  std::printf("  replicated wnc       %.6f rad/s (%.4f Hz)\n", m.wnc_radps, m.wnc_radps / (2 * M_PI));
  std::printf("  frequency error e_f  %.4f %%  (limit %.2f %%)\n", 100 * m.frequency_error,
              100 * cfg.validation.max_frequency_error);
  std::printf("  rebound R            %.6f  (v_in %.6f m/s, v_out %.6f m/s)\n", m.rebound, m.v_in_mps, m.v_out_mps);
  std::printf("  rebound error e_r    %.4f %%  (limit %.2f %%)\n", 100 * m.rebound_error,
              100 * cfg.validation.max_rebound_error);
  std::printf("  peak force           %.3f N\n", m.peak_force_N);
  std::printf("  contact duration     %.3f ms%s\n", 1e3 * m.contact_duration_s,
              cfg.plant.contact.mode == dockhil::model::ContactMode::kBilateral ? " (period)" : "");
  if (!r.failure.empty()) std::printf("  stopped: %s\n", r.failure.c_str());
  std::printf("  result               %s\n", r.passed ? "PASS" : "FAIL");
}

int runValidate(const Options& o) {
  using namespace dockhil;
  dockhil::app::LoadedRig loaded = dockhil::app::loadRig(o.config, o.overrides);
  config::RigConfig& cfg = loaded.cfg;
  const model::StewartKinematics& kin = *loaded.kin;

  std::string json;
  bool all_passed = true;
  if (o.can) {
    if (o.sweep) throw UsageError("--sweep runs in process only (drop --backend can)");
    if (!cfg.can.present) throw config::ConfigError(cfg.file + ": no can: section (needed for --backend can)");
    dockhil::app::Buses buses = dockhil::app::openBuses(cfg);
    hil::SocketWaiter waiter(buses.raw);
    hil::CanRigOptions ro;
    ro.connect_timeout_s = o.connect_timeout_s;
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
    if (!o.json.empty()) {
      std::ofstream out(o.json);
      if (!out) throw std::runtime_error("cannot write --json file '" + o.json + "'");
      out << json;
    }
    if (r.rig_fault) return kExitRigFault;
    return r.passed ? kExitPassed : kExitFailedThresholds;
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
  if (!o.json.empty()) {
    std::ofstream out(o.json);
    if (!out) throw std::runtime_error("cannot write --json file '" + o.json + "'");
    out << json;
  }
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
      std::fputs(dockhil::app::defaultConfigHelp("  ").c_str(), stdout);
      return kExitPassed;
    }
    if (cmd == "version" || cmd == "--version") {
      std::printf("dockhil %s\n", DOCKHIL_VERSION);
      return kExitPassed;
    }
    if (cmd == "validate") return runValidate(parseValidate(argc, argv));
    if (cmd == "command") return runCommand(argc, argv);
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
