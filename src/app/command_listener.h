#pragma once
// dockhild's command thread: receives dockhil_lcm::command_t on executive.commands.channel as raw
// bytes, decodes them with exec::decodeCommand (never the generated decoder: see
// exec/command_wire.h), verifies them with exec::CommandVerifier (MAC bound to the rig id and the
// channel, replay counters persisted in the state directory) and hands accepted commands to a
// CommandTarget (the executive). Every refused message is counted there with its reason.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <string>
#include <thread>

#include "dockhil/config/rig_config.h"
#include "dockhil/exec/command_auth.h"
#include "dockhil/exec/executive.h"
#include "thread_failure.h"

namespace lcm {
class LCM;
struct ReceiveBuffer;
}  // namespace lcm

namespace dockhil::app {

/// Where the listener delivers verdicts: the executive in the daemon, a recorder in tests.
/// Called on the command thread.
class CommandTarget {
 public:
  virtual ~CommandTarget() = default;
  virtual void accepted(const exec::CommandVerdict& verdict) = 0;
  virtual void rejected(const exec::CommandVerdict& verdict) = 0;
};

/// Executive::command() and Executive::commandRejected() (lock-free mailboxes; the next tick
/// acts and reports).
class ExecutiveTarget final : public CommandTarget {
 public:
  explicit ExecutiveTarget(exec::Executive& ex) : ex_(ex) {}
  void accepted(const exec::CommandVerdict& v) override { ex_.command(v.kind); }
  void rejected(const exec::CommandVerdict& v) override { ex_.commandRejected(v.reject); }

 private:
  exec::Executive& ex_;
};

/// Longest a command other than stop may wait between its reception (the kernel's timestamp,
/// as LCM reports it) and its verification on the command thread: a backlog held up by a slow
/// state-file write is refused as stale rather than acted on seconds late.
inline constexpr std::int64_t kCommandMaxQueueAgeUs = 2'000'000;

/// The verifier for the configuration's command section, or nullptr when commands over LCM are
/// off (no key file, or no LCM URL). Loads the key (config::ConfigError naming the config file
/// and executive.commands.key_file), checks the rig id and channel (config::ConfigError), and
/// restores the replay counters from executive.commands.state_dir (exec::CommandStateError
/// naming the directory or the file and the line).
[[nodiscard]] std::unique_ptr<exec::CommandVerifier> makeCommandVerifier(const config::RigConfig& cfg);

class CommandListener {
 public:
  /// Subscribes `channel` on `lcm` (not owned; must outlive the listener), or on its own LCM
  /// instance at `url` when lcm is null (std::runtime_error naming the URL if it cannot be
  /// opened). Without a verifier nothing is subscribed and start() does nothing. A failure of the
  /// command thread is reported to `failure` (may be null: printed only).
  CommandListener(std::string url, std::string channel, std::unique_ptr<exec::CommandVerifier> verifier,
                  CommandTarget& target, ThreadFailure* failure, lcm::LCM* lcm = nullptr);
  ~CommandListener();
  CommandListener(const CommandListener&) = delete;
  CommandListener& operator=(const CommandListener&) = delete;

  /// Starts the command thread (normal priority; it inherits the caller's signal mask).
  void start();
  /// Stops and joins the command thread.
  void stop();
  [[nodiscard]] bool active() const noexcept { return verifier_ != nullptr; }

  /// Handles one message as received: `size` bytes at `data`, LCM's reception time `recv_utime`
  /// (wall clock, µs; <= 0 unknown). Nothing the bytes contain can make it throw: undecodable,
  /// malformed, forged, replayed or stale messages are refused verdicts, given to the target's
  /// rejected(), and an exception inside decoding or verification is a kInternal refusal. Only
  /// what the target itself throws propagates. Command thread only (or a test's thread while the
  /// command thread is not running).
  exec::CommandVerdict handleBytes(const void* data, std::size_t size, std::int64_t recv_utime);

  /// The verifier (counters, statistics); read it only while the command thread is stopped.
  [[nodiscard]] const exec::CommandVerifier* verifier() const noexcept { return verifier_.get(); }

 private:
  static void onRaw(const lcm::ReceiveBuffer* rbuf, const std::string& channel, CommandListener* self);
  exec::CommandVerdict screen(const void* data, std::size_t size, std::int64_t recv_utime) noexcept;
  void loop();

  std::string url_;
  std::string channel_;
  std::unique_ptr<exec::CommandVerifier> verifier_;
  CommandTarget& target_;
  ThreadFailure* failure_;
  std::unique_ptr<lcm::LCM> own_lcm_;
  lcm::LCM* lcm_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  /// What a handler threw inside LCM's dispatch (C code must not be unwound): rethrown on the
  /// command thread once handleTimeout() returns.
  std::exception_ptr pending_;
};

}  // namespace dockhil::app
