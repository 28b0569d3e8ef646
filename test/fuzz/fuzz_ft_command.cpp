// libFuzzer harness: the F/T command decoder (io::decodeFtCommand), which the virtual rig's
// emulated sensor applies to every frame it receives.
//
// Input: a config byte, then frames until the input ends, each preceded by a selector byte:
//   sel % 4 == 0, 1: a frame on the command id (readFrameOnId)
//   sel % 4 == 2:    any frame as the socket delivers it (readSocketFrame)
//   sel % 4 == 3:    an encoded command (command byte, rate u16) that must decode to itself
// Checked: kNone exactly for frames not addressed to the sensor's command id, and
// makeFtCommandFrame -> decodeFtCommand is the identity for the three commands.
#include <cstddef>
#include <cstdint>

#include "dockhil/io/ft_sensor.h"
#include "fuzz_support.h"

namespace {

using dockhil::fuzz::ByteReader;
using dockhil::io::CanFrame;
using dockhil::io::FtCommand;
using dockhil::io::FtProtocolConfig;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ByteReader in(data, size);
  FtProtocolConfig cfg;
  if (in.u8() & 1) {
    cfg.command_id = 0x7FF;
    cfg.data_base_id = 0x100;
  }
  while (!in.empty()) {
    const std::uint8_t sel = in.u8();
    if (sel % 4 == 3) {
      const std::uint8_t command = in.u8();
      const std::uint16_t rate = in.u16();
      const CanFrame f = dockhil::io::makeFtCommandFrame(cfg, command, rate);
      const FtCommand c = dockhil::io::decodeFtCommand(f, cfg);
      switch (command) {
        case dockhil::io::kFtCmdStart: DOCKHIL_FUZZ_CHECK(c.kind == FtCommand::Kind::kStart); break;
        case dockhil::io::kFtCmdStop: DOCKHIL_FUZZ_CHECK(c.kind == FtCommand::Kind::kStop); break;
        case dockhil::io::kFtCmdSetRate:
          DOCKHIL_FUZZ_CHECK(c.kind == FtCommand::Kind::kSetRate && c.rate_hz == rate);
          break;
        default: DOCKHIL_FUZZ_CHECK(c.kind == FtCommand::Kind::kUnknown); break;
      }
      continue;
    }
    const CanFrame f =
        sel % 4 == 2 ? dockhil::fuzz::readSocketFrame(in) : dockhil::fuzz::readFrameOnId(in, cfg.command_id);
    const FtCommand c = dockhil::io::decodeFtCommand(f, cfg);
    const bool addressed = !f.error && !f.extended && f.id == cfg.command_id;
    DOCKHIL_FUZZ_CHECK((c.kind == FtCommand::Kind::kNone) == !addressed);
    if (c.kind != FtCommand::Kind::kSetRate) DOCKHIL_FUZZ_CHECK(c.rate_hz == 0);
  }
  return 0;
}
