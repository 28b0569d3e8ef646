// libFuzzer harness: the generated decoders of the telemetry types (state_t, spacecraft_state_t,
// wrench_t, platform_t, loop_stats_t, event_t) on raw bytes, as a C++ LCM subscriber (a log
// reader, a test, an lcm-spy-like tool) would run them: decode inside try/catch(std::exception).
//
// Input: the message bytes (LCM fingerprint first); every type's decode() gets them. The
// fixed-size types must re-encode to exactly the bytes they consumed. state_t and event_t (strings,
// a variable array) are decoded only after the length check of lcm_guard.h, which a C++
// subscriber needs (findings F1, F2 in docs/fuzzing.md); the harness checks that it suffices.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <span>
#include <vector>

#include "dockhil_lcm/event_t.hpp"
#include "dockhil_lcm/loop_stats_t.hpp"
#include "dockhil_lcm/platform_t.hpp"
#include "dockhil_lcm/spacecraft_state_t.hpp"
#include "dockhil_lcm/state_t.hpp"
#include "dockhil_lcm/wrench_t.hpp"
#include "fuzz_support.h"
#include "lcm_guard.h"

namespace {

/// Decodes; for a fixed-size type (no strings, no variable arrays) also checks the round trip.
template <class Msg>
void decodeOne(const std::uint8_t* data, int size, bool fixed_size, const dockhil::fuzz::LcmLayout* guard = nullptr) {
  if (guard != nullptr &&
      !dockhil::fuzz::lcmLengthsSane(std::span<const std::uint8_t>(data, static_cast<std::size_t>(size)), *guard))
    return;
  Msg msg;
  int used = -1;
  try {
    used = msg.decode(data, 0, size);
  } catch (const std::exception&) {
    return;
  }
  if (used < 0) return;
  DOCKHIL_FUZZ_CHECK(used <= size);
  // Strings are not re-encoded: LCM's encoder writes them up to the first NUL, which the
  // decoder does not forbid inside a string, so the bytes need not come back.
  if (!fixed_size) return;
  const int len = msg.getEncodedSize();
  DOCKHIL_FUZZ_CHECK(len == used);
  std::vector<std::uint8_t> again(static_cast<std::size_t>(len));
  DOCKHIL_FUZZ_CHECK(msg.encode(again.data(), 0, len) == len);
  DOCKHIL_FUZZ_CHECK(std::memcmp(again.data(), data, static_cast<std::size_t>(len)) == 0);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  if (!dockhil::fuzz::typeLayoutCurrent<dockhil_lcm::state_t>(dockhil::fuzz::kStateLayout) ||
      !dockhil::fuzz::typeLayoutCurrent<dockhil_lcm::event_t>(dockhil::fuzz::kEventLayout)) {
    std::fprintf(stderr, "fuzz_lcm_telemetry: lcmtypes/state_t or event_t changed: update test/fuzz/lcm_guard.h\n");
    std::abort();
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > static_cast<std::size_t>(std::numeric_limits<int>::max())) return 0;
  const int n = static_cast<int>(size);
  decodeOne<dockhil_lcm::state_t>(data, n, false, &dockhil::fuzz::kStateLayout);
  decodeOne<dockhil_lcm::spacecraft_state_t>(data, n, true);
  decodeOne<dockhil_lcm::wrench_t>(data, n, true);
  decodeOne<dockhil_lcm::platform_t>(data, n, true);
  decodeOne<dockhil_lcm::loop_stats_t>(data, n, true);
  decodeOne<dockhil_lcm::event_t>(data, n, false, &dockhil::fuzz::kEventLayout);
  return 0;
}
