// The loop runner on a fake clock: absolute deadlines, wake-up latency and compute time per tick
// into the executive's record, overrun accounting with skip-ahead (no burst of catch-up ticks),
// the overrun streak fault, the lockstep policy (the rig paces, nothing sleeps), a pacing rig that
// stops answering, and the orderly end of run() on the in-process plant rig.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <thread>

#include <pthread.h>
#include <sched.h>
#include <stdexcept>
#include <string>
#include <vector>

#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_runner.h"
#include "dockhil/exec/realtime.h"
#include "dockhil/sim/plant_rig.h"
#include "dockhil/validation/validation_run.h"
#include "support/alloc_counter.h"
#include "support/memory_rig.h"

namespace dockhil::exec {
namespace {

constexpr std::int64_t kUs = 1000;
constexpr std::int64_t kPeriodNs = 1000 * kUs;  // the reference config: 1 kHz

/// Time only moves when the runner sleeps or a tick "works".
class FakeClock final : public LoopClockSource {
 public:
  std::int64_t now_ns = 5 * kPeriodNs;
  std::int64_t wake_latency_ns = 0;  ///< added to every sleep's wake-up
  int sleeps = 0;
  std::int64_t wall_step_us = 0;  ///< the wall clock stepped (NTP, an operator) by this much
  std::int64_t monotonicNs() override { return now_ns; }
  std::int64_t wallUs() override { return 1'700'000'000'000'000 + now_ns / 1000 + wall_step_us; }
  void sleepUntilNs(std::int64_t deadline_ns) override {
    ++sleeps;
    if (deadline_ns > now_ns) now_ns = deadline_ns;
    now_ns += wake_latency_ns;
  }
};

/// A rig that never boots; each read() costs the next work time on the fake clock.
class FakeRig final : public rig::RigInterface {
 public:
  FakeRig(FakeClock& clock, bool paces) : clock_(clock), paces_(paces) {
    in_.leg_actual_m = model::LegVector::Constant(0.5);
  }
  std::vector<std::int64_t> work_ns;  ///< per read(); the last value repeats
  int cycles = 0, writes = 0;
  bool answer = true;
  void configure() override {}
  void activate(double) override { in_.drives = rig::DrivePhase::kBooting; }
  void startSensor(double) override {}
  void quickStop() override {}
  void reset(double) override {}
  void shutdown() override {}
  const rig::RigInput& read(double t_s) override {
    if (!work_ns.empty()) {
      clock_.now_ns += work_ns[std::min(reads_, work_ns.size() - 1)];
      ++reads_;
    }
    in_.t_s = t_s;
    return in_;
  }
  void write(double, const model::LegVector*) override { ++writes; }
  [[nodiscard]] bool pacesLoop() const override { return paces_; }
  bool endCycle() override {
    ++cycles;
    return answer;
  }
  [[nodiscard]] const char* why() const override { return "lockstep: the virtual rig did not acknowledge (test)"; }

 private:
  FakeClock& clock_;
  bool paces_;
  std::size_t reads_ = 0;
  rig::RigInput in_;
};

/// Keeps the records the executive publishes.
class Records final : public TelemetrySink {
 public:
  void onTick(const telemetry::TelemetrySample& r) noexcept override { ticks.push_back(r); }
  void onEvent(const telemetry::TelemetryEvent&) noexcept override {}
  std::vector<telemetry::TelemetrySample> ticks;
};

struct Fixture {
  dockhil::testing::MemoryRig cfg_holder;  // the reference config and kinematics
  FakeClock clock;
  FakeRig rig;
  Records records;
  Executive ex;
  explicit Fixture(bool paces = false)
      : rig(clock, paces), ex(cfg_holder.cfg, *cfg_holder.kin, rig, &records) {}
};

TEST(LoopRunner, SleepsToAbsoluteDeadlinesAndRecordsLatencyAndComputePerTick) {
  Fixture f;
  f.rig.work_ns = {100 * kUs};
  f.clock.wake_latency_ns = 7 * kUs;
  const std::int64_t t0 = f.clock.now_ns;
  LoopRunner runner(f.ex, f.rig, f.clock);
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(runner.cycle());
  EXPECT_EQ(f.clock.sleeps, 5);
  // Deadline k is t0 + (k+1) T whatever the compute took: the last wake-up is at t0 + 5 T + 7 µs,
  // and the tick's 100 µs of work follow it.
  EXPECT_EQ(f.clock.now_ns, t0 + 5 * kPeriodNs + 7 * kUs + 100 * kUs);
  ASSERT_EQ(f.records.ticks.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    const auto& r = f.records.ticks[k];
    EXPECT_DOUBLE_EQ(r.loop.wakeup_latency_us, 7.0) << "tick " << k;
    EXPECT_DOUBLE_EQ(r.loop.compute_us, 100.0) << "wake-up to the end of the tick";
    EXPECT_EQ(r.loop.ticks, static_cast<std::int64_t>(k + 1));
    EXPECT_EQ(r.loop.overruns, 0);
    // utime is the wall clock at the wake-up, not start time plus executive time.
    EXPECT_EQ(r.utime_us, 1'700'000'000'000'000 + (t0 + static_cast<std::int64_t>(k + 1) * kPeriodNs + 7 * kUs) / 1000);
    EXPECT_DOUBLE_EQ(r.t_s, static_cast<double>(k + 1) * 1e-3);
  }
  const LoopFigures fig = runner.figures();
  EXPECT_EQ(fig.ticks, 5u);
  EXPECT_EQ(fig.overruns, 0u);
  EXPECT_EQ(runner.latency().count(), 5u);
  EXPECT_DOUBLE_EQ(fig.latency_max_us, 7.0);
  EXPECT_DOUBLE_EQ(fig.compute_max_us, 100.0);
  EXPECT_EQ(f.rig.cycles, 0) << "a free-running rig is never asked to end the period";
}

TEST(LoopRunner, AnOverrunIsCountedRunAtOnceAndTheScheduleSkipsAhead) {
  Fixture f;
  // Tick 1 works 2.5 periods; the others 100 µs.
  f.rig.work_ns = {2500 * kUs, 100 * kUs};
  const std::int64_t t0 = f.clock.now_ns;
  LoopRunner runner(f.ex, f.rig, f.clock);
  ASSERT_TRUE(runner.cycle());  // wakes at t0 + T, ends at t0 + 3.5 T
  ASSERT_TRUE(runner.cycle());  // deadline t0 + 2 T passed: runs at once, 1.5 T late
  EXPECT_EQ(f.clock.sleeps, 1) << "no sleep for the late tick";
  ASSERT_EQ(f.records.ticks.size(), 2u);
  EXPECT_DOUBLE_EQ(f.records.ticks[1].loop.wakeup_latency_us, 1500.0);
  EXPECT_EQ(f.records.ticks[1].loop.overruns, 1);
  EXPECT_EQ(f.records.ticks[1].loop.consecutive_overruns, 1);
  // Deadline t0 + 3 T passed during the late tick too: skipped, the next one is t0 + 4 T.
  ASSERT_TRUE(runner.cycle());
  EXPECT_EQ(f.clock.now_ns, t0 + 4 * kPeriodNs + 100 * kUs);
  EXPECT_EQ(f.records.ticks[2].loop.consecutive_overruns, 0);
  const LoopFigures fig = runner.figures();
  EXPECT_EQ(fig.overruns, 1u);
  EXPECT_EQ(fig.skipped_periods, 1u);
  EXPECT_EQ(fig.ticks, 3u) << "no burst of catch-up ticks";
}

TEST(LoopRunner, AStreakOfOverrunsLatchesTheOverrunFault) {
  Fixture f;
  f.rig.work_ns = {1500 * kUs};  // every tick overruns the next deadline
  LoopRunner runner(f.ex, f.rig, f.clock);
  const int limit = f.cfg_holder.cfg.executive.safety.overrun_fault_streak;
  for (int k = 0; k < limit; ++k) {
    ASSERT_TRUE(runner.cycle());
    EXPECT_NE(f.ex.state(), State::kFault) << "after " << k + 1 << " ticks";
  }
  ASSERT_TRUE(runner.cycle());  // the streak reaches the limit
  EXPECT_EQ(f.ex.state(), State::kFault);
  EXPECT_EQ(f.ex.fault().cause, FaultCause::kOverrun) << f.ex.fault().text;
  EXPECT_EQ(f.ex.fault().value, limit);
}

TEST(LoopRunner, LockstepNeverSleepsAndEndsEachPeriodWithTheRig) {
  Fixture f(/*paces=*/true);
  f.rig.work_ns = {50 * kUs};
  LoopRunner runner(f.ex, f.rig, f.clock);
  EXPECT_TRUE(runner.lockstep());
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(runner.cycle());
  EXPECT_EQ(f.clock.sleeps, 0);
  EXPECT_EQ(f.rig.cycles, 4);
  EXPECT_EQ(f.rig.writes, 4);
  EXPECT_DOUBLE_EQ(f.records.ticks.back().loop.wakeup_latency_us, 0.0);
  EXPECT_DOUBLE_EQ(f.records.ticks.back().loop.compute_us, 50.0);
  EXPECT_EQ(runner.latency().count(), 0u) << "no deadline, no wake-up latency";
}

TEST(LoopRunner, APacingRigThatStopsAnsweringEndsTheRunWithItsCause) {
  Fixture f(/*paces=*/true);
  LoopRunner runner(f.ex, f.rig, f.clock);
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(runner.cycle());
  f.rig.answer = false;
  EXPECT_EQ(runner.run(), RunEnd::kClockLost);
  EXPECT_EQ(f.ex.state(), State::kFault);
  EXPECT_EQ(f.ex.fault().cause, FaultCause::kBus);
  EXPECT_NE(std::string(f.ex.fault().text).find("did not acknowledge"), std::string::npos) << f.ex.fault().text;
}

TEST(LoopRunner, RunEndsInDoneAndShutsTheDrivesDownInTheOrderlyEnd) {
  dockhil::testing::MemoryRig m;
  sim::PlantRig plant(validation::plantRigParams(m.cfg), *m.kin, config::scenarioStartPose(m.cfg, *m.kin));
  Records records;
  ExecutiveOptions eo;
  eo.skip_homing_at_start = true;
  Executive ex(m.cfg, *m.kin, plant, &records, eo);
  FakeClock clock;
  RunnerOptions ro;
  ro.shutdown_ticks = 7;
  LoopRunner runner(ex, plant, clock, ro);
  EXPECT_EQ(runner.run(), RunEnd::kDone);
  EXPECT_EQ(ex.state(), State::kDone);
  // The session ended in done at tick N; seven more periods carried the shutdown.
  std::size_t done_at = 0;
  while (done_at < records.ticks.size() && telemetry::textView(records.ticks[done_at].state.name) != "done") ++done_at;
  ASSERT_LT(done_at, records.ticks.size());
  EXPECT_EQ(records.ticks.size() - done_at - 1, 7u);
  EXPECT_EQ(plant.read(ex.time()).drives, rig::DrivePhase::kOff);
  EXPECT_EQ(clock.sleeps, 0) << "the plant paces the loop";
}

/// The plant rig with a NaN in the F/T sample from a given tick of the run on.
class NanSensorRig final : public rig::RigInterface {
 public:
  NanSensorRig(sim::PlantRig& inner, double nan_from_s) : inner_(inner), nan_from_s_(nan_from_s) {}
  void configure() override { inner_.configure(); }
  void activate(double t_s) override { inner_.activate(t_s); }
  void startSensor(double t_s) override { inner_.startSensor(t_s); }
  void quickStop() override { inner_.quickStop(); }
  void reset(double t_s) override { inner_.reset(t_s); }
  void shutdown() override { inner_.shutdown(); }
  const rig::RigInput& read(double t_s) override {
    in_ = inner_.read(t_s);
    if (t_s >= nan_from_s_) in_.sensor.wrench_in_S.force_N.y() = std::numeric_limits<double>::quiet_NaN();
    return in_;
  }
  void write(double t_s, const model::LegVector* targets_m) override { inner_.write(t_s, targets_m); }
  [[nodiscard]] bool pacesLoop() const override { return true; }
  bool endCycle() override { return inner_.endCycle(); }
  [[nodiscard]] const char* why() const override { return ""; }

 private:
  sim::PlantRig& inner_;
  double nan_from_s_;
  rig::RigInput in_;
};

TEST(Executive, ANonFiniteSampleIsReportedAsSuchBeforeTheDynamicsSeesIt) {
  dockhil::testing::MemoryRig m;
  sim::PlantRig plant(validation::plantRigParams(m.cfg), *m.kin, config::scenarioStartPose(m.cfg, *m.kin));
  NanSensorRig rig(plant, 0.5);  // skip homing + 0.2 s tare: the run is going at 0.5 s
  Records records;
  ExecutiveOptions eo;
  eo.skip_homing_at_start = true;
  Executive ex(m.cfg, *m.kin, rig, &records, eo);
  FakeClock clock;
  RunnerOptions ro;
  ro.exit_on_fault = true;
  LoopRunner runner(ex, rig, clock, ro);
  EXPECT_EQ(runner.run(), RunEnd::kFault);
  ASSERT_EQ(ex.state(), State::kFault);
  EXPECT_EQ(ex.fault().cause, FaultCause::kNonFinite) << ex.fault().text;
  EXPECT_NE(std::string(ex.fault().text).find("F/T sample not finite"), std::string::npos) << ex.fault().text;
  EXPECT_NEAR(ex.fault().t_s, 0.5, 1e-9) << "the first tick with the NaN";
  EXPECT_GT(ex.summary().run_started_s, 0.0);
  // The dynamics never integrated it: the bodies' state is finite and the solver did not fail.
  EXPECT_TRUE(ex.model().dynamics().active().position_m.allFinite());
  EXPECT_TRUE(ex.model().dynamics().passive().velocity_mps.allFinite());
  EXPECT_STREQ(ex.model().dynamics().stepError(), "");
}

/// A rig whose read() throws at a given tick (a programming error on the tick path).
class ThrowingRig final : public rig::RigInterface {
 public:
  explicit ThrowingRig(int throw_at) : throw_at_(throw_at) { in_.leg_actual_m = model::LegVector::Constant(0.5); }
  int quick_stops = 0;
  void configure() override {}
  void activate(double) override {}
  void startSensor(double) override {}
  void quickStop() override { ++quick_stops; }
  void reset(double) override {}
  void shutdown() override {}
  const rig::RigInput& read(double) override {
    if (++reads_ == throw_at_) throw std::logic_error("vector::at: index 7 >= 6 (injected)");
    return in_;
  }
  void write(double t_s, const model::LegVector* targets) override {
    if (quick_stops == 0) return;
    ++writes_after_stop;
    if (targets != nullptr) ++targets_after_stop;
    last_write_t = t_s;
  }
  [[nodiscard]] bool pacesLoop() const override { return true; }
  bool endCycle() override {
    if (quick_stops > 0) ++cycles_after_stop;
    return true;
  }
  [[nodiscard]] const char* why() const override { return ""; }

  int writes_after_stop = 0, targets_after_stop = 0, cycles_after_stop = 0;
  double last_write_t = 0.0;

 private:
  int throw_at_, reads_ = 0;
  rig::RigInput in_;
};

TEST(LoopRunner, AnExceptionEscapingATickQuickStopsTheRigAndEndsTheRunWithItsText) {
  dockhil::testing::MemoryRig m;
  ThrowingRig rig(25);
  Executive ex(m.cfg, *m.kin, rig);
  FakeClock clock;
  LoopRunner runner(ex, rig, clock);
  EXPECT_EQ(runner.run(), RunEnd::kException);
  EXPECT_EQ(rig.quick_stops, 1) << "the drives are stopped from the rig's side at once";
  // A CiA 402 drive acts on the quick stop of its synchronous RPDO at the next SYNC: the runner
  // keeps the rig's protocol going (no targets) for the orderly-end periods.
  EXPECT_EQ(rig.writes_after_stop, RunnerOptions{}.shutdown_ticks);
  EXPECT_EQ(rig.cycles_after_stop, RunnerOptions{}.shutdown_ticks);
  EXPECT_EQ(rig.targets_after_stop, 0);
  EXPECT_NEAR(rig.last_write_t, ex.time() + RunnerOptions{}.shutdown_ticks * m.cfg.period_s, 1e-9);
  EXPECT_NE(std::string(runner.exceptionText()).find("index 7 >= 6"), std::string::npos) << runner.exceptionText();
  EXPECT_EQ(runner.figures().ticks, 25u);
}

TEST(LoopRunner, AWallClockStepOfAnHourMovesUtimeOnlyNeverTheLoop) {
  for (const std::int64_t step_us : {3'600'000'000LL, -3'600'000'000LL}) {
    Fixture f;
    f.rig.work_ns = {100 * kUs};
    f.clock.wake_latency_ns = 7 * kUs;
    const std::int64_t t0 = f.clock.now_ns;
    LoopRunner runner(f.ex, f.rig, f.clock);
    for (int k = 0; k < 100; ++k) {
      if (k == 50) f.clock.wall_step_us = step_us;
      ASSERT_TRUE(runner.cycle());
    }
    // The deadlines are on the monotonic clock: 100 periods, no overrun, no skipped period.
    EXPECT_EQ(f.clock.now_ns, t0 + 100 * kPeriodNs + 7 * kUs + 100 * kUs);
    EXPECT_EQ(runner.figures().overruns, 0u);
    EXPECT_EQ(runner.figures().skipped_periods, 0u);
    EXPECT_DOUBLE_EQ(runner.figures().latency_max_us, 7.0);
    // utime is the wall clock: it steps with it, by exactly the step; t_s does not.
    const auto& before = f.records.ticks[49];
    const auto& after = f.records.ticks[50];
    EXPECT_EQ(after.utime_us - before.utime_us, 1000 + step_us);
    EXPECT_DOUBLE_EQ(after.t_s - before.t_s, 1e-3);
  }
}

}  // namespace
}  // namespace dockhil::exec

namespace dockhil::exec {
namespace {

// The system clock's wake-ahead (executive.realtime.wake_ahead_us): the sleep ends early and the
// rest is spun, so it must never return before the deadline, and it neither allocates nor
// (being a spin on the vDSO clock) calls into anything that could. Not a timing test: the
// property holds however late the kernel wakes the thread. 20 sleeps of 0.3 ms.
TEST(SystemClock, WakeAheadNeverReturnsBeforeTheDeadlineAndDoesNotAllocate) {
  for (const std::int64_t ahead_ns : {std::int64_t{0}, 200 * kUs, 400 * kUs}) {
    SystemClock clock(ahead_ns);
    testsupport::AllocationCounter allocations;
    std::int64_t earliest = std::numeric_limits<std::int64_t>::max();
    for (int i = 0; i < 20; ++i) {
      const std::int64_t deadline = clock.monotonicNs() + 300 * kUs;
      clock.sleepUntilNs(deadline);
      earliest = std::min(earliest, clock.monotonicNs() - deadline);
    }
    EXPECT_EQ(allocations.count(), 0) << ahead_ns;
    EXPECT_GE(earliest, 0) << "returned " << -earliest << " ns before the deadline with wake-ahead " << ahead_ns;
  }
  // A deadline in the past returns at once.
  SystemClock clock(200 * kUs);
  const std::int64_t t0 = clock.monotonicNs();
  clock.sleepUntilNs(t0 - kPeriodNs);
  EXPECT_GE(clock.monotonicNs(), t0);
}

}  // namespace
}  // namespace dockhil::exec

namespace dockhil::exec {
namespace {

cpu_set_t affinityOfThisThread() {
  cpu_set_t set;
  CPU_ZERO(&set);
  EXPECT_EQ(pthread_getaffinity_np(pthread_self(), sizeof set, &set), 0);
  return set;
}

// executive.realtime.helper_cpu: threads started inside the scope run on that CPU only (they
// inherit the mask, as dockhild's helpers do), and the starting thread gets its mask back.
TEST(ScopedAffinity, ThreadsStartedInsideInheritTheCpuAndTheMaskIsRestored) {
  const cpu_set_t before = affinityOfThisThread();
  int cpu = -1;
  for (int c = 0; c < CPU_SETSIZE && cpu < 0; ++c)
    if (CPU_ISSET(c, &before)) cpu = c;
  ASSERT_GE(cpu, 0);
  cpu_set_t in_helper;
  CPU_ZERO(&in_helper);
  {
    const ScopedAffinity pinned(cpu);
    ASSERT_TRUE(pinned.active()) << pinned.problem();
    std::thread helper([&in_helper] { in_helper = affinityOfThisThread(); });
    helper.join();
  }
  EXPECT_EQ(CPU_COUNT(&in_helper), 1);
  EXPECT_TRUE(CPU_ISSET(cpu, &in_helper));
  const cpu_set_t after = affinityOfThisThread();
  EXPECT_TRUE(CPU_EQUAL(&before, &after));
  // -1 does nothing; a CPU that does not exist is reported, not applied.
  EXPECT_FALSE(ScopedAffinity(-1).active());
  const ScopedAffinity bad(CPU_SETSIZE - 1);
  EXPECT_FALSE(bad.active());
  EXPECT_NE(bad.problem().find("CPU " + std::to_string(CPU_SETSIZE - 1)), std::string::npos) << bad.problem();
  const cpu_set_t still = affinityOfThisThread();
  EXPECT_TRUE(CPU_EQUAL(&before, &still));
}

}  // namespace
}  // namespace dockhil::exec

namespace dockhil::exec {
namespace {

// The ceil(q n)-th smallest sample: the order statistic DurationHistogram::percentile bins.
double orderStatistic(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const auto k = std::max<std::size_t>(static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))), 1);
  return v[k - 1];
}

// Against the exact order statistic of the same samples, from 0.1 µs to 100 s (log-uniform):
// never below it, never above the maximum, at most 1 µs above it below 2048 µs and 1/128 of it
// above.
TEST(DurationHistogram, PercentilesAreTheExactOrderStatisticWithinOneBinFromMicrosecondsToMinutes) {
  std::mt19937_64 rng(20261217);
  std::uniform_real_distribution<double> decades(-1.0, 8.0);
  DurationHistogram h;
  std::vector<double> samples;
  for (int i = 0; i < 20000; ++i) {
    const double us = std::pow(10.0, decades(rng));
    samples.push_back(us);
    h.record(us);
  }
  const double max = *std::max_element(samples.begin(), samples.end());
  EXPECT_EQ(h.count(), samples.size());
  EXPECT_DOUBLE_EQ(h.max(), max);
  for (double q : {0.001, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999, 1.0}) {
    const double x = orderStatistic(samples, q);
    const double p = h.percentile(q);
    EXPECT_GE(p, x) << "q " << q;
    EXPECT_LE(p, max) << "q " << q;
    EXPECT_LE(p - x, x < DurationHistogram::kLinearUs ? 1.0 : x / DurationHistogram::kSubBins) << "q " << q << ", x " << x;
  }
}

// What a stalled guest's 100 Hz run looked like: the median tick 5 ms late and one 70 ms stall.
// The median is 5 ms (to 0.8 %), not the stall: the 2 ms linear range is not the range.
TEST(DurationHistogram, ADurationBeyondTheLinearBinsIsReportedAsItselfNotAsTheMaximum) {
  DurationHistogram h;
  for (int i = 0; i < 99; ++i) h.record(5000.0 + i);
  h.record(70000.0);
  EXPECT_GE(h.percentile(0.5), 5049.0);
  EXPECT_LE(h.percentile(0.5), 5049.0 * (1.0 + 1.0 / DurationHistogram::kSubBins));
  EXPECT_GE(h.percentile(0.99), 5098.0);
  EXPECT_LE(h.percentile(0.99), 5098.0 * (1.0 + 1.0 / DurationHistogram::kSubBins));
  EXPECT_DOUBLE_EQ(h.percentile(1.0), 70000.0);
  // Every bin's upper edge is above its lower one and continues the one before: no gap, no overlap.
  for (int b = 1; b < DurationHistogram::kBins; ++b) {
    ASSERT_GT(DurationHistogram::upperEdgeUs(b), DurationHistogram::upperEdgeUs(b - 1)) << "bin " << b;
    const double below_edge = std::nextafter(DurationHistogram::upperEdgeUs(b - 1), 0.0);
    ASSERT_EQ(DurationHistogram::binOf(below_edge), b - 1) << "bin " << b;
    ASSERT_EQ(DurationHistogram::binOf(DurationHistogram::upperEdgeUs(b - 1)), b) << "bin " << b;
  }
}

// Beyond 2^27 µs (134 s) the overflow bin: the percentile is the exact maximum. NaN and negative
// durations count as 0 (a clock that stepped back is not a long tick).
TEST(DurationHistogram, OverflowReadsTheMaximumAndNaNOrNegativeCountsAsZero) {
  DurationHistogram h;
  EXPECT_EQ(h.percentile(0.5), 0.0);
  h.record(200e6);
  h.record(300e6);
  EXPECT_DOUBLE_EQ(h.percentile(0.5), 300e6);
  DurationHistogram z;
  z.record(std::numeric_limits<double>::quiet_NaN());
  z.record(-5.0);
  z.record(0.4);
  EXPECT_EQ(z.count(), 3u);
  EXPECT_EQ(z.bins()[0], 3u);
  EXPECT_DOUBLE_EQ(z.percentile(1.0), 0.4);
  EXPECT_DOUBLE_EQ(z.max(), 0.4);
}

}  // namespace
}  // namespace dockhil::exec
