// dockhil scenario run: loads scenario files, runs each through the executive, prints the figures.
#include "scenario_cmd.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "app_common.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/contact/geometric_contact.h"
#include "dockhil/validation/scenario.h"
#include "dockhil/validation/scenario_multibody.h"

namespace dockhil::app {

const char* kScenarioUsage =
    "  scenario    Run docking scenarios in six degrees of freedom (config/scenarios/*.yaml,\n"
    "              docs/scenarios.md): dockhil scenario run FILE... [--set KEY=VALUE]\n"
    "              [--json FILE] [--no-series] [--plot DIR] [--backend inprocess|can|multibody]\n"
    "              [--connect-timeout S] [--step S].\n"
    "              Prints capture and its time, peak contact force and torque, buffer force, the\n"
    "              final relative state and one PASS/FAIL line per figure (published, or dockhil's\n"
    "              criterion). Exit status 0 every checked figure passed, 1 a figure failed (a value\n"
    "              the run did not produce, e.g. a capture time without capture, fails), 2 usage/config\n"
    "              (or only the --plot failed), 4 a limit or rig fault. A comparison with a scenario not\n"
    "              in this batch is NOT CHECKED: neither a pass nor a failure (result PASS with a note).\n"
    "              --backend can: against `dockhil-vrig --scenario FILE` on the rig's vcan buses.\n"
    "              --backend multibody: the rig-less reference (no HIL): the two spacecraft and the\n"
    "              mechanisms' contact integrated together, as seed 000's ADAMS co-simulation; no\n"
    "              platform, sensor, compensation or executive, so no --set or --connect-timeout.\n"
    "              --step S: its first contact sub-step (default 1e-5 s), halved until the peak\n"
    "              contact force (up to capture, and over the whole run) changes by < 1 %.\n"
    "              --plot DIR: one PNG per scenario in DIR (force components, relative pose,\n"
    "              legs; tools/plot_scenario.py, matplotlib; the series go to --json or\n"
    "              DIR/scenarios.json).\n";

namespace {

struct ScenarioOptions {
  std::vector<std::string> files;
  std::vector<std::string> overrides;
  std::string json;
  std::string plot;
  bool series = true;
  bool can = false;
  bool multibody = false;
  double connect_timeout_s = 10.0;
  bool connect_timeout_given = false;
  double step_s = 0.0;  ///< --step (multibody only); 0: not given
};

ScenarioOptions parse(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]) != "run") throw UsageError("scenario needs 'run FILE...'");
  ScenarioOptions o;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) { return flagValue(i, argc, argv, flag); };
    if (a == "--set") {
      o.overrides.push_back(value("--set"));
    } else if (a == "--json") {
      o.json = value("--json");
    } else if (a == "--plot") {
      o.plot = value("--plot");
    } else if (a == "--no-series") {
      o.series = false;
    } else if (a == "--backend") {
      const std::string b = value("--backend");
      if (b != "inprocess" && b != "can" && b != "multibody")
        throw UsageError("--backend must be inprocess, can or multibody, not '" + b + "'");
      o.can = b == "can";
      o.multibody = b == "multibody";
    } else if (a == "--connect-timeout") {
      o.connect_timeout_s = parseSeconds("--connect-timeout", value("--connect-timeout"));
      o.connect_timeout_given = true;
    } else if (a == "--step") {
      o.step_s = parseSeconds("--step", value("--step"));
      if (!(o.step_s > 0.0) || o.step_s > 1e-3) throw UsageError("--step: the contact sub-step must be > 0 and at most 1e-3 s");
    } else if (a == "-h" || a == "--help") {
      std::fputs(kScenarioUsage, stdout);
      std::exit(0);
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("unknown option '" + a + "' for scenario run");
    } else {
      o.files.push_back(a);
    }
  }
  if (o.files.empty()) throw UsageError("scenario run needs at least one scenario FILE");
  if (!o.plot.empty() && !o.series) throw UsageError("--plot needs the series (drop --no-series)");
  if (o.multibody) {
    // The rig-less reference has no rig: what configures one would not act.
    if (!o.overrides.empty())
      throw UsageError("--set " + o.overrides.front() +
                       ": --backend multibody has no rig (platform, actuators, sensor, compensation, executive, CAN), "
                       "so the rig's keys do not act on it; change the scenario file instead");
    if (o.connect_timeout_given) throw UsageError("--connect-timeout is a CAN option; --backend multibody has no buses");
  } else if (o.step_s > 0.0) {
    throw UsageError("--step is the multibody backend's contact sub-step; it needs --backend multibody");
  }
  if (o.can && o.files.size() != 1)
    throw UsageError("--backend can runs one scenario per virtual rig session (dockhil-vrig --scenario FILE)");
  return o;
}

void print(const validation::ScenarioResult& r) {
  auto q = [&](const char* k) {
    const auto it = r.quantities.find(k);
    return it == r.quantities.end() ? NAN : it->second;
  };
  std::printf("dockhil scenario %s: %s (%s) [%s]\n", r.id.c_str(), r.name.c_str(), r.source.c_str(), r.backend.c_str());
  // The multibody reference has no executive and no stop: its run ends at capture + end_after_s
  // or at the duration.
  const char* until = r.backend == "multibody" ? "until the run's end" : "until the stop";
  if (r.quantities.count("peak_force_before_run_N") != 0 && (r.loaded_before_run || !r.run_started)) {
    // A load before the run (the tare, the arming) or a session that never reached the run: said
    // here, with the sensor's untared reading and the plant's true force (in process).
    std::printf("  before the run       the F/T sensor read up to %.1f N (untared, in S, its bias included)%s %.3f s into the tare\n",
                q("peak_force_before_run_N"), r.quantities.count("sensor_saturated_before_run") != 0 ? ", saturated," : "",
                q("peak_force_before_run_time_s"));
    if (r.quantities.count("first_contact_before_run_time_s") != 0)
      std::printf("                       plant truth: in contact from %.3f s into the tare, peak %.1f N %.3f s into it\n",
                  q("first_contact_before_run_time_s"), q("peak_true_force_before_run_N"), q("peak_true_force_before_run_time_s"));
    else if (r.quantities.count("peak_true_force_before_run_N") != 0)
      std::printf("                       plant truth: no contact before the run\n");
    // The executive's own measurement (every backend; over CAN the only one besides saturation).
    if (r.quantities.count("tare_drift_N") != 0)
      std::printf("                       the tare's readings: %.2f N of drift between its halves (limit %.2f N)\n",
                  q("tare_drift_N"), q("tare_drift_limit_N"));
    if (r.quantities.count("peak_force_after_tare_before_run_N") != 0)
      std::printf("                       after the tare: tared reading up to %.2f N %.3f s into the tare (limit %.2f N)\n",
                  q("peak_force_after_tare_before_run_N"), q("peak_force_after_tare_before_run_time_s"),
                  q("peak_force_after_tare_limit_N"));
  }
  if (!r.run_started) {
    // No running tick: no peak, no final state (none was measured; 0 would be invented).
    std::printf("  run                  never started: the session faulted before it; no run quantity exists\n");
    if (!r.failure.empty()) std::printf("  FAULT                %s\n", r.failure.c_str());
    for (const auto& f : r.figures) std::printf("  %s\n", f.text.c_str());
    std::printf("  result               %s\n", r.passed ? "PASS" : "FAIL");
    return;
  }
  if (r.captured) {
    std::printf("  captured             yes, at %.3f s\n", r.capture_time_s);
    std::printf("  after capture        peak force %.1f N, torque %.1f N m about the port (%s)\n",
                q("peak_force_after_capture_N"), q("peak_torque_after_capture_Nm"), until);
    if (r.quantities.count("peak_true_latch_force_N") != 0)
      std::printf("  latch (plant truth)  peak force %.1f N\n", q("peak_true_latch_force_N"));
  } else {
    std::printf("  captured             no\n");
  }
  std::printf("  peak contact force   %.1f N (lateral %.1f N, axial %.1f N)%s\n", q("peak_contact_force_N"),
              q("peak_lateral_force_N"), q("peak_axial_force_N"), r.captured ? " up to capture" : "");
  std::printf("  whole run            peak contact force %.1f N (before and after capture, %s)\n",
              q("peak_contact_force_whole_run_N"), until);
  std::printf("  peak contact torque  %.1f N m about the active CoM, %.1f N m about the port\n", q("peak_contact_torque_Nm"),
              q("peak_torque_about_port_Nm"));
  std::printf("  peak buffer force    %.1f N (compression along the docking axis)\n", q("peak_buffer_force_N"));
  std::printf("  final relative state offset %.4f m, z %.4f m, angle %.3f deg, speed %.4f m/s, rate %.3f deg/s\n",
              q("final_offset_m"), q("final_z_m"), q("final_angle_deg"), q("final_speed_mps"), q("final_rate_degps"));
  if (r.quantities.count("peak_stop_force_N") != 0) {
    std::printf("  stop                 peak force %.1f N, torque %.1f N m (return home: %.1f N)", q("peak_stop_force_N"),
                q("peak_stop_torque_Nm"), r.quantities.count("peak_home_force_N") != 0 ? q("peak_home_force_N") : 0.0);
    if (r.quantities.count("gap_at_return_home_m") != 0)
      std::printf("; gap when the return home began (plant truth) %.4f m", q("gap_at_return_home_m"));
    std::printf("\n");
  }
  if (r.quantities.count("min_clearance_m") != 0)
    std::printf("  interference         smallest clearance %.4f m (%s; the check's whole session)\n", q("min_clearance_m"),
                r.min_clearance_parts.c_str());
  if (r.backend == "multibody") {
    // The change is the larger of the two peaks' (up to capture, the whole run): both coarse values.
    std::printf("  reference            rig-less (no HIL): the two bodies and the contact integrated together, no platform,\n"
                "                       sensor, compensation or executive; contact sub-step %.3g s (at %.3g s the peak force\n"
                "                       was %.1f N%s, whole run %.1f N: %.3g %% off), %.0f sub-steps (%.0f in contact), %.3f s simulated\n",
                q("multibody_step_s"), q("multibody_coarse_step_s"), q("multibody_coarse_peak_contact_force_N"),
                r.captured ? " up to capture" : "", q("multibody_coarse_peak_contact_force_whole_run_N"),
                100.0 * q("multibody_peak_change"), q("multibody_substeps"), q("multibody_contact_substeps"), q("final_time_s"));
  }
  if (!r.failure.empty()) std::printf("  FAULT                %s\n", r.failure.c_str());
  for (const auto& f : r.figures) std::printf("  %s\n", f.text.c_str());
  const auto unjudged = std::count_if(r.figures.begin(), r.figures.end(), [](const auto& f) { return !f.judged; });
  std::printf("  result               %s", r.passed ? "PASS" : "FAIL");
  if (unjudged > 0)
    std::printf(" (%ld figure%s NOT CHECKED, neither a pass nor a failure: the partner scenario did not run)",
                static_cast<long>(unjudged), unjudged == 1 ? "" : "s");
  std::printf("\n");
}

}  // namespace

int runScenarioCommand(int argc, char** argv) {
  ScenarioOptions o = parse(argc, argv);
  std::string plot_script;
  if (!o.plot.empty()) {
    plot_script = toolScript("DOCKHIL_PLOT_SCENARIO", "plot_scenario.py");
    if (plot_script.empty()) throw UsageError("--plot: tools/plot_scenario.py not found (set DOCKHIL_PLOT_SCENARIO)");
    std::error_code ec;
    std::filesystem::create_directories(o.plot, ec);
    if (ec) throw UsageError("--plot: cannot create directory '" + o.plot + "': " + ec.message());
    if (o.json.empty()) o.json = (std::filesystem::path(o.plot) / "scenarios.json").string();
  }
  // Written whole or not at all (app::OutputFile): an error before the end (a bad scenario file,
  // a run that throws) leaves an existing FILE as it was; an unwritable place is refused before
  // any run.
  OutputFile json_out(o.json, "--json");
  json_out.open();
  std::vector<validation::ScenarioResult> results;
  for (const std::string& file : o.files) {
    validation::ScenarioSpec spec = validation::loadScenario(file, o.overrides);
    const model::StewartGeometry g = validation::resolveScenario(spec);
    // In process and rig-less the plant's contact is built here; over CAN dockhil-vrig says it.
    printStartupNotes(("dockhil scenario " + file).c_str(), spec.cfg, g, !o.can);
    const model::StewartKinematics kin(g);
    // The rig backends start the top at the compensator's first command: refused before any
    // rig is set up when the mechanisms touch there (the rig-less reference starts at
    // initial.P_in_A, which loadScenario checked).
    if (!o.multibody) validation::refuseStartInContactOnTheRig(spec, kin);
    if (o.multibody) {
      validation::MultibodyOptions mo;
      if (o.step_s > 0.0) mo.contact_step_s = o.step_s;
      results.push_back(validation::runScenarioMultibody(spec, mo, o.series && !o.json.empty()));
      continue;
    }
    if (!o.can) {
      results.push_back(validation::runScenario(spec, kin, o.series && !o.json.empty()));
      continue;
    }
    if (!spec.cfg.can.present) throw config::ConfigError(spec.cfg.file + ": no can: section (needed for --backend can)");
    Buses buses = openBuses(spec.cfg);
    hil::SocketWaiter waiter(buses.raw);
    hil::CanRigOptions ro;
    ro.connect_timeout_s = o.connect_timeout_s;
    hil::CanRig can_rig(spec.cfg.can, buses.ports, waiter, ro);
    try {
      can_rig.configure();
    } catch (const rig::RigError& e) {
      std::fprintf(stderr, "dockhil scenario --backend can: %s\n", e.what());
      return 4;
    }
    results.push_back(validation::runScenario(spec, kin, can_rig, o.series && !o.json.empty()));
    results.back().backend = "can";
  }
  validation::judgeFigures(results);
  nlohmann::json all = nlohmann::json::array();
  bool fault = false, passed = true;
  for (const auto& r : results) {
    print(r);
    all.push_back(validation::toJsonValue(r, o.series));
    if (r.backend == "multibody")
      all.back()["reference"] = "rig-less multibody reference (no HIL): the two bodies and the mechanisms' contact integrated together";
    fault = fault || r.rig_fault;
    passed = passed && r.passed;
  }
  json_out.write(all.dump(2) + "\n");
  json_out.commit();
  if (!o.plot.empty()) {
    std::fflush(stdout);  // the results before the tool's lines
    const std::string cmd = "/usr/bin/python3 " + shellQuoted(plot_script) + " " + shellQuoted(o.json) + " " + shellQuoted(o.plot);
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "dockhil scenario: the plot failed (%s)\n", cmd.c_str());
      // A fault (4) or a failed figure (1) says more than the plot: 2 only when everything else passed.
      if (!fault && passed) return 2;
    }
  }
  return fault ? 4 : (passed ? 0 : 1);
}

}  // namespace dockhil::app
