#pragma once
/// @file lcm_guard.h
/// A length check to run on received LCM bytes BEFORE the generated decode() of LCM 1.3.1, found
/// necessary by the fuzz harnesses (docs/fuzzing.md, findings F1 and F2). The generated decoders
/// trust the lengths in the message:
///
///  - a string length L is only checked against the bytes left (L > left), then
///    `assign(p, L - 1)` runs: L = 0 or a negative L throws std::length_error (platform-facts.md),
///    but L = INT32_MIN makes `L - 1` overflow (undefined behaviour; in practice 0x7FFFFFFF),
///    so the decoder copies 2 GiB from a 28-byte buffer and the process dies with SIGSEGV inside
///    any try/catch (F1: every type with a string: command_t, state_t, event_t);
///  - a variable array `double values[n]` is resized to n before its bytes are checked, so n =
///    0x7FFFFFFF allocates and zero-fills 16 GiB for a 60-byte message (F2: event_t).
///
/// lcmLengthsSane() walks a message by the type's field layout and refuses it unless every string
/// length is 1..(bytes left) and every array fits the bytes left. Each layout carries the type's
/// LCM fingerprint as generated when the layout was written; typeLayoutCurrent() compares it with
/// the generated code, so a changed .lcm file is noticed (the harnesses abort, the unit test
/// fails) instead of the check silently walking the wrong fields.
///
/// Test code: the daemon's own safe decoder (branch h8-cmd) is what must run in production.

#include <cstddef>
#include <cstdint>
#include <span>

namespace dockhil::fuzz {

/// One field of an LCM message as laid out on the wire (big-endian).
struct LcmField {
  enum Kind : std::uint8_t {
    kFixed,      ///< `bytes` bytes (numbers, booleans, fixed arrays)
    kString,     ///< int32 length L (including the NUL), then L bytes
    kCount,      ///< int32 element count of the next kDoubles field
    kDoubles,    ///< count × 8 bytes
  };
  Kind kind;
  int bytes = 0;
};

/// A type's wire layout after the 8-byte fingerprint, and the fingerprint it was written for.
struct LcmLayout {
  std::int64_t fingerprint;
  std::span<const LcmField> fields;
};

inline std::int32_t lcmI32(const std::uint8_t* p) {
  return static_cast<std::int32_t>((static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
                                   (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]));
}

/// True when the message's lengths are safe to hand to the generated decoder: the fields walk
/// to at most the end of the bytes, strings have 1 <= L <= bytes left, arrays fit the bytes left.
/// False for anything that cannot be walked (including a short message: decode() refuses it too).
inline bool lcmLengthsSane(std::span<const std::uint8_t> msg, const LcmLayout& layout) {
  std::size_t pos = 8;  // fingerprint
  if (msg.size() < pos) return false;
  std::int64_t count = 0;
  for (const LcmField& f : layout.fields) {
    const std::size_t left = msg.size() - pos;
    switch (f.kind) {
      case LcmField::kFixed:
        if (static_cast<std::size_t>(f.bytes) > left) return false;
        pos += static_cast<std::size_t>(f.bytes);
        break;
      case LcmField::kString: {
        if (left < 4) return false;
        const std::int32_t len = lcmI32(msg.data() + pos);
        pos += 4;
        if (len < 1 || static_cast<std::size_t>(len) > left - 4) return false;
        pos += static_cast<std::size_t>(len);
        break;
      }
      case LcmField::kCount:
        if (left < 4) return false;
        count = lcmI32(msg.data() + pos);
        pos += 4;
        break;
      case LcmField::kDoubles:
        if (count < 0 || static_cast<std::uint64_t>(count) > left / 8) return false;
        pos += static_cast<std::size_t>(count) * 8;
        break;
    }
  }
  return true;
}

/// True when the layout was written for the type as generated now (same fingerprint).
template <class Msg>
bool typeLayoutCurrent(const LcmLayout& layout) {
  return Msg::getHash() == layout.fingerprint;
}

// Layouts of lcmtypes/*.lcm with a string or a variable array (fingerprints of lcm-gen 1.3.1).
inline constexpr LcmField kCommandFields[] = {
    {LcmField::kFixed, 8}, {LcmField::kFixed, 8},  // utime, counter
    {LcmField::kString, 0}, {LcmField::kString, 0},  // command, sender
    {LcmField::kFixed, 32}};                       // hmac
inline constexpr LcmField kStateFields[] = {
    {LcmField::kFixed, 8}, {LcmField::kFixed, 8}, {LcmField::kFixed, 8}, {LcmField::kFixed, 8},  // utime seq tick t_s
    {LcmField::kString, 0}, {LcmField::kString, 0},                                               // state, fault_cause
    {LcmField::kFixed, 1}, {LcmField::kFixed, 8}};                                                // armed, run_time_s
inline constexpr LcmField kEventFields[] = {
    {LcmField::kFixed, 8}, {LcmField::kFixed, 8}, {LcmField::kFixed, 8}, {LcmField::kFixed, 8},  // utime seq tick t_s
    {LcmField::kFixed, 1},                                                                         // severity
    {LcmField::kString, 0}, {LcmField::kString, 0}, {LcmField::kString, 0},                        // code text state
    {LcmField::kCount, 0}, {LcmField::kDoubles, 0}};                                              // n, values[n]
inline constexpr LcmLayout kCommandLayout{static_cast<std::int64_t>(0x43a0162821415774ULL), kCommandFields};
inline constexpr LcmLayout kStateLayout{static_cast<std::int64_t>(0x3432ce6170a1cea4ULL), kStateFields};
inline constexpr LcmLayout kEventLayout{static_cast<std::int64_t>(0x7f8066ea831c749aULL), kEventFields};

}  // namespace dockhil::fuzz
