// dockhil-vrig: the virtual rig on SocketCAN (vcan). Thin: parses arguments, opens the ports and
// runs vrig::VirtualRig until told to stop.
#include <poll.h>
#include <signal.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "app_common.h"
#include "dockhil/contact/geometric_contact.h"
#include "dockhil/validation/scenario.h"
#include "vrig_watch.h"
#include "dockhil/config/rig_config.h"
#include "dockhil/io/can_port.h"
#include "dockhil/io/rig_case.h"
#include "dockhil/validation/validation_run.h"
#include "dockhil/vrig/virtual_rig.h"

namespace {

using dockhil::app::UsageError;
constexpr int kExitOk = 0;
constexpr int kExitRuntime = dockhil::app::kExitRuntime;

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

const char* kUsage =
    "Usage: dockhil-vrig [options]\n"
    "\n"
    "The virtual rig: six emulated CiA 402 leg drives (CSP), the platform's dynamics (leg\n"
    "actuators, forward kinematics, spring-rebound contact device) and an emulated F/T sensor,\n"
    "on the SocketCAN interfaces named in the configuration's can.buses (vcan0..vcan5 in\n"
    "config/validation.yaml). The platform starts at rest at the scenario's start pose.\n"
    "\n"
    "Options:\n"
    "  --config FILE        Rig configuration.\n"
    "%s"
    "  --scenario FILE      A docking scenario (config/scenarios/*.yaml, docs/scenarios.md) instead of\n"
    "                       --config: its rig, spacecraft, start pose and geometric contact (what\n"
    "                       `dockhil scenario run FILE --backend can` needs).\n"
    "  --set KEY=VALUE      Override a configuration key (repeatable), e.g. --set can.clock=free.\n"
    "  --case KEY=VALUE[;KEY=VALUE...]  Lockstep: one more rig case (repeatable), the configuration\n"
    "                       with these keys, e.g. --case contact.stiffness_N_per_m=5e4: the devices\n"
    "                       a real rig would have mounted by hand. Case 0 is the configuration. A\n"
    "                       master session that asks for a case (dockhil calibrate --case ...\n"
    "                       --backend can) by the fingerprint of its rig-side parameters gets the\n"
    "                       first case that matches and the rig's confirmation, or \"no such case\"\n"
    "                       (the rig keeps its case). Not with --scenario; can.* keys refused.\n"
    "  --session-seeds      Lockstep: the F/T noise of the n-th master session (0 the first) on\n"
    "                       sensor.seed + n, new noise every session as on a real rig (dockhil\n"
    "                       calibrate --repeats N --backend can: the search's k-th run on\n"
    "                       sensor.seed + k, as in process; with --case, n counts the sessions of\n"
    "                       every case, each on its own case's sensor.seed + n). Default: every\n"
    "                       session on sensor.seed.\n"
    "  --clock MODE         lockstep: advance one period per SYNC round and acknowledge it\n"
    "                       (deterministic; what `dockhil validate --backend can` needs);\n"
    "                       free: run in real time. Default: can.clock of the configuration.\n"
    "  --nodes LIST         Emulate only the drives with these node ids, e.g. 2-6 or 1,3-6 (default:\n"
    "                       all six); the others are real or third-party drives on the same buses\n"
    "                       (docs/devices.md). Lockstep acknowledgements go on can.lockstep_ack_bus.\n"
    "  --fault SPEC         Inject a fault (repeatable). SPEC is KIND[@T][:ARG]:\n"
    "%s"
    "  --idle-exit S        Exit when no frame arrived for S seconds of real time (0: never;\n"
    "                       counted from the first frame, or from the start if none came).\n"
    "  --quiet              Print nothing but errors.\n"
    "  --can-log FILE       Record every CAN frame the rig sends and receives, candump log format\n"
    "                       (docs/can.md); a path that cannot be opened is exit 2.\n"
    "  --report FILE        At exit, write JSON about every drive: state, error code, when it left\n"
    "                       Operation Enabled and how long after the master's last heartbeat,\n"
    "                       its leg length then and now, the stroke, and a compliant mount's\n"
    "                       overload (contact.mount; tests, see test/vcan).\n"
    "  --free-after-idle S  Lockstep: once no frame arrived for S seconds of real time (after a\n"
    "                       drive was enabled), go on in real time, as a real rig's clock does\n"
    "                       when its master dies (drive timers such as the heartbeat consumer\n"
    "                       run on).\n"
    "  --exit-after-stop S  Exit S seconds of rig time after every drive that was enabled in the\n"
    "                       current master session has stopped (fault, quick stop, disabled), e.g.\n"
    "                       after the master died; a new session (the master's boot-up) starts\n"
    "                       afresh, so an earlier session's orderly end does not count.\n"
    "  -h, --help           This text.\n"
    "\n"
    "By hand (see docs/vcan.md): on a kernel with vcan, `sudo ip link add vcan0 type vcan &&\n"
    "sudo ip link set vcan0 up` for vcan0..vcan5; without SocketCAN run everything inside\n"
    "`bash tools/with-vcan.sh -- ...`. Then start dockhil-vrig, watch with `candump -td any`,\n"
    "poke it with cansend, e.g. `cansend vcan5 064#0B00000000000000` starts the F/T stream\n"
    "(free clock) and `cansend vcan0 000#8201` resets drive 1.\n"
    "\n"
    "Exit status: 0 stopped (signal or --idle-exit), 2 bad usage or configuration, 3 runtime\n"
    "error (e.g. an interface that does not exist).\n";

struct Options {
  std::string config;  // "": the default lookup (app::resolveConfig)
  std::string scenario;  // a scenario file instead of the configuration
  std::vector<std::string> overrides;
  std::string clock;
  std::string nodes;  // "": all
  std::vector<dockhil::vrig::Fault> faults;
  double idle_exit_s = 0.0;
  std::string report;
  double exit_after_stop_s = -1.0;
  double free_after_idle_s = 0.0;
  bool quiet = false;
  bool session_seeds = false;
  std::string can_log;  // "": no CAN record
  std::vector<std::string> cases;  // --case specs: rig cases 1..N
};

void printUsage(FILE* f) {
  const std::string config_help = dockhil::app::defaultConfigHelp("                       ");
  std::fprintf(f, kUsage, config_help.c_str(), dockhil::vrig::faultKindsHelp());
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) { return dockhil::app::flagValue(i, argc, argv, flag); };
    if (dockhil::app::rigFlag(a, i, argc, argv, o.config, o.overrides)) {
      continue;
    } else if (a == "--scenario") {
      o.scenario = value("--scenario");
    } else if (a == "--case") {
      o.cases.push_back(value("--case"));
      const std::vector<std::string> kv = dockhil::app::splitCase(o.cases.back());
      if (kv.empty()) throw UsageError("--case needs KEY=VALUE[;KEY=VALUE...], not '" + o.cases.back() + "'");
      for (const std::string& k : kv) {
        if (k.find('=') == std::string::npos)
          throw UsageError("--case needs KEY=VALUE[;KEY=VALUE...], not '" + o.cases.back() + "'");
        if (k.rfind("can.", 0) == 0)
          throw UsageError("--case '" + o.cases.back() + "': " + k.substr(0, k.find('=')) +
                           ": a case cannot change the rig's buses (can.*)");
      }
    } else if (a == "--clock") {
      o.clock = value("--clock");
      if (o.clock != "lockstep" && o.clock != "free")
        throw UsageError("--clock must be lockstep or free, not '" + o.clock + "'");
    } else if (a == "--nodes") {
      o.nodes = value("--nodes");
    } else if (a == "--fault") {
      try {
        o.faults.push_back(dockhil::vrig::parseFault(value("--fault")));
      } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--fault: ") + e.what());
      }
    } else if (a == "--idle-exit") {
      o.idle_exit_s = dockhil::app::parseSeconds("--idle-exit", value("--idle-exit"), /*allow_zero=*/true);
    } else if (a == "--report") {
      o.report = value("--report");
      if (o.report.empty()) throw UsageError("--report needs a file name");
    } else if (a == "--free-after-idle") {
      o.free_after_idle_s = dockhil::app::parseSeconds("--free-after-idle", value("--free-after-idle"));
    } else if (a == "--exit-after-stop") {
      o.exit_after_stop_s = dockhil::app::parseSeconds("--exit-after-stop", value("--exit-after-stop"), true);
    } else if (a == "--can-log") {
      o.can_log = value("--can-log");
      if (o.can_log.empty()) throw UsageError("--can-log needs a file name");
    } else if (a == "--session-seeds") {
      o.session_seeds = true;
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (a == "-h" || a == "--help") {
      printUsage(stdout);
      std::exit(kExitOk);
    } else {
      throw UsageError("unknown option '" + a + "'");
    }
  }
  return o;
}

/// --nodes LIST ("2-6", "1,3-6") -> which legs the rig emulates; every id must be a configured drive.
std::array<bool, dockhil::model::kNumLegs> parseNodes(const std::string& list, const dockhil::config::CanConfig& can) {
  std::array<bool, dockhil::model::kNumLegs> on{};
  auto bad = [&](const std::string& why) { throw UsageError("--nodes " + list + ": " + why); };
  auto id = [&](const std::string& t) {
    std::size_t used = 0;
    int v = -1;
    try {
      v = std::stoi(t, &used, 0);
    } catch (const std::exception&) {
      used = 0;
    }
    if (t.empty() || used != t.size() || v < 1 || v > 127) bad("'" + t + "' is not a node id 1..127");
    return v;
  };
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = list.find(',', start);
    const std::string item = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const std::size_t dash = item.find('-');
    const int lo = id(dash == std::string::npos ? item : item.substr(0, dash));
    const int hi = dash == std::string::npos ? lo : id(item.substr(dash + 1));
    if (hi < lo) bad("range " + item + " is empty");
    for (int n = lo; n <= hi; ++n) {
      bool found = false;
      for (int i = 0; i < dockhil::model::kNumLegs; ++i)
        if (can.master.drives[static_cast<std::size_t>(i)].node_id == n) on[static_cast<std::size_t>(i)] = found = true;
      if (!found) bad("node " + std::to_string(n) + " is not one of can.drives");
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return on;
}

double monotonicSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

int run(const Options& o) {
  using namespace dockhil;
  std::vector<std::string> overrides = o.overrides;
  if (!o.clock.empty()) overrides.push_back("can.clock=" + o.clock);
  app::LoadedRig loaded;
  if (o.scenario.empty()) {
    loaded = app::loadRig(o.config, overrides);
  } else {
    if (!o.config.empty()) throw app::UsageError("--scenario and --config do not go together (the scenario names its rig)");
    validation::ScenarioSpec spec = validation::loadScenario(o.scenario, overrides);
    loaded.geometry = validation::resolveScenario(spec);
    loaded.cfg = spec.cfg;
    loaded.kin = std::make_unique<model::StewartKinematics>(loaded.geometry);
    validation::refuseStartInContactOnTheRig(spec, *loaded.kin);  // as the master does: never tare under load
  }
  const config::RigConfig& cfg = loaded.cfg;
  if (!cfg.can.present) throw config::ConfigError(cfg.file + ": no can: section (the virtual rig needs its buses)");
  const model::StewartKinematics& kin = *loaded.kin;
  const model::Pose start = config::scenarioStartPose(cfg, kin);
  std::array<bool, model::kNumLegs> emulated{true, true, true, true, true, true};
  if (!o.nodes.empty()) emulated = parseNodes(o.nodes, cfg.can);  // before the buses: a bad flag is exit 2
  if (!o.cases.empty() && !o.scenario.empty()) throw UsageError("--case goes with --config, not --scenario");
  if (!o.cases.empty() && cfg.can.clock != config::RigClock::kLockstep)
    throw UsageError("--case needs the lockstep clock (a master asks for a case between lockstep sessions)");
  // The rig cases (before the buses: a bad one is exit 2): 0 the configuration, k the
  // configuration with the k-th --case's keys.
  std::vector<app::LoadedRig> extra;
  extra.reserve(o.cases.size());
  for (const std::string& spec : o.cases) {
    std::vector<std::string> ov = overrides;
    for (const std::string& kv : app::splitCase(spec)) ov.push_back(kv);
    try {
      extra.push_back(app::loadRig(o.config, ov));
    } catch (const config::ConfigError& e) {
      throw config::ConfigError("--case '" + spec + "': " + e.what());
    }
  }
  std::vector<const app::LoadedRig*> cases{&loaded};
  for (const auto& r : extra) cases.push_back(&r);
  std::vector<std::uint32_t> fingerprints;
  for (const auto* c : cases) fingerprints.push_back(config::rigCaseFingerprint(c->cfg));
  // A drive fault on a leg this rig does not emulate would do nothing and still be reported as fired.
  for (const auto& f : o.faults) {
    const bool drive_fault = f.kind == vrig::Fault::Kind::kDriveEmcy || f.kind == vrig::Fault::Kind::kHeartbeatStop ||
                             f.kind == vrig::Fault::Kind::kDriveJam;
    if (f.kind == vrig::Fault::Kind::kSensorEmcy && cfg.can.sensor.profile != io::FtProfile::kCanopen)
      throw UsageError(std::string("--fault sensor-emcy: the F/T sensor is not a CANopen device (can.sensor.profile ") +
                       io::toString(cfg.can.sensor.profile) + ")");
    if (drive_fault && !emulated[static_cast<std::size_t>(f.index)])
      throw UsageError(std::string("--fault ") + vrig::toString(f.kind) + ": leg " + std::to_string(f.index + 1) +
                       " is not emulated by this rig (--nodes " + o.nodes + ")");
  }
  // The record is opened (a bad path refused, exit 2) before the buses.
  std::unique_ptr<io::CanRecorder> can_record = app::openCanRecord(o.can_log, "--can-log");
  app::Buses buses;
  try {
    buses = app::openBuses(cfg);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "dockhil-vrig: %s\n", e.what());
    return kExitRuntime;
  }
  if (can_record) {
    app::recordBuses(*can_record, buses);
    can_record->start();
  }
  struct RecordEnd {  // stopped and reported on every way out
    io::CanRecorder* r;
    bool quiet;
    ~RecordEnd() {
      if (r == nullptr) return;
      r->stop();
      app::reportCanRecord(*r, "dockhil-vrig", quiet);
    }
  } record_end{can_record.get(), o.quiet};
  app::DriveWatch watch(cfg, kin, buses.ports);
  const std::vector<io::CanPort*>& ports = watch.ports();
  std::vector<pollfd> pfds;
  for (const auto* sp : buses.raw) pfds.push_back(pollfd{sp->fd(), POLLIN, 0});

  std::size_t current = 0;
  int restarts_before = 0;  // session restarts counted by the rigs a case change replaced
  auto makeRig = [&](std::size_t k) {
    const app::LoadedRig& c = *cases[k];
    const model::Pose at = k == 0 ? start : config::scenarioStartPose(c.cfg, *c.kin);
    auto r = std::make_unique<vrig::VirtualRig>(c.cfg, *c.kin, ports, at);
    watch.attach(*r);
    r->emulateOnly(emulated);
    r->setSessionSeeds(o.session_seeds, restarts_before);  // the process's session count goes on
    for (const auto& f : o.faults) r->schedule(f);
    r->powerOn();
    return r;
  };
  // One line of a rig's counters (since its last power-on: the present master session's), naming
  // its case when the rig has a case list.
  auto printCounters = [&](const char* what, const vrig::VirtualRig& r, std::size_t k) {
    const auto& s = r.stats();
    char which[48] = "";
    if (cases.size() > 1) std::snprintf(which, sizeof which, " (rig case %zu)", k);
    std::printf("dockhil-vrig: %s at rig time %.3f s%s: %llu rounds, %llu frames in, %llu F/T samples out, "
                "%llu acks, %llu faults fired, %llu sends dropped\n",
                what, r.time(), which, static_cast<unsigned long long>(s.ticks),
                static_cast<unsigned long long>(s.frames_received), static_cast<unsigned long long>(s.sensor_samples_sent),
                static_cast<unsigned long long>(s.acks_sent), static_cast<unsigned long long>(s.faults_fired),
                static_cast<unsigned long long>(s.tx_dropped));
    std::fflush(stdout);
  };
  std::unique_ptr<vrig::VirtualRig> rig_owner = makeRig(0);
  const bool lockstep = rig_owner->lockstep();
  vrig::VirtualRig* rig = rig_owner.get();
  if (!o.quiet) {
    std::printf("dockhil-vrig: %zu buses (", cfg.can.buses.size());
    for (std::size_t i = 0; i < cfg.can.buses.size(); ++i)
      std::printf("%s%s", i ? "," : "", cfg.can.buses[i].interface.c_str());
    std::string nodes;
    for (int i = 0; i < model::kNumLegs; ++i)
      if (rig->emulated(i))
        nodes += (nodes.empty() ? "" : ",") + std::to_string(cfg.can.master.drives[static_cast<std::size_t>(i)].node_id);
    std::printf("), drives (nodes %s) powered on, F/T sensor on %s, clock %s, %zu fault(s) scheduled\n", nodes.c_str(),
                cfg.can.buses[static_cast<std::size_t>(cfg.can.sensor_bus)].interface.c_str(),
                lockstep ? "lockstep" : "free", o.faults.size());
    for (std::size_t k = 1; k < cases.size(); ++k)
      std::printf("dockhil-vrig: rig case %zu: %s (fingerprint 0x%08x)\n", k, o.cases[k - 1].c_str(),
                  static_cast<unsigned>(fingerprints[k]));
    std::fflush(stdout);
  }
  // The start-up notes (a contact geometry whose query allocates in the plant's step, the
  // URDF's unchecked <collision>): said once per rig case.
  for (std::size_t k = 0; k < cases.size(); ++k) {
    app::printStartupNotes("dockhil-vrig", cases[k]->cfg, cases[k]->geometry, true,
                           cases.size() > 1 ? "rig case " + std::to_string(k) : std::string());
  }

  struct sigaction sa{};
  sa.sa_handler = onSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const double t0 = monotonicSeconds();
  double last_frame = t0;
  bool stream_reported = false;
  long overloads_reported = 0;  // the present rig's mount overloads already named (per session)
  int restarts_seen = 0;  // VirtualRig::sessionRestarts() last reported
  bool went_free = false;  // --free-after-idle: lockstep until the master went quiet, then real time
  double free_wall0 = 0.0, free_rig0 = 0.0;
  while (!g_stop) {
    const int timeout_ms = lockstep && !went_free ? 100 : 1;  // free: advance about every millisecond
    const int n = ::poll(pfds.data(), pfds.size(), timeout_ms);
    if (n < 0 && errno != EINTR) {
      std::fprintf(stderr, "dockhil-vrig: poll: %s\n", std::strerror(errno));
      return kExitRuntime;
    }
    const double now = monotonicSeconds();
    int handled = 0;
    if (!lockstep) {
      // In slices of at most 10 ms with the frames handled in between: when the plant runs
      // slower than real time (a loaded machine, a QEMU guest), frames are taken at most a slice
      // after they arrived, rather than after the whole backlog was integrated (which would
      // stretch the gaps between heartbeats and fault the drives' consumers).
      const double target = now - t0;
      while (rig->time() < target - 1e-9 && !g_stop) {
        rig->advanceTo(std::min(target, rig->time() + 0.010));
        handled += rig->poll();
      }
    }
    // Lockstep with a silent master (killed, hung): the rig clock goes on in real time, as a real
    // rig's does, so that the drives' heartbeat consumers can act (--free-after-idle). The frames
    // waiting are handled first: a guest that stalled for longer than S (the master alive, its
    // frames queued) takes them instead of going free under a live master.
    if (went_free) rig->advanceTo(free_rig0 + (now - free_wall0));
    handled += rig->poll();
    if (handled > 0) last_frame = now;
    if (lockstep && !went_free && handled == 0 && o.free_after_idle_s > 0.0 && watch.anyEnabled() &&
        now - last_frame > o.free_after_idle_s) {
      went_free = true;
      free_wall0 = now;
      free_rig0 = rig->time();
      watch.wentFree(free_rig0);
      if (!o.quiet) {
        std::printf("dockhil-vrig: no frame for %.3f s: rig time goes on in real time from %.4f s\n",
                    now - last_frame, free_rig0);
        std::fflush(stdout);
      }
    }
    std::uint32_t asked = 0;
    if (rig->takeCaseRequest(asked)) {
      // A master asks for a rig case (io/rig_case.h): the first of the list that matches is
      // mounted (a new rig of that case, at rest at its start pose, as a fresh session gives),
      // and the reply says what runs now. No match: the rig keeps its case and says so.
      std::size_t k = 0;
      while (k < fingerprints.size() && fingerprints[k] != asked) ++k;
      const bool found = k < fingerprints.size();
      if (found && k != current) {
        // The counters are the rig's since its last power-on (a session's): the replaced rig's
        // go with it, so they are printed here.
        if (!o.quiet) printCounters("case change", *rig, current);
        restarts_before += rig->sessionRestarts();
        rig_owner = makeRig(k);
        overloads_reported = 0;
        rig = rig_owner.get();
        current = k;
      }
      io::RigCaseReply reply;
      reply.fingerprint = fingerprints[current];
      reply.index = found ? static_cast<std::uint16_t>(current) : io::kRigCaseNone;
      reply.cases = static_cast<std::uint16_t>(fingerprints.size());
      ports[static_cast<std::size_t>(cfg.can.ack_bus)]->send(io::encodeRigCaseReply(cfg.can.lockstep_ack_id, reply));
      if (!o.quiet) {
        if (found)
          std::printf("dockhil-vrig: master asked for rig case 0x%08x: running case %zu%s%s\n", static_cast<unsigned>(asked),
                      current, current == 0 ? " (the configuration)" : ": ", current == 0 ? "" : o.cases[current - 1].c_str());
        else
          std::printf("dockhil-vrig: master asked for rig case 0x%08x: no such case (still case %zu)\n",
                      static_cast<unsigned>(asked), current);
        std::fflush(stdout);
      }
    }
    if (restarts_before + rig->sessionRestarts() != restarts_seen) {
      restarts_seen = restarts_before + rig->sessionRestarts();
      stream_reported = false;
      overloads_reported = 0;
      if (!o.quiet) {
        std::printf("dockhil-vrig: new master session (%d): drives re-booted, platform at the start pose, rig time 0\n",
                    restarts_seen + 1);
        std::fflush(stdout);
      }
    }
    // The compliant mount's contact force beyond sensor.range_force_N: the F/T device reports
    // saturation from now on (the executive faults on it as on any saturated sensor), and the rig
    // names the cause, which the sensor's overload bit cannot (even with --quiet: it ends the run).
    if (const model::PlatformMechanics::MountOverload& ov = rig->mechanics().mountOverload();
        ov.count > 0 && overloads_reported == 0) {
      overloads_reported = ov.count;
      std::fprintf(stderr,
                   "dockhil-vrig: plant: contact force %.4g N at rig time %.4f s beyond sensor.range_force_N %.4g N "
                   "(contact.mount's stability assumption): the F/T sensor reports saturation from now on\n",
                   ov.first_force_N, ov.first_time_s, ov.limit_N);
      std::fflush(stderr);
    }
    if (!o.quiet && !stream_reported && rig->stats().stream_started_s >= 0.0) {
      std::printf("dockhil-vrig: F/T stream started at rig time %.3f s\n", rig->stats().stream_started_s);
      std::fflush(stdout);
      stream_reported = true;
    }
    if (watch.observe(o.quiet) && o.exit_after_stop_s >= 0.0 &&
        rig->time() - watch.allStoppedS() >= o.exit_after_stop_s)
      break;
    if (o.idle_exit_s > 0.0 && now - last_frame > o.idle_exit_s) break;
  }
  if (!o.report.empty()) {
    const std::string j = watch.json();
    FILE* f = std::fopen(o.report.c_str(), "w");
    bool written = f != nullptr && std::fwrite(j.data(), 1, j.size(), f) == j.size();
    if (f != nullptr && std::fclose(f) != 0) written = false;
    if (!written) {
      std::fprintf(stderr, "dockhil-vrig: cannot write the report '%s': %s\n", o.report.c_str(), std::strerror(errno));
      return kExitRuntime;
    }
  }
  if (!o.quiet) printCounters("stopped", *rig, current);
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return dockhil::app::guardedMain("dockhil-vrig", [&] { return run(parse(argc, argv)); });
}
