// libFuzzer harness: the operator command verifier (exec::CommandVerifier::verify) with arbitrary
// message fields, a sequence of messages against one verifier (the replay state carries over).
//
// Input: key length byte (32 + b % 64 key bytes follow), max-age selector byte, then messages
// until the input ends: flags byte (bit 0: sign the fields with the right key, bit 1: then flip
// one MAC bit, bit 2: pass the MAC as uint8_t instead of int8_t), command (length byte + bytes,
// up to 12), sender (up to 80), counter i64, utime i64, now i64, MAC (32 bytes, used unless
// signed).
// Checked against a model of the documented rules (command_auth.h): the verdict and its reason
// (first failing check: malformed, bad MAC, replay, stale), the counters, the replay floor, and a
// detail line that is printable ASCII (safe to log) whatever the fields were.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dockhil/exec/command_auth.h"
#include "fuzz_support.h"

namespace {

using dockhil::exec::CommandReject;

CommandReject expectedVerdict(const dockhil::exec::CommandKey& key, const std::string& command,
                              const std::string& sender, std::int64_t counter, std::int64_t utime,
                              const dockhil::exec::Digest& mac, std::int64_t now, std::int64_t max_age,
                              const std::optional<std::int64_t>& last) {
  if (!dockhil::exec::parseCommandKind(command)) return CommandReject::kMalformed;
  if (sender.empty() || sender.size() > dockhil::exec::kMaxCommandSenderBytes) return CommandReject::kMalformed;
  for (const char c : sender) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7E) return CommandReject::kMalformed;
  }
  if (dockhil::exec::signCommand(key, command, sender, counter, utime) != mac) return CommandReject::kBadMac;
  if (last && counter <= *last) return CommandReject::kReplay;
  if (max_age > 0) {
    // |now - utime| as unsigned 64 bits: exact for any pair of int64 (two's complement wrap).
    const std::uint64_t d = now >= utime ? static_cast<std::uint64_t>(now) - static_cast<std::uint64_t>(utime)
                                         : static_cast<std::uint64_t>(utime) - static_cast<std::uint64_t>(now);
    if (d > static_cast<std::uint64_t>(max_age)) return CommandReject::kStale;
  }
  return CommandReject::kNone;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  dockhil::fuzz::ByteReader in(data, size);
  std::vector<std::uint8_t> key_bytes(32 + in.u8() % 64);
  in.bytes(key_bytes.data(), key_bytes.size());
  const dockhil::exec::CommandKey key(key_bytes);
  std::int64_t max_age = 0;
  switch (in.u8() % 4) {
    case 0: max_age = 0; break;
    case 1: max_age = 1; break;
    case 2: max_age = 5'000'000; break;
    default: max_age = in.i64() & 0x7FFFFFFFFFFFFFFF; break;
  }
  dockhil::exec::CommandVerifier verifier(key, max_age);
  std::optional<std::int64_t> last;
  std::uint64_t verdicts = 0;

  while (!in.empty()) {
    const std::uint8_t flags = in.u8();
    const std::string command = in.string(12);
    const std::string sender = in.string(80);
    const std::int64_t counter = in.i64();
    const std::int64_t utime = in.i64();
    const std::int64_t now = in.i64();
    dockhil::exec::Digest mac{};
    in.bytes(mac.data(), mac.size());
    if (flags & 1) {
      mac = dockhil::exec::signCommand(key, command, sender, counter, utime);
      if (flags & 2) mac[flags % 32] ^= static_cast<std::uint8_t>(1U << (flags % 8));
    }
    const CommandReject want = expectedVerdict(key, command, sender, counter, utime, mac, now, max_age, last);

    dockhil::exec::CommandVerdict v;
    if (flags & 4) {
      v = verifier.verify(command, sender, counter, utime, std::span<const std::uint8_t, 32>(mac), now);
    } else {
      std::int8_t smac[32];
      std::memcpy(smac, mac.data(), sizeof smac);
      v = verifier.verify(command, sender, counter, utime, std::span<const std::int8_t, 32>(smac), now);
    }
    ++verdicts;
    DOCKHIL_FUZZ_CHECK(v.reject == want);
    if (v.accepted()) {
      DOCKHIL_FUZZ_CHECK(v.kind == *dockhil::exec::parseCommandKind(command));
      last = counter;
    }
    DOCKHIL_FUZZ_CHECK(verifier.lastAcceptedCounter() == last);
    DOCKHIL_FUZZ_CHECK(!v.detail.empty());
    for (const char c : v.detail) {
      DOCKHIL_FUZZ_CHECK(static_cast<unsigned char>(c) >= 0x20 && static_cast<unsigned char>(c) <= 0x7E);
    }
    const auto& st = verifier.stats();
    DOCKHIL_FUZZ_CHECK(st.accepted + st.rejected() == verdicts);
    (void)dockhil::exec::toString(v.reject);
  }
  return 0;
}
