// The soak: an hour of simulated time (DOCKHIL_SOAK_S overrides it, e.g. 86400 for a day on the
// rig PC: docs/executive.md) of the executive through the loop runner against the in-memory
// virtual rig (CAN rig, six emulated drives, platform, F/T sensor on MemoryCanBus, lockstep): the
// reference session — boot, homing, tare, the seed-002 bounce, the return home, shutdown — again
// and again on the same virtual rig, buses, publisher and complete log, each session a new
// executive and CAN rig (the drives re-boot from where the last session left them). It checks what
// a long run breaks: memory after the first session flat, no fault in any session, no sample
// missed, no message lost from the log (every channel's seq 0..n-1 across all sessions, as many
// as were published), every session's contact replicated. It steps simulated time as fast as the
// machine goes; nothing sleeps.
//
// One session cannot be an hour long with the scenarios there are: after the bounce the
// spacecraft separate at 1 cm/s (the platform would leave its stroke), and a bilateral spring
// (which keeps them together) stops on the leg stroke after ~9 s (leg 5, 0.2 mm beyond).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_runner.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/telemetry/publisher.h"
#include "dockhil/validation/analysis.h"
#include "support/memory_rig.h"

namespace dockhil {
namespace {

long residentKiB() {
  std::ifstream statm("/proc/self/statm");
  long size = 0, resident = 0;
  statm >> size >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

/// Publishes every tick's record and event; counts fault events; the running phase's contact.
class SoakSink final : public exec::TelemetrySink {
 public:
  SoakSink(telemetry::Publisher& pub, const config::RigConfig& cfg)
      : contact(true, cfg.period_s, cfg.validation.contact_threshold_N,
                validation::naturalFrequency(cfg.plant.contact.stiffness_N_per_m, cfg.active.mass_kg,
                                             cfg.passive.mass_kg)),
        pub_(pub) {}
  void onTick(const telemetry::TelemetrySample& r) noexcept override {
    const bool running = telemetry::textView(r.state.name) == "running";
    if (running) {
      if (!was_running_) contact.reset(r.t_s);
      contact.push(-r.wrench.force_N[2], r.spacecraft.rel_linear_mps[2]);
    }
    was_running_ = running;
    pub_.submit(r);
  }
  void onEvent(const telemetry::TelemetryEvent& e) noexcept override {
    if (e.severity == telemetry::Severity::kFault) ++faults;
    pub_.submitEvent(e);
  }
  validation::ContactAnalyser contact;
  int faults = 0;

 private:
  telemetry::Publisher& pub_;
  bool was_running_ = false;
};

/// Does the publisher's work every 1000 ticks, on the loop thread (a test's stand-in for its thread).
template <class F>
class Drainer final : public exec::TickObserver {
 public:
  explicit Drainer(F& f) : f_(f) {}
  void afterTick(const exec::Executive& /*ex*/) noexcept override {
    if (++n_ % 1000 == 0) f_();
  }

 private:
  F& f_;
  long n_ = 0;
};

TEST(Soak, AnHourOfSimulatedSessionsKeepsMemoryFlatAndLosesNothing) {
  const char* env = std::getenv("DOCKHIL_SOAK_S");
  const double soak_s = env != nullptr ? std::atof(env) : 3600.0;
  ASSERT_GT(soak_s, 10.0);
  testing::MemoryRig m({"executive.telemetry.url=\"\""});

  const auto dir = std::filesystem::temp_directory_path() / ("dockhil_soak_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string log_path = (dir / "soak.lcmlog").string();
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  telemetry::PublisherConfig pc;
  pc.state_every = 1000;
  pc.loop_every = 1000;
  pc.spacecraft_every = 100;
  pc.wrench_every = 100;
  pc.platform_every = 100;
  pc.sample_ring_capacity = 4096;
  pc.event_ring_capacity = 256;
  pc.log_path = log_path;
  telemetry::Publisher pub(pc, lcm);
  // The publisher's work on this thread every 1000 ticks (its ring holds 4096): deterministic,
  // and the memq queue is drained so that nothing piles up there either.
  const auto drain = [&] {
    pub.processPending();
    while (lcm.handleTimeout(0) > 0) {
    }
  };

  double simulated_s = 0.0;
  long ticks = 0, rss_after_first = -1;
  int sessions = 0;
  double worst_rebound_error = 0.0;
  std::uint64_t missed = 0, malformed = 0, unknown = 0;
  while (simulated_s < soak_s) {
    SoakSink sink(pub, m.cfg);
    hil::CanRig rig(m.cfg.can, m.exec_ports, m.waiter, m.options);
    rig.configure();
    exec::Executive ex(m.cfg, *m.kin, rig, &sink);
    exec::SystemClock clock;  // compute times only: the rig paces the loop
    Drainer drainer(drain);
    exec::RunnerOptions ro;
    ro.observer = &drainer;
    exec::LoopRunner runner(ex, rig, clock, ro);
    ASSERT_EQ(runner.run(), exec::RunEnd::kDone) << "session " << sessions + 1 << ": " << ex.fault().text;
    ASSERT_EQ(ex.state(), exec::State::kDone) << ex.fault().text;
    ASSERT_EQ(sink.faults, 0) << "session " << sessions + 1;
    const validation::Metrics c = sink.contact.result();
    ASSERT_TRUE(c.ok) << "session " << sessions + 1 << ": " << c.error;
    worst_rebound_error = std::max(worst_rebound_error, c.rebound_error);
    missed += ex.summary().sensor_missed;
    malformed += ex.summary().sensor_malformed;
    unknown += ex.summary().unknown_frames;
    simulated_s += ex.time();
    ticks += ex.summary().ticks;
    ++sessions;
    drain();
    if (rss_after_first < 0) rss_after_first = residentKiB();
  }
  pub.stop();  // flush and close the log
  const long rss_end = residentKiB();
  std::printf("soak: %d sessions, %.0f s simulated, %ld ticks; RSS %ld KiB after the first session, %ld KiB at the "
              "end; worst e_r %.4f %%\n",
              sessions, simulated_s, ticks, rss_after_first, rss_end, 100.0 * worst_rebound_error);

  // Memory after the first session is flat (allowance: allocator noise; a leak of one byte per
  // tick would be 3.5 MiB, of one KiB per session 0.8 MiB).
  EXPECT_LT(rss_end - rss_after_first, 512) << "KiB grown after the first session";
  EXPECT_EQ(missed, 0u);
  EXPECT_EQ(malformed, 0u);
  EXPECT_EQ(unknown, 0u);
  EXPECT_LT(worst_rebound_error, 0.005);
  // Nothing dropped on the way to the log, and the log holds every message: seq 0..n-1 per channel.
  const telemetry::PublisherStats st = pub.stats();
  EXPECT_EQ(st.samples_dropped, 0u);
  EXPECT_EQ(st.events_dropped, 0u);
  EXPECT_EQ(st.publish_errors, 0u);
  EXPECT_EQ(st.log_errors, 0u);
  std::map<std::string, std::int64_t> next_seq;
  std::int64_t gaps = 0;
  {
    lcm::LogFile log(log_path, "r");
    ASSERT_TRUE(log.good()) << log_path;
    for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
      ASSERT_GE(e->datalen, 24);
      const auto* d = static_cast<const unsigned char*>(e->data);
      std::int64_t seq = 0;
      for (int i = 16; i < 24; ++i) seq = (seq << 8) | d[i];  // fingerprint, utime, then seq (big-endian)
      std::int64_t& expect = next_seq[e->channel];
      if (seq != expect) ++gaps;
      expect = seq + 1;
    }
  }
  EXPECT_EQ(gaps, 0);
  for (std::size_t c = 0; c < telemetry::kPublishedChannels; ++c) {
    const std::string name = pub.channelName(static_cast<telemetry::Channel>(c));
    EXPECT_EQ(static_cast<std::uint64_t>(next_seq[name]), st.published[c]) << name;
    EXPECT_EQ(st.logged[c], st.published[c]) << name;
  }
  EXPECT_GE(next_seq["DOCKHIL_WRENCH"], ticks / 100);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dockhil
