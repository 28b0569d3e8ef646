#pragma once
// dockhild's helper threads (command listener, telemetry publisher, event printer) must not die
// silently: an exception that escapes one is reported here, which stops the executive at once
// (quick stop) and makes the daemon exit with kExitThread after the loop's orderly end.
#include <atomic>
#include <exception>
#include <functional>
#include <string>

namespace dockhil::app {

/// dockhild's exit status after a helper thread failed.
inline constexpr int kExitThread = 6;

/// The first exception that escaped a helper thread. Any thread may report; the first report
/// wins, later ones are only printed.
class ThreadFailure {
 public:
  /// on_failure runs once, on the first failing thread, after the cause is recorded (the daemon:
  /// Executive::requestStop(true) and leave the loop). It must not throw.
  explicit ThreadFailure(std::function<void()> on_failure = {});

  /// Records "<thread> thread: <what>" (the first report only), prints it on stderr and runs
  /// on_failure (the first report only). Never throws.
  void report(const char* thread, const char* what) noexcept;
  [[nodiscard]] bool failed() const noexcept { return state_.load(std::memory_order_acquire) == 2; }
  /// The first report, e.g. "command listener thread: LCM handleTimeout failed"; "" if none.
  [[nodiscard]] std::string cause() const;

 private:
  std::function<void()> on_failure_;
  std::atomic<int> state_{0};  ///< 0 none, 1 a report is being recorded, 2 recorded
  char cause_[512] = {};
};

/// Runs body() and reports whatever escapes it to `failure` (std::exception: its what(); anything
/// else: "unknown exception"). Never throws. failure may be null: the cause is printed only.
template <class Body>
void runGuarded(ThreadFailure* failure, const char* thread, Body&& body) noexcept {
  const char* what = nullptr;
  std::string text;
  try {
    body();
    return;
  } catch (const std::exception& e) {
    try {
      text = e.what();
      what = text.c_str();
    } catch (...) {
      what = "exception (what() could not be copied)";
    }
  } catch (...) {
    what = "unknown exception (not a std::exception)";
  }
  if (failure != nullptr) {
    failure->report(thread, what);
  } else {
    ThreadFailure unattached;
    unattached.report(thread, what);
  }
}

}  // namespace dockhil::app
