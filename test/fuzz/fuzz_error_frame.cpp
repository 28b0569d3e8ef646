// libFuzzer harness: the SocketCAN error-frame decoder (io::decodeErrorFrame), which the CAN rig
// applies to every error frame of every bus.
//
// Input: frames until the input ends, each a selector byte then either any frame as the socket
// delivers it (even selector) or an error frame: class bits u32 (CAN_ERR_*), len, data (odd).
// Checked: kNone exactly for non-error frames, every kind has a name.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "dockhil/io/can_port.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  dockhil::fuzz::ByteReader in(data, size);
  while (!in.empty()) {
    const std::uint8_t sel = in.u8();
    dockhil::io::CanFrame f;
    if (sel % 2 == 0) {
      f = dockhil::fuzz::readSocketFrame(in);
    } else {
      const std::uint32_t cls = in.u32();
      f = dockhil::fuzz::readFrameOnId(in, 0);  // flags and data from the input ...
      f.error = true;                           // ... then as the socket marks an error frame
      f.extended = f.rtr = f.fd = f.brs = false;
      f.id = cls & dockhil::fuzz::kCanErrMask;
      if (f.len > 8) f.len = 8;
      std::fill(f.data.begin() + f.len, f.data.end(), std::uint8_t{0});
    }
    const dockhil::io::CanErrorKind kind = dockhil::io::decodeErrorFrame(f);
    DOCKHIL_FUZZ_CHECK((kind == dockhil::io::CanErrorKind::kNone) == !f.error);
    const char* name = dockhil::io::toString(kind);
    DOCKHIL_FUZZ_CHECK(name != nullptr && std::strlen(name) > 0);
  }
  return 0;
}
