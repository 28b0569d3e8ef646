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
#include "dockhil/exec/command_wire.h"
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
  // What dockhild does with the bytes of a message on the command channel: the bounds-checked
  // wire decoder (exec/command_wire.h), then the verifier of a freshly started daemon.
  dockhil::exec::CommandMessage msg;
  const dockhil::exec::CommandDecodeStatus st = dockhil::exec::decodeCommand(data, size, msg);
  // The daemon's decoder and the generated one (behind the length guard) agree on what decodes.
  const auto generated = dockhil::fuzz::decodeCommandAsDaemon(data, size);
  if (st.ok()) DOCKHIL_FUZZ_CHECK(generated.has_value());
  if (!st.ok()) return 0;
  DOCKHIL_FUZZ_CHECK(msg.command() == generated->command && msg.sender() == generated->sender);
  DOCKHIL_FUZZ_CHECK(msg.counter == generated->counter && msg.utime == generated->utime);
  dockhil::exec::CommandVerifierOptions options;
  options.scope = {"fuzz-rig", "DOCKHIL_COMMAND"};
  dockhil::exec::CommandVerifier verifier(testKey(), options);
  const auto v = verifier.verify(msg, 0, 0);
  DOCKHIL_FUZZ_CHECK(!v.detail.empty());
  if (v.accepted()) DOCKHIL_FUZZ_CHECK(dockhil::exec::parseCommandKind(msg.command()).has_value());
  return 0;
}
