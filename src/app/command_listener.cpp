#include "command_listener.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <utility>

#include <lcm/lcm-cpp.hpp>

#include "dockhil/exec/command_wire.h"

namespace dockhil::app {

namespace {

std::int64_t monotonicUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::int64_t wallUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

std::unique_ptr<exec::CommandVerifier> makeCommandVerifier(const config::RigConfig& cfg) {
  const auto& c = cfg.executive.commands;
  if (c.key_file.empty() || cfg.executive.telemetry.url.empty()) return nullptr;
  std::optional<exec::CommandKey> key;
  try {
    key.emplace(exec::loadCommandKey(c.key_file));
  } catch (const exec::CommandKeyError& e) {
    throw config::ConfigError(cfg.file + ": executive.commands.key_file: " + e.what());
  }
  if (c.state_dir.empty()) {
    throw config::ConfigError(cfg.file + ": executive.commands.state_dir: expected a directory for the command "
                              "counters when key_file is set (or dockhild --state-dir DIR)");
  }
  exec::CommandVerifierOptions o;
  o.scope.rig_id = c.rig_id;
  o.scope.channel = c.channel;
  o.state_dir = c.state_dir;
  o.max_age_us = kCommandMaxQueueAgeUs;
  try {
    return std::make_unique<exec::CommandVerifier>(std::move(*key), std::move(o));
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError(cfg.file + ": executive.commands: " + e.what());
  }
}

CommandListener::CommandListener(std::string url, std::string channel, std::unique_ptr<exec::CommandVerifier> verifier,
                                 CommandTarget& target, ThreadFailure* failure, lcm::LCM* lcm)
    : url_(std::move(url)),
      channel_(std::move(channel)),
      verifier_(std::move(verifier)),
      target_(target),
      failure_(failure),
      lcm_(lcm) {
  if (!verifier_) return;
  if (lcm_ == nullptr) {
    own_lcm_ = std::make_unique<lcm::LCM>(url_);
    if (!own_lcm_->good()) throw std::runtime_error("LCM: cannot open " + url_ + " for commands");
    lcm_ = own_lcm_.get();
  }
  // The raw form: the bytes reach decodeCommand(), never the generated command_t::decode().
  // (subscribeFunction, not subscribe(): LCM 1.3.1's member-function form crashes under
  // -fsanitize=undefined.)
  lcm_->subscribeFunction(channel_, &CommandListener::onRaw, this);
}

CommandListener::~CommandListener() { stop(); }

void CommandListener::start() {
  if (!verifier_ || thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { runGuarded(failure_, "command listener", [this] { loop(); }); });
}

void CommandListener::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void CommandListener::loop() {
  while (!stop_.load()) {
    const int rc = lcm_->handleTimeout(50);
    if (pending_) {
      std::exception_ptr e = std::exchange(pending_, nullptr);
      std::rethrow_exception(e);
    }
    if (rc < 0) throw std::runtime_error("LCM handleTimeout() failed on " + url_ + " (command channel " + channel_ + ")");
  }
}

void CommandListener::onRaw(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/, CommandListener* self) {
  // Called from LCM's C dispatch: nothing may unwind through it.
  try {
    self->handleBytes(rbuf->data, rbuf->data_size, rbuf->recv_utime);
  } catch (...) {
    if (!self->pending_) self->pending_ = std::current_exception();
  }
}

exec::CommandVerdict CommandListener::screen(const void* data, std::size_t size, std::int64_t recv_utime) noexcept {
  try {
    exec::CommandMessage m;
    const exec::CommandDecodeStatus st = exec::decodeCommand(data, size, m);
    if (!st.ok()) return verifier_->refuse(st.reject, exec::describe(st));
    // The reception on the monotonic clock: now, less how long ago the kernel received it.
    const std::int64_t now = monotonicUs();
    const std::int64_t queued = recv_utime > 0 ? std::max<std::int64_t>(0, wallUs() - recv_utime) : 0;
    return verifier_->verify(m, now - queued, now);
  } catch (const std::exception& e) {
    try {
      return verifier_->refuse(exec::CommandReject::kInternal, std::string("internal: ") + e.what());
    } catch (...) {
    }
  } catch (...) {
    try {
      return verifier_->refuse(exec::CommandReject::kInternal, "internal: unknown exception");
    } catch (...) {
    }
  }
  exec::CommandVerdict v;  // out of memory even for the verdict's text
  v.reject = exec::CommandReject::kInternal;
  return v;
}

exec::CommandVerdict CommandListener::handleBytes(const void* data, std::size_t size, std::int64_t recv_utime) {
  if (!verifier_) {
    exec::CommandVerdict v;
    v.reject = exec::CommandReject::kInternal;
    v.detail = "no command key: commands over LCM are off";
    return v;
  }
  exec::CommandVerdict v = screen(data, size, recv_utime);
  if (v.accepted()) {
    target_.accepted(v);
  } else {
    target_.rejected(v);
  }
  return v;
}

}  // namespace dockhil::app
