#pragma once
/// @file realtime.h
/// Real-time set-up of the daemon's process and loop thread: memory locked (mlockall), stack
/// prefaulted, SCHED_FIFO priority, CPU affinity. On the rig every setting is enforced (a
/// failure refuses to run and says which setting and why); CI and developer machines allow it
/// off with `executive.realtime.enforce: false`, and the report says what was not applied.

#include "dockhil/error.h"
#include <stdexcept>
#include <string>
#include <vector>

#include "dockhil/config/exec_config.h"

namespace dockhil::exec {

struct RealtimeReport {
  bool memory_locked = false;
  bool scheduler_set = false;
  bool affinity_set = false;
  int stack_prefaulted_kib = 0;
  std::vector<std::string> problems;  ///< one line per setting that could not be applied
  [[nodiscard]] std::string summary() const;
};

class RealtimeError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

/// Applies `cfg` to the calling thread (and the process's memory). Throws RealtimeError listing
/// every problem when cfg.enforce and anything failed. Not real-time safe (call once at start).
RealtimeReport setupRealtime(const config::RealtimeConfig& cfg);

}  // namespace dockhil::exec
