#pragma once
// dockhil command: an operator command (arm, start, stop, reset, tare) signed with HMAC-SHA256
// under the key file, bound to the rig id and the channel, and published on LCM
// (dockhil_lcm::command_t). The counter comes from the sender's own counter file, not from its
// clock, so a console whose clock was stepped back is not refused as a replay.
#include <cstdint>
#include <optional>
#include <string>

namespace dockhil::app {

struct CommandRequest {
  std::string command;
  std::string key_file;
  std::string rig_id;  ///< the daemon's executive.commands.rig_id (required)
  std::string sender = "dockhil-cli";
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::string channel = "DOCKHIL_COMMAND";
  /// Explicit counter; nullopt: the counter file's last value + 1. Either way the counter file
  /// ends up holding max(its value, the counter sent).
  std::optional<std::int64_t> counter;
  std::string counter_file;   ///< "" = defaultCounterFile()
  int repeat = 1;             ///< publish the same message this many times (tests: replay)
  bool corrupt_mac = false;   ///< tests: flip one MAC bit
};

/// $XDG_STATE_HOME/dockhil/command-counter when XDG_STATE_HOME is an absolute path, else
/// $HOME/.local/state/dockhil/command-counter; std::runtime_error when neither is set.
[[nodiscard]] std::string defaultCounterFile();

/// The next counter from the counter file at `path`, which is updated (atomically, fsync'ed)
/// before this returns, under an exclusive lock (flock on `path`.lock) so that concurrent senders
/// never use the same counter. A missing file starts at the wall clock in µs (above any counter of
/// the older clock-based senders); `explicit_counter` is used as given (the file keeps the
/// larger). Missing parent directories are created (mode 0700). std::runtime_error naming the
/// file when it cannot be read, is corrupt, or cannot be written.
[[nodiscard]] std::int64_t nextCommandCounter(const std::string& path, std::optional<std::int64_t> explicit_counter);

/// Checks the request (UsageError naming the bad field: command word, sender, rig id, channel,
/// repeat), draws the counter, signs and publishes; throws exec::CommandKeyError for a bad key
/// file, std::runtime_error for a counter file or LCM failure. Returns 0.
int sendCommand(const CommandRequest& request);

}  // namespace dockhil::app
