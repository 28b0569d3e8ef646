#include "thread_failure.h"

#include <cstdio>
#include <utility>

namespace dockhil::app {

ThreadFailure::ThreadFailure(std::function<void()> on_failure) : on_failure_(std::move(on_failure)) {}

void ThreadFailure::report(const char* thread, const char* what) noexcept {
  std::fprintf(stderr, "dockhild: %s thread failed: %s; quick stop, exit %d\n", thread, what, kExitThread);
  std::fflush(stderr);
  int expected = 0;
  if (!state_.compare_exchange_strong(expected, 1, std::memory_order_acq_rel)) return;  // not the first
  std::snprintf(cause_, sizeof cause_, "%s thread: %s", thread, what);
  state_.store(2, std::memory_order_release);
  if (on_failure_) {
    try {
      on_failure_();
    } catch (...) {
      std::fputs("dockhild: the thread-failure action threw\n", stderr);
    }
  }
}

std::string ThreadFailure::cause() const { return failed() ? std::string(cause_) : std::string(); }

}  // namespace dockhil::app
