// libFuzzer harness: the CiA 402 master (io::Cia402Master) after start(), fed any frames from
// the drives' buses while time advances, between calls the executive makes.
//
// Input: a config byte (bit 0: SYNC counter, 1: no quick stop on fault, 2: following-error
// window, 3: no TPDO timeout, 4-5: drives on 1, 2, 3 or 6 ports, 6: no master heartbeat, 7: SYNC
// every cycle), then operations until the input ends (drive k = byte % 6, node = drive's id):
//   op % 12 ==  0: any frame as the socket delivers it
//   op % 12 ==  1: a frame on a COB-ID of drive k (function byte, then readFrameOnId)
//   op % 12 ==  2: boot-up of drive k
//   op % 12 ==  3: heartbeat of drive k, state byte from the input
//   op % 12 ==  4: SDO answer of drive k to the master's last request (byte: 0-127 the right
//                  answer, else an abort or a wrong-kind response; value u32)
//   op % 12 ==  5: TPDO1 of drive k (statusword u16, position i32)
//   op % 12 ==  6: EMCY of drive k (code u16, register u8)
//   op % 12 ==  7: step(now + dt)   (byte: < 0x80 dt = byte * 0.1 ms; else (byte & 0x7F) * 20 ms,
//                  0xFF: a step back in time)
//   op % 12 ==  8: writeTargets (selector byte: near the held position, or six doubles)
//   op % 12 ==  9: quickStop / disable / abort / faultReset / start (byte % 5)
//   op % 12 == 10: the ports' transmit queues full / not full
//   op % 12 == 11: one cooperative round: every drive answers as a CiA 402 drive would (boot-up
//                  after a reset, the right SDO answer, TPDO1 following the controlword, a
//                  heartbeat), then step(now + 1 ms): the fuzzer's path to Operational.
// Checked after every operation: a latched fault and the faulted phase go together, describe()
// formats any fault, the SYNC count never goes back, the lengths are finite or NaN.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "dockhil/io/can_port.h"
#include "dockhil/io/canopen.h"
#include "dockhil/io/cia402_master.h"
#include "fuzz_support.h"

namespace {

using namespace dockhil::io;
using dockhil::fuzz::ByteReader;
using dockhil::model::kNumLegs;

constexpr std::uint8_t kFirstNode = 0x11;
constexpr double kCountsPerM = 1.0e7;

/// What the master sent to one node, as a drive would remember it.
struct NodeView {
  bool reset_pending = false;  ///< NMT reset communication/node not answered with a boot-up yet
  bool started = false;        ///< NMT start seen
  bool sdo_pending = false;
  CanFrame sdo_request;
  std::uint16_t controlword = 0;
  std::int32_t target = 0;
  std::uint16_t statusword = 0x0240;  ///< switch on disabled
  std::int32_t position = 5'000'000;  ///< 0.5 m
};

/// A port that keeps nothing but what the cooperative drives need to answer.
class FuzzPort final : public CanPort {
 public:
  explicit FuzzPort(std::array<NodeView, 128>& nodes) : nodes_(nodes) {}
  bool receive(CanFrame& /*out*/) override { return false; }
  bool send(const CanFrame& f) override {
    if (full) {
      ++stats_.tx_dropped;
      return false;
    }
    ++stats_.tx_frames;
    NmtMessage nmt;
    if (decodeNmt(f, nmt)) {
      for (std::uint8_t n = 1; n < 128; ++n) {
        if (nmt.node != 0 && nmt.node != n) continue;
        auto& v = nodes_[n];
        if (nmt.command == NmtCommand::kResetCommunication || nmt.command == NmtCommand::kResetNode) {
          v.reset_pending = true;
          v.started = false;
          v.sdo_pending = false;
        } else if (nmt.command == NmtCommand::kStart) {
          v.started = true;
        } else {
          v.started = false;
        }
      }
      return true;
    }
    std::uint8_t node = 0;
    SdoMessage sdo;
    if (decodeSdoRequest(f, node, sdo)) {
      nodes_[node].sdo_pending = sdo.kind != SdoKind::kAbort;
      nodes_[node].sdo_request = f;
      return true;
    }
    Rpdo1 pdo;
    if (decodeRpdo1(f, node, pdo)) {
      nodes_[node].controlword = pdo.controlword;
      nodes_[node].target = pdo.target_position;
    }
    return true;
  }
  [[nodiscard]] const CanStats& stats() const override { return stats_; }
  [[nodiscard]] std::string_view name() const override { return "fuzz"; }

  bool full = false;

 private:
  std::array<NodeView, 128>& nodes_;
  CanStats stats_;
};

MasterConfig configFor(std::uint8_t c) {
  MasterConfig cfg;
  int ports = 1;
  switch ((c >> 4) & 3) {
    case 0: ports = 1; break;
    case 1: ports = 2; break;
    case 2: ports = 3; break;
    default: ports = 6; break;
  }
  for (int i = 0; i < kNumLegs; ++i) {
    auto& d = cfg.drives[static_cast<std::size_t>(i)];
    d.node_id = static_cast<std::uint8_t>(kFirstNode + i);
    d.port = i % ports;
    d.scaling.counts_per_m = kCountsPerM;
    d.scaling.sign = i % 2 == 0 ? 1 : -1;
    d.scaling.offset_m = i % 2 == 0 ? 0.0 : 1.0;
  }
  cfg.cycle_s = 0.001;
  cfg.sync_counter_overflow = (c & 0x01) ? 16 : 0;
  cfg.quick_stop_on_fault = (c & 0x02) == 0;
  cfg.following_error_window_m = (c & 0x04) ? 0.002 : 0.0;
  cfg.following_error_timeout_ms = (c & 0x04) ? 10 : 0;
  cfg.tpdo_timeout_s = (c & 0x08) ? 0.0 : 0.01;
  if (c & 0x40) {
    cfg.master_heartbeat_ms = 0;
    cfg.drive_consumer_ms = 0;
  }
  cfg.sync_every_cycle = (c & 0x80) != 0;
  cfg.bootup_timeout_s = 2.0;
  cfg.sdo_timeout_s = 0.2;
  cfg.start_timeout_s = 0.2;
  cfg.state_timeout_s = 0.2;
  return cfg;
}

/// The right answer of a CiA 402 drive to an SDO request (the master's configuration sequence).
CanFrame rightAnswer(std::uint8_t node, const NodeView& v, std::uint32_t fuzz_value, bool use_fuzz_value) {
  SdoMessage m;
  std::uint8_t n = 0;
  (void)decodeSdoRequest(v.sdo_request, n, m);
  if (m.kind == SdoKind::kDownloadRequest) return encodeSdoDownloadResponse(node, m.index, m.subindex);
  std::uint32_t value = fuzz_value;
  std::uint8_t size = 4;
  if (!use_fuzz_value) {
    switch (m.index) {
      case 0x1000: value = 0x00020192; break;  // CiA 402 servo drive
      case 0x6061: value = 8; size = 1; break;  // CSP
      case 0x6041: value = v.statusword; size = 2; break;
      case 0x6064: value = static_cast<std::uint32_t>(v.position); break;
      default: value = 0; break;
    }
  }
  return encodeSdoUploadResponse(node, m.index, m.subindex, value, size);
}

/// The statusword a drive reaches for a controlword (CiA 402 device control, simplified: the
/// transitions the master asks for happen at once; a fault stays until the fault reset edge).
std::uint16_t follow(std::uint16_t statusword, std::uint16_t previous_cw, std::uint16_t cw) {
  const Cia402State s = decodeStatusword(statusword);
  if (s == Cia402State::kFault) {
    const bool edge = (cw & kCwFaultReset) && !(previous_cw & kCwFaultReset);
    return edge ? 0x0240 : statusword;
  }
  switch (decodeControlword(cw)) {
    case Cia402Command::kDisableVoltage: return 0x0240;
    case Cia402Command::kQuickStop: return s == Cia402State::kOperationEnabled ? 0x0217 : 0x0240;
    case Cia402Command::kShutdown: return 0x0221;
    case Cia402Command::kSwitchOn: return s == Cia402State::kSwitchOnDisabled ? statusword : 0x0233;
    case Cia402Command::kEnableOperation:
      return (s == Cia402State::kSwitchedOn || s == Cia402State::kOperationEnabled ||
              s == Cia402State::kQuickStopActive)
                 ? 0x1237
                 : (s == Cia402State::kReadyToSwitchOn ? 0x0233 : statusword);
    case Cia402Command::kFaultReset: return statusword;
  }
  return statusword;
}

constexpr std::uint32_t kFunctions[] = {kCobEmcyBase, kCobTpdo1Base, kCobRpdo1Base, kCobSdoResponseBase,
                                        kCobSdoRequestBase, kCobHeartbeatBase, 0x280, 0x480};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ByteReader in(data, size);
  std::array<NodeView, 128> nodes{};
  std::array<FuzzPort, kNumLegs> ports{FuzzPort(nodes), FuzzPort(nodes), FuzzPort(nodes),
                                       FuzzPort(nodes), FuzzPort(nodes), FuzzPort(nodes)};
  std::array<CanPort*, kNumLegs> port_ptrs{};
  for (int i = 0; i < kNumLegs; ++i) port_ptrs[static_cast<std::size_t>(i)] = &ports[static_cast<std::size_t>(i)];

  const MasterConfig cfg = configFor(in.u8());
  Cia402Master master(cfg, std::span<CanPort* const>(port_ptrs.data(), port_ptrs.size()));
  double now = 0.0;
  master.start(now);
  std::array<std::uint16_t, kNumLegs> seen_cw{};
  std::uint64_t syncs = 0;

  auto deliver = [&](const CanFrame& f) { master.onFrame(f); };
  auto nodeOf = [&](int drive) { return cfg.drives[static_cast<std::size_t>(drive)].node_id; };

  while (!in.empty()) {
    const std::uint8_t op = in.u8();
    switch (op % 12) {
      case 0: deliver(dockhil::fuzz::readSocketFrame(in)); break;
      case 1: {
        const std::uint32_t function = kFunctions[in.u8() % 8];
        const int drive = in.u8() % kNumLegs;
        deliver(dockhil::fuzz::readFrameOnId(in, function + nodeOf(drive)));
        break;
      }
      case 2: {
        const int drive = in.u8() % kNumLegs;
        nodes[nodeOf(drive)].reset_pending = false;
        deliver(encodeHeartbeat(nodeOf(drive), NmtState::kBootUp));
        break;
      }
      case 3: {
        const int drive = in.u8() % kNumLegs;
        CanFrame f = encodeHeartbeat(nodeOf(drive), NmtState::kOperational);
        f.data[0] = in.u8();
        deliver(f);
        break;
      }
      case 4: {
        const int drive = in.u8() % kNumLegs;
        const std::uint8_t how = in.u8();
        const std::uint32_t value = in.u32();
        auto& v = nodes[nodeOf(drive)];
        SdoMessage m;
        std::uint8_t n = 0;
        (void)decodeSdoRequest(v.sdo_request, n, m);
        CanFrame answer;
        if (how < 0x80) answer = rightAnswer(nodeOf(drive), v, value, (how & 0x40) != 0);
        else if (how < 0xC0) answer = encodeSdoAbort(nodeOf(drive), m.index, m.subindex, value, true);
        else if (how < 0xE0) answer = encodeSdoDownloadResponse(nodeOf(drive), m.index, m.subindex);
        else
          answer = encodeSdoUploadResponse(nodeOf(drive), m.index, m.subindex, value, static_cast<std::uint8_t>(how & 7));
        v.sdo_pending = false;
        deliver(answer);
        break;
      }
      case 5: {
        const int drive = in.u8() % kNumLegs;
        Tpdo1 pdo;
        pdo.statusword = in.u16();
        pdo.position_actual = static_cast<std::int32_t>(in.u32());
        deliver(encodeTpdo1(nodeOf(drive), pdo));
        break;
      }
      case 6: {
        const int drive = in.u8() % kNumLegs;
        EmcyMessage e;
        e.node = nodeOf(drive);
        e.error_code = in.u16();
        e.error_register = in.u8();
        deliver(encodeEmcy(e));
        break;
      }
      case 7: {
        const std::uint8_t b = in.u8();
        double dt = b < 0x80 ? b * 1e-4 : (b & 0x7F) * 0.02;
        if (b == 0xFF) dt = -0.5;
        now += dt;
        master.step(now);
        break;
      }
      case 8: {
        const std::uint8_t how = in.u8();
        dockhil::model::LegVector lengths;
        for (int i = 0; i < kNumLegs; ++i) {
          if (how & 1) {
            lengths[i] = in.f64();
          } else {
            const auto& d = cfg.drives[static_cast<std::size_t>(i)];
            lengths[i] = countsToLength(d.scaling, nodes[d.node_id].position) +
                         static_cast<std::int8_t>(in.u8()) * 1e-5;
          }
        }
        (void)master.writeTargets(lengths);
        break;
      }
      case 9:
        switch (in.u8() % 5) {
          case 0: master.quickStop(); break;
          case 1: master.disable(); break;
          case 2: master.abort(); break;
          case 3: master.faultReset(); break;
          default: master.start(now); break;
        }
        break;
      case 10: {
        const std::uint8_t mask = in.u8();
        for (int p = 0; p < kNumLegs; ++p) ports[static_cast<std::size_t>(p)].full = (mask >> p) & 1;
        break;
      }
      default: {
        for (int i = 0; i < kNumLegs; ++i) {
          const std::uint8_t node = nodeOf(i);
          auto& v = nodes[node];
          if (v.reset_pending) {
            v.reset_pending = false;
            v.statusword = 0x0240;
            deliver(encodeHeartbeat(node, NmtState::kBootUp));
            continue;
          }
          if (v.sdo_pending) {
            v.sdo_pending = false;
            deliver(rightAnswer(node, v, 0, false));
          }
          if (v.started) {
            v.statusword = follow(v.statusword, seen_cw[static_cast<std::size_t>(i)], v.controlword);
            seen_cw[static_cast<std::size_t>(i)] = v.controlword;
            if (decodeStatusword(v.statusword) == Cia402State::kOperationEnabled) v.position = v.target;
            deliver(encodeTpdo1(node, Tpdo1{v.statusword, v.position}));
          }
          deliver(encodeHeartbeat(node, v.started ? NmtState::kOperational : NmtState::kPreOperational));
        }
        now += cfg.cycle_s;
        master.step(now);
        if (master.operational()) {
          dockhil::model::LegVector hold;
          for (int i = 0; i < kNumLegs; ++i) {
            const auto& d = cfg.drives[static_cast<std::size_t>(i)];
            hold[i] = countsToLength(d.scaling, nodes[d.node_id].position);
          }
          (void)master.writeTargets(hold);
        }
        break;
      }
    }

    DOCKHIL_FUZZ_CHECK(master.faulted() == (master.phase() == MasterPhase::kFaulted));
    if (master.faulted()) {
      const MasterFault& f = master.fault();
      DOCKHIL_FUZZ_CHECK(f.drive >= -1 && f.drive < kNumLegs);
      DOCKHIL_FUZZ_CHECK(!f.describe().empty());
      (void)toString(f.kind);
    }
    (void)toString(master.phase());
    DOCKHIL_FUZZ_CHECK(master.syncCount() >= syncs);
    syncs = master.syncCount();
    const auto actual = master.actualLengths();
    const auto target = master.targetLengths();
    for (int i = 0; i < kNumLegs; ++i) {
      DOCKHIL_FUZZ_CHECK(std::isfinite(actual[i]) || std::isnan(actual[i]));
      DOCKHIL_FUZZ_CHECK(std::isfinite(target[i]));
      (void)master.tpdoAge(i);
    }
  }
  // For writing seeds: DOCKHIL_FUZZ_VERBOSE=1 fuzz_cia402_master SEED prints where the input ends.
  static const bool verbose = std::getenv("DOCKHIL_FUZZ_VERBOSE") != nullptr;
  if (verbose) {
    std::fprintf(stderr, "cia402_master: phase '%s' at t = %.4f s, %llu SYNC, fault: %s\n", toString(master.phase()),
                 master.time(), static_cast<unsigned long long>(master.syncCount()), master.fault().describe().c_str());
  }
  return 0;
}
