#include "dockhil/vrig/virtual_rig.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

#include "dockhil/io/canopen.h"
#include "dockhil/io/rig_case.h"

namespace dockhil::vrig {

namespace {

constexpr double kTimeEps = 1e-9;  // s

struct KindName {
  Fault::Kind kind;
  const char* name;
};
constexpr KindName kKindNames[] = {
    {Fault::Kind::kSensorDrop, "sensor-drop"},         {Fault::Kind::kSensorDelay, "sensor-delay"},
    {Fault::Kind::kSensorCorrupt, "sensor-corrupt"},   {Fault::Kind::kSensorFreeze, "sensor-freeze"},
    {Fault::Kind::kSensorSaturate, "sensor-saturate"}, {Fault::Kind::kDriveEmcy, "drive-emcy"},
    {Fault::Kind::kHeartbeatStop, "heartbeat-stop"},   {Fault::Kind::kDriveJam, "drive-jam"},
    {Fault::Kind::kSilent, "silent"},                  {Fault::Kind::kSensorStatus, "sensor-status"},
    {Fault::Kind::kSensorEmcy, "sensor-emcy"},
};

bool isDriveFault(Fault::Kind k) {
  return k == Fault::Kind::kDriveEmcy || k == Fault::Kind::kHeartbeatStop || k == Fault::Kind::kDriveJam;
}

bool parseDouble(const std::string& s, double& out) {
  if (s.empty()) return false;
  std::size_t used = 0;
  try {
    out = std::stod(s, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == s.size() && std::isfinite(out);
}

bool parseInt(const std::string& s, int& out) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  const auto r = std::from_chars(b, e, out);
  return !s.empty() && r.ec == std::errc() && r.ptr == e;
}

}  // namespace

const char* toString(Fault::Kind kind) {
  for (const auto& kn : kKindNames)
    if (kn.kind == kind) return kn.name;
  return "unknown";
}

const char* faultKindsHelp() {
  return "    sensor-drop@T          no F/T frames from T on (the executive sees a stale sensor)\n"
         "    sensor-delay@T:N       each F/T sample sent N periods late (1..60, default 5)\n"
         "    sensor-corrupt@T       F/T frame A sent with 7 data bytes (malformed)\n"
         "    sensor-freeze@T        the last F/T frames repeated unchanged (same counter)\n"
         "    sensor-saturate@T      full-scale Fz with the overload bit\n"
         "    drive-emcy@T:LEG       drive of leg LEG (1..6) faults: EMCY 0x2310, statusword fault\n"
         "    heartbeat-stop@T:LEG   drive of leg LEG stops its heartbeat\n"
         "    drive-jam@T:LEG        axis of leg LEG blocked (following error after 0x6066)\n"
         "    silent@T               the rig sends nothing (lockstep acknowledgements excepted)\n"
         "    sensor-status@T:WORD   the F/T device reports status WORD (default 0x8020): ati_netcan its\n"
         "                           status word (0x8040 bad calibration, critical; 0x8001 watchdog\n"
         "                           reset, a warning), robotous_rft the overload byte (0x08 Fz),\n"
         "                           canopen and dockhil the status byte\n"
         "    sensor-emcy@T:CODE     the CANopen F/T device sends one EMCY with error code CODE\n"
         "                           (default 0x5000, device hardware)\n"
         "    T: rig time in s since power-on (default 0).\n";
}

Fault parseFault(const std::string& spec) {
  std::string name = spec, at, arg;
  const auto colon = name.find(':');
  if (colon != std::string::npos) {
    arg = name.substr(colon + 1);
    name = name.substr(0, colon);
  }
  const auto amp = name.find('@');
  if (amp != std::string::npos) {
    at = name.substr(amp + 1);
    name = name.substr(0, amp);
  }
  Fault f;
  bool known = false;
  for (const auto& kn : kKindNames) {
    if (name == kn.name) {
      f.kind = kn.kind;
      known = true;
    }
  }
  if (!known) throw std::invalid_argument("fault '" + spec + "': unknown kind '" + name + "' (kinds:\n" + faultKindsHelp() + ")");
  if (amp != std::string::npos && (!parseDouble(at, f.at_s) || f.at_s < 0.0))
    throw std::invalid_argument("fault '" + spec + "': time '" + at + "' is not a non-negative number of seconds");
  if (isDriveFault(f.kind)) {
    int leg = 1;
    if (colon != std::string::npos && (!parseInt(arg, leg) || leg < 1 || leg > model::kNumLegs))
      throw std::invalid_argument("fault '" + spec + "': leg '" + arg + "' is not 1..6");
    f.index = leg - 1;
    if (f.kind == Fault::Kind::kDriveEmcy) f.value = io::kEmcyOverCurrent;
  } else if (f.kind == Fault::Kind::kSensorDelay) {
    f.value = 5;
    if (colon != std::string::npos && (!parseInt(arg, f.value) || f.value < 1 || f.value > 60))
      throw std::invalid_argument("fault '" + spec + "': delay '" + arg + "' is not 1..60 periods");
  } else if (f.kind == Fault::Kind::kSensorStatus || f.kind == Fault::Kind::kSensorEmcy) {
    f.value = f.kind == Fault::Kind::kSensorStatus ? 0x8020 : 0x5000;
    if (colon != std::string::npos) {
      const bool hex = arg.size() > 2 && arg[0] == '0' && (arg[1] == 'x' || arg[1] == 'X');
      const char* b = arg.data() + (hex ? 2 : 0);
      const char* e = arg.data() + arg.size();
      const auto r = std::from_chars(b, e, f.value, hex ? 16 : 10);
      if (arg.empty() || r.ec != std::errc() || r.ptr != e || f.value < 0 || f.value > 0xFFFF)
        throw std::invalid_argument("fault '" + spec + "': value '" + arg + "' is not 0..0xFFFF");
    }
  } else if (colon != std::string::npos) {
    throw std::invalid_argument("fault '" + spec + "': " + name + " takes no argument");
  }
  return f;
}

// ---------------------------------------------------------------------------------------------
VirtualRig::VirtualRig(const config::RigConfig& cfg, const model::StewartKinematics& kinematics,
                       std::span<io::CanPort* const> ports, const model::Pose& start_top_in_base)
    : cfg_(cfg),
      kin_(kinematics),
      framed_(ports, cfg.can.present ? config::fdFraming(cfg.can) : std::vector<io::FdFraming>{}),
      ports_(framed_.ports().begin(), framed_.ports().end()),
      mech_(cfg.plant, kinematics),
      start_pose_(start_top_in_base),
      start_legs_(kinematics.inverse(start_top_in_base)) {
  if (!cfg.can.present) throw std::invalid_argument("virtual rig: the configuration has no can: section");
  if (ports_.size() != cfg.can.buses.size())
    throw std::invalid_argument("virtual rig: " + std::to_string(ports_.size()) + " ports given for " +
                                std::to_string(cfg.can.buses.size()) + " buses in can.buses");
  for (std::size_t i = 0; i < ports_.size(); ++i)
    if (ports_[i] == nullptr) throw std::invalid_argument("virtual rig: no port for bus " + cfg.can.buses[i].name);
  lockstep_ = cfg.can.clock == config::RigClock::kLockstep;
  period_s_ = cfg.period_s;
  substep_s_ = cfg.plant.substep_s;
  drive_bus_.assign(ports_.size(), 0);
  sync_seen_.assign(ports_.size(), 0);

  // The emulated ATI board's calibration: 0.02 N and 0.0005 N·m per gauge count at 1e6 counts
  // per unit, with some cross-coupling between gauges (a real matrix is never diagonal).
  {
    model::Mat6 m;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) {
        const double scale = (i < 3 ? 0.02 : 0.0005) * kAtiCountsPerForce;
        m(i, j) = scale * (i == j ? 1.0 : 0.03 * ((i + 2 * j) % 5 - 2));
        ati_matrix_[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = static_cast<float>(m(i, j));
        m(i, j) = ati_matrix_[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];  // as the wire has it
      }
    ati_inverse_ = m.inverse();
  }
  EmulatedDriveOptions opt;
  opt.substep_s = substep_s_;  // the same sub-steps as the in-process plant
  // The same following-error supervision as the in-process drives (actuator.following_error).
  opt.following_error_window_m = cfg.plant.actuator.following_error_window_m;
  // A whole number of ms >= 1 (the config refuses anything else), so the rounding is exact.
  opt.following_error_timeout_ms = static_cast<std::uint16_t>(std::lround(cfg.plant.actuator.following_error_timeout_s * 1e3));
  const auto& geo = kinematics.geometry();
  for (int i = 0; i < model::kNumLegs; ++i) {
    const auto& dc = cfg.can.master.drives[static_cast<std::size_t>(i)];
    if (dc.port < 0 || dc.port >= static_cast<int>(ports_.size()))
      throw std::invalid_argument("virtual rig: drive " + std::to_string(i + 1) + " has no bus");
    drive_bus_[static_cast<std::size_t>(dc.port)] = 1;
    const auto& leg = geo.legs[static_cast<std::size_t>(i)];
    drives_[static_cast<std::size_t>(i)] = std::make_unique<EmulatedDrive>(
        dc.node_id, model::legActuatorParams(cfg.plant.actuator, i), leg.min_length_m, leg.max_length_m, dc.scaling,
        *ports_[static_cast<std::size_t>(dc.port)], opt);
  }
}

VirtualRig::~VirtualRig() = default;

void VirtualRig::emulateOnly(const std::array<bool, model::kNumLegs>& emulated) {
  emulated_ = emulated;
  std::fill(drive_bus_.begin(), drive_bus_.end(), 0);
  for (int i = 0; i < model::kNumLegs; ++i)
    if (emulated_[static_cast<std::size_t>(i)])
      drive_bus_[static_cast<std::size_t>(cfg_.can.master.drives[static_cast<std::size_t>(i)].port)] = 1;
}

void VirtualRig::powerOn() {
  t_ = 0.0;
  streaming_ = false;
  have_sample_ = false;
  delay_written_ = 0;
  std::fill(sync_seen_.begin(), sync_seen_.end(), 0);
  std::fill(fired_.begin(), fired_.end(), false);
  sensor_drop_ = sensor_corrupt_ = sensor_freeze_ = sensor_saturate_ = silent_ = false;
  sensor_status_ = 0;
  sensor_delay_ = 0;
  rft_rate_code_ = 0;
  rft_new_samples_ = 0;
  rft_bias_.setZero();
  ati_restart_pending_ = false;
  stats_ = RigStats{};
  mech_.reset(0.0, start_pose_);
  for (int i = 0; i < model::kNumLegs; ++i) {
    auto& d = *drives_[static_cast<std::size_t>(i)];
    d.goSilent(false);
    d.stopHeartbeat(false);
    d.jam(false);
    foreign_m_[i] = start_legs_[i];
    if (emulated_[static_cast<std::size_t>(i)]) {
      d.powerOn(0.0, start_legs_[i]);
    } else {  // axis at the start length, drive off: it neither answers nor sends
      d.goSilent(true);
      d.powerOn(0.0, start_legs_[i]);
      d.powerOff();
    }
  }
  fireDueFaults();
}

void VirtualRig::schedule(const Fault& fault) {
  if (fault_count_ >= kMaxFaults) throw std::invalid_argument("virtual rig: more than 16 faults scheduled");
  if (isDriveFault(fault.kind) && (fault.index < 0 || fault.index >= model::kNumLegs))
    throw std::invalid_argument("virtual rig: fault drive index out of range");
  if (fault.kind == Fault::Kind::kSensorEmcy && cfg_.can.sensor.profile != io::FtProfile::kCanopen)
    throw std::invalid_argument(std::string("virtual rig: sensor-emcy needs a CANopen F/T device (can.sensor.profile is ") +
                                io::toString(cfg_.can.sensor.profile) + ")");
  faults_[static_cast<std::size_t>(fault_count_)] = fault;
  fired_[static_cast<std::size_t>(fault_count_)] = false;
  ++fault_count_;
}

model::LegVector VirtualRig::legLengths() const {
  model::LegVector l;
  for (int i = 0; i < model::kNumLegs; ++i)
    l[i] = emulated_[static_cast<std::size_t>(i)] ? drives_[static_cast<std::size_t>(i)]->actualLength() : foreign_m_[i];
  return l;
}

void VirtualRig::send(int bus, const io::CanFrame& frame) {
  if (!ports_[static_cast<std::size_t>(bus)]->send(frame)) ++stats_.tx_dropped;
}

// ---------------------------------------------------------------------------------------------
int VirtualRig::poll() {
  constexpr int kMaxFrames = 100000;  // bound the work of one call
  int handled = 0;
  bool progress = true;
  io::CanFrame frame;
  while (progress && handled < kMaxFrames) {
    progress = false;
    for (std::size_t b = 0; b < ports_.size(); ++b) {
      // Lockstep: frames behind this round's SYNC stay queued until the round is complete.
      while (!(lockstep_ && sync_seen_[b]) && handled < kMaxFrames && ports_[b]->receive(frame)) {
        handle(static_cast<int>(b), frame);
        ++handled;
        progress = true;
      }
    }
    if (lockstep_) {
      bool complete = false;
      for (std::size_t b = 0; b < ports_.size(); ++b) {
        if (!drive_bus_[b]) continue;
        complete = sync_seen_[b] != 0;
        if (!complete) break;
      }
      if (complete) {
        lockstepRound();
        progress = true;
      }
    }
  }
  return handled;
}

void VirtualRig::setSessionSeeds(bool on, int sessions_before) {
  session_seeds_ = on;
  sessions_before_ = sessions_before;
  mech_.setSensorSeed(cfg_.plant.sensor.seed +
                      static_cast<std::uint64_t>(on ? sessions_before_ + session_restarts_ : 0));
}

void VirtualRig::handle(int bus, const io::CanFrame& frame) {
  ++stats_.frames_received;
  if (frame.error) {
    ++stats_.error_frames;
    return;
  }
  // A new master session (the master's boot-up message) after rounds of an earlier one: the
  // rig restarts as a fresh one (see poll() in the header). The other buses' copies of the same
  // boot-up find the rig at round 0 and change nothing.
  if (lockstep_ && stats_.ticks > 0 && !frame.extended && !frame.rtr && frame.len == 1 && frame.data[0] == 0 &&
      frame.id == io::kCobHeartbeatBase + cfg_.can.master.master_node_id) {
    ++session_restarts_;
    if (session_seeds_)
      mech_.setSensorSeed(cfg_.plant.sensor.seed + static_cast<std::uint64_t>(sessions_before_ + session_restarts_));
    powerOn();
    ++stats_.frames_received;  // this frame, counted in the new session
  }
  std::uint32_t fp = 0;
  // A rig-case request only between sessions (before the session's first round, io/rig_case.h):
  // in a running session the id is no request and goes on like any other frame.
  if (lockstep_ && stats_.ticks == 0 && bus == cfg_.can.ack_bus && io::decodeRigCaseRequest(frame, cfg_.can.lockstep_ack_id, fp)) {
    case_request_ = true;
    case_request_fp_ = fp;
    return;
  }
  if (bus == cfg_.can.sensor_bus && handleSensor(frame)) return;
  for (int i = 0; i < model::kNumLegs; ++i) {
    const auto& dc = cfg_.can.master.drives[static_cast<std::size_t>(i)];
    if (dc.port != bus) continue;
    if (emulated_[static_cast<std::size_t>(i)]) {
      drives_[static_cast<std::size_t>(i)]->onFrame(frame);
      continue;
    }
    std::uint8_t node = 0;
    io::Tpdo1 pdo;
    if (io::decodeTpdo1(frame, node, pdo) && node == dc.node_id)
      foreign_m_[i] = io::countsToLength(dc.scaling, pdo.position_actual);
  }
  std::uint8_t counter = 0;
  if (lockstep_ && drive_bus_[static_cast<std::size_t>(bus)] && io::decodeSync(frame, counter))
    sync_seen_[static_cast<std::size_t>(bus)] = 1;
}

bool VirtualRig::takeCaseRequest(std::uint32_t& fingerprint) {
  if (!case_request_) return false;
  case_request_ = false;
  fingerprint = case_request_fp_;
  return true;
}

void VirtualRig::lockstepRound() {
  std::fill(sync_seen_.begin(), sync_seen_.end(), 0);
  ++stats_.ticks;
  advanceTo(static_cast<double>(stats_.ticks) * period_s_);
  io::CanFrame ack;
  ack.id = cfg_.can.lockstep_ack_id;
  ack.len = 8;
  io::putU32Le(ack.data.data(), static_cast<std::uint32_t>(stats_.ticks));
  io::putU32Le(ack.data.data() + 4, static_cast<std::uint32_t>(std::llround(t_ * 1e6)));
  send(cfg_.can.ack_bus, ack);
  ++stats_.acks_sent;
}

void VirtualRig::advanceTo(double t_s) {
  model::LegVector lengths, rates;
  while (t_ < t_s - kTimeEps) {
    const double t_next = std::min(t_s, t_ + substep_s_);  // the in-process plant's sub-steps
    for (int i = 0; i < model::kNumLegs; ++i) {
      auto& d = *drives_[static_cast<std::size_t>(i)];
      d.advance(t_next);
      const bool own = emulated_[static_cast<std::size_t>(i)];
      lengths[i] = own ? d.actualLength() : foreign_m_[i];
      rates[i] = own ? d.velocity() : 0.0;
    }
    mech_.update(t_next, lengths, rates);
    t_ = t_next;
  }
  // The compliant mount's validity: a true contact force beyond the sensor's range (its stability
  // check's assumption) and the F/T device reports saturation from then on, as the in-process rig
  // faults (the executive faults on it over CAN as on any saturated sensor).
  if (mech_.mountOverload().count > 0) sensor_saturate_ = true;
  fireDueFaults();
  sendSensor();
}

void VirtualRig::fireDueFaults() {
  for (int k = 0; k < fault_count_; ++k) {
    const Fault& f = faults_[static_cast<std::size_t>(k)];
    if (fired_[static_cast<std::size_t>(k)] || t_ < f.at_s - kTimeEps) continue;
    fired_[static_cast<std::size_t>(k)] = true;
    ++stats_.faults_fired;
    auto& d = *drives_[static_cast<std::size_t>(f.index)];
    switch (f.kind) {
      case Fault::Kind::kSensorDrop: sensor_drop_ = true; break;
      case Fault::Kind::kSensorDelay: sensor_delay_ = f.value; break;
      case Fault::Kind::kSensorCorrupt: sensor_corrupt_ = true; break;
      case Fault::Kind::kSensorFreeze: sensor_freeze_ = true; break;
      case Fault::Kind::kSensorSaturate: sensor_saturate_ = true; break;
      case Fault::Kind::kDriveEmcy: d.injectFault(static_cast<std::uint16_t>(f.value)); break;
      case Fault::Kind::kHeartbeatStop: d.stopHeartbeat(true); break;
      case Fault::Kind::kDriveJam: d.jam(true); break;
      case Fault::Kind::kSensorStatus: sensor_status_ = static_cast<std::uint16_t>(f.value); break;
      case Fault::Kind::kSensorEmcy:
        if (cfg_.can.sensor.profile == io::FtProfile::kCanopen && !silent_) {
          io::EmcyMessage m;
          m.node = cfg_.can.sensor.canopen.node_id;
          m.error_code = static_cast<std::uint16_t>(f.value);
          m.error_register = io::errorRegisterFor(m.error_code);
          send(cfg_.can.sensor_bus, io::encodeEmcy(m));
        }
        break;
      case Fault::Kind::kSilent:
        silent_ = true;
        for (auto& drive : drives_) drive->goSilent(true);
        break;
    }
  }
}

void VirtualRig::startStream() {
  mech_.restartSensor(t_);  // counter 0, noise re-seeded: the stream starts like the in-process one
  streaming_ = true;
  have_sample_ = false;
  delay_written_ = 0;
  rft_new_samples_ = 0;
  stats_.stream_started_s = t_;
}

bool VirtualRig::handleSensor(const io::CanFrame& frame) {
  const io::FtProtocolConfig& sc = cfg_.can.sensor;
  switch (sc.profile) {
    case io::FtProfile::kDockhil: {
      if (frame.extended || frame.id != sc.command_id) return false;
      ++stats_.sensor_commands;
      const io::FtCommand cmd = io::decodeFtCommand(frame, sc);
      switch (cmd.kind) {
        case io::FtCommand::Kind::kStart: startStream(); break;
        case io::FtCommand::Kind::kStop: streaming_ = false; break;
        case io::FtCommand::Kind::kSetRate:
          // The emulated sensor samples at sensor.sample_rate_hz; another rate is not honoured.
          if (std::abs(cmd.rate_hz - cfg_.plant.sensor.sample_rate_hz) > 0.5) ++stats_.sensor_bad_commands;
          break;
        default: ++stats_.sensor_bad_commands; break;
      }
      return true;
    }
    case io::FtProfile::kRobotousRft: {
      const io::RftCommand cmd = io::decodeRftCommand(frame, sc.rft);
      if (!cmd.addressed) return false;
      ++stats_.sensor_commands;
      if (!cmd.valid) {
        ++stats_.sensor_bad_commands;
        return true;
      }
      switch (cmd.command) {
        case io::kRftCmdFtStart: startStream(); break;
        case io::kRftCmdFtStop: streaming_ = false; break;
        case io::kRftCmdFtOnce: answerSample(); break;
        case io::kRftCmdSetBias:
          // Only while measuring (manual 3.3); on: the present reading becomes the zero.
          if (!streaming_ || cmd.param > 1) {
            ++stats_.sensor_bad_commands;
          } else {
            const model::FtSample now = mech_.sensorSample(t_);
            rft_bias_ = cmd.param == 1 && now.valid ? now.wrench_in_S.asVector() : model::Vec6::Zero();
          }
          break;
        case io::kRftCmdSetRate: {
          // Parameters only while idle (manual 3.3); the response says whether it was taken.
          const bool ok = !streaming_ && io::rftRateHz(cmd.param) > 0.0;
          if (ok) rft_rate_code_ = cmd.param;
          if (!ok) ++stats_.sensor_bad_commands;
          std::array<std::uint8_t, 16> field{};
          field[0] = io::kRftCmdSetRate;
          field[1] = ok ? 1 : 0;
          field[2] = ok ? 0 : 2;  // error code 2: set value out of range
          SensorFrames fr;
          io::encodeRftResponse(sc.rft, field, fr.f.data());
          fr.n = 2;
          if (!silent_) transmit(fr);
          break;
        }
        default: ++stats_.sensor_bad_commands; break;
      }
      return true;
    }
    case io::FtProfile::kAtiNetCan: {
      const io::AtiFrame a = io::classifyAti(frame, sc.ati);
      if (!a.addressed) return false;
      ++stats_.sensor_commands;
      if (frame.fd || frame.rtr || silent_) return true;
      SensorFrames fr;
      if (a.op == io::kAtiOpGauge && frame.len == 0) {
        // The first poll after a calibration selection starts the board's sample sequence: at
        // the stream start, as for the other profiles (not at the handshake, whose length
        // depends on real time), so that the run is deterministic.
        if (ati_restart_pending_) {
          ati_restart_pending_ = false;
          startStream();
        }
        answerSample();
        return true;
      }
      if (a.op == io::kAtiOpCalibration && frame.len == 1 && frame.data[0] <= 15) {
        ati_restart_pending_ = true;
        fr.f[0] = io::encodeAtiCalibration(sc.ati, frame.data[0]);
        fr.n = 1;
      } else if (a.op == io::kAtiOpMatrix && frame.len == 1 && frame.data[0] < 6) {
        io::encodeAtiMatrixRow(sc.ati, ati_matrix_[frame.data[0]], fr.f.data());
        fr.n = 3;
      } else if (a.op == io::kAtiOpCounts && frame.len == 0) {
        fr.f[0] = io::encodeAtiCounts(sc.ati, kAtiCountsPerForce, kAtiCountsPerTorque);
        fr.n = 1;
      } else {
        ++stats_.sensor_bad_commands;
        return true;
      }
      transmit(fr);
      return true;
    }
    case io::FtProfile::kCanopen: {
      // NMT to the device's node (or to all) starts / stops it; SYNC makes it send its TPDOs.
      // Neither is the sensor's alone: the drives see them too.
      if (frame.extended || frame.fd || frame.rtr) return false;
      if (frame.id == io::kCobNmt && frame.len == 2 && (frame.data[1] == sc.canopen.node_id || frame.data[1] == 0)) {
        ++stats_.sensor_commands;
        if (frame.data[0] == 0x01) {
          if (!streaming_) startStream();
        } else {
          streaming_ = false;
        }
        return false;
      }
      std::uint8_t counter = 0;
      if (streaming_ && io::decodeSync(frame, counter)) answerSample();
      return false;
    }
  }
  return false;
}

bool VirtualRig::encodeSensor(model::FtSample s, SensorFrames& out) {
  const io::FtProtocolConfig& sc = cfg_.can.sensor;
  if (sensor_saturate_) {
    s.wrench_in_S.force_N.z() = -cfg_.plant.sensor.range_force_N;
    s.saturated = true;
  }
  out = SensorFrames{};
  switch (sc.profile) {
    case io::FtProfile::kDockhil:
      io::encodeSample(s, sc, out.f.data());
      out.f[0].data[7] = static_cast<std::uint8_t>(out.f[0].data[7] | (sensor_status_ & 0xFF));
      out.n = 2;
      return true;
    case io::FtProfile::kRobotousRft: {
      const model::Vec6 w = s.wrench_in_S.asVector() - rft_bias_;
      std::array<std::int16_t, 6> raw{};
      std::uint8_t overload = 0;
      for (int i = 0; i < 6; ++i) {
        const double counts = std::round(w[i] * (i < 3 ? sc.rft.force_divider : sc.rft.torque_divider));
        const double c = std::isnan(counts) ? 0.0 : std::clamp(counts, -32768.0, 32767.0);
        raw[static_cast<std::size_t>(i)] = static_cast<std::int16_t>(c);
        if (c != counts || s.saturated) overload = static_cast<std::uint8_t>(overload | (io::kRftOverloadFx >> i));
      }
      overload = static_cast<std::uint8_t>(overload | (sensor_status_ & 0x3F));
      io::encodeRftResponse(sc.rft, io::rftFtField(raw, overload), out.f.data());
      out.n = 2;
      return true;
    }
    case io::FtProfile::kAtiNetCan: {
      model::Vec6 counts = s.wrench_in_S.asVector();
      counts.head<3>() *= kAtiCountsPerForce;
      counts.tail<3>() *= kAtiCountsPerTorque;
      const model::Vec6 g = ati_inverse_ * counts;
      std::array<std::int16_t, 6> sg{};
      int biggest = 0;
      for (int i = 0; i < 6; ++i) {
        const double r = std::isnan(g[i]) ? 0.0 : std::clamp(std::round(g[i]), -32768.0, 32767.0);
        sg[static_cast<std::size_t>(i)] = static_cast<std::int16_t>(r);
        if (std::abs(g[i]) > std::abs(g[biggest])) biggest = i;
      }
      if (s.saturated) sg[static_cast<std::size_t>(biggest)] = g[biggest] < 0.0 ? -32768 : 32767;  // a gauge at its end
      io::encodeAtiGauges(sc.ati, sensor_status_, sg, out.f.data());
      out.n = 2;
      return true;
    }
    case io::FtProfile::kCanopen: {
      std::array<std::int32_t, 6> raw{};
      auto status = static_cast<std::uint8_t>((s.saturated ? 0x02 : 0x00) | (sensor_status_ & 0xFF));
      const model::Vec6 w = s.wrench_in_S.asVector();
      for (std::size_t i = 0; i < 6; ++i) {
        bool clipped = false;
        raw[i] = io::canopenFtCounts(sc.canopen.axes[i], w[static_cast<Eigen::Index>(i)], clipped);
        if (clipped) status = static_cast<std::uint8_t>(status | 0x01);
      }
      std::array<io::CanFrame, 4> pdos;
      io::encodeCanopenFt(sc.canopen, raw, static_cast<std::uint8_t>(s.counter & 0xFFU), status, pdos.data());
      for (const auto& p : pdos)
        if (p.len > 0) out.f[static_cast<std::size_t>(out.n++)] = p;
      return true;
    }
  }
  return false;
}

void VirtualRig::transmit(const SensorFrames& frames) {
  for (int k = 0; k < frames.n; ++k) send(cfg_.can.sensor_bus, frames.f[static_cast<std::size_t>(k)]);
}

void VirtualRig::deliver(SensorFrames frames) {
  if (sensor_corrupt_ && frames.n > 0) frames.f[0].len = 7;
  last_frames_ = frames;
  delay_ring_[static_cast<std::size_t>(delay_written_ % kDelayRing)] = frames;
  ++delay_written_;
  if (sensor_delay_ > 0) {
    if (delay_written_ <= static_cast<std::uint64_t>(sensor_delay_)) return;
    frames = delay_ring_[static_cast<std::size_t>((delay_written_ - 1 - static_cast<std::uint64_t>(sensor_delay_)) % kDelayRing)];
  }
  transmit(frames);
  ++stats_.sensor_samples_sent;
}

void VirtualRig::answerSample() {
  // Request/response (ATI gauge data, RFT once) and SYNC-triggered (CANopen) profiles: the newest
  // sample at the present rig time.
  if (silent_ || sensor_drop_) return;
  if (sensor_freeze_) {
    if (have_sample_) transmit(last_frames_);
    return;
  }
  const model::FtSample s = mech_.sensorSample(t_);
  if (!s.valid) return;
  have_sample_ = true;
  last_counter_ = s.counter;
  SensorFrames frames;
  if (encodeSensor(s, frames)) deliver(frames);
}

void VirtualRig::sendSensor() {
  const io::FtProfile profile = cfg_.can.sensor.profile;
  if (profile != io::FtProfile::kDockhil && profile != io::FtProfile::kRobotousRft) return;  // not streamed
  if (!streaming_ || silent_ || sensor_drop_) return;
  if (sensor_freeze_) {
    if (have_sample_) transmit(last_frames_);
    return;
  }
  const model::FtSample s = mech_.sensorSample(t_);
  if (!s.valid || (have_sample_ && s.counter == last_counter_)) return;
  have_sample_ = true;
  last_counter_ = s.counter;
  if (profile == io::FtProfile::kRobotousRft) {
    // The RFT outputs every k-th of the element's samples at its output rate.
    const double rate = io::rftRateHz(rft_rate_code_);
    const auto every = static_cast<std::uint64_t>(
        std::max(1.0, std::round(cfg_.plant.sensor.sample_rate_hz / std::max(rate, 1.0))));
    if (rft_new_samples_++ % every != 0) return;
  }
  SensorFrames frames;
  if (encodeSensor(s, frames)) deliver(frames);
}

}  // namespace dockhil::vrig
