#include "dockhil/sim/plant_rig.h"

#include <cmath>
#include <cstdio>

namespace dockhil::sim {

namespace {
// CiA 402 statuswords the plant's drives report (0x6041: state bits plus voltage enabled 0x10
// and remote 0x200 where a real drive sets them).
constexpr std::uint16_t kSwSwitchOnDisabled = 0x0240;
constexpr std::uint16_t kSwReadyToSwitchOn = 0x0231;
constexpr std::uint16_t kSwOperationEnabled = 0x0237;
constexpr std::uint16_t kSwQuickStopActive = 0x0217;
constexpr std::uint16_t kSwFault = 0x0218;
}  // namespace

PlantRig::PlantRig(const PlantRigParams& params, const model::StewartKinematics& kinematics,
                   const model::Pose& start_top_in_base)
    : params_(params), plant_(params.plant, kinematics), supervisor_(params.stale_after_periods) {
  for (auto& fe : fe_) {
    fe.setWindow(params.plant.actuator.following_error_window_m);
    fe.setTimeout(params.plant.actuator.following_error_timeout_s);
  }
  plant_.reset(0.0, start_top_in_base);
  legs_at_sync_ = plant_.legs().measured();
  in_.leg_actual_m = legs_at_sync_;
}

void PlantRig::activate(double /*t_s*/) {
  phase_ = rig::DrivePhase::kOperational;  // the plant's drives enable at once, holding where they are
  hold();
}

void PlantRig::hold() {
  pending_ = legs_at_sync_;
  have_pending_ = true;
  for (auto& fe : fe_) fe.clear();
}

void PlantRig::startSensor(double /*t_s*/) {
  plant_.restartSensor(plant_.time());
  streaming_ = true;
  have_counter_ = false;
  age_ = 0;
  supervisor_.restart();
}

void PlantRig::quickStop() {
  if (phase_ == rig::DrivePhase::kOperational || phase_ == rig::DrivePhase::kBooting) hold();
  if (phase_ != rig::DrivePhase::kFaulted) phase_ = rig::DrivePhase::kStopped;
}

void PlantRig::reset(double /*t_s*/) {
  in_.fault = rig::RigFault{};
  streaming_ = false;
  phase_ = rig::DrivePhase::kOperational;
  hold();
}

void PlantRig::shutdown() {
  hold();
  phase_ = rig::DrivePhase::kOff;
}

const rig::RigInput& PlantRig::read(double t_s) {
  in_.t_s = t_s;
  const model::FtSample s = plant_.sensorSample(plant_.time());
  rig::SensorReading& r = in_.sensor;
  const bool fresh = streaming_ && s.valid && (!have_counter_ || s.counter != last_counter_);
  if (fresh) {
    have_counter_ = true;
    last_counter_ = s.counter;
    age_ = 0;
    r.wrench_in_S = s.wrench_in_S;
    r.counter = s.counter;
    r.saturated = s.saturated;
    r.status = s.saturated ? 0x40 : 0x00;
    ++in_.counters.sensor_samples;
  } else if (have_counter_) {
    ++age_;
  }
  r.valid = have_counter_;
  r.fresh = fresh;
  r.age_ticks = age_;
  const rig::RigFault f = supervisor_.check(r, streaming_);
  if (f.active() && !in_.fault.active()) {
    in_.fault = f;
    phase_ = rig::DrivePhase::kFaulted;
  }
  in_.leg_actual_m = legs_at_sync_;
  std::uint16_t sw = kSwSwitchOnDisabled;
  switch (phase_) {
    case rig::DrivePhase::kOff: sw = kSwSwitchOnDisabled; break;
    case rig::DrivePhase::kBooting: sw = kSwReadyToSwitchOn; break;
    case rig::DrivePhase::kOperational: sw = kSwOperationEnabled; break;
    case rig::DrivePhase::kStopped: sw = kSwQuickStopActive; break;
    case rig::DrivePhase::kFaulted: sw = kSwFault; break;
  }
  in_.statusword.fill(sw);
  in_.drives = phase_;
  in_.streaming = streaming_;
  in_.counters.cycles = cycles_;
  return in_;
}

void PlantRig::write(double /*t_s*/, const model::LegVector* targets_m) {
  if (phase_ == rig::DrivePhase::kOperational && targets_m != nullptr) {
    pending_ = *targets_m;
    have_pending_ = true;
  }
}

bool PlantRig::endCycle() {
  // Plant time from the cycle count (no accumulated rounding of t += T).
  const double t = static_cast<double>(cycles_) * params_.period_s;
  if (have_pending_) plant_.commandLegs(t, pending_);
  legs_at_sync_ = plant_.legs().measured();  // a drive reports its encoder (whole counts) as sampled at SYNC
  ++cycles_;
  plant_.advance(static_cast<double>(cycles_) * params_.period_s);
  // The compliant mount's validity (the simulator's own limit, as a rig's overload would be):
  // the true contact force beyond the sensor's range its stability check assumes.
  if (const model::PlatformMechanics::MountOverload& o = plant_.mechanics().mountOverload(); o.count > overloads_seen_) {
    overloads_seen_ = o.count;
    if (!in_.fault.active()) {
      rig::RigFault& f = in_.fault;
      f.kind = rig::RigFaultKind::kSensorSaturated;
      f.index = -1;
      f.value = o.first_force_N;
      f.limit = o.limit_N;
      std::snprintf(f.text, sizeof f.text,
                    "plant: contact force %.4g N at t %.4f s beyond sensor.range_force_N %.4g N (contact.mount's stability assumption)",
                    o.first_force_N, o.first_time_s, o.limit_N);
      phase_ = rig::DrivePhase::kFaulted;
      hold();
    }
  }
  if (phase_ == rig::DrivePhase::kOperational && have_pending_) {
    const model::LegVector actual = plant_.legs().measured();
    for (int i = 0; i < model::kNumLegs; ++i) {
      model::FollowingErrorCheck& fe = fe_[static_cast<std::size_t>(i)];
      if (!fe.update(plant_.time(), pending_[i], actual[i]) || in_.fault.active()) continue;
      rig::RigFault& f = in_.fault;
      f.kind = rig::RigFaultKind::kDrive;
      f.index = i;
      f.value = 0x8611;
      f.limit = fe.window();
      std::snprintf(f.text, sizeof f.text,
                    "drive: drive %d (in process) following error, code 0x8611: |demand - actual| %.4f m beyond %.4f m "
                    "for more than %.0f ms",
                    i + 1, fe.lastError(), fe.window(), fe.timeout() * 1e3);
      phase_ = rig::DrivePhase::kFaulted;
      hold();
      break;
    }
  }
  return true;
}

}  // namespace dockhil::sim
