// Regression tests for what the fuzz harnesses found in LCM 1.3.1's generated C++ decoders
// (docs/fuzzing.md, findings F1 and F2), and for the length check that keeps a receiver alive
// (test/fuzz/lcm_guard.h) behind the daemon's decode seam (test/fuzz/daemon_command_decode.h,
// to be pointed at the safe decoder of branch h8-cmd).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <span>
#include <string>
#include <vector>

#include "dockhil_lcm/command_t.hpp"
#include "dockhil_lcm/event_t.hpp"
#include "dockhil_lcm/state_t.hpp"
#include "fuzz/daemon_command_decode.h"
#include "fuzz/lcm_guard.h"

namespace {

using dockhil::fuzz::decodeCommandAsDaemon;
using dockhil::fuzz::lcmLengthsSane;

template <class Msg>
std::vector<std::uint8_t> encode(const Msg& m) {
  std::vector<std::uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  return b;
}

void putI32Be(std::vector<std::uint8_t>& b, std::size_t at, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  b.resize(std::max(b.size(), at + 4));
  for (int i = 0; i < 4; ++i) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(u >> (24 - 8 * i));
}

dockhil_lcm::command_t command(const std::string& word, const std::string& sender) {
  dockhil_lcm::command_t m;
  m.utime = 1'700'000'000'000'000;
  m.counter = 7;
  m.command = word;
  m.sender = sender;
  for (int i = 0; i < 32; ++i) m.hmac[i] = static_cast<std::int8_t>(i * 7 - 100);
  return m;
}

/// The first 28 bytes of a command: fingerprint, utime, counter, then the command's length.
std::vector<std::uint8_t> commandWithLength(std::int32_t len) {
  std::vector<std::uint8_t> b = encode(command("arm", "console"));
  b.resize(24);
  putI32Be(b, 24, len);
  return b;
}

TEST(LcmDecodeFindings, TheGuardLayoutsMatchTheGeneratedTypes) {
  EXPECT_TRUE(dockhil::fuzz::typeLayoutCurrent<dockhil_lcm::command_t>(dockhil::fuzz::kCommandLayout))
      << "lcmtypes/command_t.lcm changed: update test/fuzz/lcm_guard.h";
  EXPECT_TRUE(dockhil::fuzz::typeLayoutCurrent<dockhil_lcm::state_t>(dockhil::fuzz::kStateLayout));
  EXPECT_TRUE(dockhil::fuzz::typeLayoutCurrent<dockhil_lcm::event_t>(dockhil::fuzz::kEventLayout));
}

TEST(LcmDecodeFindings, ValidMessagesPassTheGuardAndDecode) {
  for (const std::string& sender : std::vector<std::string>{"", "c", "console", std::string(64, 's')}) {
    const auto bytes = encode(command("tare", sender));
    ASSERT_TRUE(lcmLengthsSane(bytes, dockhil::fuzz::kCommandLayout)) << sender;
    const auto m = decodeCommandAsDaemon(bytes.data(), bytes.size());
    ASSERT_TRUE(m.has_value()) << sender;
    EXPECT_EQ(m->command, "tare");
    EXPECT_EQ(m->sender, sender);
    EXPECT_EQ(m->counter, 7);
    EXPECT_EQ(std::memcmp(m->hmac, command("tare", sender).hmac, 32), 0);
  }
  dockhil_lcm::state_t s;
  s.state = "running";
  s.fault_cause = "force_limit: |F| 412 N > 400 N";
  EXPECT_TRUE(lcmLengthsSane(encode(s), dockhil::fuzz::kStateLayout));
  dockhil_lcm::event_t e;
  e.code = "force_limit";
  e.text = "t";
  e.state = "running";
  for (const int n : {0, 1, 5}) {
    e.n = n;
    e.values.assign(static_cast<std::size_t>(n), 1.5);
    EXPECT_TRUE(lcmLengthsSane(encode(e), dockhil::fuzz::kEventLayout)) << n;
  }
}

// platform-facts.md: a 28-byte command_t whose command length is 0 makes the generated decoder
// throw std::length_error (assign(p, 0 - 1)).
TEST(LcmDecodeFindings, TheTwentyEightByteLengthZeroCommandIsRefused) {
  const auto bytes = commandWithLength(0);
  ASSERT_EQ(bytes.size(), 28U);
  dockhil_lcm::command_t raw;
  EXPECT_THROW((void)raw.decode(bytes.data(), 0, static_cast<int>(bytes.size())), std::length_error);
  EXPECT_FALSE(lcmLengthsSane(bytes, dockhil::fuzz::kCommandLayout));
  EXPECT_FALSE(decodeCommandAsDaemon(bytes.data(), bytes.size()).has_value());
}

// F1 (fuzz_lcm_command): length INT32_MIN passes the decoder's only check (len > bytes left),
// then `len - 1` overflows (UBSan: "signed integer overflow: -2147483648 - 1") and wraps to
// 0x7FFFFFFF: assign() copies 2 GiB from a 28-byte buffer. SIGSEGV, which no try/catch stops.
TEST(LcmDecodeFindings, IntMinStringLengthIsRefusedBeforeTheGeneratedDecoderRuns) {
  for (const std::int32_t len : {std::int32_t{-2147483647 - 1}, std::int32_t{-1}, std::int32_t{-2147483647}}) {
    const auto bytes = commandWithLength(len);
    EXPECT_FALSE(lcmLengthsSane(bytes, dockhil::fuzz::kCommandLayout)) << len;
    EXPECT_FALSE(decodeCommandAsDaemon(bytes.data(), bytes.size()).has_value()) << len;
  }
  // The sender's length, after a valid command.
  auto bytes = encode(command("arm", "console"));
  bytes.resize(32);
  putI32Be(bytes, 32, -2147483647 - 1);
  EXPECT_FALSE(decodeCommandAsDaemon(bytes.data(), bytes.size()).has_value());
}

// The reproducer itself, against the generated decoder inside a try/catch: the process dies. When
// this test fails, LCM's decoder was fixed (a newer lcm-gen) and the finding can be closed.
TEST(LcmDecodeFindingsDeathTest, GeneratedDecoderDiesOnIntMinLengthEvenInsideTryCatch) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const auto bytes = commandWithLength(-2147483647 - 1);
  EXPECT_DEATH(
      {
        dockhil_lcm::command_t raw;
        try {
          (void)raw.decode(bytes.data(), 0, static_cast<int>(bytes.size()));
        } catch (const std::exception&) {
          std::fprintf(stderr, "caught\n");
          std::exit(0);  // a catchable error would not be the finding
        }
        std::exit(0);
      },
      "");
}

// F2 (fuzz_lcm_telemetry): event_t's `double values[n]` is resized to n before the decoder checks
// that n * 8 bytes are there: n = INT32_MAX allocates and zero-fills 16 GiB for a 60-byte
// message (libFuzzer: out-of-memory (malloc(17179869176))); n < 0 throws std::length_error.
TEST(LcmDecodeFindings, EventValueCountBeyondTheMessageIsRefused) {
  dockhil_lcm::event_t e;
  e.code = "c";
  e.text = "t";
  e.state = "s";
  e.n = 0;
  auto bytes = encode(e);  // ends with n = 0
  const std::size_t at_n = bytes.size() - 4;
  for (const std::int32_t n :
       {std::int32_t{2147483647}, std::int32_t{1}, std::int32_t{-1}, std::int32_t{-2147483647 - 1}}) {
    putI32Be(bytes, at_n, n);
    EXPECT_FALSE(lcmLengthsSane(bytes, dockhil::fuzz::kEventLayout)) << n;
  }
  putI32Be(bytes, at_n, 1);
  bytes.resize(at_n + 4 + 8, 0);  // one double present: fits
  EXPECT_TRUE(lcmLengthsSane(bytes, dockhil::fuzz::kEventLayout));
}

TEST(LcmDecodeFindings, StateStringLengthsAreChecked) {
  dockhil_lcm::state_t s;
  s.state = "idle";
  auto bytes = encode(s);
  const std::size_t at_state = 8 + 4 * 8;
  for (const std::int32_t len : {std::int32_t{0}, std::int32_t{-2147483647 - 1}, std::int32_t{100000}}) {
    auto b = bytes;
    putI32Be(b, at_state, len);
    EXPECT_FALSE(lcmLengthsSane(b, dockhil::fuzz::kStateLayout)) << len;
  }
}

TEST(LcmDecodeFindings, ShortAndForeignBytesAreRefused) {
  const auto good = encode(command("stop", "console"));
  for (std::size_t n = 0; n < good.size(); ++n) {
    EXPECT_FALSE(decodeCommandAsDaemon(good.data(), n).has_value()) << n;
  }
  auto foreign = good;
  foreign[0] ^= 0xFF;  // fingerprint
  EXPECT_FALSE(decodeCommandAsDaemon(foreign.data(), foreign.size()).has_value());
}

}  // namespace
