// bench_loop: the executive's loop timing on this machine, to set beside cyclictest (figures,
// not a gate; tools/bench_loop.sh runs both). exec::LoopRunner at the given period and
// SCHED_FIFO priority wakes on absolute CLOCK_MONOTONIC deadlines and runs the executive's own
// tick (exec::Executive::tick: the CAN rig's read of every bus, commands, safety, the docking
// model while running, the CAN rig's write of RPDOs and SYNC) against the in-memory virtual rig
// (MemoryCanBus; the rig's side runs in the runner's endCycle(), outside the timed compute): the
// reference session again and again, figures from the ticks' own records.
//   bench_loop [--period-us N] [--ticks N] [--priority P] [--cpu C] [--cpu-dma-latency US]
//              [--publisher LCM_URL [--helper-cpu C]] [--wake-ahead-us US] [--config FILE]
//              [--set KEY=VALUE]... [--dump FILE]
// (--cpu-dma-latency: executive.realtime.cpu_dma_latency_us, -1 = none; --publisher: the
// daemon's publisher thread publishing the ticks' telemetry, e.g. udpm://239.255.76.67:7699?ttl=0,
// pinned like executive.realtime.helper_cpu; --wake-ahead-us: executive.realtime.wake_ahead_us; --set: config overrides as dockhil --set, after
// loop.rate_hz = 1e6 / period; --dump: each tick's executive time, compute, wake-up latency, the
// thread's CPU time in its cycle, the overruns so far and whether it ran in running, one line per
// tick, written after the loop.) Prints wake-up
// latency and compute time p50/p99/max in µs, the overruns, and the loop thread's page faults
// and context switches inside the cycles.
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>

#include "dockhil/config/rig_config.h"
#include <memory>
#include <vector>

#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_runner.h"
#include "dockhil/exec/realtime.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/io/can_port.h"
#include "dockhil/telemetry/publisher.h"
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

/// The per-tick wake-up latency and compute time from the executive's records (across sessions),
/// and the compute time of the ticks spent in running (the model tick's share of the loop).
class TickFigures final : public exec::TelemetrySink {
 public:
  telemetry::Publisher* publisher = nullptr;  ///< --publisher: the daemon's publisher thread as well
  void onTick(const telemetry::TelemetrySample& r) noexcept override {
    if (publisher != nullptr) publisher->submit(r);
    latency.record(r.loop.wakeup_latency_us);
    compute.record(r.loop.compute_us);
    const bool running = telemetry::textView(r.state.name) == "running";
    if (running) running_compute.record(r.loop.compute_us);
    if (ticks.size() < ticks.capacity())
      ticks.push_back({r.t_s, r.loop.compute_us, r.loop.wakeup_latency_us, r.loop.overruns, running});
  }
  void onEvent(const telemetry::TelemetryEvent& e) noexcept override {
    if (publisher != nullptr) publisher->submitEvent(e);
  }
  exec::DurationHistogram latency, compute, running_compute;
  /// --dump: every tick's figures, into storage reserved before the loop (never grows in a tick).
  struct Tick {
    double t_s, compute_us, latency_us;
    std::int64_t overruns;  ///< the runner's count so far (restarts at 0 with each session)
    bool running;
  };
  std::vector<Tick> ticks;
};

}  // namespace

int main(int argc, char** argv) {
  long period_us = 1000, ticks = 10000;
  int priority = 80, cpu = -1, dma_latency_us = -1, helper_cpu = -1, wake_ahead_us = 0;
  std::string publisher_url, dump;
  std::vector<std::string> sets{"executive.telemetry.url=\"\""};
  std::string config = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (i + 1 >= argc || a.find('=') != std::string::npos) {
      std::fprintf(stderr, "bench_loop: option %s needs a value after it (--option VALUE, not --option=VALUE)\n",
                   a.c_str());
      return 2;
    }
    if (a == "--period-us") period_us = std::atol(argv[i + 1]);
    else if (a == "--ticks") ticks = std::atol(argv[i + 1]);
    else if (a == "--priority") priority = std::atoi(argv[i + 1]);
    else if (a == "--cpu") cpu = std::atoi(argv[i + 1]);
    else if (a == "--cpu-dma-latency") dma_latency_us = std::atoi(argv[i + 1]);
    else if (a == "--helper-cpu") helper_cpu = std::atoi(argv[i + 1]);
    else if (a == "--wake-ahead-us") wake_ahead_us = std::atoi(argv[i + 1]);
    else if (a == "--publisher") publisher_url = argv[i + 1];
    else if (a == "--set") sets.emplace_back(argv[i + 1]);
    else if (a == "--config") config = argv[i + 1];
    else if (a == "--dump") dump = argv[i + 1];
    else {
      std::fprintf(stderr, "bench_loop: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  // The reference session (boot, homing, tare, the bounce, the return home), again and again.
  // The loop rate goes in as loop.rate_hz, so that every rate-dependent setting and check (the
  // bus-load check, the master's cycle, the plant's sub-steps, the compensator) sees it.
  char rate[64];
  std::snprintf(rate, sizeof rate, "loop.rate_hz=%.17g", 1e6 / static_cast<double>(period_us));
  sets.insert(sets.begin(), rate);
  config::RigConfig cfg = config::loadRigConfig(config, sets);
  const model::StewartGeometry g = config::loadPlatform(cfg);
  config::resolveMounting(cfg, g);
  const model::StewartKinematics kin(g);
  // --publisher: the daemon's telemetry publisher thread (its decimations from the config), started
  // as dockhild starts it: before the loop thread's real-time set-up, on --helper-cpu if given.
  std::unique_ptr<telemetry::Publisher> publisher;
  std::string helper_problem;
  if (!publisher_url.empty()) {
    telemetry::PublisherConfig pc;
    pc.lcm_url = publisher_url;
    pc.channel_prefix = "DOCKHIL_BENCH_";
    pc.wrench_every = pc.platform_every = pc.spacecraft_every = cfg.executive.telemetry.decimation;
    pc.state_every = pc.loop_every = cfg.executive.telemetry.stats_decimation;
    publisher = std::make_unique<telemetry::Publisher>(pc);
    const exec::ScopedAffinity pinned(helper_cpu);
    helper_problem = pinned.problem();
    publisher->start();
  }
  config::RealtimeConfig rc;
  rc.enforce = false;
  rc.priority = priority;
  rc.cpu = cpu;
  rc.cpu_dma_latency_us = dma_latency_us;
  const exec::RealtimeReport rt = exec::setupRealtime(rc);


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
  TickFigures sink;
  sink.publisher = publisher.get();
  sink.ticks.reserve(static_cast<std::size_t>(ticks));
  exec::SystemClock clock(static_cast<std::int64_t>(wake_ahead_us) * 1000);
  exec::RunnerOptions ro;
  ro.force_deadlines = true;  // sleep to absolute deadlines as on the rig; the virtual rig answers in endCycle()
  long done = 0, sessions = 0;
  std::uint64_t overruns = 0, skipped = 0;
  // Page faults and context switches of the loop thread: inside the cycles (the timed part and
  // the rig's side in endCycle) and in the set-up between sessions (building the executive).
  const auto usage = [] {
    rusage u{};
    getrusage(RUSAGE_THREAD, &u);
    return u;
  };
  long cyc_minflt = 0, cyc_majflt = 0, cyc_nvcsw = 0, cyc_nivcsw = 0;
  // The loop thread's CPU time in each cycle (its sleep excluded): the loop's own work, the
  // virtual rig's side included. Storage made before the loop.
  const auto threadCpuNs = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
  };
  std::vector<double> cycle_cpu_us(static_cast<std::size_t>(ticks), 0.0);
  const rusage u_start = usage();
  while (done < ticks) {
    hil::CanRig rig(cfg.can, exec_ports, waiter);
    rig.configure();
    exec::Executive ex(cfg, kin, rig, &sink);
    exec::LoopRunner runner(ex, rig, clock, ro);
    ++sessions;
    while (done < ticks && !ex.finished()) {
      const rusage u0 = usage();
      const std::int64_t cpu0 = threadCpuNs();
      const bool ok = runner.cycle();
      const std::int64_t cpu1 = threadCpuNs();
      const rusage u1 = usage();
      if (static_cast<std::size_t>(done) < cycle_cpu_us.size())
        cycle_cpu_us[static_cast<std::size_t>(done)] = static_cast<double>(cpu1 - cpu0) * 1e-3;
      cyc_minflt += u1.ru_minflt - u0.ru_minflt;
      cyc_majflt += u1.ru_majflt - u0.ru_majflt;
      cyc_nvcsw += u1.ru_nvcsw - u0.ru_nvcsw;
      cyc_nivcsw += u1.ru_nivcsw - u0.ru_nivcsw;
      if (!ok) {
        std::fprintf(stderr, "bench_loop: the virtual rig stopped answering: %s\n", rig.why());
        return 1;
      }
      ++done;
      if (ex.state() == exec::State::kFault) {
        std::fprintf(stderr, "bench_loop: fault after %ld ticks: %s\n", done, ex.fault().text);
        return 1;
      }
    }
    overruns += runner.figures().overruns;
    skipped += runner.figures().skipped_periods;
  }
  const rusage u_end = usage();
  exec::LoopFigures f;
  f.latency_p50_us = sink.latency.percentile(0.5);
  f.latency_p99_us = sink.latency.percentile(0.99);
  f.latency_max_us = sink.latency.max();
  f.compute_p50_us = sink.compute.percentile(0.5);
  f.compute_p99_us = sink.compute.percentile(0.99);
  f.compute_max_us = sink.compute.max();
  f.overruns = overruns;
  f.skipped_periods = skipped;
  std::printf("bench_loop: period %ld us, %ld ticks in %ld sessions, %s\n", period_us, ticks, sessions,
              rt.summary().c_str());
  if (publisher) {
    publisher->stop();
    std::printf("publisher %s on %s: %llu samples, %llu dropped%s%s\n", publisher_url.c_str(),
                helper_cpu >= 0 ? ("CPU " + std::to_string(helper_cpu)).c_str() : "any CPU",
                static_cast<unsigned long long>(publisher->stats().samples_submitted),
                static_cast<unsigned long long>(publisher->stats().samples_dropped),
                helper_problem.empty() ? "" : ", not pinned: ", helper_problem.c_str());
  }
  std::printf("latency_us p50 %.1f p99 %.1f max %.1f\n", f.latency_p50_us, f.latency_p99_us, f.latency_max_us);
  std::printf("compute_us p50 %.1f p99 %.1f max %.1f\n", f.compute_p50_us, f.compute_p99_us, f.compute_max_us);
  std::printf("overruns %llu skipped %llu\n", static_cast<unsigned long long>(f.overruns),
              static_cast<unsigned long long>(f.skipped_periods));
  const exec::DurationHistogram& run = sink.running_compute;
  std::printf("running_compute_us p50 %.1f p99 %.1f max %.1f (%llu ticks in running)\n", run.percentile(0.5),
              run.percentile(0.99), run.max(), static_cast<unsigned long long>(run.count()));
  std::printf("faults in cycles: minflt %ld majflt %ld; all (with %ld session set-ups): minflt %ld majflt %ld\n",
              cyc_minflt, cyc_majflt, sessions, u_end.ru_minflt - u_start.ru_minflt,
              u_end.ru_majflt - u_start.ru_majflt);
  std::printf("context switches in cycles: voluntary %ld involuntary %ld\n", cyc_nvcsw, cyc_nivcsw);
  // Each overrun's cause. Tick k overran when cycle k-1 (its wake-up, its compute, then the rest:
  // publishing, the virtual rig's side, getrusage) ended after tick k's deadline.
  //  - late wake-up: cycle k-1 itself woke more than half a period after its deadline (the timer
  //    fired, the thread did not run: a vCPU the host had descheduled, as cyclictest's misses);
  //  - own work: woke in time, and the thread's CPU time in the cycle took more than half a
  //    period. An upper bound: where the guest does not account the host's steal time per task
  //    (seen here: a cycle woken 11 ms late had 9.5 ms of "CPU time"), a stall while the thread is
  //    current counts as its CPU time;
  //  - elsewhere: neither (the time went while the thread was not running).
  // The involuntary context switches above say whether anything in the guest preempted it.
  {
    const double period = static_cast<double>(period_us);
    long own = 0, late = 0, elsewhere = 0;
    double worst_cpu = 0.0;
    for (std::size_t k = 1; k < sink.ticks.size() && k < cycle_cpu_us.size(); ++k) {
      if (sink.ticks[k].overruns <= sink.ticks[k - 1].overruns) continue;  // none (or a new session)
      const double cycle_cpu = cycle_cpu_us[k - 1];
      if (sink.ticks[k - 1].latency_us > 0.5 * period) {
        ++late;
        continue;
      }
      worst_cpu = std::max(worst_cpu, cycle_cpu);
      if (cycle_cpu > 0.5 * period) ++own;
      else ++elsewhere;
    }
    std::printf("overruns by cause: own work %ld (woke in time, the thread's CPU time in the cycle over half a period; "
                "an upper bound), late wake-up %ld, elsewhere %ld; longest CPU time of an in-time cycle before an "
                "overrun %.1f us\n",
                own, late, elsewhere, worst_cpu);
  }
  if (!dump.empty()) {
    std::FILE* out = std::fopen(dump.c_str(), "w");
    if (out == nullptr) {
      std::fprintf(stderr, "bench_loop: cannot write --dump %s\n", dump.c_str());
      return 1;
    }
    std::fprintf(out, "t_s compute_us latency_us cycle_cpu_us overruns running\n");
    for (std::size_t k = 0; k < sink.ticks.size(); ++k) {
      const auto& r = sink.ticks[k];
      std::fprintf(out, "%.6f %.2f %.2f %.2f %lld %d\n", r.t_s, r.compute_us, r.latency_us,
                   k < cycle_cpu_us.size() ? cycle_cpu_us[k] : 0.0, static_cast<long long>(r.overruns),
                   r.running ? 1 : 0);
    }
    std::fclose(out);
  }
  return 0;
}
