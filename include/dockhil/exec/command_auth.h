#pragma once
/// @file command_auth.h
/// Authentication of operator commands (arm, start, stop, reset, tare) received over LCM:
/// HMAC-SHA256 (OpenSSL), the command key file, the signed message, and the verifier that
/// accepts a command only when its MAC is right and its counter is new, and that keeps the last
/// accepted counter of every sender in a state directory so that a restart does not open a
/// replay window.
///
/// Independent of LCM: the verifier takes the message fields as plain C++ values (or a
/// CommandMessage, what exec/command_wire.h decodes from the wire), so it is tested without a
/// bus. The daemon's non-real-time command thread calls it; nothing here is used in the tick.
///
/// ## The signed message (version 2)
///
/// LCM fields: `int64_t utime; int64_t counter; string command; string sender; int8_t hmac[32];`
///
///     hmac = HMAC-SHA256(key, canonical bytes)
///     canonical bytes = "dockhil-cmd-v2\n" + rig_id + "\n" + channel + "\n" + command + "\n"
///                       + sender + "\n" + decimal(counter) + "\n" + decimal(utime)
///
/// rig_id and channel are not on the wire: the receiver uses its own (executive.commands.rig_id,
/// executive.commands.channel), so a command signed for another rig, or for another channel of
/// the same rig, is a bad MAC. decimal() is base-10 ASCII, '-' for negatives, no leading zeros,
/// no '+' ("0", "42", "-7"). No trailing newline. Example: rig "virtual-rig", channel
/// "DOCKHIL_COMMAND", command "arm", sender "console", counter 1, utime 1700000000000000 gives
/// `dockhil-cmd-v2\nvirtual-rig\nDOCKHIL_COMMAND\narm\nconsole\n1\n1700000000000000`.
///
/// Field rules (anything else is kMalformed):
///
/// | field   | rule                                                                        |
/// |---------|-----------------------------------------------------------------------------|
/// | command | exactly one of `arm`, `start`, `stop`, `reset`, `tare` (lower case)          |
/// | sender  | 1..64 bytes, printable ASCII 0x20..0x7E (so never a newline)                 |
/// | counter | any int64; strictly greater than the last counter accepted from this sender |
/// |         | (a `stop` is accepted whatever its counter)                                 |
/// | utime   | the sender's clock at sending, µs since the epoch; signed and logged, never |
/// |         | compared with the receiver's clock                                          |
///
/// rig_id: 1..64 printable ASCII bytes; channel: 1..63 printable ASCII bytes (LCM's limit).
/// Because none of rig_id, channel, command or sender can contain '\n' and the decimals contain
/// none, the canonical bytes of two different valid messages always differ.
///
/// ## Key file
///
/// The key as hex digits (upper or lower case), at least 64 digits (32 bytes), any length above.
/// The key is the concatenation of all hex digits in the file: spaces, tabs and newlines between
/// them are ignored, and `#` starts a comment that runs to the end of the line. The file must be
/// a regular file, owned by the effective user of the process that reads it (or by root), and
/// not accessible to group or others (`chmod 600`). Example (not a real key):
///
///     # dockhil command key, generated 2024-05-01 (e.g. `openssl rand -hex 32`)
///     3f9c0a51d2e84b7706f1c3a9be2d4f60
///     8a17c5e92b04d36f71e0a8c4d9b25f13
///
/// ## Counter state file
///
/// `<state_dir>/command-counters`, written by the verifier after every command that advanced a
/// counter (temporary file, fsync, rename, fsync of the directory: a crash leaves the old or
/// the new file, never a torn one), read back when a verifier starts:
///
///     # dockhil command counters: the last accepted counter of each sender (dockhild writes it)
///     dockhil-command-counters 1
///     12 console
///     1700000000000123 ops laptop #2
///
/// One `<decimal counter> <sender>` line per sender, sender as in the field rules, every line
/// ending in '\n'. A missing file means no history; anything else that does not parse is a
/// CommandStateError naming the file and the line.

#include "dockhil/error.h"

#include <sys/types.h>

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace dockhil::exec {

/// A SHA-256 digest or an HMAC-SHA256 tag.
using Digest = std::array<std::uint8_t, 32>;

/// SHA-256 (FIPS 180-4) of a whole message, computed by OpenSSL. Throws std::runtime_error if
/// OpenSSL reports a failure. Not real-time safe.
[[nodiscard]] Digest sha256(std::span<const std::uint8_t> message);
[[nodiscard]] Digest sha256(std::string_view message);

/// HMAC-SHA256 (RFC 2104) by OpenSSL's HMAC(): keys longer than 64 bytes are hashed first, any
/// key length is accepted (an empty key too). Throws std::runtime_error if OpenSSL reports a
/// failure. Not real-time safe.
[[nodiscard]] Digest hmacSha256(std::span<const std::uint8_t> key, std::span<const std::uint8_t> message);
[[nodiscard]] Digest hmacSha256(std::span<const std::uint8_t> key, std::string_view message);

/// True when a and b have the same length and the same bytes. The time taken depends only on the
/// lengths, not on where the bytes differ (OpenSSL's CRYPTO_memcmp; for comparing MACs).
[[nodiscard]] bool constantTimeEqual(std::span<const std::uint8_t> a, std::span<const std::uint8_t> b) noexcept;

/// Thrown by loadCommandKey() and the CommandKey constructor; the message names the file (when
/// there is one) and the problem.
class CommandKeyError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

/// A state directory or counter file that cannot be used: missing directory, unreadable or
/// corrupt file, failed write. The message names the path (and the line for a corrupt file).
class CommandStateError : public dockhil::Error {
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
/// `/etc/dockhil/cmd.key: owned by uid 12345, not by this process's user (uid 0) or root; chown ...`,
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

/// Why a command was refused. The first group comes from the wire decoder
/// (exec/command_wire.h), the second from the verifier, the last from the command thread.
enum class CommandReject {
  kNone,             ///< accepted
  // The wire (nothing of the message was used).
  kBadFingerprint,   ///< the first 8 bytes are not command_t's LCM fingerprint (another type, junk)
  kTruncated,        ///< the message ends inside a field
  kBadStringLength,  ///< a string length prefix outside 1..limit+1 (0, negative, huge)
  kBadString,        ///< a string not NUL-terminated, or with a NUL inside
  kTrailingBytes,    ///< bytes after the last field
  // The verifier.
  kMalformed,        ///< unknown command word, sender empty, longer than 64 bytes or not printable ASCII
  kBadMac,           ///< MAC does not match the fields under the key, rig id and channel
  kReplay,           ///< authentic, but counter <= the last counter accepted from this sender
  kStale,            ///< authentic and new, but waited longer than the maximum age since reception
  kStateError,       ///< authentic and new, but the counter could not be persisted (refused so that
                     ///< it cannot be replayed after a restart)
  // The command thread.
  kInternal,         ///< an exception while handling the message (reported; the message is dropped)
};
inline constexpr std::size_t kNumCommandRejects = 12;

/// "none", "bad_fingerprint", "truncated", "bad_string_length", "bad_string", "trailing_bytes",
/// "malformed", "bad_mac", "replay", "stale", "state_error", "internal" (events, telemetry).
[[nodiscard]] const char* toString(CommandReject reject);

/// Longest accepted sender, bytes.
inline constexpr std::size_t kMaxCommandSenderBytes = 64;
/// Longest command word the wire decoder takes, bytes (the valid words have at most 5).
inline constexpr std::size_t kMaxCommandWordBytes = 15;
/// Longest rig id, bytes.
inline constexpr std::size_t kMaxRigIdBytes = 64;
/// Longest channel name, bytes (LCM's LCM_MAX_CHANNEL_NAME_LENGTH).
inline constexpr std::size_t kMaxCommandChannelBytes = 63;

/// "" when `rig_id` is a valid rig id (1..64 printable ASCII), otherwise what is wrong with it,
/// e.g. "is empty", "has the non-printable byte 0x0A at offset 3".
[[nodiscard]] std::string rigIdProblem(std::string_view rig_id);
/// The same for a channel name (1..63 printable ASCII).
[[nodiscard]] std::string channelProblem(std::string_view channel);

/// What a MAC is bound to besides the message fields.
struct CommandScope {
  std::string rig_id;   ///< executive.commands.rig_id of the receiving daemon
  std::string channel;  ///< the LCM channel the command travels on
};

/// The canonical bytes that are signed (see the file comment). No validation: any strings are
/// concatenated as given. Not real-time safe (allocates).
[[nodiscard]] std::string canonicalCommandBytes(const CommandScope& scope, std::string_view command,
                                                std::string_view sender, std::int64_t counter, std::int64_t utime);

/// HMAC-SHA256 of the canonical bytes under key: the value for the message's hmac field (copy the
/// bytes into int8_t hmac[32] unchanged). No validation of the fields, so tests can sign
/// malformed commands; the command-sending tool should check them with parseCommandKind() first.
[[nodiscard]] Digest signCommand(const CommandKey& key, const CommandScope& scope, std::string_view command,
                                 std::string_view sender, std::int64_t counter, std::int64_t utime);

/// A command_t as it came off the wire (exec/command_wire.h decodes it), in fixed-size storage so
/// that decoding never allocates. Fields are unchecked beyond the wire format.
struct CommandMessage {
  std::int64_t utime = 0;
  std::int64_t counter = 0;
  std::array<char, kMaxCommandWordBytes> command_bytes{};
  std::size_t command_size = 0;
  std::array<char, kMaxCommandSenderBytes> sender_bytes{};
  std::size_t sender_size = 0;
  Digest hmac{};

  [[nodiscard]] std::string_view command() const noexcept { return {command_bytes.data(), command_size}; }
  [[nodiscard]] std::string_view sender() const noexcept { return {sender_bytes.data(), sender_size}; }
  /// Sets the two strings; false (and unchanged) when either does not fit its storage.
  bool setText(std::string_view command, std::string_view sender) noexcept;
};

/// The outcome of CommandVerifier::verify().
struct CommandVerdict {
  CommandReject reject = CommandReject::kMalformed;  ///< kNone when accepted
  CommandKind kind = CommandKind::kArm;  ///< the command; meaningful only when accepted()
  /// One line for the event log, e.g. "accepted tare from 'console' counter 12" or
  /// "replay: tare from 'console' counter 11 <= last accepted 12". Fields from the message are
  /// quoted, truncated and non-printable bytes escaped (\xNN), so the text is safe to log.
  std::string detail;

  [[nodiscard]] bool accepted() const noexcept { return reject == CommandReject::kNone; }
};

/// Counters since construction.
struct CommandVerifierStats {
  std::uint64_t accepted = 0;
  std::array<std::uint64_t, kNumCommandRejects> by_reason{};  ///< index: CommandReject (kNone unused)

  [[nodiscard]] std::uint64_t count(CommandReject reason) const noexcept {
    return by_reason[static_cast<std::size_t>(reason)];
  }
  /// Sum of all reject counters.
  [[nodiscard]] std::uint64_t rejected() const noexcept;
};

struct CommandVerifierOptions {
  CommandScope scope;  ///< rig id and channel every MAC is bound to (both checked, see above)
  /// Directory of the counter state file; "" keeps the counters in memory only (tests, tools).
  /// The directory must exist.
  std::string state_dir;
  /// > 0: a command other than stop that waited longer than this between its reception and its
  /// verification (both on the receiver's monotonic clock) is kStale. 0 disables.
  std::int64_t max_age_us = 0;
};

/// Checks received commands and keeps the replay state.
///
/// Order of checks in verify(), first failure wins:
///  1. kMalformed: command word and sender rules. These are syntax checks on fields an attacker
///     chose anyway, so doing them before the MAC leaks nothing about the key; it bounds the work
///     spent on junk (an oversized sender is never hashed) and keeps the detail honest ("unknown
///     command" rather than "bad MAC" for a message that could never be valid).
///  2. kBadMac: HMAC over the canonical bytes (with this verifier's rig id and channel),
///     compared in constant time. Everything below trusts the counter, so it only runs on
///     authentic messages.
///  3. stop: accepted whatever its counter and age (idempotent and safe; refusing it could only
///     keep a platform moving). A stop with a new counter advances the sender's counter (and
///     persists it; a failed write is reported in the detail, the stop is accepted anyway).
///  4. kReplay: counter <= the last counter accepted from this sender.
///  5. kStale: only when max_age_us > 0.
///  6. kStateError: the new counter could not be written to the state file.
/// Only an accepted command advances a counter; every verdict is counted.
///
/// Restart: with a state directory the counters survive restarts (written before verify()
/// returns the acceptance); without one a new verifier accepts any first counter.
///
/// Not real-time safe (allocates, and writes the state file); not thread-safe (one command
/// thread owns it).
class CommandVerifier {
 public:
  static constexpr const char* kStateFileName = "command-counters";

  /// Throws std::invalid_argument for a bad rig id or channel (naming which) or a negative
  /// max_age_us; CommandStateError when state_dir is set but is not a directory, or its counter
  /// file cannot be read or does not parse (naming the file and the line).
  CommandVerifier(CommandKey key, CommandVerifierOptions options);

  /// Checks one message (fields as received). received_us and now_us: the message's reception
  /// and the present on the receiver's monotonic clock, µs (only used with a maximum age).
  /// Never throws (a failure inside is a kInternal verdict); only std::bad_alloc if memory runs
  /// out while building the verdict.
  [[nodiscard]] CommandVerdict verify(std::string_view command, std::string_view sender, std::int64_t counter,
                                      std::int64_t utime, std::span<const std::uint8_t, 32> hmac,
                                      std::int64_t received_us, std::int64_t now_us);
  [[nodiscard]] CommandVerdict verify(const CommandMessage& message, std::int64_t received_us, std::int64_t now_us);

  /// Counts a message refused before verification (a wire decoder reason, kInternal) and returns
  /// its verdict with `detail`.
  CommandVerdict refuse(CommandReject reason, std::string detail);

  /// The last counter accepted from `sender` (restored from the state file or accepted since);
  /// nullopt when there is none.
  [[nodiscard]] std::optional<std::int64_t> lastAcceptedCounter(std::string_view sender) const;
  /// Every sender's last accepted counter.
  [[nodiscard]] const std::map<std::string, std::int64_t, std::less<>>& counters() const noexcept {
    return counters_;
  }

  [[nodiscard]] const CommandVerifierStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const CommandVerifierOptions& options() const noexcept { return options_; }
  /// `<state_dir>/command-counters`, or "" without a state directory.
  [[nodiscard]] const std::string& statePath() const noexcept { return state_path_; }

 private:
  CommandVerdict reject(CommandReject reason, std::string detail);
  CommandVerdict verifyChecked(std::string_view command, std::string_view sender, std::int64_t counter,
                               std::int64_t utime, std::span<const std::uint8_t, 32> hmac, std::int64_t received_us,
                               std::int64_t now_us);
  /// Writes counters_ with `sender` at `counter` (throws CommandStateError); commits it to
  /// counters_ only when the write succeeded.
  void advance(std::string_view sender, std::int64_t counter);

  CommandKey key_;
  CommandVerifierOptions options_;
  std::string state_path_;
  std::map<std::string, std::int64_t, std::less<>> counters_;
  CommandVerifierStats stats_;
};

/// Reads a counter state file (format above). nullopt when the file does not exist; throws
/// CommandStateError naming the file (and the line) when it cannot be read or does not parse.
[[nodiscard]] std::optional<std::map<std::string, std::int64_t, std::less<>>> readCommandCounters(
    const std::string& path);
/// The text of a counter state file for `counters`.
[[nodiscard]] std::string formatCommandCounters(const std::map<std::string, std::int64_t, std::less<>>& counters);

/// Replaces the file at `path` with `content` atomically: writes `path.tmp` (mode `mode`),
/// fsyncs it, renames it over `path` and fsyncs the directory, so that a crash leaves either the
/// old or the new content. Throws CommandStateError naming the path and the system's reason.
void writeFileAtomically(const std::string& path, std::string_view content, mode_t mode = 0600);

}  // namespace dockhil::exec
