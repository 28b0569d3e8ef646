// dockhil-vrig's drive report (vrig_watch.h).
#include "vrig_watch.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "dockhil/io/canopen.h"

namespace dockhil::app {

bool HeartbeatSpyPort::receive(io::CanFrame& out) {
  if (!inner_.receive(out)) return false;
  // Classic or CAN FD (CiA 1301: on an fd_frames bus the heartbeat is an FD data frame, the same byte).
  if (!out.error && !out.extended && !out.rtr && out.id == heartbeat_id_ && out.len >= 1) {
    last_s_ = rig_ != nullptr ? rig_->time() : -1.0;
    ++count_;
  }
  return true;
}

DriveWatch::DriveWatch(const config::RigConfig& cfg, const model::StewartKinematics& kinematics,
                       const std::vector<io::CanPort*>& ports) {
  const std::uint32_t hb_id = io::kCobHeartbeatBase + cfg.can.master.master_node_id;
  for (io::CanPort* p : ports) {
    spies_.push_back(std::make_unique<HeartbeatSpyPort>(*p, hb_id));
    spied_.push_back(spies_.back().get());
  }
  drives_.resize(model::kNumLegs);
  for (int i = 0; i < model::kNumLegs; ++i) {
    auto& d = drives_[static_cast<std::size_t>(i)];
    d.bus = cfg.can.master.drives[static_cast<std::size_t>(i)].port;
    d.min_m = kinematics.geometry().legs[static_cast<std::size_t>(i)].min_length_m;
    d.max_m = kinematics.geometry().legs[static_cast<std::size_t>(i)].max_length_m;
  }
}

void DriveWatch::attach(const vrig::VirtualRig& rig) {
  // A rig replacing another (dockhil-vrig's case change) is a new session whatever its own
  // restart count: the old rig's sessions carry on in session(), its records go.
  if (rig_ != nullptr && rig_ != &rig) session_base_ += rig_->sessionRestarts();
  rig_ = &rig;
  for (auto& s : spies_) s->setRig(&rig);
  newSession();
  session_restarts_ = rig.sessionRestarts();
}

void DriveWatch::newSession() {
  for (auto& d : drives_) {
    Drive fresh;
    fresh.bus = d.bus;
    fresh.min_m = d.min_m;
    fresh.max_m = d.max_m;
    d = fresh;
  }
  for (auto& sp : spies_) sp->newSession();
  all_stopped_s_ = -1.0;
  last_t_ = -1.0;
}

bool DriveWatch::observe(bool quiet) {
  if (rig_ == nullptr) return false;
  if (rig_->sessionRestarts() != session_restarts_) {
    // A new master session: the drives re-booted at rig time 0; what the last one did is its own.
    session_restarts_ = rig_->sessionRestarts();
    newSession();
  }
  const double t = rig_->time();
  if (last_t_ >= 0.0 && t - last_t_ > max_step_s_) max_step_s_ = t - last_t_;
  last_t_ = t;
  bool any = false, all = true;
  for (int i = 0; i < model::kNumLegs; ++i) {
    auto& d = drives_[static_cast<std::size_t>(i)];
    const vrig::EmulatedDrive& drive = rig_->drive(i);
    const io::Cia402State st = drive.state();
    if (st == io::Cia402State::kOperationEnabled) {
      d.enabled = true;
    } else if (d.enabled && !d.stopped) {
      d.stopped = true;
      d.stopped_s = t;
      d.stop_state = st;
      d.stop_error = drive.errorCode();
      d.stop_length_m = drive.actualLength();
      d.last_hb_at_stop_s = spies_[static_cast<std::size_t>(d.bus)]->lastHeartbeatS();
      if (!quiet) {
        // A following error's size and time beyond the window when it was raised, and the rig's
        // longest step between two looks so far: a stalled rig process, not a stalled master.
        char why[160] = "";
        if (d.stop_error == io::kEmcyFollowingError)
          std::snprintf(why, sizeof why, "; |demand - leg| %.3f mm for %.1f ms", 1e3 * drive.followingErrorAtFault(),
                        1e3 * drive.followingErrorDurationAtFault());
        std::printf("dockhil-vrig: drive %d (node %u) stopped at rig time %.4f s: %s, error 0x%04X, %.1f ms after "
                    "the master's last heartbeat%s; the rig's longest step %.1f ms\n",
                    i + 1, static_cast<unsigned>(drive.nodeId()), t, io::toString(st), d.stop_error,
                    d.last_hb_at_stop_s >= 0.0 ? 1e3 * (t - d.last_hb_at_stop_s) : -1.0, why, 1e3 * max_step_s_);
        std::fflush(stdout);
      }
    }
    if (d.enabled) any = true;
    if (d.enabled && !d.stopped) all = false;
  }
  const bool done = any && all;
  if (done && all_stopped_s_ < 0.0) all_stopped_s_ = t;
  return done;
}

namespace {

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

}  // namespace

std::string DriveWatch::json() const {
  std::string j = "{\n";
  if (rig_ == nullptr) return j + "}\n";
  const vrig::RigStats& s = rig_->stats();
  j += "  \"session\": " + std::to_string(session()) + ",\n";
  j += "  \"rig_time_s\": " + num(rig_->time()) + ",\n";
  j += std::string("  \"clock\": \"") + (rig_->lockstep() ? "lockstep" : "free") + "\",\n";
  j += "  \"went_free_s\": " + (went_free_s_ >= 0.0 ? num(went_free_s_) : std::string("null")) + ",\n";
  j += "  \"max_step_s\": " + num(max_step_s_) + ",\n";
  j += "  \"all_stopped_s\": " + (all_stopped_s_ >= 0.0 ? num(all_stopped_s_) : std::string("null")) + ",\n";
  j += "  \"rounds\": " + std::to_string(s.ticks) + ",\n";
  j += "  \"frames_received\": " + std::to_string(s.frames_received) + ",\n";
  j += "  \"faults_fired\": " + std::to_string(s.faults_fired) + ",\n";
  // The compliant mount's contact force beyond sensor.range_force_N (the F/T device reports
  // saturation from then on): when it first happened in this session, or null.
  const model::PlatformMechanics::MountOverload& o = rig_->mechanics().mountOverload();
  if (o.count > 0)
    j += "  \"mount_overload\": {\"count\": " + std::to_string(o.count) + ", \"first_time_s\": " + num(o.first_time_s) +
         ", \"first_force_N\": " + num(o.first_force_N) + ", \"limit_N\": " + num(o.limit_N) + "},\n";
  else
    j += "  \"mount_overload\": null,\n";
  j += "  \"drives\": [\n";
  for (int i = 0; i < model::kNumLegs; ++i) {
    const auto& d = drives_[static_cast<std::size_t>(i)];
    const vrig::EmulatedDrive& drive = rig_->drive(i);
    const auto& spy = *spies_[static_cast<std::size_t>(d.bus)];
    char b[160];
    j += "    {";
    std::snprintf(b, sizeof b, "\"leg\": %d, \"node\": %u, \"bus\": %d, ", i + 1, static_cast<unsigned>(drive.nodeId()),
                  d.bus);
    j += b;
    j += std::string("\"state\": \"") + io::toString(drive.state()) + "\", ";
    j += std::string("\"nmt\": \"") + io::toString(drive.nmtState()) + "\", ";
    j += "\"error_code\": " + std::to_string(drive.errorCode()) + ", ";
    j += "\"consumer_heartbeat_ms\": " + std::to_string(drive.consumerHeartbeat() & 0xFFFFU) + ", ";
    j += "\"consumer_node\": " + std::to_string((drive.consumerHeartbeat() >> 16) & 0xFFU) + ", ";
    j += "\"master_heartbeats\": " + std::to_string(spy.heartbeats()) + ", ";
    j += "\"last_master_heartbeat_s\": " + (spy.lastHeartbeatS() >= 0.0 ? num(spy.lastHeartbeatS()) : "null") + ", ";
    j += std::string("\"was_enabled\": ") + (d.enabled ? "true" : "false") + ", ";
    if (d.stopped) {
      j += "\"stopped_s\": " + num(d.stopped_s) + ", ";
      j += std::string("\"stop_state\": \"") + io::toString(d.stop_state) + "\", ";
      j += "\"stop_error_code\": " + std::to_string(d.stop_error) + ", ";
      j += "\"last_master_heartbeat_at_stop_s\": " +
           (d.last_hb_at_stop_s >= 0.0 ? num(d.last_hb_at_stop_s) : std::string("null")) + ", ";
      j += "\"length_at_stop_m\": " + num(d.stop_length_m) + ", ";
    } else {
      j += "\"stopped_s\": null, \"stop_state\": null, \"stop_error_code\": null, "
           "\"last_master_heartbeat_at_stop_s\": null, \"length_at_stop_m\": null, ";
    }
    j += "\"length_m\": " + num(drive.actualLength()) + ", ";
    j += "\"min_length_m\": " + num(d.min_m) + ", \"max_length_m\": " + num(d.max_m) + "}";
    j += i + 1 < model::kNumLegs ? ",\n" : "\n";
  }
  j += "  ]\n}\n";
  return j;
}

}  // namespace dockhil::app
