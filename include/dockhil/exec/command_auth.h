#pragma once
/// @file command_auth.h
/// Authentication of operator commands (arm, start, stop, reset, tare) received over LCM:
/// SHA-256 (FIPS 180-4), HMAC-SHA256 (RFC 2104), the command key file, and the verifier that
/// accepts a command only when its MAC is right and its counter is new.
///
/// Independent of LCM: the verifier takes the message fields as plain C++ values, so it is tested
/// without a bus. The daemon's non-real-time command thread calls it; nothing here is used in the
/// tick.
///
/// ## The signed message
///
/// LCM fields: `int64_t utime; int64_t counter; string command; string sender; int8_t hmac[32];`
///
///     hmac = HMAC-SHA256(key, canonical bytes)
///     canonical bytes = "dockhil-cmd-v1\n" + command + "\n" + sender + "\n"
///                       + decimal(counter) + "\n" + decimal(utime)
///
/// decimal() is base-10 ASCII, '-' for negatives, no leading zeros, no '+' ("0", "42", "-7").
/// No trailing newline. Example: command "arm", sender "console", counter 1,
/// utime 1700000000000000 gives `dockhil-cmd-v1\narm\nconsole\n1\n1700000000000000`.
///
/// Field rules (anything else is kMalformed):
///
/// | field   | rule                                                                        |
/// |---------|-----------------------------------------------------------------------------|
/// | command | exactly one of `arm`, `start`, `stop`, `reset`, `tare` (lower case)          |
/// | sender  | 1..64 bytes, printable ASCII 0x20..0x7E (so never a newline)                 |
/// | counter | any int64; strictly greater than the last accepted counter                  |
/// | utime   | µs since the Unix epoch; checked against the receiver clock only when a     |
/// |         | maximum age is configured                                                   |
///
/// Because neither command nor sender can contain '\n' and the decimals contain none, the
/// canonical bytes of two different valid messages always differ.
///
/// ## Key file
///
/// The key as hex digits (upper or lower case), at least 64 digits (32 bytes), any length above.
/// The key is the concatenation of all hex digits in the file: spaces, tabs and newlines between
/// them are ignored, and `#` starts a comment that runs to the end of the line. The file must be
/// a regular file and not accessible to group or others (`chmod 600`). Example (not a real key):
///
///     # dockhil command key, generated 2024-05-01 (e.g. `openssl rand -hex 32`)
///     3f9c0a51d2e84b7706f1c3a9be2d4f60
///     8a17c5e92b04d36f71e0a8c4d9b25f13

#include "dockhil/error.h"
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace dockhil::exec {

/// A SHA-256 digest or an HMAC-SHA256 tag.
using Digest = std::array<std::uint8_t, 32>;

/// Incremental SHA-256 (FIPS 180-4). Real-time safe: no allocation, never throws.
class Sha256 {
 public:
  Sha256() noexcept { reset(); }
  /// Starts a new message.
  void reset() noexcept;
  /// Appends bytes to the message.
  void update(std::span<const std::uint8_t> data) noexcept;
  void update(std::string_view data) noexcept;
  /// Pads the message and returns its digest; the object must be reset() before reuse.
  [[nodiscard]] Digest finish() noexcept;

 private:
  void compress(const std::uint8_t* block) noexcept;

  std::array<std::uint32_t, 8> state_{};
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;      ///< bytes in buffer_
  std::uint64_t length_bytes_ = 0;  ///< message length so far
};

/// SHA-256 of a whole message. Real-time safe.
[[nodiscard]] Digest sha256(std::span<const std::uint8_t> message) noexcept;
[[nodiscard]] Digest sha256(std::string_view message) noexcept;

/// HMAC-SHA256 (RFC 2104, block size 64 bytes): keys longer than 64 bytes are hashed first, any
/// key length is accepted (an empty key too). Real-time safe.
[[nodiscard]] Digest hmacSha256(std::span<const std::uint8_t> key,
                                std::span<const std::uint8_t> message) noexcept;
[[nodiscard]] Digest hmacSha256(std::span<const std::uint8_t> key, std::string_view message) noexcept;

/// True when a and b have the same length and the same bytes. The time taken depends only on the
/// lengths, not on where the bytes differ (for comparing MACs). Real-time safe.
[[nodiscard]] bool constantTimeEqual(std::span<const std::uint8_t> a,
                                     std::span<const std::uint8_t> b) noexcept;

/// Thrown by loadCommandKey() and the CommandKey constructor; the message names the file (when
/// there is one) and the problem.
class CommandKeyError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

/// Minimum command key length in bytes (64 hex digits).
inline constexpr std::size_t kMinCommandKeyBytes = 32;

/// The shared secret of the command channel. The bytes are wiped when the object is destroyed;
/// the key is never printed. Not real-time safe (allocates).
class CommandKey {
 public:
  /// Throws CommandKeyError when bytes is shorter than kMinCommandKeyBytes.
  explicit CommandKey(std::vector<std::uint8_t> bytes);
  CommandKey(const CommandKey&) = default;
  CommandKey(CommandKey&&) noexcept = default;
  CommandKey& operator=(const CommandKey& other);
  CommandKey& operator=(CommandKey&& other) noexcept;
  ~CommandKey();

  [[nodiscard]] std::span<const std::uint8_t> bytes() const noexcept { return bytes_; }

 private:
  void wipe() noexcept;

  std::vector<std::uint8_t> bytes_;
};

/// Reads the key file described above. Throws CommandKeyError, e.g.
/// `/etc/dockhil/cmd.key: cannot open command key file: No such file or directory`,
/// `/etc/dockhil/cmd.key: mode 0644 lets group/others access the command key; chmod 600 ...`,
/// `/etc/dockhil/cmd.key: key is 16 bytes (32 hex digits), need at least 32 bytes (64 hex digits)`,
/// `/etc/dockhil/cmd.key:2:7: non-hex character 'g' in command key`,
/// as well as for an odd number of hex digits, a file that is not a regular file or is larger
/// than 64 KiB. Not real-time safe.
[[nodiscard]] CommandKey loadCommandKey(const std::string& path);

/// The operator commands.
enum class CommandKind { kArm, kStart, kStop, kReset, kTare };

/// The command word: "arm", "start", "stop", "reset", "tare".
[[nodiscard]] const char* toString(CommandKind kind);
/// Inverse of toString(CommandKind) (exact, lower case); nullopt for anything else.
[[nodiscard]] std::optional<CommandKind> parseCommandKind(std::string_view word) noexcept;

/// Why a command was refused.
enum class CommandReject {
  kNone,       ///< accepted
  kMalformed,  ///< unknown command word, sender empty, longer than 64 bytes or not printable ASCII
  kBadMac,     ///< MAC does not match the fields under the key (forged, corrupted or wrong key)
  kReplay,     ///< authentic, but counter <= the last accepted counter
  kStale,      ///< authentic and new, but |now − utime| > the configured maximum age
};

/// "none", "malformed", "bad_mac", "replay", "stale" (for events and telemetry).
[[nodiscard]] const char* toString(CommandReject reject);

/// Longest accepted sender, bytes.
inline constexpr std::size_t kMaxCommandSenderBytes = 64;

/// The canonical bytes that are signed (see the file comment). No validation: any strings are
/// concatenated as given. Not real-time safe (allocates).
[[nodiscard]] std::string canonicalCommandBytes(std::string_view command, std::string_view sender,
                                                std::int64_t counter, std::int64_t utime);

/// HMAC-SHA256 of the canonical bytes under key: the value for the message's hmac field (copy the
/// bytes into int8_t hmac[32] unchanged). No validation of the fields, so tests can sign
/// malformed commands; the command-sending tool should check them with parseCommandKind() first.
[[nodiscard]] Digest signCommand(const CommandKey& key, std::string_view command,
                                 std::string_view sender, std::int64_t counter, std::int64_t utime);
[[nodiscard]] Digest signCommand(const CommandKey& key, CommandKind command, std::string_view sender,
                                 std::int64_t counter, std::int64_t utime);

/// The outcome of CommandVerifier::verify().
struct CommandVerdict {
  CommandReject reject = CommandReject::kMalformed;  ///< kNone when accepted
  CommandKind kind = CommandKind::kArm;  ///< the command; meaningful only when accepted()
  /// One line for the event log, e.g. "accepted tare from 'console' counter 12" or
  /// "replay: counter 11 <= last accepted 12". Fields from the message are quoted, truncated and
  /// non-printable bytes escaped (\xNN), so the text is safe to log.
  std::string detail;

  [[nodiscard]] bool accepted() const noexcept { return reject == CommandReject::kNone; }
};

/// Counters since construction.
struct CommandVerifierStats {
  std::uint64_t accepted = 0;
  std::uint64_t malformed = 0;
  std::uint64_t bad_mac = 0;
  std::uint64_t replay = 0;
  std::uint64_t stale = 0;

  /// Sum of all reject counters.
  [[nodiscard]] std::uint64_t rejected() const noexcept { return malformed + bad_mac + replay + stale; }
};

/// Checks received commands and keeps the replay state.
///
/// Order of checks in verify(), first failure wins:
///  1. kMalformed: command word and sender rules. These are syntax checks on fields an attacker
///     chose anyway, so doing them before the MAC leaks nothing about the key; it bounds the work
///     spent on junk (an oversized sender is never hashed) and keeps the detail honest ("unknown
///     command" rather than "bad MAC" for a message that could never be valid).
///  2. kBadMac: HMAC over the canonical bytes, compared in constant time. Everything below trusts
///     the counter and utime, so it only runs on authentic messages.
///  3. kReplay: counter <= last accepted counter. Reported before staleness because a replayed
///     message is the more important event.
///  4. kStale: only when max_age_us > 0.
/// Only an accepted command advances the last accepted counter; every verdict is counted.
///
/// Restart: a new verifier accepts any first counter, so messages recorded before a restart of
/// the daemon could be replayed once. Configure a maximum age (with synchronised clocks) or
/// persist lastAcceptedCounter() and give it back with restoreLastAcceptedCounter(). Senders
/// should use a counter that grows across their own restarts (e.g. the send time in µs).
///
/// Not real-time safe (verify() allocates the detail string); not thread-safe (one command
/// thread owns it).
class CommandVerifier {
 public:
  /// max_age_us: 0 disables the staleness check; > 0 rejects |now_utime − utime| > max_age_us.
  /// Throws std::invalid_argument for a negative max_age_us.
  explicit CommandVerifier(CommandKey key, std::int64_t max_age_us = 0);

  /// Checks one message (fields as received). hmac is the message's int8_t[32] field (or the
  /// uint8_t form); now_utime is the receiver's clock in µs since the epoch (used only with a
  /// maximum age). Never throws for any input (only std::bad_alloc if memory runs out).
  [[nodiscard]] CommandVerdict verify(std::string_view command, std::string_view sender,
                                      std::int64_t counter, std::int64_t utime,
                                      std::span<const std::int8_t, 32> hmac, std::int64_t now_utime);
  [[nodiscard]] CommandVerdict verify(std::string_view command, std::string_view sender,
                                      std::int64_t counter, std::int64_t utime,
                                      std::span<const std::uint8_t, 32> hmac, std::int64_t now_utime);

  /// The counter of the last accepted command; nullopt before the first.
  [[nodiscard]] std::optional<std::int64_t> lastAcceptedCounter() const noexcept {
    return last_counter_;
  }
  /// Sets the replay floor (e.g. a persisted lastAcceptedCounter()); later commands need a
  /// greater counter.
  void restoreLastAcceptedCounter(std::int64_t counter) noexcept { last_counter_ = counter; }

  [[nodiscard]] const CommandVerifierStats& stats() const noexcept { return stats_; }
  [[nodiscard]] std::int64_t maxAgeUs() const noexcept { return max_age_us_; }

 private:
  CommandVerdict reject(CommandReject reason, std::string detail);

  CommandKey key_;
  std::int64_t max_age_us_;
  std::optional<std::int64_t> last_counter_;
  CommandVerifierStats stats_;
};

}  // namespace dockhil::exec
