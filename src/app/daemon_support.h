#pragma once
// dockhild's plumbing around exec::Executive: the telemetry sink (LCM publisher, event log to
// stdout from a non-real-time thread, the run's force/velocity record for the summary) and the
// LCM command listener (HMAC-verified commands into the executive's mailbox).
#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "dockhil/config/rig_config.h"
#include "dockhil/exec/command_auth.h"
#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_timing.h"
#include "dockhil/exec/realtime.h"
#include "dockhil/telemetry/publisher.h"
#include "dockhil/telemetry/spsc_ring.h"
#include "dockhil/validation/analysis.h"

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm
namespace dockhil_lcm {
class command_t;
}

namespace dockhil::app {

/// exec::TelemetrySink for the daemon. onTick/onEvent are real-time safe (ring pushes and the
/// streaming contact analyser); the printer thread writes events to stdout.
class DaemonSink final : public exec::TelemetrySink {
 public:
  DaemonSink(const config::RigConfig& cfg, const model::StewartGeometry& geometry);
  ~DaemonSink() override;
  void start();
  void stop();
  void onTick(const telemetry::TelemetrySample& r) noexcept override;
  void onEvent(const telemetry::TelemetryEvent& e) noexcept override;

  /// The run summary as JSON (states, fault, contact metrics, loop figures, counters).
  /// io: CAN-in to CAN-out latency (free clock only; empty otherwise).
  [[nodiscard]] std::string summaryJson(const exec::Executive& ex, const exec::LoopFigures& loop,
                                        const exec::RealtimeReport& rt, const exec::DurationHistogram& io) const;
  /// "R 1.000137, wnc 25.81 rad/s (e_r 0.014 %, e_f 0.034 %)" or why there is none.
  [[nodiscard]] std::string resultLine() const;
  [[nodiscard]] const telemetry::Publisher* publisher() const { return publisher_.get(); }

 private:
  [[nodiscard]] validation::Metrics metrics() const;
  void printLoop();

  config::RigConfig cfg_;
  model::StewartGeometry geometry_;
  std::unique_ptr<telemetry::Publisher> publisher_;
  telemetry::SpscRing<telemetry::TelemetryEvent> log_;
  std::thread printer_;
  std::atomic<bool> stop_{false};
  validation::ContactAnalyser contact_;  ///< streaming: memory constant in the run's length
  bool was_running_ = false;
};

/// Receives dockhil_lcm::command_t on executive.commands.channel, verifies the HMAC with the key
/// file's key and the replay counter, and hands accepted commands to the executive; rejected
/// ones are counted and reported (as events, by the executive's tick). Without a key file
/// nothing is subscribed: commands over LCM are refused.
class CommandListener {
 public:
  CommandListener(const config::RigConfig& cfg, exec::Executive& ex, DaemonSink& sink);
  ~CommandListener();
  void start();
  void stop();
  /// Handles one message (also used by tests without LCM).
  void handle(const dockhil_lcm::command_t& msg);

 private:
  static void onMessageThunk(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                             const dockhil_lcm::command_t* msg, CommandListener* self);
  void loop();
  config::RigConfig cfg_;
  exec::Executive& ex_;
  std::unique_ptr<exec::CommandVerifier> verifier_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

}  // namespace dockhil::app
