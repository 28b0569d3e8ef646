// The virtual rig and the executive's CAN rig on in-memory buses (one MemoryCanBus per bus of the
// reference config): lockstep clocking, the CiA 402 boot of six emulated drives, the F/T stream,
// the validation run over CAN against the in-process run (an independent second path through
// the same physics), every injected fault ending in its own cause, malformed frames counted.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "dockhil/config/rig_config.h"
#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_runner.h"
#include "dockhil/hil/can_rig.h"
#include "dockhil/io/canopen.h"
#include "dockhil/sim/plant_rig.h"
#include "dockhil/validation/scenario.h"
#include "dockhil/validation/validation_run.h"
#include "dockhil/vrig/virtual_rig.h"
#include "support/can_bench.h"
#include "support/memory_rig.h"
#include "support/rig_stepper.h"
#include "vrig_watch.h"

namespace dockhil {
namespace {

/// The memory rig with the executive's CanRig on the executive's side.
struct Bench : testing::MemoryRig, testing::CanBenchSteps<Bench> {
  std::unique_ptr<hil::CanRig> link;
  explicit Bench(const std::vector<std::string>& overrides = {}, const std::vector<vrig::Fault>& faults = {})
      : MemoryRig(overrides, faults), link(std::make_unique<hil::CanRig>(cfg.can, exec_ports, waiter, options)) {}
  validation::RunResult inProcess() const { return validation::runValidation(cfg, *kin, false); }
};

double relDiff(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

TEST(VirtualRig, AdvancesOnePeriodWhenEveryDriveBusHasItsSync) {
  Bench b;
  const io::CanFrame sync = io::encodeSync(0);
  for (std::size_t i = 0; i + 1 < b.exec_ports.size(); ++i) b.exec_ports[i]->send(sync);
  b.rig->poll();
  EXPECT_EQ(b.rig->stats().ticks, 0u) << "a round is complete only with the SYNC of every drive bus";
  // A second SYNC on bus 0 belongs to the next round: it must wait behind this round's.
  b.exec_ports[0]->send(sync);
  b.exec_ports.back()->send(sync);
  b.rig->poll();
  EXPECT_EQ(b.rig->stats().ticks, 1u);
  EXPECT_NEAR(b.rig->time(), b.cfg.period_s, 1e-12);
  // The acknowledgement: round count and rig time in µs, little-endian, on the ack bus.
  io::CanFrame f;
  bool got = false;
  while (b.exec_ports[static_cast<std::size_t>(b.cfg.can.ack_bus)]->receive(f)) {
    if (f.id == b.cfg.can.lockstep_ack_id) {
      got = true;
      ASSERT_EQ(f.len, 8);
      EXPECT_EQ(io::getU32Le(f.data.data()), 1u);
      EXPECT_EQ(io::getU32Le(f.data.data() + 4), 1000u);
    }
  }
  EXPECT_TRUE(got);
}

TEST(CanRig, BootsSixDrivesToOperationEnabledAndFollowsATrajectory) {
  Bench b;
  const model::Pose top0 = config::scenarioStartPose(b.cfg, *b.kin);
  const model::LegVector legs0 = b.kin->inverse(top0);
  ASSERT_TRUE(b.boot()) << b.why();
  for (int i = 0; i < model::kNumLegs; ++i) {
    const vrig::EmulatedDrive& d = b.rig->drive(i);
    EXPECT_EQ(d.state(), io::Cia402State::kOperationEnabled) << "drive " << i + 1;
    EXPECT_EQ(d.nmtState(), io::NmtState::kOperational);
    EXPECT_EQ(d.modeDisplay(), io::kModeCyclicSynchronousPosition);
    EXPECT_EQ(d.producerHeartbeatMs(), b.cfg.can.master.drive_heartbeat_ms);
    EXPECT_EQ(d.interpolationPeriodValue(), 1);
    EXPECT_EQ(d.interpolationPeriodIndex(), -3);
  }
  EXPECT_GT(b.link->stats().boot_s, 0.0);
  EXPECT_LT(b.link->stats().boot_s, 1.0);
  // A 2 Hz, 1 mm sine on every leg for 1 s: the legs follow as the second-order lag predicts
  // (amplitude ratio at 2 Hz of a 15 Hz, zeta 0.7 lag with 3 ms delay is within 1 % of 1).
  const int n = 1000;
  double max_err = 0.0;
  for (int k = 0; k < n; ++k) {
    const double t = k * b.cfg.period_s;
    model::LegVector target = legs0;
    for (int i = 0; i < model::kNumLegs; ++i) target[i] += 1e-3 * std::sin(2 * M_PI * 2.0 * t);
    ASSERT_TRUE(b.step(&target)) << b.why();
    if (k > 500) {
      // The leg lags the target: compare with the target ~phase lag earlier (tolerance 0.1 mm).
      const model::LegVector actual = b.link->master().actualLengths();
      for (int i = 0; i < model::kNumLegs; ++i) max_err = std::max(max_err, std::abs(actual[i] - target[i]));
    }
  }
  EXPECT_LT(max_err, 1e-3 * 2 * M_PI * 2.0 * 0.03) << "lag bounded by the amplitude times omega times 30 ms";
  EXPECT_GT(max_err, 1e-6) << "the legs cannot follow without any lag";
  // Back to the start lengths and settled: the rig's true leg lengths, the TPDO1 position actual
  // and the target agree to the quantisation (one count, 1e-7 m).
  for (int k = 0; k < 300; ++k) ASSERT_TRUE(b.step(&legs0)) << b.why();
  const model::LegVector rig_legs = b.rig->legLengths();
  const model::LegVector reported = b.link->master().actualLengths();
  for (int i = 0; i < model::kNumLegs; ++i) {
    EXPECT_NEAR(rig_legs[i], reported[i], 1.01e-7);
    EXPECT_NEAR(reported[i], legs0[i], 1.01e-7);
  }
  // Sensor frames arrived and decoded: one sample per period, counters in sequence.
  const auto& st = b.link->sensor().stats();
  EXPECT_GE(st.samples, static_cast<std::uint64_t>(n - 1));
  EXPECT_EQ(st.malformed_frames, 0u);
  EXPECT_EQ(st.missed_samples, 0u);
  EXPECT_EQ(st.counter_mismatches, 0u);
  EXPECT_EQ(b.link->stats().unknown_frames, 0u);
}

TEST(CanRig, ValidationOverCanReproducesTheInProcessRun) {
  Bench b;
  const validation::RunResult over_can = b.run();
  const validation::RunResult local = b.inProcess();
  ASSERT_TRUE(over_can.metrics.ok) << over_can.failure;
  ASSERT_TRUE(local.metrics.ok) << local.failure;
  EXPECT_TRUE(over_can.passed) << over_can.failure;
  std::printf("over CAN: R %.12f wnc %.12f; in process: R %.12f wnc %.12f; rel. diff %.3g / %.3g; boot %.3f s\n",
              over_can.metrics.rebound, over_can.metrics.wnc_radps, local.metrics.rebound, local.metrics.wnc_radps,
              relDiff(over_can.metrics.rebound, local.metrics.rebound),
              relDiff(over_can.metrics.wnc_radps, local.metrics.wnc_radps), b.link->stats().boot_s);
  // One code path (the executive on a rig): the two rigs differ only in the bus between them.
  EXPECT_LE(relDiff(over_can.metrics.rebound, local.metrics.rebound), 1e-9)
      << over_can.metrics.rebound << " vs " << local.metrics.rebound;
  EXPECT_LE(relDiff(over_can.metrics.wnc_radps, local.metrics.wnc_radps), 1e-9)
      << over_can.metrics.wnc_radps << " vs " << local.metrics.wnc_radps;
  EXPECT_LE(relDiff(over_can.metrics.peak_force_N, local.metrics.peak_force_N), 1e-9);
  EXPECT_EQ(over_can.tare_samples, local.tare_samples);
  // The tare went through the CAN encoding (0.02 N counts) and gives the same bias.
  EXPECT_NEAR((over_can.tare_bias_in_S.asVector() - local.tare_bias_in_S.asVector()).norm(), 0.0, 1e-9);
  EXPECT_EQ(b.link->stats().unknown_frames, 0u);
  EXPECT_EQ(b.link->sensor().stats().missed_samples, 0u);
}

TEST(CanRig, ValidationOverFdFramesGivesTheClassicRunsResult) {
  Bench fd(testing::fdBuses());
  // What travels on leg6 (drive 6 and the F/T sensor), seen by a third node on the bus.
  io::CanPort& spy = fd.buses[5]->addPort("spy");
  const validation::RunResult over_fd = fd.run();
  ASSERT_TRUE(over_fd.metrics.ok) << over_fd.failure;
  Bench classic;
  const validation::RunResult over_classic = classic.run();
  ASSERT_TRUE(over_classic.metrics.ok) << over_classic.failure;
  std::printf("FD frames: R %.12f wnc %.12f; classic: R %.12f wnc %.12f\n", over_fd.metrics.rebound,
              over_fd.metrics.wnc_radps, over_classic.metrics.rebound, over_classic.metrics.wnc_radps);
  // The same bytes in a different frame format: the same run, bit for bit.
  EXPECT_EQ(over_fd.metrics.rebound, over_classic.metrics.rebound);
  EXPECT_EQ(over_fd.metrics.wnc_radps, over_classic.metrics.wnc_radps);
  EXPECT_EQ(over_fd.metrics.peak_force_N, over_classic.metrics.peak_force_N);
  EXPECT_EQ(fd.link->stats().unknown_frames, 0u);
  EXPECT_EQ(fd.link->sensor().stats().missed_samples, 0u);
  // On the wire: SYNC, RPDO1/TPDO1 of node 6, the F/T frames A and B and the heartbeats of node
  // 6 and the master (CiA 1301) as FD with BRS; the rest (SDOs, NMT, EMCY) classic.
  int fd_frames = 0, classic_frames = 0, ids_seen = 0;
  bool seen[0x800] = {};
  io::CanFrame f;
  while (spy.receive(f)) {
    const bool cyclic = f.id == 0x080 || f.id == 0x206 || f.id == 0x186 || f.id == 0x001 || f.id == 0x002 ||
                        f.id == 0x706 || f.id == 0x77F;
    EXPECT_EQ(f.fd, cyclic) << std::hex << f.id;
    EXPECT_EQ(f.brs, cyclic) << std::hex << f.id;
    (f.fd ? fd_frames : classic_frames) += 1;
    if (cyclic && !seen[f.id]) ++ids_seen;
    seen[f.id] = true;
  }
  EXPECT_EQ(ids_seen, 7);  // SYNC, 0x206, 0x186, 0x001, 0x002, 0x706, 0x77F
  EXPECT_GT(fd_frames, 1000);
  EXPECT_GT(classic_frames, 0);
}

TEST(CanRig, ANewMasterSessionOnTheSameRigIsTheRunOfAFreshRig) {
  // What `dockhil calibrate --backend can` does: one rig process, one master session per run.
  // The second session's boot-up message restarts the rig (drives re-booted, platform at the
  // start pose, rig time 0); its run with another compensation must equal the in-process run of
  // that compensation, as the first session's run equals the in-process one of its own.
  Bench b;
  const validation::RunResult first = b.run();
  ASSERT_TRUE(first.metrics.ok) << first.failure;
  EXPECT_GT(b.rig->time(), 1.0);
  EXPECT_EQ(b.rig->sessionRestarts(), 0);
  b.stepper_.reset();
  b.link.reset();
  io::CanFrame stale;  // a closed socket's queue goes with it
  for (auto* p : b.exec_ports)
    while (p->receive(stale)) {
    }
  config::RigConfig c = b.cfg;
  c.transport_delay_auto = false;
  c.compensation.transport_delay_s -= 0.0005;  // R moves by about 0.02 (issue 9's table)
  hil::CanRig second(c.can, b.exec_ports, b.waiter, b.options);
  second.configure();
  EXPECT_EQ(b.rig->sessionRestarts(), 1);
  const validation::RunResult over_can = validation::runValidation(c, *b.kin, second, false);
  const validation::RunResult local = validation::runValidation(c, *b.kin, false);
  ASSERT_TRUE(over_can.metrics.ok) << over_can.failure;
  ASSERT_TRUE(local.metrics.ok) << local.failure;
  EXPECT_GT(std::abs(local.metrics.rebound - first.metrics.rebound), 0.005) << "the two runs must differ";
  EXPECT_LE(relDiff(over_can.metrics.rebound, local.metrics.rebound), 1e-9)
      << over_can.metrics.rebound << " vs " << local.metrics.rebound;
  EXPECT_LE(relDiff(over_can.metrics.wnc_radps, local.metrics.wnc_radps), 1e-9);
  EXPECT_EQ(over_can.tare_samples, local.tare_samples);
  EXPECT_EQ(second.stats().unknown_frames, 0u);
  EXPECT_EQ(b.rig->sessionRestarts(), 1) << "one restart per session, not one per bus";
}

/// Starts the experiment on a clean bench to learn the rig time of the stream start, so faults
/// can be placed at a chosen experiment time.
double streamStart() {
  Bench b;
  EXPECT_TRUE(b.boot());
  b.rig->poll();  // handle the start command
  return b.rig->stats().stream_started_s;
}

struct FaultCase {
  const char* spec;      ///< fault, at experiment time 0.25 s (tare 0.1 s + 0.15 s of scenario)
  const char* expected;  ///< text the failure must contain
};

class FaultEndsTheRun : public ::testing::TestWithParam<FaultCase> {};

TEST_P(FaultEndsTheRun, WithTheRightCause) {
  const double t0 = streamStart();
  ASSERT_GT(t0, 0.0);
  vrig::Fault f = vrig::parseFault(GetParam().spec);
  f.at_s += t0;
  Bench b({}, {f});
  const validation::RunResult r = b.run();
  EXPECT_FALSE(r.passed);
  EXPECT_TRUE(r.rig_fault) << r.failure;
  EXPECT_NE(r.failure.find(GetParam().expected), std::string::npos) << "failure: " << r.failure;
  // After the fault the master holds or quick-stops: no leg target moves beyond the stroke.
  const auto& geo = b.kin->geometry();
  const model::LegVector legs = b.rig->legLengths();
  for (int i = 0; i < model::kNumLegs; ++i) {
    EXPECT_GE(legs[i], geo.legs[static_cast<std::size_t>(i)].min_length_m);
    EXPECT_LE(legs[i], geo.legs[static_cast<std::size_t>(i)].max_length_m);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Faults, FaultEndsTheRun,
    ::testing::Values(FaultCase{"sensor-drop@0.25", "sensor_stale: no new F/T sample"},
                      FaultCase{"sensor-freeze@0.25", "sensor_stale: no new F/T sample"},
                      FaultCase{"sensor-corrupt@0.25", "sensor_stale: no new F/T sample"},
                      FaultCase{"sensor-saturate@0.25", "sensor_saturated: overload bit set"},
                      FaultCase{"drive-emcy@0.25:3", "drive 3"},
                      FaultCase{"heartbeat-stop@0.25:2", "drive 2"},
                      FaultCase{"drive-jam@0.25:4", "drive 4"},
                      FaultCase{"silent@0.25", "bus: silence"}));

TEST(CanRig, EmcyNamesTheCodeAndHeartbeatLossNamesItself) {
  const double t0 = streamStart();
  {
    vrig::Fault f = vrig::parseFault("drive-emcy@0.25:3");
    f.at_s += t0;
    Bench b({}, {f});
    const auto r = b.run();
    EXPECT_EQ(b.link->master().fault().kind, io::MasterFaultKind::kEmergency) << r.failure;
    EXPECT_EQ(b.link->master().fault().drive, 2);
    EXPECT_EQ(b.link->master().fault().code, io::kEmcyOverCurrent);
  }
  {
    vrig::Fault f = vrig::parseFault("heartbeat-stop@0.25:2");
    f.at_s += t0;
    Bench b({}, {f});
    const auto r = b.run();
    EXPECT_EQ(b.link->master().fault().kind, io::MasterFaultKind::kHeartbeatLost) << r.failure;
    EXPECT_EQ(b.link->master().fault().drive, 1);
  }
  {
    vrig::Fault f = vrig::parseFault("drive-jam@0.25:4");
    f.at_s += t0;
    Bench b({}, {f});
    const auto r = b.run();
    EXPECT_EQ(b.link->master().fault().kind, io::MasterFaultKind::kEmergency) << r.failure;
    EXPECT_EQ(b.link->master().fault().code, io::kEmcyFollowingError);
  }
}

/// Forwards to the CAN rig and injects malformed frames on the executive's side before one period.
class InjectingRig final : public rig::RigInterface {
 public:
  InjectingRig(Bench& b, long at_cycle) : b_(b), at_cycle_(at_cycle) {}
  void configure() override { b_.link->configure(); }
  void activate(double t_s) override { b_.link->activate(t_s); }
  void startSensor(double t_s) override { b_.link->startSensor(t_s); }
  void quickStop() override { b_.link->quickStop(); }
  void reset(double t_s) override { b_.link->reset(t_s); }
  void shutdown() override { b_.link->shutdown(); }
  const rig::RigInput& read(double t_s) override {
    if (cycles_++ == at_cycle_) inject();
    return b_.link->read(t_s);
  }
  void write(double t_s, const model::LegVector* targets_m) override { b_.link->write(t_s, targets_m); }
  [[nodiscard]] bool pacesLoop() const override { return b_.link->pacesLoop(); }
  bool endCycle() override { return b_.link->endCycle(); }
  [[nodiscard]] const char* why() const override { return b_.link->why(); }

 private:
  void inject() {
    const auto& s = b_.cfg.can.sensor;
    io::MemoryCanBus& sensor_bus = *b_.buses[static_cast<std::size_t>(b_.cfg.can.sensor_bus)];
    io::CanFrame short_a;  // frame A with 6 bytes
    short_a.id = s.data_base_id;
    short_a.len = 6;
    sensor_bus.inject(short_a);
    io::CanFrame reserved;  // an id of the sensor's block that carries nothing
    reserved.id = s.data_base_id + 2;
    reserved.len = 8;
    sensor_bus.inject(reserved);
    io::CanFrame lone_b;  // frame B without its A, counter off
    lone_b.id = s.data_base_id + 1;
    lone_b.len = 8;
    lone_b.data[6] = 0xEE;
    sensor_bus.inject(lone_b);
    io::CanFrame unknown;
    unknown.id = 0x123;
    unknown.len = 2;
    b_.buses[0]->inject(unknown);
  }
  Bench& b_;
  long at_cycle_;
  long cycles_ = 0;
};

TEST(CanRig, MalformedFramesAreCountedAndIgnored) {
  Bench clean;
  const validation::RunResult reference = clean.run();
  ASSERT_TRUE(reference.passed) << reference.failure;

  Bench b;
  InjectingRig rig(b, 500);
  rig.configure();
  const validation::RunResult r = validation::runValidation(b.cfg, *b.kin, rig, false);
  EXPECT_TRUE(r.passed) << r.failure;
  const auto& st = b.link->sensor().stats();
  EXPECT_EQ(st.malformed_frames, 2u);  // short A, reserved id
  EXPECT_GE(st.incomplete_pairs + st.counter_mismatches, 1u);
  EXPECT_EQ(b.link->stats().unknown_frames, 1u);
  // Ignored means ignored: the run is the clean run, bit for bit.
  EXPECT_EQ(r.metrics.rebound, reference.metrics.rebound);
  EXPECT_EQ(r.metrics.wnc_radps, reference.metrics.wnc_radps);
}

TEST(CanRig, NoRigIsAClearErrorAfterTheConnectTimeout) {
  Bench b;
  b.waiter.rig = nullptr;  // nobody answers
  try {
    b.link->configure();
    ADD_FAILURE() << "configure() without a rig must throw";
  } catch (const rig::RigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("no lockstep acknowledgement from the virtual rig"), std::string::npos) << what;
    EXPECT_NE(what.find("vcan0"), std::string::npos) << "names the interfaces";
  }
}

// The rig-case handshake (io/rig_case.h) from the master's side: the request reaches the rig
// (VirtualRig::takeCaseRequest, with the fingerprint asked for), and the session goes on only
// on a reply that confirms exactly that case; a rig without it, one that runs another case and
// one that does not answer each end configure() naming the case.
TEST(CanRig, ARigCaseIsConfirmedByTheRigOrTheSessionStops) {
  const std::uint32_t want = config::rigCaseFingerprint(config::loadRigConfig(testing::kReferenceConfig,
                                                                               {"contact.stiffness_N_per_m=5e4"}));
  auto attempt = [&](const std::optional<io::RigCaseReply>& reply) {
    Bench b;
    b.link.reset();
    b.options.rig_case = true;
    b.options.rig_case_fingerprint = want;
    b.options.rig_case_name = "contact.stiffness_N_per_m=5e4";
    b.options.connect_timeout_s = 0.2;
    b.link = std::make_unique<hil::CanRig>(b.cfg.can, b.exec_ports, b.waiter, b.options);
    const auto ack_bus = static_cast<std::size_t>(b.cfg.can.ack_bus);
    if (reply) {
      EXPECT_TRUE(b.rig_ports[ack_bus]->send(io::encodeRigCaseReply(b.cfg.can.lockstep_ack_id, *reply)));
    }
    std::string what;
    try {
      b.link->configure();
    } catch (const rig::RigError& e) {
      what = e.what();
    }
    std::uint32_t asked = 0;
    EXPECT_TRUE(b.rig->takeCaseRequest(asked));
    EXPECT_EQ(asked, want);
    return what;
  };
  EXPECT_EQ(attempt(io::RigCaseReply{want, 1, 2}), "");
  EXPECT_NE(attempt(io::RigCaseReply{want ^ 1u, 0, 2}).find("the rig runs its case 0"), std::string::npos);
  EXPECT_NE(attempt(io::RigCaseReply{want ^ 1u, io::kRigCaseNone, 1})
                .find("the rig has no case matching 'contact.stiffness_N_per_m=5e4'"),
            std::string::npos);
  EXPECT_NE(attempt(std::nullopt).find("the rig did not confirm case 'contact.stiffness_N_per_m=5e4'"),
            std::string::npos);
}

// The rig-case ids are handshake frames only during the handshake: a reply (ack id + 2) in a
// session without it, or after the connection, is an unknown frame and no case reply; a request
// (ack id + 1) reaching the rig in a running session is no case request.
TEST(CanRig, RigCaseFramesOutsideTheHandshakeAreNotTakenAsOne) {
  Bench b;
  b.link->configure();
  testing::RigStepper s{*b.link, b.cfg.period_s};
  b.link->activate(s.t);
  for (int k = 0; k < 20; ++k) ASSERT_TRUE(s.step(nullptr)) << s.why();
  ASSERT_GT(b.rig->stats().ticks, 0u);
  const auto before = b.link->stats().unknown_frames;
  const auto ack_bus = static_cast<std::size_t>(b.cfg.can.ack_bus);
  EXPECT_TRUE(b.rig_ports[ack_bus]->send(io::encodeRigCaseReply(b.cfg.can.lockstep_ack_id, io::RigCaseReply{1, 0, 1})));
  EXPECT_TRUE(b.exec_ports[ack_bus]->send(io::encodeRigCaseRequest(b.cfg.can.lockstep_ack_id, 0x1234u)));
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(s.step(nullptr)) << s.why();
  EXPECT_EQ(b.link->stats().unknown_frames, before + 1u) << "the reply outside the handshake is an unknown frame";
  std::uint32_t asked = 0;
  EXPECT_FALSE(b.rig->takeCaseRequest(asked)) << "a request in a running session is none";
}

TEST(CanRig, FreeClockIsRefusedForTheValidationRun) {
  Bench b({"can.clock=free"});
  const validation::RunResult r = b.run();
  EXPECT_FALSE(r.passed);
  EXPECT_NE(r.failure.find("lockstep"), std::string::npos) << r.failure;
}

TEST(Fault, ParsesSpecsAndRejectsBadOnes) {
  const vrig::Fault f = vrig::parseFault("drive-emcy@0.5:3");
  EXPECT_EQ(f.kind, vrig::Fault::Kind::kDriveEmcy);
  EXPECT_DOUBLE_EQ(f.at_s, 0.5);
  EXPECT_EQ(f.index, 2);
  EXPECT_EQ(f.value, io::kEmcyOverCurrent);
  EXPECT_EQ(vrig::parseFault("sensor-delay@0.2:7").value, 7);
  EXPECT_EQ(vrig::parseFault("silent").at_s, 0.0);
  auto message = [](const char* spec) {
    try {
      (void)vrig::parseFault(spec);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("sensor-melt@1").find("unknown kind 'sensor-melt'"), std::string::npos);
  EXPECT_NE(message("drive-emcy@1:7").find("leg '7' is not 1..6"), std::string::npos);
  EXPECT_NE(message("drive-emcy@-1").find("time '-1'"), std::string::npos);
  EXPECT_NE(message("sensor-delay@1:0").find("delay '0'"), std::string::npos);
  EXPECT_NE(message("silent@1:3").find("takes no argument"), std::string::npos);
  EXPECT_NE(message("silent@x").find("time 'x'"), std::string::npos);
}

}  // namespace
}  // namespace dockhil

namespace dockhil {
namespace {

/// Passes every call to a rig and keeps what read() gave the executive, tick by tick.
class TappedRig final : public rig::RigInterface {
 public:
  explicit TappedRig(rig::RigInterface& inner) : inner_(inner) { inputs.reserve(8000); }
  void configure() override { inner_.configure(); }
  void activate(double t_s) override { inner_.activate(t_s); }
  void startSensor(double t_s) override {
    inner_.startSensor(t_s);
    stream_started_at = inputs.size();
  }
  void quickStop() override { inner_.quickStop(); }
  void reset(double t_s) override { inner_.reset(t_s); }
  void shutdown() override { inner_.shutdown(); }
  const rig::RigInput& read(double t_s) override {
    const rig::RigInput& in = inner_.read(t_s);
    inputs.push_back(in);
    return in;
  }
  void write(double t_s, const model::LegVector* targets_m) override { inner_.write(t_s, targets_m); }
  [[nodiscard]] bool pacesLoop() const override { return inner_.pacesLoop(); }
  bool endCycle() override { return inner_.endCycle(); }
  [[nodiscard]] const char* why() const override { return inner_.why(); }
  std::vector<rig::RigInput> inputs;
  std::size_t stream_started_at = 0;

 private:
  rig::RigInterface& inner_;
};

TEST(Rigs, TheCanAndThePlantRigGiveTheExecutiveIdenticalInputsForTheSamePlant) {
  // The same experiment through the executive on both rigs; from the stream start on (the CAN
  // rig's boot takes some periods the plant's does not), every tick's input must agree: the F/T
  // sample (the plant's sensor quantises to the counts the CAN protocol carries), its freshness
  // and counter, staleness, the measured legs (to one encoder count), the drives' phase.
  Bench b;
  b.link->configure();
  TappedRig can(*b.link);
  (void)validation::runValidation(b.cfg, *b.kin, can, false);
  sim::PlantRig plant_rig(validation::plantRigParams(b.cfg), *b.kin, config::scenarioStartPose(b.cfg, *b.kin));
  TappedRig plant(plant_rig);
  (void)validation::runValidation(b.cfg, *b.kin, plant, false);

  ASSERT_GT(can.stream_started_at, plant.stream_started_at) << "the CAN boot takes periods";
  const std::size_t n = std::min(can.inputs.size() - can.stream_started_at, plant.inputs.size() - plant.stream_started_at);
  ASSERT_GT(n, 2000u);
  std::size_t fresh = 0, compared = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const rig::RigInput& c = can.inputs[can.stream_started_at + k];
    const rig::RigInput& p = plant.inputs[plant.stream_started_at + k];
    // Up to the orderly end (the drives shut down: a CiA 402 drive and the plant's differ there).
    if (p.drives != rig::DrivePhase::kOperational) break;
    ++compared;
    ASSERT_EQ(c.sensor.fresh, p.sensor.fresh) << "tick " << k << " after the stream start";
    ASSERT_EQ(c.sensor.valid, p.sensor.valid) << k;
    ASSERT_EQ(c.sensor.stale, p.sensor.stale) << k;
    if (!c.sensor.valid) continue;
    ASSERT_EQ(c.sensor.counter % 256, p.sensor.counter % 256) << k;
    ASSERT_LE((c.sensor.wrench_in_S.asVector() - p.sensor.wrench_in_S.asVector()).cwiseAbs().maxCoeff(), 1e-9)
        << "tick " << k << ": CAN " << c.sensor.wrench_in_S.asVector().transpose() << " plant "
        << p.sensor.wrench_in_S.asVector().transpose();
    ASSERT_LE((c.leg_actual_m - p.leg_actual_m).cwiseAbs().maxCoeff(), 1.01e-7) << k;
    ASSERT_EQ(c.drives, p.drives) << k;
    ASSERT_FALSE(c.fault.active()) << c.fault.text;
    fresh += c.sensor.fresh ? 1 : 0;
  }
  EXPECT_GT(compared, 2500u) << "tare, run and the return home";
  EXPECT_GT(fresh, compared - 5) << "one new sample per period";
}

}  // namespace
}  // namespace dockhil

namespace dockhil {
namespace {

TEST(Rigs, WhenTheExecutiveDiesMidRunEveryDriveStopsOnItsHeartbeatConsumer) {
  // The daemon killed (SIGKILL) while the platform moves: nothing more comes from the master.
  // The drives' own heartbeat consumer (0x1016, can.heartbeat.drive_consumer_ms, written by the
  // master at boot) must fault every drive — EMCY 0x8130 on the bus — within the consumer time
  // after the master's last heartbeat, and the legs must stay inside their stroke.
  testing::MemoryRig m;
  hil::CanRig rig(m.cfg.can, m.exec_ports, m.waiter, m.options);
  rig.configure();
  exec::Executive ex(m.cfg, *m.kin, rig);
  exec::SystemClock clock;
  exec::LoopRunner runner(ex, rig, clock);
  while (ex.state() != exec::State::kRunning) ASSERT_TRUE(runner.cycle()) << rig.why();
  for (int k = 0; k < 300; ++k) ASSERT_TRUE(runner.cycle());  // in the bounce
  for (int i = 0; i < model::kNumLegs; ++i)
    ASSERT_EQ(m.rig->drive(i).consumerHeartbeat() & 0xFFFFu, static_cast<unsigned>(m.cfg.can.master.drive_consumer_ms));
  // The executive is gone; the virtual rig goes on in real time, 1 ms at a time.
  const double t_dead = m.rig->time();
  const double consumer_s = m.cfg.can.master.drive_consumer_ms * 1e-3;
  const model::LegVector at_death = m.rig->legLengths();
  std::array<double, model::kNumLegs> faulted_at{};
  faulted_at.fill(-1.0);
  int emcy_8130 = 0;
  for (int k = 1; k <= 500; ++k) {
    m.rig->advanceTo(t_dead + k * 1e-3);
    for (int i = 0; i < model::kNumLegs; ++i)
      if (faulted_at[static_cast<std::size_t>(i)] < 0.0 && m.rig->drive(i).state() == io::Cia402State::kFault)
        faulted_at[static_cast<std::size_t>(i)] = m.rig->time() - t_dead;
    io::CanFrame f;
    for (auto* port : m.exec_ports)
      while (port->receive(f))
        if (f.id >= io::kCobEmcyBase + 1 && f.id <= io::kCobEmcyBase + 6 && f.len == 8 &&
            (f.data[0] | (f.data[1] << 8)) == io::kEmcyHeartbeat)
          ++emcy_8130;
  }
  const auto& geo = m.kin->geometry();
  const model::LegVector after = m.rig->legLengths();
  for (int i = 0; i < model::kNumLegs; ++i) {
    const double t = faulted_at[static_cast<std::size_t>(i)];
    EXPECT_GT(t, 0.0) << "drive " << i + 1 << " never stopped";
    // The master's last heartbeat was at most one heartbeat period before it died.
    EXPECT_LE(t, consumer_s + 2e-3) << "drive " << i + 1;
    EXPECT_GE(after[i], geo.legs[static_cast<std::size_t>(i)].min_length_m);
    EXPECT_LE(after[i], geo.legs[static_cast<std::size_t>(i)].max_length_m);
    EXPECT_LT(std::abs(after[i] - at_death[i]), 5e-3) << "leg " << i + 1 << " ran on after the executive died";
  }
  EXPECT_EQ(emcy_8130, model::kNumLegs) << "one heartbeat-error EMCY per drive";
}

}  // namespace
}  // namespace dockhil

namespace dockhil {
namespace {

/// A scenario's rig over in-memory CAN: a bus of two ports (executive, rig) per configured bus,
/// the virtual rig at the scenario's start pose, the master's CanRig configured against it. run()
/// runs the scenario over it; the rig stays for a look at its state afterwards. `spec` and `kin`
/// must outlive it.
struct ScenarioOverCan {
  const validation::ScenarioSpec& spec;
  const model::StewartKinematics& kin;
  std::vector<std::unique_ptr<io::MemoryCanBus>> buses;
  std::vector<io::CanPort*> exec_ports, rig_ports;
  vrig::VirtualRig vr;
  testing::PumpWaiter waiter;
  hil::CanRig can;
  ScenarioOverCan(const validation::ScenarioSpec& s, const model::StewartKinematics& k)
      : spec(s), kin(k), vr(s.cfg, k, makePorts(), config::scenarioStartPose(s.cfg, k)),
        can(s.cfg.can, exec_ports, waiter, options()) {
    vr.powerOn();
    waiter.rig = &vr;
    can.configure();
  }
  validation::ScenarioResult run() { return validation::runScenario(spec, kin, can, false); }

 private:
  const std::vector<io::CanPort*>& makePorts() {
    for (const auto& b : spec.cfg.can.buses) {
      buses.push_back(std::make_unique<io::MemoryCanBus>());
      exec_ports.push_back(&buses.back()->addPort("exec-" + b.interface));
      rig_ports.push_back(&buses.back()->addPort("rig-" + b.interface));
    }
    return rig_ports;
  }
  static hil::CanRigOptions options() {
    hil::CanRigOptions o;
    o.connect_timeout_s = 1.0;
    o.ack_timeout_s = 1.0;
    return o;
  }
};

// A docking scenario over (in-memory) CAN against the virtual rig ends as the same scenario in
// process: seed 001 condition 1 with the reference's 5 mm following window (the scenario's rig
// opens it to 12 mm for the legs' 0.5 m/s, docs/scenarios.md) ends on a drive's following error
// (EMCY 0x8611 from the emulated drive over CAN; the in-process rig's drives run the same
// model::FollowingErrorCheck), the same drive both ways, with the same figures up to then.
TEST(VirtualRigScenario, CanRunEndsOnTheSameFollowingErrorAsTheInProcessRun) {
  const std::string file = std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition1.yaml";
  validation::ScenarioSpec spec = validation::loadScenario(file, {"actuator.following_error.window_m=0.005"});
  const model::StewartGeometry g = validation::resolveScenario(spec);
  const model::StewartKinematics kin(g);
  const validation::ScenarioResult in_process = validation::runScenario(spec, kin, false);

  ScenarioOverCan bench(spec, kin);
  const validation::ScenarioResult over_can = bench.run();

  ASSERT_TRUE(in_process.rig_fault) << in_process.failure;
  ASSERT_TRUE(over_can.rig_fault) << over_can.failure;
  const std::size_t at = in_process.failure.find(" (in process) following error, code 0x8611");
  ASSERT_NE(at, std::string::npos) << in_process.failure;
  const std::size_t drive = in_process.failure.rfind("drive ", at);
  ASSERT_NE(drive, std::string::npos) << in_process.failure;
  const std::string which = in_process.failure.substr(drive, at - drive);  // "drive N"
  EXPECT_NE(over_can.failure.find(which), std::string::npos) << which << " / " << over_can.failure;
  EXPECT_NE(over_can.failure.find("0x8611"), std::string::npos) << over_can.failure;
  const auto q = [](const validation::ScenarioResult& r, const char* k) { return r.quantities.at(k); };
  EXPECT_NEAR(q(over_can, "peak_contact_force_N"), q(in_process, "peak_contact_force_N"),
              0.02 * q(in_process, "peak_contact_force_N"));
  EXPECT_NEAR(q(over_can, "peak_buffer_force_N"), q(in_process, "peak_buffer_force_N"),
              0.02 * q(in_process, "peak_buffer_force_N"));
}

// The seed-002 geometry as a scenario file in the test's temporary directory (300 + 300 kg, a
// face and a 50 mm ball 5 mm apart closing at 10 mm/s, a linear 1e5 N/m law, 1 s), `tail` after
// its contact's passive line (more contact keys indented, or a top-level block); "" if it could
// not be written.
std::string writeSeed002GeometryScenario(const std::string& tag, const std::string& name, const std::string& tail) {
  const std::string file =
      std::string(::testing::TempDir()) + "/dockhil_vrig_" + tag + "_" + std::to_string(::getpid()) + ".yaml";
  std::FILE* f = std::fopen(file.c_str(), "w");
  if (f == nullptr) return "";
  std::fprintf(f, "%s",
               ("name: seed-002 geometry, " + name + "\nsource: test\nrig: " + std::string(DOCKHIL_SOURCE_DIR) +
                "/config/validation.yaml\n"
                "spacecraft:\n"
                "  active: {mass_kg: 300.0, inertia_kgm2: [[40, 0, 0], [0, 40, 0], [0, 0, 30]],\n"
                "           port_in_body: {position_m: [0, 0, 0.6]}, thrust_N: [0, 0, 0]}\n"
                "  passive: {mass_kg: 300.0, inertia_kgm2: [[40, 0, 0], [0, 40, 0], [0, 0, 30]],\n"
                "            port_in_body: {position_m: [0, 0, -0.6]}}\n"
                "initial: {P_in_A: {position_m: [0.0, 0.0, 0.005]}, twist_in_A: {linear_mps: [0.0, 0.0, -0.010], angular_radps: [0, 0, 0]}}\n"
                "duration_s: 1.0\n"
                "contact:\n"
                "  model: geometric\n"
                "  law: {type: linear, stiffness_N_per_m: 1.0e5}\n"
                "  active: {name: face, shapes: [{name: plane, type: halfspace}]}\n"
                "  passive: {name: ball,\n"
                "            shapes: [{name: ball, type: sphere, radius_m: 0.05, pose: {position_m: [0, 0, 0.05]}}]}\n"
                + tail)
                   .c_str());
  std::fclose(f);
  return file;
}

// A capture latch over CAN: the virtual rig's plant holds the latch (model::PlatformMechanics,
// shared with the in-process plant), so the CAN run captures, holds and releases as the in-process
// one does and ends in done (the seed-002 geometry, a face and a sphere, closing at 10 mm/s; the
// latch closes 2 mm before contact and opens 0.1 s before the stop).
TEST(VirtualRigScenario, ALatchedCaptureReleasedBeforeTheStopEndsInDoneOverCanAsInProcess) {
  const std::string file = writeSeed002GeometryScenario(
      "latch", "latched",
      "capture: {point_in_A: [0, 0, 0.05], point_in_P: [0, 0, 0.05], radius_m: 0.002, release_after_s: 0.3,\n"
      "          end_after_s: 0.4, latch: {stiffness_N_per_m: 2.0e4, damping_Ns_per_m: 2.4e3, ramp_s: 0.03}}\n");
  ASSERT_FALSE(file.empty());
  validation::ScenarioSpec spec = validation::loadScenario(file);
  const model::StewartGeometry g = validation::resolveScenario(spec);
  const model::StewartKinematics kin(g);
  const validation::ScenarioResult in_process = validation::runScenario(spec, kin, false);

  ScenarioOverCan bench(spec, kin);
  const validation::ScenarioResult over_can = bench.run();
  std::remove(file.c_str());

  for (const auto* r : {&in_process, &over_can}) {
    EXPECT_TRUE(r->failure.empty()) << r->backend << ": " << r->failure;
    EXPECT_EQ(r->final_state, "done") << r->backend;
    ASSERT_TRUE(r->captured) << r->backend;
  }
  EXPECT_NEAR(over_can.capture_time_s, in_process.capture_time_s, 1.5e-3);
  const auto q = [](const validation::ScenarioResult& r, const char* k) { return r.quantities.at(k); };
  EXPECT_GT(q(in_process, "peak_force_after_capture_N"), 5.0);  // the latch's hold, measured by the sensor
  EXPECT_NEAR(q(over_can, "peak_force_after_capture_N"), q(in_process, "peak_force_after_capture_N"),
              0.02 * q(in_process, "peak_force_after_capture_N"));
  // The rig's latch opened in its plant too: the CAN run's sensor reads no load after the release.
  const contact::LatchState& l = bench.vr.mechanics().latch();
  EXPECT_TRUE(l.released);
  EXPECT_EQ(l.force_on_active_N, model::Vec3::Zero());
}

// A capture that must be held (capture.dwell_s) over CAN: the capture test is the runner's, on
// the executive's records, so the CAN run decides as the in-process run does. The seed-002
// geometry: P's undamped rebound stays within 2 mm for 0.5217 s by hand (test_capture_dwell):
// a dwell 20 ms shorter captures at the stay's start (0.3 s), one 25 ms longer does not.
TEST(VirtualRigScenario, ACaptureDwellDecidesOverCanAsInProcess) {
  for (const double dwell : {0.5017, 0.5467}) {
    char tail[200];
    std::snprintf(tail, sizeof tail,
                  "capture: {point_in_A: [0, 0, 0], point_in_P: [0, 0, 0], radius_m: 0.002, dwell_s: %.4f, "
                  "end_after_s: %.4f}\n",
                  dwell, dwell);
    const std::string file = writeSeed002GeometryScenario("dwell", "a dwell", tail);
    ASSERT_FALSE(file.empty());
    validation::ScenarioSpec spec = validation::loadScenario(file);
    const model::StewartGeometry g = validation::resolveScenario(spec);
    const model::StewartKinematics kin(g);
    const validation::ScenarioResult in_process = validation::runScenario(spec, kin, false);
    ScenarioOverCan bench(spec, kin);
    const validation::ScenarioResult over_can = bench.run();
    std::remove(file.c_str());
    const bool held = dwell < 0.52;
    for (const auto* r : {&in_process, &over_can}) {
      EXPECT_TRUE(r->failure.empty()) << r->backend << ": " << r->failure;
      EXPECT_EQ(r->final_state, "done") << r->backend;
      EXPECT_EQ(r->captured, held) << r->backend << " dwell " << dwell;
    }
    const auto q = [](const validation::ScenarioResult& r, const char* k) { return r.quantities.at(k); };
    if (held) {
      EXPECT_NEAR(in_process.capture_time_s, 0.3, 1.5e-3);
      EXPECT_NEAR(over_can.capture_time_s, in_process.capture_time_s, 1e-9);
      // The impact (0.5 s) within the dwell: after the capture's start on both.
      EXPECT_GT(q(in_process, "peak_force_after_capture_N"), 30.0);
      EXPECT_NEAR(q(over_can, "peak_force_after_capture_N"), q(in_process, "peak_force_after_capture_N"),
                  1e-9 * q(in_process, "peak_force_after_capture_N"));
      EXPECT_LT(q(over_can, "peak_contact_force_N"), 1.0);
    } else {
      // The stay broke off: the impact is the approach's on both.
      EXPECT_GT(q(in_process, "peak_contact_force_N"), 30.0);
      EXPECT_NEAR(q(over_can, "peak_contact_force_N"), q(in_process, "peak_contact_force_N"),
                  1e-9 * q(in_process, "peak_contact_force_N"));
    }
    // The same plant and drive model on both rigs, lockstep: the same run (1e-9, as vcan_scenarios).
    for (const char* k : {"peak_contact_force_N", "peak_contact_force_whole_run_N", "final_offset_m"})
      EXPECT_NEAR(q(over_can, k), q(in_process, k), 1e-9 * std::max(1e-3, std::abs(q(in_process, k)))) << k;
  }
}

// A compliant mount's contact force beyond the sensor's range (the mount's stability check's
// assumption, here an 8 N range against the first touch of the 10 kg mounted face at 10 mm/s,
// v sqrt(k_c m) = 10 N, before the soft mount (1e4 N/m along z) passes it to the sensor): the
// in-process rig faults naming contact.mount, the virtual rig's F/T device reports saturation
// over CAN (the seed-002 geometry).
TEST(VirtualRigScenario, AMountedContactBeyondTheCheckedRangeFaultsInProcessAndOverCan) {
  const std::string file = writeSeed002GeometryScenario(
      "mount", "mounted",
      "  mount: {stiffness_N_per_m: [1.0e6, 1.0e6, 1.0e4], stiffness_Nm_per_rad: [1.0e5, 1.0e5, 1.0e5],\n"
      "          mass_kg: 10.0, inertia_kgm2: [0.1, 0.1, 0.1]}\n");
  ASSERT_FALSE(file.empty());
  validation::ScenarioSpec spec = validation::loadScenario(file, {"sensor.range_force_N=8"});
  const model::StewartGeometry g = validation::resolveScenario(spec);
  const model::StewartKinematics kin(g);
  const validation::ScenarioResult in_process = validation::runScenario(spec, kin, false);
  ScenarioOverCan bench(spec, kin);
  const validation::ScenarioResult over_can = bench.run();
  std::remove(file.c_str());
  EXPECT_TRUE(in_process.rig_fault);
  EXPECT_NE(in_process.failure.find("contact.mount"), std::string::npos) << in_process.failure;
  EXPECT_NE(in_process.failure.find("sensor.range_force_N 8 N"), std::string::npos) << in_process.failure;
  EXPECT_TRUE(over_can.rig_fault);
  EXPECT_NE(over_can.failure.find("satur"), std::string::npos) << over_can.failure;
  const model::PlatformMechanics::MountOverload& o = bench.vr.mechanics().mountOverload();
  EXPECT_GT(o.count, 0);
  EXPECT_GT(o.first_force_N, 8.0);
  EXPECT_GT(o.first_time_s, 0.0);
  // The sensor's overload bit cannot say why; dockhil-vrig's report (--report) names the cause:
  // the overload the rig's own plant recorded, with the limit the scenario set.
  app::DriveWatch watch(spec.cfg, kin, bench.rig_ports);
  watch.attach(bench.vr);
  const nlohmann::json report = nlohmann::json::parse(watch.json());
  ASSERT_TRUE(report.contains("mount_overload")) << watch.json();
  ASSERT_TRUE(report["mount_overload"].is_object()) << watch.json();
  EXPECT_EQ(report["mount_overload"]["count"].get<long>(), o.count);
  EXPECT_DOUBLE_EQ(report["mount_overload"]["limit_N"].get<double>(), 8.0);
  EXPECT_NEAR(report["mount_overload"]["first_force_N"].get<double>(), o.first_force_N, 1e-8 * o.first_force_N);  // %.9g
  EXPECT_NEAR(report["mount_overload"]["first_time_s"].get<double>(), o.first_time_s, 1e-9);
}

}  // namespace
}  // namespace dockhil

namespace dockhil {
namespace {

// The in-process drives' following-error supervision against the analytic step response of the
// leg (x'' = wn^2 (u - x) - 2 zeta wn x', u a step of A after the transport delay): checked at
// every SYNC from the command on, the error |A - x| stays beyond the 5 mm window until
// x = A - window; the drive faults (EMCY 0x8611) at the first SYNC more than 20 ms after the
// first one that saw the error, if the error is still beyond the window then.
TEST(PlantRigFollowingError, TripsWhenTheStepResponseLagsBeyondTheWindowForLongerThanTheTimeOut) {
  config::RigConfig cfg = config::loadRigConfig(testing::kReferenceConfig);
  const model::StewartGeometry g = config::loadPlatform(cfg);
  config::resolveMounting(cfg, g);
  const model::StewartKinematics kin(g);
  const auto& act = cfg.plant.actuator;
  const double wn = 2.0 * M_PI * act.natural_frequency_hz, z = act.damping_ratio, wd = wn * std::sqrt(1.0 - z * z);
  const double T = cfg.period_s, window = act.following_error_window_m, timeout = act.following_error_timeout_s;
  auto step = [&](double t) {
    return t <= 0.0 ? 0.0 : 1.0 - std::exp(-z * wn * t) * (std::cos(wd * t) + z / std::sqrt(1.0 - z * z) * std::sin(wd * t));
  };
  for (const double A : {0.008, 0.012, 0.020, 0.030}) {
    // Expected: the first check k (at k T after the command) with (k - 1) T > timeout while
    // A (1 - step(k T - delay)) > window.
    int expected = -1;
    for (int k = 1; k < 200 && expected < 0; ++k) {
      const double err = A * (1.0 - step(k * T - act.delay_s));
      if (!(err > window)) break;
      if ((k - 1) * T > timeout + 1e-9) expected = k;
    }
    sim::PlantRig rig(validation::plantRigParams(cfg), kin, config::scenarioStartPose(cfg, kin));
    rig.configure();
    rig.activate(0.0);
    model::LegVector target = rig.read(0.0).leg_actual_m;
    target[0] += A;
    int faulted_at = -1;
    for (int k = 1; k <= 100 && faulted_at < 0; ++k) {
      rig.write((k - 1) * T, &target);
      rig.endCycle();
      const rig::RigInput& in = rig.read(k * T);
      if (in.fault.active()) {
        faulted_at = k;
        EXPECT_EQ(in.fault.kind, rig::RigFaultKind::kDrive);
        EXPECT_EQ(in.fault.index, 0);
        EXPECT_EQ(in.fault.value, 0x8611);
        EXPECT_EQ(in.drives, rig::DrivePhase::kFaulted);
      }
    }
    EXPECT_EQ(faulted_at, expected) << "step of " << A << " m";
  }
}

TEST(DriveWatch, ExitAfterStopCountsTheStopsOfTheCurrentMasterSessionOnly) {
  // dockhil-vrig --exit-after-stop S ends the rig S s of rig time after DriveWatch::observe()
  // says every enabled drive stopped. Two master sessions on one rig: the first ends with its
  // orderly shutdown, the second boots (rig time from 0 again) and runs past the rig time of the
  // first one's stop; the second's drives are enabled then, so nothing may say "all stopped"
  // until they stop. The reference: the emulated drives' own states.
  Bench b;
  app::DriveWatch watch(b.cfg, *b.kin, b.rig_ports);  // the spies see no frame here (heartbeats untimed)
  watch.attach(*b.rig);
  const auto drivesIn = [&](io::Cia402State st) {
    for (int i = 0; i < model::kNumLegs; ++i)
      if (b.rig->drive(i).state() != st) return false;
    return true;
  };
  const auto none = [&] {
    for (int i = 0; i < model::kNumLegs; ++i)
      if (b.rig->drive(i).state() == io::Cia402State::kOperationEnabled) return false;
    return true;
  };
  // Session 1: boot to Operation Enabled, a while enabled, shutdown.
  b.link->configure();
  testing::RigStepper s1{*b.link, b.cfg.period_s};
  b.link->activate(s1.t);
  for (int k = 0; k < 5000 && !drivesIn(io::Cia402State::kOperationEnabled); ++k) {
    ASSERT_TRUE(s1.step(nullptr)) << s1.why();
    EXPECT_FALSE(watch.observe(true));
  }
  ASSERT_TRUE(drivesIn(io::Cia402State::kOperationEnabled));
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(s1.step(nullptr));
    EXPECT_FALSE(watch.observe(true));
  }
  b.link->shutdown();
  bool stopped = false;
  for (int k = 0; k < 100 && !stopped; ++k) {
    s1.step(nullptr);
    stopped = watch.observe(true);
  }
  ASSERT_TRUE(stopped);
  EXPECT_TRUE(none());
  const double first_stop_s = watch.allStoppedS();
  EXPECT_NEAR(first_stop_s, b.rig->time(), 1e-12);
  EXPECT_EQ(watch.session(), 1);

  // Session 2 on the same rig: a new master, its boot-up restarts the rig.
  b.link.reset();
  io::CanFrame stale;
  for (auto* p : b.exec_ports)
    while (p->receive(stale)) {
    }
  hil::CanRig second(b.cfg.can, b.exec_ports, b.waiter, b.options);
  second.configure();
  ASSERT_EQ(b.rig->sessionRestarts(), 1);
  testing::RigStepper s2{second, b.cfg.period_s};
  second.activate(s2.t);
  int enabled_periods = 0;
  for (int k = 0; k < 20000 && b.rig->time() < first_stop_s + 0.1; ++k) {
    ASSERT_TRUE(s2.step(nullptr)) << s2.why();
    EXPECT_FALSE(watch.observe(true)) << "session 1's stops counted in session 2 at rig time " << b.rig->time();
    EXPECT_LT(watch.allStoppedS(), 0.0);
    if (drivesIn(io::Cia402State::kOperationEnabled)) ++enabled_periods;
  }
  EXPECT_GE(b.rig->time(), first_stop_s + 0.1);
  EXPECT_GT(enabled_periods, 100) << "session 2's drives must be enabled past session 1's stop time";
  EXPECT_EQ(watch.session(), 2);
  // Session 2 stops: now all its drives did.
  second.quickStop();
  stopped = false;
  for (int k = 0; k < 100 && !stopped; ++k) {
    s2.step(nullptr);
    stopped = watch.observe(true);
  }
  ASSERT_TRUE(stopped);
  EXPECT_TRUE(none());
  EXPECT_NEAR(watch.allStoppedS(), b.rig->time(), 1e-12);
  EXPECT_GT(watch.allStoppedS(), first_stop_s);
  EXPECT_NE(watch.json().find("\"session\": 2,"), std::string::npos);
}

// dockhil-vrig's case change replaces the rig by a fresh one (sessionRestarts() 0 again):
// attach() starts a new session, so the old rig's stops never count against the new rig's
// drives. Reference: the old rig's own stop, then a fresh rig whose drives were never enabled.
TEST(DriveWatch, AttachingAReplacementRigStartsANewSession) {
  Bench b;
  app::DriveWatch watch(b.cfg, *b.kin, b.rig_ports);
  watch.attach(*b.rig);
  b.link->configure();
  testing::RigStepper s1{*b.link, b.cfg.period_s};
  b.link->activate(s1.t);
  const auto enabled = [&] {
    for (int i = 0; i < model::kNumLegs; ++i)
      if (b.rig->drive(i).state() != io::Cia402State::kOperationEnabled) return false;
    return true;
  };
  for (int k = 0; k < 5000 && !enabled(); ++k) {
    ASSERT_TRUE(s1.step(nullptr)) << s1.why();
    watch.observe(true);
  }
  ASSERT_TRUE(enabled());
  b.link->shutdown();
  bool stopped = false;
  for (int k = 0; k < 100 && !stopped; ++k) {
    s1.step(nullptr);
    stopped = watch.observe(true);
  }
  ASSERT_TRUE(stopped);
  ASSERT_GE(watch.allStoppedS(), 0.0);
  EXPECT_EQ(watch.session(), 1);
  // The next master's boot-up restarts the old rig (as in dockhil-vrig before the case request),
  // then the case change mounts a fresh rig on the same ports.
  ASSERT_TRUE(b.exec_ports[0]->send(io::encodeHeartbeat(b.cfg.can.master.master_node_id, io::NmtState::kBootUp)));
  b.rig->poll();
  ASSERT_EQ(b.rig->sessionRestarts(), 1);
  auto fresh = std::make_unique<vrig::VirtualRig>(b.cfg, *b.kin, b.rig_ports, config::scenarioStartPose(b.cfg, *b.kin));
  fresh->powerOn();
  watch.attach(*fresh);
  b.rig.reset();
  EXPECT_EQ(fresh->sessionRestarts(), 0);
  EXPECT_LT(watch.allStoppedS(), 0.0) << "the old rig's stop time";
  EXPECT_FALSE(watch.observe(true)) << "the old rig's stops counted for the new rig";
  EXPECT_FALSE(watch.anyEnabled());
  EXPECT_EQ(watch.session(), 2);
  EXPECT_NE(watch.json().find("\"session\": 2,"), std::string::npos);
}

// On fd_frames buses the master's heartbeats are CAN FD frames (CiA 1301): the spy sees them.
// Reference: a third node on each bus counting the master's heartbeat frames (all FD here).
TEST(DriveWatch, HeartbeatSpySeesTheMastersFdHeartbeats) {
  Bench b(testing::fdBuses());
  app::DriveWatch watch(b.cfg, *b.kin, b.rig_ports);
  std::vector<io::CanPort*> third;
  for (auto& bus : b.buses) third.push_back(&bus->addPort("third"));
  // The rig reads through the spies.
  b.rig = std::make_unique<vrig::VirtualRig>(b.cfg, *b.kin, watch.ports(), config::scenarioStartPose(b.cfg, *b.kin));
  b.rig->powerOn();
  b.waiter.rig = b.rig.get();
  watch.attach(*b.rig);
  ASSERT_GT(b.cfg.can.master.master_heartbeat_ms, 0);
  b.link->configure();
  testing::RigStepper s{*b.link, b.cfg.period_s};
  b.link->activate(s.t);
  for (int k = 0; k < 1000; ++k) ASSERT_TRUE(s.step(nullptr)) << s.why();
  b.rig->poll();
  const std::uint32_t hb = io::kCobHeartbeatBase + b.cfg.can.master.master_node_id;
  for (std::size_t i = 0; i < third.size(); ++i) {
    std::uint64_t all = 0, sent = 0, fd = 0;  // every frame of the id (the boot-up too); the Operational ones
    io::CanFrame f;
    while (third[i]->receive(f)) {
      if (f.error || f.extended || f.id != hb) continue;
      ++all;
      if (f.len == 1 && f.data[0] == 0x05) {
        ++sent;
        if (f.fd) ++fd;
      }
    }
    const auto* spy = dynamic_cast<const app::HeartbeatSpyPort*>(watch.ports()[i]);
    ASSERT_NE(spy, nullptr);
    EXPECT_GT(sent, 0u) << "bus " << i;
    EXPECT_EQ(fd, sent) << "bus " << i << ": the heartbeats are FD on an fd_frames bus";
    EXPECT_EQ(spy->heartbeats(), all) << "bus " << i;
    EXPECT_GE(spy->lastHeartbeatS(), 0.0) << "bus " << i;
  }
}

}  // namespace
}  // namespace dockhil
