// libFuzzer harness: the CANopen codecs of include/dockhil/io/canopen.h (every decode function,
// the value helpers and the leg-length scaling), on frames as the socket delivers them.
//
// Input: records until the input ends, each a selector byte and its payload:
//   sel % 6 == 0:    any frame as the socket delivers it (readSocketFrame)
//   sel % 6 == 1, 2: a frame on a CANopen COB-ID: function byte (% 8: NMT, SYNC, EMCY, TPDO1,
//                    RPDO1, SDO response, SDO request, heartbeat), node byte (not for NMT and
//                    SYNC), then readFrameOnId
//   sel % 6 == 3:    statusword u16, controlword u16, SDO value u32 and size u8, EMCY code u16,
//                    SDO abort code u32, object index u16 (the describe/decode helpers)
//   sel % 6 == 4:    a period (f64) for interpolationPeriodFor
//   sel % 6 == 5:    a scaling (counts_per_m, offset_m: f64, sign: i8) and a length (f64)
// Checked: the decoders' id ranges are disjoint, every decoded message re-encodes to the frame
// (or, where the frame has don't-care bits, encodes to a frame that decodes to the same message),
// and the helpers keep their documented contracts.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "dockhil/io/canopen.h"
#include "fuzz_support.h"

namespace {

using namespace dockhil::io;
using dockhil::fuzz::ByteReader;

bool sameFrame(const CanFrame& a, const CanFrame& b) {
  return a.id == b.id && a.len == b.len && a.extended == b.extended && a.rtr == b.rtr && a.fd == b.fd &&
         a.error == b.error && std::memcmp(a.data.data(), b.data.data(), a.len) == 0;
}

bool plain(const CanFrame& f) { return !f.extended && !f.rtr && !f.fd && !f.error; }

bool sameSdo(const SdoMessage& a, const SdoMessage& b) {
  return a.kind == b.kind && a.index == b.index && a.subindex == b.subindex && a.size == b.size && a.value == b.value;
}

void checkSdo(const CanFrame& f, std::uint8_t node, const SdoMessage& m, bool request) {
  const std::uint32_t base = request ? kCobSdoRequestBase : kCobSdoResponseBase;
  DOCKHIL_FUZZ_CHECK(plain(f) && f.len == 8 && isValidNodeId(node) && f.id == base + node);
  DOCKHIL_FUZZ_CHECK(m.size <= 4);
  if (m.size > 0 && m.size < 4) DOCKHIL_FUZZ_CHECK(m.value < (1U << (8U * m.size)));
  (void)describeSdoAbort(m.value);
  (void)objectName(m.index);
  (void)sdoSigned(m.value, m.size);
  // Encode what was decoded and decode it again: the same message (the frame itself may differ in
  // don't-care bits, e.g. the unused data bytes of an upload request).
  CanFrame again;
  bool have = true;
  if (request) {
    switch (m.kind) {
      case SdoKind::kDownloadRequest:
        if (m.size == 0) have = false;  // size not indicated: our encoder always indicates it
        else again = encodeSdoDownloadRequest(node, m.index, m.subindex, m.value, m.size);
        break;
      case SdoKind::kUploadRequest: again = encodeSdoUploadRequest(node, m.index, m.subindex); break;
      case SdoKind::kAbort: again = encodeSdoAbort(node, m.index, m.subindex, m.value, false); break;
      default: have = false; break;
    }
  } else {
    switch (m.kind) {
      case SdoKind::kDownloadResponse: again = encodeSdoDownloadResponse(node, m.index, m.subindex); break;
      case SdoKind::kUploadResponse:
        if (m.size == 0) have = false;
        else again = encodeSdoUploadResponse(node, m.index, m.subindex, m.value, m.size);
        break;
      case SdoKind::kAbort: again = encodeSdoAbort(node, m.index, m.subindex, m.value, true); break;
      default: have = false; break;
    }
  }
  if (!have) return;
  std::uint8_t node2 = 0;
  SdoMessage m2;
  const bool ok = request ? decodeSdoRequest(again, node2, m2) : decodeSdoResponse(again, node2, m2);
  DOCKHIL_FUZZ_CHECK(ok && node2 == node && sameSdo(m, m2));
}

void decodeAll(const CanFrame& f) {
  int accepted = 0;
  {
    NmtMessage m;
    if (decodeNmt(f, m)) {
      ++accepted;
      DOCKHIL_FUZZ_CHECK(sameFrame(f, encodeNmt(m.command, m.node)));
      (void)toString(m.command);
    }
  }
  {
    std::uint8_t counter = 0xAA;
    if (decodeSync(f, counter)) {
      ++accepted;
      DOCKHIL_FUZZ_CHECK(plain(f) && f.id == kCobSync && f.len <= 1);
      if (counter != 0) DOCKHIL_FUZZ_CHECK(sameFrame(f, encodeSync(counter)));
    }
  }
  {
    std::uint8_t node = 0;
    NmtState state = NmtState::kBootUp;
    if (decodeHeartbeat(f, node, state)) {
      ++accepted;
      const CanFrame again = encodeHeartbeat(node, state);
      DOCKHIL_FUZZ_CHECK(plain(f) && isValidNodeId(node) && again.id == f.id && again.len == f.len &&
                         again.data[0] == (f.data[0] & 0x7F));
      (void)toString(state);
    }
  }
  {
    EmcyMessage e;
    if (decodeEmcy(f, e)) {
      ++accepted;
      DOCKHIL_FUZZ_CHECK(isValidNodeId(e.node) && sameFrame(f, encodeEmcy(e)));
      (void)describeEmcy(e.error_code);
      (void)errorRegisterFor(e.error_code);
    }
  }
  {
    std::uint8_t node = 0;
    SdoMessage m;
    if (decodeSdoRequest(f, node, m)) {
      ++accepted;
      checkSdo(f, node, m, true);
    }
  }
  {
    std::uint8_t node = 0;
    SdoMessage m;
    if (decodeSdoResponse(f, node, m)) {
      ++accepted;
      checkSdo(f, node, m, false);
    }
  }
  {
    std::uint8_t node = 0;
    Rpdo1 p;
    if (decodeRpdo1(f, node, p)) {
      ++accepted;
      const CanFrame again = encodeRpdo1(node, p);
      DOCKHIL_FUZZ_CHECK(plain(f) && f.len >= 6 && again.id == f.id &&
                         std::memcmp(again.data.data(), f.data.data(), 6) == 0);
      (void)decodeControlword(p.controlword);
    }
  }
  {
    std::uint8_t node = 0;
    Tpdo1 p;
    if (decodeTpdo1(f, node, p)) {
      ++accepted;
      const CanFrame again = encodeTpdo1(node, p);
      DOCKHIL_FUZZ_CHECK(plain(f) && f.len >= 6 && again.id == f.id &&
                         std::memcmp(again.data.data(), f.data.data(), 6) == 0);
      (void)toString(decodeStatusword(p.statusword));
    }
  }
  DOCKHIL_FUZZ_CHECK(accepted <= 1);  // the COB-ID ranges do not overlap
}

constexpr std::uint32_t kFunctions[] = {kCobNmt,           kCobSync,           kCobEmcyBase,     kCobTpdo1Base,
                                        kCobRpdo1Base,     kCobSdoResponseBase, kCobSdoRequestBase, kCobHeartbeatBase};

void helpers(ByteReader& in) {
  const std::uint16_t sw = in.u16();
  const Cia402State s = decodeStatusword(sw);
  (void)toString(s);
  const std::uint16_t cw = in.u16();
  const Cia402Command c = decodeControlword(cw);
  if (cw & kCwFaultReset) DOCKHIL_FUZZ_CHECK(c == Cia402Command::kFaultReset);
  const std::uint32_t value = in.u32();
  const std::uint8_t size = in.u8();
  const std::int32_t v = sdoSigned(value, size);
  if (size == 1) DOCKHIL_FUZZ_CHECK(v >= -128 && v <= 127);
  if (size == 2) DOCKHIL_FUZZ_CHECK(v >= -32768 && v <= 32767);
  if (size == 3) DOCKHIL_FUZZ_CHECK(v >= -8388608 && v <= 8388607);
  const std::uint16_t code = in.u16();
  DOCKHIL_FUZZ_CHECK(describeEmcy(code) != nullptr);
  DOCKHIL_FUZZ_CHECK(((errorRegisterFor(code) & 0x01) != 0) == (code != kEmcyErrorReset));
  DOCKHIL_FUZZ_CHECK(describeSdoAbort(in.u32()) != nullptr);
  DOCKHIL_FUZZ_CHECK(objectName(in.u16()) != nullptr);
}

void interpolation(ByteReader& in) {
  const double period = in.f64();
  std::uint8_t value = 0;
  std::int8_t index = 0;
  if (interpolationPeriodFor(period, value, index)) {
    DOCKHIL_FUZZ_CHECK(value >= 1 && index >= -6 && index <= 0);
    const double back = value * std::pow(10.0, index);
    DOCKHIL_FUZZ_CHECK(std::fabs(back - period) <= 1e-9 * period);
  }
}

void scaling(ByteReader& in) {
  LegScaling sc;
  sc.counts_per_m = in.f64();
  sc.offset_m = in.f64();
  sc.sign = static_cast<std::int8_t>(in.u8());
  const double length = in.f64();
  try {
    validateScaling(sc);
  } catch (const ScalingError&) {
    return;  // documented: an invalid scaling is refused
  }
  std::int32_t counts = 0;
  const bool ok = tryLengthToCounts(sc, length, counts);
  bool threw = false;
  try {
    DOCKHIL_FUZZ_CHECK(lengthToCounts(sc, length) == counts || !ok);
  } catch (const ScalingError&) {
    threw = true;
  }
  DOCKHIL_FUZZ_CHECK(threw == !ok);
  if (ok) {
    const double back = countsToLength(sc, counts);
    const double tol = 0.5 / sc.counts_per_m + 1e-9 * (std::fabs(length) + std::fabs(sc.offset_m)) + 1e-12;
    DOCKHIL_FUZZ_CHECK(std::isfinite(back) && std::fabs(back - length) <= tol);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ByteReader in(data, size);
  while (!in.empty()) {
    const std::uint8_t sel = in.u8();
    switch (sel % 6) {
      case 0: decodeAll(dockhil::fuzz::readSocketFrame(in)); break;
      case 1:
      case 2: {
        const std::uint8_t which = in.u8() % 8;
        const std::uint32_t function = kFunctions[which];
        const std::uint32_t node = which < 2 ? 0 : in.u8();  // NMT and SYNC carry no node id
        decodeAll(dockhil::fuzz::readFrameOnId(in, function + node));
        break;
      }
      case 3: helpers(in); break;
      case 4: interpolation(in); break;
      default: scaling(in); break;
    }
  }
  return 0;
}
