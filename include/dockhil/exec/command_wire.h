#pragma once
/// @file command_wire.h
/// The LCM wire format of dockhil_lcm::command_t (lcmtypes/command_t.lcm), decoded without
/// trusting a single byte of it.
///
/// Why not the generated `command_t::decode`: LCM 1.3.1's generated decoder checks a string's
/// length prefix only against the bytes left (`len > maxlen - pos`) and then does
/// `assign(ptr, len - 1)`, so a length of 0 or below becomes a huge size and throws
/// std::length_error (a 28-byte message is enough to kill a daemon that decodes with it).
///
/// The encoding (all integers big-endian):
///
/// | bytes   | field                                                                     |
/// |---------|---------------------------------------------------------------------------|
/// | 8       | fingerprint: dockhil_lcm::command_t::getHash()                            |
/// | 8       | utime (int64)                                                             |
/// | 8       | counter (int64)                                                           |
/// | 4 + n   | command: int32 n = length + 1, the bytes, a NUL                           |
/// | 4 + n   | sender: the same                                                          |
/// | 32      | hmac (int8[32])                                                           |
///
/// decodeCommand() accepts exactly that: the fingerprint of the generated type, each string
/// length in 1..limit+1 (command ≤ kMaxCommandWordBytes, sender ≤ kMaxCommandSenderBytes bytes)
/// with its NUL last and none before, and nothing after the hmac. The meaning of the fields
/// (command word, printable sender, MAC, counter) is the verifier's (command_auth.h).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dockhil/exec/command_auth.h"

namespace dockhil::exec {

/// Smallest and largest valid encodings, bytes.
inline constexpr std::size_t kMinCommandWireBytes = 8 + 8 + 8 + (4 + 1) + (4 + 1) + 32;
inline constexpr std::size_t kMaxCommandWireBytes =
    8 + 8 + 8 + (4 + kMaxCommandWordBytes + 1) + (4 + kMaxCommandSenderBytes + 1) + 32;

/// Where and why decodeCommand() refused a message (kNone: decoded).
struct CommandDecodeStatus {
  CommandReject reject = CommandReject::kNone;
  const char* field = "";    ///< "fingerprint", "utime", "counter", "command", "sender", "hmac" or ""
  std::size_t offset = 0;    ///< byte offset of the offending field (or of the trailing bytes)
  /// The length prefix (kBadStringLength); the index of the early NUL, or -1 for a missing
  /// final NUL (kBadString); the number of extra bytes (kTrailingBytes); the fingerprint seen
  /// (kBadFingerprint).
  std::int64_t value = 0;
  std::size_t size = 0;      ///< size of the message

  [[nodiscard]] bool ok() const noexcept { return reject == CommandReject::kNone; }
};

/// The fingerprint the generated C++ type writes first (dockhil_lcm::command_t::getHash()).
[[nodiscard]] std::int64_t commandFingerprint() noexcept;

/// Decodes `size` bytes at `data` into `out`. Never throws, never allocates, never reads outside
/// [data, data + size); `out` is meaningful only when the status is ok(). data may be null when
/// size is 0. Real-time safe.
[[nodiscard]] CommandDecodeStatus decodeCommand(const void* data, std::size_t size, CommandMessage& out) noexcept;

/// One line for the event log, e.g. "bad_string_length: sender length prefix 0 at byte 33 of a
/// 66-byte message (expected 1..65)". Not real-time safe.
[[nodiscard]] std::string describe(const CommandDecodeStatus& status);

/// The encoding of `message` as the generated C++ type produces it (the sender uses it).
/// Not real-time safe.
[[nodiscard]] std::vector<std::uint8_t> encodeCommand(const CommandMessage& message);

}  // namespace dockhil::exec
