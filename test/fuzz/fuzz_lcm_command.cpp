// libFuzzer harness: a DOCKHIL_COMMAND message as raw bytes, through what the daemon does with it:
// decode (daemon_command_decode.h: today's LCM decoder behind a per-message try/catch and the
// length check of lcm_guard.h; to be pointed at the safe decoder of branch h8-cmd), then the
// verifier, as CommandListener::handle does (src/app/daemon_support.cpp).
//
// Input: the message bytes as they arrive on the channel (LCM fingerprint first). The verifier's
// key is the test key of test/fuzz/corpus (bytes 0x00..0x1F), so that the seeds signed with it
// reach the accepted path. Must not crash, abort or leak for any bytes.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "daemon_command_decode.h"
#include "dockhil/exec/command_auth.h"
#include "fuzz_support.h"

namespace {

dockhil::exec::CommandKey testKey() {
  std::vector<std::uint8_t> k(32);
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<std::uint8_t>(i);
  return dockhil::exec::CommandKey(k);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  if (!dockhil::fuzz::typeLayoutCurrent<dockhil_lcm::command_t>(dockhil::fuzz::kCommandLayout)) {
    std::fprintf(stderr, "fuzz_lcm_command: lcmtypes/command_t.lcm changed: update test/fuzz/lcm_guard.h\n");
    std::abort();
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto msg = dockhil::fuzz::decodeCommandAsDaemon(data, size);
  if (!msg) return 0;
  // One verifier per message as a freshly started daemon has it; the counter rule and the
  // age check (off by default in the daemon) are the verifier harness's business.
  dockhil::exec::CommandVerifier verifier(testKey());
  const auto v = verifier.verify(msg->command, msg->sender, msg->counter, msg->utime,
                                 std::span<const std::int8_t, 32>(msg->hmac, 32), msg->utime);
  DOCKHIL_FUZZ_CHECK(!v.detail.empty());
  if (v.accepted()) DOCKHIL_FUZZ_CHECK(dockhil::exec::parseCommandKind(msg->command).has_value());
  return 0;
}
