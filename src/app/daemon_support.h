#pragma once
// dockhild's plumbing around exec::Executive: the telemetry sink (LCM publisher, event log to
// stdout from a non-real-time thread, the run's force/velocity record for the summary). The LCM
// command listener is in command_listener.h.
#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "dockhil/config/rig_config.h"
#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_timing.h"
#include "dockhil/exec/realtime.h"
#include "dockhil/telemetry/publisher.h"
#include "dockhil/telemetry/spsc_ring.h"
#include "dockhil/validation/analysis.h"
#include "thread_failure.h"

namespace dockhil::app {

/// exec::TelemetrySink for the daemon. onTick/onEvent are real-time safe (ring pushes and the
/// streaming contact analyser); the printer thread writes events to stdout. An exception that
/// escapes the printer or the publisher thread is reported to `failure` (may be null).
class DaemonSink final : public exec::TelemetrySink {
 public:
  DaemonSink(const config::RigConfig& cfg, const model::StewartGeometry& geometry, ThreadFailure* failure = nullptr);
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
  ThreadFailure* failure_;
  std::unique_ptr<telemetry::Publisher> publisher_;
  telemetry::SpscRing<telemetry::TelemetryEvent> log_;
  std::thread printer_;
  std::atomic<bool> stop_{false};
  validation::ContactAnalyser contact_;  ///< streaming: memory constant in the run's length
  bool was_running_ = false;
};

}  // namespace dockhil::app
