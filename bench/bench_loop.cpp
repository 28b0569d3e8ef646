// bench_loop: the executive's loop timing on this machine, to set beside cyclictest (figures,
// not a gate; tools/bench_loop.sh runs both). exec::LoopRunner at the given period and
// SCHED_FIFO priority wakes on absolute CLOCK_MONOTONIC deadlines and runs the executive's own
// tick (exec::Executive::tick: the CAN rig's read of every bus, commands, safety, the docking
// model while running, the CAN rig's write of RPDOs and SYNC) against the in-memory virtual rig
// (MemoryCanBus; the rig's side runs in the runner's endCycle(), outside the timed compute) on
// the reference scenario with a bilateral spring, so the contact lasts the whole benchmark.
//   bench_loop [--period-us N] [--ticks N] [--priority P] [--cpu C] [--config FILE]
// Prints wake-up latency and compute time p50/p99/max in µs and the overruns.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "dockhil/config/rig_config.h"
#include <memory>
#include <vector>

#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_runner.h"
#include "dockhil/exec/realtime.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/io/can_port.h"
#include "dockhil/vrig/virtual_rig.h"

namespace {

using namespace dockhil;

/// The virtual rig handles what reached it whenever the CAN rig waits for its answer.
class PumpWaiter final : public hil::FrameWaiter {
 public:
  explicit PumpWaiter(vrig::VirtualRig& rig) : rig_(rig) {}
  bool wait(double /*timeout_s*/) override { return rig_.poll() > 0; }

 private:
  vrig::VirtualRig& rig_;
};

/// The compute time of the ticks spent in running (the model tick's share of the loop).
class RunningCompute final : public exec::TelemetrySink {
 public:
  void onTick(const telemetry::TelemetrySample& r) noexcept override {
    if (telemetry::textView(r.state.name) == "running") compute.record(r.loop.compute_us);
  }
  void onEvent(const telemetry::TelemetryEvent& /*e*/) noexcept override {}
  exec::DurationHistogram compute;
};

}  // namespace

int main(int argc, char** argv) {
  long period_us = 1000, ticks = 10000;
  int priority = 80, cpu = -1;
  std::string config = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--period-us") period_us = std::atol(argv[i + 1]);
    else if (a == "--ticks") ticks = std::atol(argv[i + 1]);
    else if (a == "--priority") priority = std::atoi(argv[i + 1]);
    else if (a == "--cpu") cpu = std::atoi(argv[i + 1]);
    else if (a == "--config") config = argv[i + 1];
    else {
      std::fprintf(stderr, "bench_loop: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  // A bilateral spring keeps the contact (and CVODE's restarts) going for the whole benchmark.
  config::RigConfig cfg = config::loadRigConfig(
      config, {"contact.mode=bilateral", "executive.run_s=1e6", "executive.exit_when_done=false",
               "executive.telemetry.url=\"\""});
  const model::StewartGeometry g = config::loadPlatform(cfg);
  config::resolveMounting(cfg, g);
  const model::StewartKinematics kin(g);
  config::RealtimeConfig rc;
  rc.enforce = false;
  rc.priority = priority;
  rc.cpu = cpu;
  const exec::RealtimeReport rt = exec::setupRealtime(rc);

  const double T = static_cast<double>(period_us) * 1e-6;
  cfg.period_s = T;
  cfg.rate_hz = 1.0 / T;

  // The in-memory virtual rig: one MemoryCanBus per configured bus, the emulated drives, platform
  // and F/T sensor on one side, the executive's CAN rig on the other; the virtual rig handles its
  // frames while the CAN rig waits for the round's acknowledgement (outside the timed compute).
  std::vector<std::unique_ptr<io::MemoryCanBus>> buses;
  std::vector<io::CanPort*> exec_ports, rig_ports;
  for (const auto& b : cfg.can.buses) {
    buses.push_back(std::make_unique<io::MemoryCanBus>());
    exec_ports.push_back(&buses.back()->addPort("exec-" + b.interface));
    rig_ports.push_back(&buses.back()->addPort("rig-" + b.interface));
  }
  vrig::VirtualRig vr(cfg, kin, rig_ports, config::scenarioStartPose(cfg, kin));
  vr.powerOn();
  PumpWaiter waiter(vr);
  hil::CanRig rig(cfg.can, exec_ports, waiter);
  rig.configure();
  RunningCompute sink;
  exec::Executive ex(cfg, kin, rig, &sink);
  exec::SystemClock clock;
  exec::RunnerOptions ro;
  ro.force_deadlines = true;  // sleep to absolute deadlines as on the rig; the virtual rig answers in endCycle()
  exec::LoopRunner runner(ex, rig, clock, ro);
  for (long k = 0; k < ticks; ++k) {
    if (!runner.cycle()) {
      std::fprintf(stderr, "bench_loop: the virtual rig stopped answering: %s\n", rig.why());
      return 1;
    }
    if (ex.state() == exec::State::kFault) {
      std::fprintf(stderr, "bench_loop: fault after %ld ticks: %s\n", k + 1, ex.fault().text);
      return 1;
    }
  }
  const exec::LoopFigures f = runner.figures();
  std::printf("bench_loop: period %ld us, %ld ticks, %s\n", period_us, ticks, rt.summary().c_str());
  std::printf("latency_us p50 %.1f p99 %.1f max %.1f\n", f.latency_p50_us, f.latency_p99_us, f.latency_max_us);
  std::printf("compute_us p50 %.1f p99 %.1f max %.1f\n", f.compute_p50_us, f.compute_p99_us, f.compute_max_us);
  std::printf("overruns %llu skipped %llu\n", static_cast<unsigned long long>(f.overruns),
              static_cast<unsigned long long>(f.skipped_periods));
  const exec::DurationHistogram& run = sink.compute;
  std::printf("running_compute_us p50 %.1f p99 %.1f max %.1f (%llu ticks in running, state at the end: %s)\n",
              run.percentile(0.5), run.percentile(0.99), run.max(), static_cast<unsigned long long>(run.count()),
              exec::toString(ex.state()));
  return 0;
}
