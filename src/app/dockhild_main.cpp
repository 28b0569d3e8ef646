// dockhild: the real-time executive on the test-rig PC. Thin: parses arguments, opens the
// buses, sets up real time, runs exec::Executive at its fixed rate and writes the run summary.
#include <signal.h>

#include <pthread.h>

#include <atomic>
#include <time.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app_common.h"
#include "command_listener.h"
#include "daemon_support.h"
#include "thread_failure.h"
#include "dockhil/config/rig_config.h"
#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_runner.h"
#include "dockhil/exec/loop_timing.h"
#include "dockhil/exec/realtime.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/rig/rig.h"
#include "dockhil/io/can_port.h"
#include "dockhil/io/can_record.h"

namespace {

using dockhil::app::UsageError;
constexpr int kExitDone = 0;
constexpr int kExitRuntime = dockhil::app::kExitRuntime;
constexpr int kExitFault = 4;
constexpr int kExitLinkLost = 5;
constexpr int kExitThread = dockhil::app::kExitThread;

const char* kUsage =
    "Usage: dockhild [options]\n"
    "\n"
    "The real-time executive of the dockhil HIL docking rig: CiA 402 boot of the six leg drives,\n"
    "homing, tare, the docking scenario at the configured rate (F/T sensor -> spacecraft dynamics ->\n"
    "D(s) compensation -> Stewart IK -> drives), safe stop; LCM telemetry and authenticated LCM\n"
    "commands (arm, start, stop, reset, tare). See docs/executive.md.\n"
    "\n"
    "Options:\n"
    "  --config FILE        Rig configuration (default: see below).\n"
    "  --set KEY=VALUE      Override a configuration key (repeatable).\n"
    "  --summary FILE       Write the run summary (JSON) here (default: executive.summary_file).\n"
    "  --log FILE           Write the complete LCM log of every published message here, from the\n"
    "                       publisher thread (default: executive.telemetry.log_file; needs a\n"
    "                       telemetry URL, memq:// publishes nowhere but still logs).\n"
    "  --can-log FILE       Record every CAN frame the daemon sends and receives, with its\n"
    "                       timestamp, in candump's log format (canplayer, cantools), from a\n"
    "                       writer thread fed by lock-free rings; lost frames are counted in the\n"
    "                       summary (can_record) and warned about. Default:\n"
    "                       executive.can_log_file (none). See docs/can.md.\n"
    "  --exit-on-fault      Leave the loop 0.2 s after a fault latched (tests, CI); default: hold\n"
    "                       in fault until a reset command or a signal.\n"
    "  --max-time S         Leave the loop after S seconds of executive time whatever the state.\n"
    "  --connect-timeout S  Lockstep: seconds to wait for the virtual rig (default 10).\n"
    "  --state-dir DIR      Where the last accepted command counter of each sender is kept, so\n"
    "                       that a restart does not let recorded commands be replayed (default:\n"
    "                       executive.commands.state_dir, /var/lib/dockhil; must exist).\n"
    "  --quiet              Print only the summary line and errors.\n"
    "  --throw-in-tick S    Fault injection (tests): the first tick at or after S seconds of\n"
    "                       executive time throws std::logic_error (as a programming error\n"
    "                       would), to exercise the exit-6 path end to end.\n"
    "  --throw-in-can-writer N  Fault injection (tests): the CAN record's writer thread throws\n"
    "                       once it has written N lines (needs a CAN record): exit 6.\n"
    "  -h, --help           This text.\n"
    "\n"
    "Signals: SIGINT/SIGTERM once = safe stop (smooth return to the home pose, then exit 0);\n"
    "twice = immediate quick stop (operator fault, exit 4). A crash leaves the drives to their\n"
    "heartbeat consumer (0x1016, can.heartbeat.drive_consumer_ms), which stops them.\n"
    "\n"
    "Exit status: 0 done (or safely stopped), 2 bad usage or configuration, 3 runtime error (CAN\n"
    "interface, real-time set-up with executive.realtime.enforce), 4 ended in a fault (the\n"
    "summary and stderr name the cause), 5 the lockstep virtual rig stopped answering, 6 an\n"
    "exception escaped a daemon thread: the loop (a programming error: the rig is quick-stopped\n"
    "first) or a helper (command listener, telemetry publisher, event printer: the executive is\n"
    "quick-stopped); stderr and the summary (thread_failure) name the thread and why.\n";

struct Options {
  std::string config;  ///< "" = the default lookup (app::resolveConfig)
  std::vector<std::string> overrides;
  std::string summary;
  std::string log;
  std::string can_log;  ///< "" = no CAN record
  bool exit_on_fault = false;
  double max_time_s = 0.0;
  double connect_timeout_s = 10.0;
  std::string state_dir;  ///< "" = executive.commands.state_dir
  double throw_in_tick_s = -1.0;  ///< >= 0: fault injection (ThrowingRig)
  long throw_in_can_writer = 0;   ///< > 0: fault injection (CanRecorder::throwAfterLines)
  bool quiet = false;
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) { return dockhil::app::flagValue(i, argc, argv, flag); };
    if (dockhil::app::rigFlag(a, i, argc, argv, o.config, o.overrides)) {
      continue;
    } else if (a == "--summary") {
      o.summary = value("--summary");
    } else if (a == "--log") {
      o.log = value("--log");
      if (o.log.empty()) throw UsageError("--log needs a file name");
    } else if (a == "--can-log") {
      o.can_log = value("--can-log");
      if (o.can_log.empty()) throw UsageError("--can-log needs a file name");
    } else if (a == "--exit-on-fault") {
      o.exit_on_fault = true;
    } else if (a == "--max-time") {
      o.max_time_s = dockhil::app::parseSeconds("--max-time", value("--max-time"));
    } else if (a == "--connect-timeout") {
      o.connect_timeout_s = dockhil::app::parseSeconds("--connect-timeout", value("--connect-timeout"));
    } else if (a == "--state-dir") {
      o.state_dir = value("--state-dir");
      if (o.state_dir.empty()) throw UsageError("--state-dir needs a directory");
    } else if (a == "--throw-in-can-writer") {
      const std::string n = value("--throw-in-can-writer");
      char* end = nullptr;
      const long v = std::strtol(n.c_str(), &end, 10);
      if (end == n.c_str() || *end != '\0' || v < 1)
        throw UsageError("--throw-in-can-writer needs a positive number of lines, not '" + n + "'");
      o.throw_in_can_writer = v;
    } else if (a == "--throw-in-tick") {
      o.throw_in_tick_s = dockhil::app::parseSeconds("--throw-in-tick", value("--throw-in-tick"), true);
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      std::fputs(dockhil::app::defaultConfigHelp("  ").c_str(), stdout);
      std::exit(kExitDone);
    } else {
      throw UsageError("unknown option '" + a + "'");
    }
  }
  return o;
}

// Only the loop thread takes SIGINT/SIGTERM (the helper threads block them), and the handler
// touches nothing but lock-free atomics.
std::atomic<dockhil::exec::Executive*> g_exec{nullptr};
std::atomic<int> g_signals{0};
void onSignal(int) {
  const int n = g_signals.fetch_add(1) + 1;
  if (auto* ex = g_exec.load()) ex->requestStop(n >= 2);
}

/// Starts the helper threads with SIGINT/SIGTERM blocked (they inherit the mask) and before the
/// loop thread gets its real-time priority and affinity (they inherit those too), pinned to
/// executive.realtime.helper_cpu when that is set (away from the loop's CPU). A pinning that
/// fails is returned (a problem of the real-time set-up: refused with enforce, reported without).
std::string startHelpers(dockhil::app::DaemonSink& sink, dockhil::app::CommandListener& commands,
                         dockhil::io::CanRecorder* can_record, dockhil::app::ThreadFailure& failure,
                         int helper_cpu) {
  const dockhil::exec::ScopedAffinity pinned(helper_cpu);
  sigset_t block, old;
  sigemptyset(&block);
  sigaddset(&block, SIGINT);
  sigaddset(&block, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &block, &old);
  sink.start();
  commands.start();
  // The record's writer is a helper thread like the others: an exception in it is reported
  // (stderr, summary) and stops the session safely (quick stop, exit 6).
  if (can_record != nullptr)
    can_record->start(0.005, [&failure](const std::function<void()>& body) {
      dockhil::app::runGuarded(&failure, "CAN record writer", body);
    });
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  return pinned.problem();
}

/// CAN-in to CAN-out latency (free clock only): from the kernel receive time of the F/T sample a
/// tick used to the end of that tick (its RPDOs and SYNC handed to the kernel), both
/// CLOCK_REALTIME. Real-time safe.
class IoLatencyProbe final : public dockhil::exec::TickObserver {
 public:
  explicit IoLatencyProbe(const dockhil::hil::CanRig& rig) : rig_(rig) {}
  void afterTick(const dockhil::exec::Executive& /*ex*/) noexcept override {
    if (rig_.lockstep()) return;
    const dockhil::io::FtReading r = rig_.sensor().latest();
    if (!r.fresh || r.timestamp_ns <= 0) return;
    timespec now{};
    clock_gettime(CLOCK_REALTIME, &now);
    const std::int64_t now_ns = static_cast<std::int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
    hist_.record(static_cast<double>(now_ns - r.timestamp_ns) * 1e-3);
  }
  [[nodiscard]] const dockhil::exec::DurationHistogram& histogram() const { return hist_; }

 private:
  const dockhil::hil::CanRig& rig_;
  dockhil::exec::DurationHistogram hist_;
};

/// --throw-in-tick: the rig as the executive sees it, forwarding everything to the CAN rig, except
/// that read() throws once the executive time reaches at_s: an exception escaping a tick.
class ThrowingRig final : public dockhil::rig::RigInterface {
 public:
  ThrowingRig(dockhil::rig::RigInterface& inner, double at_s) : inner_(inner), at_s_(at_s) {}
  void configure() override { inner_.configure(); }
  void activate(double t_s) override { inner_.activate(t_s); }
  void startSensor(double t_s) override { inner_.startSensor(t_s); }
  void quickStop() override { inner_.quickStop(); }
  void reset(double t_s) override { inner_.reset(t_s); }
  void shutdown() override { inner_.shutdown(); }
  const dockhil::rig::RigInput& read(double t_s) override {
    if (at_s_ >= 0.0 && t_s >= at_s_ - 1e-9) {
      at_s_ = -1.0;
      throw std::logic_error("injected by --throw-in-tick at t = " + std::to_string(t_s) + " s");
    }
    return inner_.read(t_s);
  }
  void write(double t_s, const dockhil::model::LegVector* targets_m) override { inner_.write(t_s, targets_m); }
  [[nodiscard]] bool pacesLoop() const override { return inner_.pacesLoop(); }
  bool endCycle() override { return inner_.endCycle(); }
  [[nodiscard]] const char* why() const override { return inner_.why(); }

 private:
  dockhil::rig::RigInterface& inner_;
  double at_s_;
};

int run(const Options& o) {
  using namespace dockhil;
  app::LoadedRig loaded = app::loadRig(o.config, o.overrides);
  if (!o.log.empty()) loaded.cfg.executive.telemetry.log_file = o.log;
  if (!o.state_dir.empty()) loaded.cfg.executive.commands.state_dir = o.state_dir;
  const config::RigConfig& cfg = loaded.cfg;
  if (!cfg.can.present) throw config::ConfigError(cfg.file + ": no can: section (the daemon needs its buses)");
  if (!cfg.executive.present) throw config::ConfigError(cfg.file + ": no executive: section");
  const model::StewartGeometry& geometry = loaded.geometry;
  // The daemon drives the rig over CAN: no plant, so no contact geometry, in this process.
  app::printStartupNotes("dockhild", cfg, geometry, false);
  const model::StewartKinematics& kin = *loaded.kin;
  // A bad key, rig id or state directory, or a corrupt counter file, is refused before the
  // buses are touched.
  std::unique_ptr<exec::CommandVerifier> verifier = app::makeCommandVerifier(cfg);
  // The CAN record file is opened (and a bad path refused, exit 2) before the buses are touched.
  // --can-log overrides executive.can_log_file.
  std::unique_ptr<io::CanRecorder> can_record =
      !o.can_log.empty() ? app::openCanRecord(o.can_log, "--can-log")
                         : app::openCanRecord(cfg.executive.can_log_file, cfg.file + ": executive.can_log_file", true);
  if (o.throw_in_can_writer > 0) {
    if (!can_record) throw UsageError("--throw-in-can-writer needs a CAN record (--can-log or executive.can_log_file)");
    can_record->throwAfterLines(static_cast<std::uint64_t>(o.throw_in_can_writer));
  }
  app::Buses buses = app::openBuses(cfg);
  if (can_record) app::recordBuses(*can_record, buses);
  hil::SocketWaiter waiter(buses.raw);
  hil::CanRigOptions lo;
  lo.connect_timeout_s = o.connect_timeout_s;
  lo.master_clock = hil::steadySeconds;  // free clock: CANopen timeouts in wall time
  hil::CanRig rig(cfg.can, buses.ports, waiter, lo);
  ThrowingRig throwing(rig, o.throw_in_tick_s);
  rig::RigInterface& loop_rig = o.throw_in_tick_s >= 0.0 ? static_cast<rig::RigInterface&>(throwing) : rig;

  // A helper thread that fails quick-stops the executive and ends the loop (the runner leaves a
  // fault after fault_hold_s once a signal was counted); the exit status is then kExitThread.
  app::ThreadFailure failure([] {
    if (auto* e = g_exec.load()) e->requestStop(true);
    g_signals.fetch_add(1);
  });
  app::DaemonSink sink(cfg, geometry, &failure);
  exec::Executive ex(cfg, kin, loop_rig, &sink);
  app::ExecutiveTarget command_target(ex);
  app::CommandListener commands(cfg.executive.telemetry.url, cfg.executive.commands.channel, std::move(verifier),
                                command_target, &failure);
  IoLatencyProbe io_probe(rig);

  g_exec = &ex;  // before the helpers start: a failing helper must reach it
  const std::string helper_problem =
      startHelpers(sink, commands, can_record.get(), failure, cfg.executive.realtime.helper_cpu);
  exec::RealtimeReport rt;
  try {
    if (!helper_problem.empty() && cfg.executive.realtime.enforce)
      throw exec::RealtimeError("real-time set-up failed (executive.realtime.enforce is true):\n  " + helper_problem);
    rt = exec::setupRealtime(cfg.executive.realtime);
    if (!helper_problem.empty()) rt.problems.push_back(helper_problem);
    rt.helper_cpu = helper_problem.empty() ? cfg.executive.realtime.helper_cpu : -1;
  } catch (const exec::RealtimeError& e) {
    std::fprintf(stderr, "dockhild: %s\n", e.what());
    g_exec = nullptr;
    commands.stop();
    sink.stop();
    if (can_record) can_record->stop();
    return kExitRuntime;
  }
  if (!o.quiet) std::printf("dockhild: real time: %s\n", rt.summary().c_str());

  struct sigaction sa{};
  sa.sa_handler = onSignal;
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const bool lockstep = rig.lockstep();
  if (!o.quiet)
    std::printf("dockhild: %zu buses, %.0f Hz, clock %s%s\n", cfg.can.buses.size(), cfg.rate_hz,
                lockstep ? "lockstep (paced by the virtual rig's acknowledgements)" : "free (absolute deadlines)",
                cfg.executive.telemetry.url.empty() ? ", no telemetry" : "");
  if (cfg.executive.motion.separation_m > 0.0) {
    // The daemon has no capture points (a scenario's): its separating stop backs out from where
    // the brake comes to rest, without centring (docs/executive.md, "The separating stop").
    std::fprintf(stderr,
                 "dockhild: warning: executive.motion.separation_m %g m: the stop backs out along the docking axis from "
                 "where the brake comes to rest, without centring the mechanisms first (only dockhil scenario run "
                 "knows the capture points)\n",
                 cfg.executive.motion.separation_m);
  }
  std::fflush(stdout);

  try {
    rig.configure();
  } catch (const rig::RigError& e) {
    std::fprintf(stderr, "dockhild: %s\n", e.what());
    g_exec = nullptr;
    sink.stop();
    commands.stop();
    if (can_record) can_record->stop();
    return kExitLinkLost;
  }

  exec::SystemClock clock(static_cast<std::int64_t>(cfg.executive.realtime.wake_ahead_us) * 1000);
  exec::RunnerOptions ro;
  ro.observer = &io_probe;
  ro.exit_on_fault = o.exit_on_fault;
  ro.max_time_s = o.max_time_s;
  exec::LoopRunner runner(ex, loop_rig, clock, ro);
  const exec::RunEnd end = runner.run(&g_signals);
  int exit_code = kExitDone;
  if (end == exec::RunEnd::kException) {
    std::fprintf(stderr, "dockhild: exception in the loop, drives quick-stopped: %s\n", runner.exceptionText());
    exit_code = kExitThread;
  }
  if (end == exec::RunEnd::kClockLost) {
    std::fprintf(stderr, "dockhild: %s\n", rig.why());
    exit_code = kExitLinkLost;
  }
  g_exec = nullptr;
  commands.stop();
  sink.stop();
  if (can_record) can_record->stop();

  const exec::LoopFigures final_figures = runner.figures();
  const exec::DurationHistogram& io_latency = io_probe.histogram();
  const std::string summary_path = o.summary.empty() ? cfg.executive.summary_file : o.summary;
  std::string json = sink.summaryJson(ex, final_figures, rt, io_latency);
  if (failure.failed() || can_record) {
    nlohmann::json j = nlohmann::json::parse(json);
    if (failure.failed()) j["thread_failure"] = failure.cause();
    if (can_record) {
      std::uint64_t kernel_overflows = 0;
      std::uint64_t tx_dropped = 0;
      for (const io::SocketCanPort* p : buses.raw) {
        kernel_overflows += p->stats().rx_overflows;
        tx_dropped += p->stats().tx_dropped;
      }
      j["can_record"] = {{"file", can_record->path()},
                         {"frames", can_record->written()},
                         {"dropped", can_record->dropped()},
                         {"kernel_rx_overflows", kernel_overflows},
                         {"master_syncs", rig.master().syncCount()},
                         {"tx_dropped", tx_dropped},
                         {"write_error", can_record->writeError()},
                         {"writer_error", can_record->writerError()}};
    }
    json = j.dump(2) + "\n";
  }
  if (!summary_path.empty()) {
    std::ofstream out(summary_path);
    if (!out) {
      std::fprintf(stderr, "dockhild: cannot write the summary '%s'\n", summary_path.c_str());
    } else {
      out << json;
    }
  }
  if (can_record) app::reportCanRecord(*can_record, "dockhild", o.quiet);
  const auto& s = ex.summary();
  if (ex.state() == exec::State::kFault) {
    std::fprintf(stderr, "dockhild: FAULT %s: %s\n", exec::toString(ex.fault().cause), ex.fault().text);
    if (rig.master().faulted()) std::fprintf(stderr, "dockhild: master: %s\n", rig.master().fault().describe().c_str());
    if (exit_code == kExitDone) exit_code = kExitFault;
  }
  if (failure.failed()) {
    std::fprintf(stderr, "dockhild: %s (exit %d)\n", failure.cause().c_str(), kExitThread);
    exit_code = kExitThread;
  }
  std::printf("dockhild: %s after %.3f s (%lld ticks); %s; loop compute p50 %.1f us p99 %.1f us max %.1f us\n",
              exec::toString(ex.state()), s.t_s, static_cast<long long>(s.ticks), sink.resultLine().c_str(),
              final_figures.compute_p50_us, final_figures.compute_p99_us, final_figures.compute_max_us);
  if (io_latency.count() > 0)
    std::printf("dockhild: CAN-in to CAN-out p50 %.0f us p99 %.0f us max %.1f us (%llu ticks); wake-up latency p50 %.1f "
                "us p99 %.1f us max %.1f us; %llu overruns\n",
                io_latency.percentile(0.5), io_latency.percentile(0.99), io_latency.max(),
                static_cast<unsigned long long>(io_latency.count()), final_figures.latency_p50_us,
                final_figures.latency_p99_us, final_figures.latency_max_us,
                static_cast<unsigned long long>(final_figures.overruns));
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  return dockhil::app::guardedMain("dockhild", [&] { return run(parse(argc, argv)); });
}
