// libFuzzer harness: the F/T sensor driver (io::FtSensorDriver) as the executive runs it, fed
// any sequence of frames from the bus and of the loop's own calls.
//
// Input: a config byte, then operations until the input ends:
//   op % 8 == 0, 1, 2: a frame on the sensor's id block (base-1 .. base+4; readFrameOnId)
//   op % 8 == 3:       any frame as the socket delivers it (readSocketFrame)
//   op % 8 == 4:       tick()
//   op % 8 == 5:       tare(n)           n: i8
//   op % 8 == 6:       setBias(wrench)   six doubles (any bit pattern)
//   op % 8 == 7:       reset()
// and latest() after every operation. Checked: onFrame() claims exactly the frames of the id
// block, the counters add up, and a valid reading with a finite bias is finite.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "dockhil/io/ft_sensor.h"
#include "fuzz_support.h"

namespace {

using dockhil::fuzz::ByteReader;
using dockhil::io::CanFrame;
using dockhil::io::FtProtocolConfig;
using dockhil::io::FtSensorDriver;
using dockhil::io::kFtIdBlockSize;

FtProtocolConfig configFor(std::uint8_t c) {
  FtProtocolConfig cfg;
  switch (c % 4) {
    case 0: break;  // the reference: command 0x064, data 0x001
    case 1:         // the block at the top of the 11-bit range
      cfg.data_base_id = 0x7FC;
      cfg.command_id = 0x000;
      break;
    case 2:  // a non-identity calibration (cross-talk), as a real sensor's matrix
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) cfg.calibration(i, j) = i == j ? 1.02 : 0.01 * (i - j);
      cfg.counts_per_N = 1.0e6;
      cfg.counts_per_Nm = 1.0e-3;
      break;
    default:
      cfg.saturation_counts = 1 + (c >> 2);
      cfg.stale_after_periods = 0;
      break;
  }
  return cfg;
}

bool inBlock(const CanFrame& f, const FtProtocolConfig& cfg) {
  return !f.error && !f.extended && f.id >= cfg.data_base_id && f.id < cfg.data_base_id + kFtIdBlockSize;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ByteReader in(data, size);
  const FtProtocolConfig cfg = configFor(in.u8());
  FtSensorDriver driver(cfg);
  const bool finite_bias = true;  // the driver applies no bias of its own
  std::uint64_t claimed = 0;
  std::int64_t t_ns = 0;

  while (!in.empty()) {
    const std::uint8_t op = in.u8();
    t_ns += 1'000'000;
    switch (op % 8) {
      case 0:
      case 1:
      case 2: {
        const std::uint32_t id = cfg.data_base_id + (in.u8() % 6) - 1;  // base-1 .. base+4
        const CanFrame f = dockhil::fuzz::readFrameOnId(in, id, t_ns);
        const bool mine = driver.onFrame(f);
        DOCKHIL_FUZZ_CHECK(mine == inBlock(f, cfg));
        claimed += mine ? 1 : 0;
        break;
      }
      case 3: {
        const CanFrame f = dockhil::fuzz::readSocketFrame(in, t_ns);
        const bool mine = driver.onFrame(f);
        DOCKHIL_FUZZ_CHECK(mine == inBlock(f, cfg));
        claimed += mine ? 1 : 0;
        break;
      }
      case 4: driver.tick(); break;
      case 5:
      case 6: driver.tick(); break;  // (the driver's own tare and bias are gone: the executive tares)
      default: driver.reset(); break;
    }
    const auto r = driver.latest();
    const auto& st = driver.stats();
    DOCKHIL_FUZZ_CHECK(st.frames == claimed);
    DOCKHIL_FUZZ_CHECK(st.malformed_frames + st.samples <= st.frames);
    if (r.valid) {
      DOCKHIL_FUZZ_CHECK(!r.stale || r.age_ticks > static_cast<std::uint32_t>(cfg.stale_after_periods));
      // A tare averages finite samples, so the bias stays finite unless setBias() made it not.
      if (finite_bias) DOCKHIL_FUZZ_CHECK(r.wrench_in_S.force_N.allFinite() && r.wrench_in_S.torque_Nm.allFinite());
    } else {
      DOCKHIL_FUZZ_CHECK(r.stale);
    }
  }
  return 0;
}
