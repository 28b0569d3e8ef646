// The command_t wire decoder against hand-made byte strings (the 28-byte message that kills the
// generated decoder, zero/negative/huge string lengths, truncation at every byte, trailing bytes,
// wrong fingerprints, unterminated strings) and against the generated C++ encoder; a fuzz run
// shows that whatever it accepts is exactly what the generated encoder writes for the decoded
// fields. (test_command_wire.py does the same against lcm-gen's Python types.)
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "dockhil/exec/command_wire.h"
#include "dockhil_lcm/command_t.hpp"
#include "dockhil_lcm/event_t.hpp"

namespace dockhil::exec {
namespace {

using Bytes = std::vector<std::uint8_t>;

// Big-endian writers: the test builds the encoding by hand, independently of both encoders.
void put64(Bytes& b, std::uint64_t v) {
  for (int i = 7; i >= 0; --i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put32(Bytes& b, std::uint32_t v) {
  for (int i = 3; i >= 0; --i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void putString(Bytes& b, const std::string& s) {
  put32(b, static_cast<std::uint32_t>(s.size() + 1));
  b.insert(b.end(), s.begin(), s.end());
  b.push_back(0);
}

// lcm-gen's fingerprint of command_t, recomputed as its generators do for a struct without
// nested types: base hash, rotated left by one (the Python generator's _get_hash_recursive).
constexpr std::uint64_t kBaseHash = 0x21d00b1410a0abbaULL;
constexpr std::uint64_t kFingerprint = (kBaseHash << 1) + (kBaseHash >> 63);

Bytes frame(std::int64_t utime, std::int64_t counter, const std::string& command, const std::string& sender,
            std::uint8_t hmac_fill = 0xA5) {
  Bytes b;
  put64(b, kFingerprint);
  put64(b, static_cast<std::uint64_t>(utime));
  put64(b, static_cast<std::uint64_t>(counter));
  putString(b, command);
  putString(b, sender);
  for (int i = 0; i < 32; ++i) b.push_back(static_cast<std::uint8_t>(hmac_fill + i));
  return b;
}

CommandDecodeStatus decode(const Bytes& b, CommandMessage& m) { return decodeCommand(b.data(), b.size(), m); }
CommandDecodeStatus decode(const Bytes& b) {
  CommandMessage m;
  return decodeCommand(b.data(), b.size(), m);
}

TEST(CommandWire, TheFingerprintIsTheGeneratedTypes) {
  EXPECT_EQ(commandFingerprint(), dockhil_lcm::command_t::getHash());
  EXPECT_EQ(static_cast<std::uint64_t>(commandFingerprint()), kFingerprint);
  EXPECT_NE(dockhil_lcm::event_t::getHash(), commandFingerprint());
}

TEST(CommandWire, DecodesAHandMadeFrame) {
  const Bytes b = frame(1700000000000000, -42, "start", "ops laptop #2");
  EXPECT_EQ(b.size(), 8u + 8 + 8 + 4 + 6 + 4 + 14 + 32);
  CommandMessage m;
  const CommandDecodeStatus s = decode(b, m);
  ASSERT_TRUE(s.ok()) << describe(s);
  EXPECT_EQ(s.size, b.size());
  EXPECT_EQ(m.utime, 1700000000000000);
  EXPECT_EQ(m.counter, -42);
  EXPECT_EQ(m.command(), "start");
  EXPECT_EQ(m.sender(), "ops laptop #2");
  for (std::size_t i = 0; i < 32; ++i) EXPECT_EQ(m.hmac[i], static_cast<std::uint8_t>(0xA5 + i)) << i;
}

// What the generated C++ encoder writes is decoded to the same fields, and encodeCommand()
// writes the same bytes as the hand-made frame.
TEST(CommandWire, AgreesWithTheGeneratedEncoder) {
  dockhil_lcm::command_t g;
  g.utime = std::numeric_limits<std::int64_t>::min();
  g.counter = std::numeric_limits<std::int64_t>::max();
  g.command = "tare";
  g.sender = std::string(kMaxCommandSenderBytes, '~');
  for (int i = 0; i < 32; ++i) g.hmac[i] = static_cast<std::int8_t>(-i);
  Bytes b(static_cast<std::size_t>(g.getEncodedSize()));
  ASSERT_EQ(g.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  EXPECT_EQ(b.size(), kMaxCommandWireBytes - (kMaxCommandWordBytes - 4));
  CommandMessage m;
  ASSERT_TRUE(decode(b, m).ok()) << describe(decode(b, m));
  EXPECT_EQ(m.utime, g.utime);
  EXPECT_EQ(m.counter, g.counter);
  EXPECT_EQ(m.command(), g.command);
  EXPECT_EQ(m.sender(), g.sender);
  for (int i = 0; i < 32; ++i) EXPECT_EQ(static_cast<std::int8_t>(m.hmac[static_cast<std::size_t>(i)]), g.hmac[i]);
  EXPECT_EQ(encodeCommand(m), b);

  const Bytes hand = frame(5, 6, "arm", "console");
  CommandMessage h;
  ASSERT_TRUE(decode(hand, h).ok());
  EXPECT_EQ(encodeCommand(h), hand);
}

// The message of platform-facts.md: fingerprint, utime, counter and a command length of 0, 28
// bytes. The generated decoder throws std::length_error on it; ours refuses it.
TEST(CommandWire, TheTwentyEightByteKillerIsRefused) {
  Bytes b;
  put64(b, kFingerprint);
  put64(b, 0);
  put64(b, 0);
  put32(b, 0);
  ASSERT_EQ(b.size(), 28u);
  dockhil_lcm::command_t generated;
  EXPECT_THROW(generated.decode(b.data(), 0, static_cast<int>(b.size())), std::length_error)
      << "the generated decoder no longer throws here: platform-facts.md is out of date";
  const CommandDecodeStatus s = decode(b);
  EXPECT_EQ(s.reject, CommandReject::kBadStringLength);
  EXPECT_STREQ(s.field, "command");
  EXPECT_EQ(s.offset, 24u);
  EXPECT_EQ(s.value, 0);
  EXPECT_EQ(describe(s), "bad_string_length: command length prefix 0 at byte 24 of a 28-byte message (expected 1..16)");
}

TEST(CommandWire, StringLengthsOutsideTheirLimitsAreRefused) {
  const std::uint32_t bad_command[] = {0, 0xFFFFFFFFu /* -1 */, 0x80000000u /* INT32_MIN */, 17, 0x7FFFFFFFu, 1000};
  for (const std::uint32_t len : bad_command) {
    Bytes b;
    put64(b, kFingerprint);
    put64(b, 1);
    put64(b, 2);
    put32(b, len);
    b.resize(b.size() + 200, 'a');  // plenty of bytes after it: the length alone is wrong
    const CommandDecodeStatus s = decode(b);
    EXPECT_EQ(s.reject, CommandReject::kBadStringLength) << "command length " << len;
    EXPECT_STREQ(s.field, "command");
    EXPECT_EQ(s.value, static_cast<std::int32_t>(len));
  }
  const std::uint32_t bad_sender[] = {0, 0xFFFFFFFFu, 0x80000000u, 66, 0x7FFFFFFFu};
  for (const std::uint32_t len : bad_sender) {
    Bytes b;
    put64(b, kFingerprint);
    put64(b, 1);
    put64(b, 2);
    putString(b, "arm");
    put32(b, len);
    b.resize(b.size() + 200, 's');
    const CommandDecodeStatus s = decode(b);
    EXPECT_EQ(s.reject, CommandReject::kBadStringLength) << "sender length " << len;
    EXPECT_STREQ(s.field, "sender");
    EXPECT_EQ(s.offset, 32u);
  }
  EXPECT_EQ(describe(decode(frame(0, 0, "arm", std::string(65, 's')))),
            "bad_string_length: sender length prefix 66 at byte 32 of a 134-byte message (expected 1..65)");
  // The limits themselves decode (the verifier judges the words).
  EXPECT_TRUE(decode(frame(0, 0, std::string(kMaxCommandWordBytes, 'w'), std::string(kMaxCommandSenderBytes, 's'))).ok());
  EXPECT_EQ(frame(0, 0, std::string(kMaxCommandWordBytes, 'w'), std::string(kMaxCommandSenderBytes, 's')).size(),
            kMaxCommandWireBytes);
  EXPECT_TRUE(decode(frame(0, 0, "", "")).ok());  // length 1: empty strings (the verifier refuses them)
  EXPECT_EQ(frame(0, 0, "", "").size(), kMinCommandWireBytes);
  EXPECT_EQ(decode(frame(0, 0, std::string(kMaxCommandWordBytes + 1, 'w'), "s")).reject, CommandReject::kBadStringLength);
}

TEST(CommandWire, EveryTruncationIsRefused) {
  const Bytes full = frame(7, 8, "reset", "console");
  const char* expected_field[] = {"fingerprint", "utime", "counter", "command", "sender", "hmac"};
  const std::size_t field_end[] = {8, 16, 24, 24 + 4 + 6, 24 + 4 + 6 + 4 + 8, full.size()};
  for (std::size_t n = 0; n < full.size(); ++n) {
    const Bytes cut(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(n));
    const CommandDecodeStatus s = decode(cut);
    ASSERT_EQ(s.reject, CommandReject::kTruncated) << n << " bytes: " << describe(s);
    std::size_t f = 0;
    while (n >= field_end[f]) ++f;
    EXPECT_STREQ(s.field, expected_field[f]) << n << " bytes";
  }
  CommandMessage m;
  EXPECT_EQ(decodeCommand(nullptr, 0, m).reject, CommandReject::kTruncated);
  EXPECT_EQ(describe(decode(Bytes(full.begin(), full.begin() + 40))),
            "truncated: a 40-byte message ends inside the sender field at byte 34");
}

TEST(CommandWire, TrailingBytesAreRefused) {
  for (const std::size_t extra : {1u, 2u, 100u}) {
    Bytes b = frame(1, 2, "arm", "console");
    const std::size_t valid = b.size();
    b.resize(valid + extra, 0);
    const CommandDecodeStatus s = decode(b);
    EXPECT_EQ(s.reject, CommandReject::kTrailingBytes) << extra;
    EXPECT_EQ(s.offset, valid);
    EXPECT_EQ(s.value, static_cast<std::int64_t>(extra));
  }
}

TEST(CommandWire, AnotherFingerprintIsRefused) {
  const Bytes good = frame(1, 2, "arm", "console");
  for (int bit = 0; bit < 64; ++bit) {
    Bytes b = good;
    b[static_cast<std::size_t>(bit / 8)] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    EXPECT_EQ(decode(b).reject, CommandReject::kBadFingerprint) << "bit " << bit;
  }
  // A real message of another type on the command channel.
  // Value-initialised: lcm-gen's structs leave numbers uninitialised, and encode() reads
  // values[0..n) for whatever n held (a segfault at -O1; -O3 happened to leave 0 there).
  dockhil_lcm::event_t e{};
  e.code = "x";
  e.text = "y";
  e.state = "z";
  e.n = 0;
  Bytes b(static_cast<std::size_t>(e.getEncodedSize()));
  ASSERT_GT(e.encode(b.data(), 0, static_cast<int>(b.size())), 0);
  const CommandDecodeStatus s = decode(b);
  EXPECT_EQ(s.reject, CommandReject::kBadFingerprint);
  EXPECT_NE(describe(s).find("is not command_t's"), std::string::npos) << describe(s);
}

TEST(CommandWire, StringsMustEndInTheirOnlyNul) {
  Bytes b = frame(1, 2, "arm", "console");
  b[24 + 4 + 3] = 'x';  // the command's NUL
  CommandDecodeStatus s = decode(b);
  EXPECT_EQ(s.reject, CommandReject::kBadString);
  EXPECT_STREQ(s.field, "command");
  EXPECT_EQ(describe(s), "bad_string: command at byte 24 does not end in a NUL");
  b = frame(1, 2, "arm", "console");
  b[24 + 4 + 1] = 0;  // a NUL inside the command ("a\0m")
  s = decode(b);
  EXPECT_EQ(s.reject, CommandReject::kBadString);
  EXPECT_EQ(s.value, 1);
  EXPECT_EQ(describe(s), "bad_string: command at byte 24 has a NUL at index 1, before its end");
  b = frame(1, 2, "arm", "console");
  b[24 + 4 + 4 + 4 + 7] = '!';  // the sender's NUL
  EXPECT_EQ(decode(b).reject, CommandReject::kBadString);
}

// Random frames (valid ones with random mutations: flipped bytes, cuts, insertions, and plain
// junk): never a crash or an exception (decodeCommand is noexcept), and whatever decodes
// re-encodes, through the generated encoder, to exactly the input bytes.
TEST(CommandWire, FuzzAcceptsOnlyExactGeneratedEncodings) {
  std::mt19937_64 rng(0xc0de'c0ffeeULL);
  auto uniform = [&](std::size_t n) { return static_cast<std::size_t>(rng() % n); };
  int decoded = 0;
  std::array<int, kNumCommandRejects> reasons{};
  for (int i = 0; i < 50000; ++i) {
    Bytes b;
    if (uniform(10) == 0) {
      b.resize(uniform(200));
      for (auto& x : b) x = static_cast<std::uint8_t>(rng());
    } else {
      std::string cmd(uniform(kMaxCommandWordBytes + 3), 'c');
      std::string snd(uniform(kMaxCommandSenderBytes + 3), 's');
      b = frame(static_cast<std::int64_t>(rng()), static_cast<std::int64_t>(rng()), cmd, snd,
                static_cast<std::uint8_t>(rng()));
      const std::size_t edits = uniform(4);
      for (std::size_t e = 0; e < edits && !b.empty(); ++e) {
        switch (uniform(4)) {
          case 0: b[uniform(b.size())] = static_cast<std::uint8_t>(rng()); break;
          case 1: b.resize(uniform(b.size() + 1)); break;
          case 2: b.insert(b.begin() + static_cast<std::ptrdiff_t>(uniform(b.size() + 1)), static_cast<std::uint8_t>(rng())); break;
          default:  // the command length
            if (b.size() >= 28) b[24 + uniform(4)] = static_cast<std::uint8_t>(rng());
            break;
        }
      }
    }
    CommandMessage m;
    const CommandDecodeStatus s = decodeCommand(b.data(), b.size(), m);
    ++reasons[static_cast<std::size_t>(s.reject)];
    if (!s.ok()) continue;
    ++decoded;
    ASSERT_EQ(encodeCommand(m), b) << "iteration " << i;
  }
  EXPECT_GT(decoded, 5000);
  for (CommandReject r : {CommandReject::kBadFingerprint, CommandReject::kTruncated, CommandReject::kBadStringLength,
                          CommandReject::kBadString, CommandReject::kTrailingBytes}) {
    EXPECT_GT(reasons[static_cast<std::size_t>(r)], 100) << toString(r);
  }
}

}  // namespace
}  // namespace dockhil::exec
