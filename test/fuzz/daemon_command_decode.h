#pragma once
/// @file daemon_command_decode.h
/// FUZZ-STAND-IN (issue 8, branch h8-cmd): what dockhild does with a message received on the
/// command channel, as one function, for fuzz_lcm_command and the regression test
/// test/unit/test_lcm_decode_findings.cpp.
///
/// Today the daemon subscribes with lcm::LCM::subscribeFunction (src/app/daemon_support.cpp), so
/// LCM 1.3.1's typed subscription decodes the message (lcm-cpp-impl.hpp: `msg.decode(...)`, a
/// negative status drops it) and the handler passes the fields to the verifier; nothing catches
/// an exception there. This stand-in is that decode inside the per-message try/catch of
/// std::exception a receiver needs for the std::length_error of platform-facts.md, plus the
/// length check of lcm_guard.h: fuzzing showed try/catch alone is not enough (finding F1: a
/// string length of INT32_MIN makes the generated decoder read 2 GiB past a 28-byte buffer and
/// die with SIGSEGV, which no catch stops).
///
/// When the safe decoder of branch h8-cmd (`decodeCommand`, in src/app or src/exec) is merged,
/// replace the body of decodeCommandAsDaemon() by a call to it (and link its library in
/// test/fuzz/CMakeLists.txt and test/unit/CMakeLists.txt), so that the harness and the
/// regression test check the code the daemon runs.

#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <optional>
#include <span>

#include "dockhil_lcm/command_t.hpp"
#include "lcm_guard.h"

namespace dockhil::fuzz {

/// The decoded command, or nullopt when the lengths are unsafe (lcm_guard.h), LCM's decoder
/// refuses the bytes (status < 0) or throws.
inline std::optional<dockhil_lcm::command_t> decodeCommandAsDaemon(const void* data, std::size_t size) {
  if (size > static_cast<std::size_t>(std::numeric_limits<int>::max())) return std::nullopt;
  if (!lcmLengthsSane(std::span<const std::uint8_t>(static_cast<const std::uint8_t*>(data), size), kCommandLayout))
    return std::nullopt;
  dockhil_lcm::command_t msg;
  try {
    if (msg.decode(data, 0, static_cast<int>(size)) < 0) return std::nullopt;
  } catch (const std::exception&) {
    return std::nullopt;
  }
  return msg;
}

}  // namespace dockhil::fuzz
