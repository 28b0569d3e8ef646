#pragma once
/// @file vrig_watch.h
/// What dockhil-vrig reports about its drives for the end-to-end fault tests (test/vcan): when
/// each emulated drive stopped (left Operation Enabled, e.g. to fault on its heartbeat consumer
/// 0x1016 or to quick stop active), how long after the master's last heartbeat on its bus, where
/// its leg was then and where it is at the end. dockhil-vrig's --report FILE writes it as JSON,
/// --exit-after-stop S ends the rig S seconds of rig time after every drive enabled in the
/// current master session stopped.
///
/// Per master session: a new session (the master's boot-up restarts a lockstep rig, rig time 0,
/// VirtualRig::sessionRestarts()) starts the drives' records afresh, so that the stops of one
/// session (its master's orderly shutdown) never count in the next (whose rig time starts again
/// from 0); the report is that of the last session.
///
/// The master's heartbeats are seen by wrapping each bus's port (HeartbeatSpyPort): the frames
/// the rig drains pass through unchanged, those with the master's heartbeat id are time-stamped
/// with the rig time at which the drives receive them. Observation only: nothing here changes
/// what the rig does. Not part of the real-time path of anything (the virtual rig is a test tool).

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "dockhil/config/rig_config.h"
#include "dockhil/io/can_port.h"
#include "dockhil/model/stewart.h"
#include "dockhil/vrig/virtual_rig.h"

namespace dockhil::app {

/// A CanPort that forwards to another and notes the rig time of every master heartbeat it
/// delivers (id 0x700 + master node, a classic or CAN FD data frame: CiA 1301 sends heartbeats
/// as FD frames on fd_frames buses).
class HeartbeatSpyPort final : public io::CanPort {
 public:
  HeartbeatSpyPort(io::CanPort& inner, std::uint32_t heartbeat_id) : inner_(inner), heartbeat_id_(heartbeat_id) {}
  /// The rig whose time stamps the heartbeats (set once it exists; until then they get -1).
  void setRig(const vrig::VirtualRig* rig) { rig_ = rig; }

  bool receive(io::CanFrame& out) override;
  bool send(const io::CanFrame& frame) override { return inner_.send(frame); }
  [[nodiscard]] const io::CanStats& stats() const override { return inner_.stats(); }
  [[nodiscard]] std::string_view name() const override { return inner_.name(); }

  /// Rig time of the last master heartbeat received, s; -1 when none came.
  [[nodiscard]] double lastHeartbeatS() const { return last_s_; }
  [[nodiscard]] std::uint64_t heartbeats() const { return count_; }
  /// Forgets the heartbeats seen (a new master session: the rig time restarted).
  void newSession() {
    last_s_ = -1.0;
    count_ = 0;
  }

 private:
  io::CanPort& inner_;
  std::uint32_t heartbeat_id_;
  const vrig::VirtualRig* rig_ = nullptr;
  double last_s_ = -1.0;
  std::uint64_t count_ = 0;
};

/// Follows the six drives of a VirtualRig (call observe() after every poll/advance) and writes
/// the report.
class DriveWatch {
 public:
  /// Wraps every port of `ports` (bus i = cfg.can.buses[i]); use ports() for the rig. The stroke
  /// limits are the URDF's (kinematics.geometry()).
  DriveWatch(const config::RigConfig& cfg, const model::StewartKinematics& kinematics,
             const std::vector<io::CanPort*>& ports);
  [[nodiscard]] const std::vector<io::CanPort*>& ports() const { return spied_; }
  /// Follows `rig` from now on: a new session (the drives' records, heartbeats and stop time
  /// cleared, the rig's present sessionRestarts() taken as this session's), also when `rig`
  /// replaces another rig (a case change) that ran sessions of its own.
  void attach(const vrig::VirtualRig& rig);

  /// Notes state changes at the rig's present time; prints one line per drive that stops unless
  /// quiet. Returns true once every drive that was enabled in this master session has stopped
  /// (false while none was). A new session (the rig's sessionRestarts() changed) first clears
  /// the records of the previous one.
  bool observe(bool quiet);
  /// Notes that a lockstep rig went on in real time from rig time t_s (--free-after-idle).
  void wentFree(double t_s) { went_free_s_ = t_s; }
  /// True once some drive was in Operation Enabled.
  [[nodiscard]] bool anyEnabled() const {
    for (const auto& d : drives_)
      if (d.enabled) return true;
    return false;
  }
  /// Rig time at which the last enabled drive of this session stopped; -1 while not all have.
  [[nodiscard]] double allStoppedS() const { return all_stopped_s_; }
  /// The master session observed, from 1 (1 + the session restarts of this rig and of the rigs
  /// it replaced).
  [[nodiscard]] int session() const { return session_base_ + session_restarts_ + 1; }
  /// The report as JSON (the master session, rig time, clock, the rig time it went on in real time, the largest rig-time step between two observations,
  /// the rig's counters, the compliant mount's overload (`mount_overload`: its count, first time,
  /// force and the limit, or null), per drive: node, bus, state, NMT state, error code, consumer heartbeat
  /// entry, master heartbeats, stop time, state and error at the stop, lengths then and now, the
  /// stroke limits).
  [[nodiscard]] std::string json() const;

 private:
  struct Drive {
    int bus = 0;
    bool enabled = false;        ///< was in Operation Enabled at some observation
    bool stopped = false;        ///< left it afterwards
    double stopped_s = -1.0;
    io::Cia402State stop_state = io::Cia402State::kUnknown;
    std::uint16_t stop_error = 0;
    double stop_length_m = 0.0;
    double last_hb_at_stop_s = -1.0;
    double min_m = 0.0, max_m = 0.0;
  };
  const vrig::VirtualRig* rig_ = nullptr;
  std::vector<std::unique_ptr<HeartbeatSpyPort>> spies_;
  std::vector<io::CanPort*> spied_;
  std::vector<Drive> drives_;
  double last_t_ = -1.0, max_step_s_ = 0.0;
  double all_stopped_s_ = -1.0;
  double went_free_s_ = -1.0;
  int session_restarts_ = 0;  ///< the rig's sessionRestarts() at the last observation
  int session_base_ = 0;      ///< session restarts of the rigs attach() replaced
  void newSession();          ///< forgets the records of the session before
};

}  // namespace dockhil::app
