#include "dockhil/exec/safety.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

namespace dockhil::exec {

InterferenceConfig interferenceSizes(const config::SafetyConfig& cfg) {
  InterferenceConfig ic;
  ic.enabled = true;
  ic.min_clearance_m = cfg.min_clearance_m;
  ic.leg_radius_m = cfg.leg_radius_m;
  ic.top_plate_radius_m = cfg.top_plate_radius_m;
  ic.top_plate_thickness_m = cfg.top_plate_thickness_m;
  ic.top_plate_opening_radius_m = cfg.top_plate_opening_radius_m;
  ic.base_plate_radius_m = cfg.base_plate_radius_m;
  ic.base_plate_thickness_m = cfg.base_plate_thickness_m;
  return ic;
}

const char* toString(FaultCause cause) {
  switch (cause) {
    case FaultCause::kNone: return "none";
    case FaultCause::kForce: return "force_limit";
    case FaultCause::kTorque: return "torque_limit";
    case FaultCause::kLegStroke: return "leg_stroke";
    case FaultCause::kLegVelocity: return "leg_velocity";
    case FaultCause::kLegAcceleration: return "leg_acceleration";
    case FaultCause::kWorkspace: return "workspace";
    case FaultCause::kNonFinite: return "non_finite";
    case FaultCause::kSensorStale: return "sensor_stale";
    case FaultCause::kSensorSaturated: return "sensor_saturated";
    case FaultCause::kDrive: return "drive";
    case FaultCause::kBus: return "bus";
    case FaultCause::kEnergy: return "energy_growth";
    case FaultCause::kOverrun: return "overrun";
    case FaultCause::kOperator: return "operator_stop";
    case FaultCause::kDynamics: return "dynamics";
    case FaultCause::kSensorDisorder: return "sensor_disorder";
    case FaultCause::kLegJerk: return "leg_jerk";
    case FaultCause::kInterference: return "interference";
    case FaultCause::kSensorDevice: return "sensor_device";
  }
  return "unknown";
}

namespace {
constexpr const char* kAxis[] = {"x", "y", "z", "norm"};
}

SafetyMonitor::SafetyMonitor(const config::SafetyConfig& cfg, const model::StewartGeometry& geometry, double period_s,
                             const MountedMechanisms& mechanisms)
    : cfg_(cfg), period_s_(period_s), diff_(period_s) {
  double v = cfg.leg_velocity_mps;
  double urdf_v = 0.0;
  for (int i = 0; i < model::kNumLegs; ++i) {
    const auto& leg = geometry.legs[static_cast<std::size_t>(i)];
    min_[i] = leg.min_length_m + cfg.stroke_margin_m;
    max_[i] = leg.max_length_m - cfg.stroke_margin_m;
    urdf_v = i == 0 ? leg.max_velocity_mps : std::min(urdf_v, leg.max_velocity_mps);
  }
  v_max_ = v > 0.0 ? v : urdf_v;
  if (cfg.interference) {
    InterferenceConfig ic = interferenceSizes(cfg);
    for (const auto& shape : cfg.frame_shapes) ic.parts.push_back({"frame." + shape.name, shape, false, false});
    if (cfg.interference_mechanisms) {
      if (mechanisms.active == nullptr || mechanisms.passive == nullptr) {
        throw InterferenceError("executive.safety.interference.mechanisms: no mechanism geometry (contact.model: geometric)");
      }
      auto mount = [&](const contact::MechanismSpec& m, const model::Pose& port, bool on_top) {
        for (std::size_t k = 0; k < m.shapes.size(); ++k) {
          InterferencePart part{m.name + "." + (m.shapes[k].name.empty() ? std::to_string(k) : m.shapes[k].name), m.shapes[k],
                                on_top, true};
          part.shape.pose = port * m.shapes[k].pose;
          // A prescribed motion is in the mechanism's frame: its travel in the part's frame (base or top).
          part.shape.motion.velocity_mps = port.orientation * m.shapes[k].motion.velocity_mps;
          ic.parts.push_back(std::move(part));
        }
      };
      mount(*mechanisms.active, mechanisms.A_in_base, false);
      mount(*mechanisms.passive, mechanisms.P_in_top, true);
    }
    interference_ = std::make_shared<InterferenceCheck>(ic, geometry);
  }
}

bool SafetyMonitor::checkClearance(double t_s, const model::Pose& top_in_base) {
  if (!interference_) return true;
  const InterferenceCheck::Result r = interference_->check(top_in_base);
  last_clearance_m_ = r.clearance_m;
  if (r.clearance_m < min_clearance_.clearance_m) min_clearance_ = {r.clearance_m, r.part_a, r.part_b};
  // Parts in contact or overlapping (distance 0) are a fault whatever the configured margin.
  if (r.clearance_m < cfg_.min_clearance_m || r.clearance_m <= 0.0) {
    raise(FaultCause::kInterference, t_s, r.part_a, r.clearance_m, cfg_.min_clearance_m,
          "interference: %s and %s %.4f m apart, below %.4f m", interference_->name(r.part_a),
          interference_->name(r.part_b), r.clearance_m, cfg_.min_clearance_m);
    return false;
  }
  return true;
}

const char* SafetyMonitor::interferencePartName(int part) const {
  return interference_ ? interference_->name(part) : "?";
}

void SafetyMonitor::resetTargets() { diff_.reset(); }

void SafetyMonitor::resetObserver() {
  work_J_ = 0.0;
  absorbed_J_ = 0.0;
  have_prev_P_ = false;
}

void SafetyMonitor::clear() {
  fault_ = Fault{};
  resetTargets();
  resetObserver();
  warned_force_ = warned_torque_ = false;
  min_clearance_ = ClearanceMinimum{};  // a new session's record
}

void SafetyMonitor::raise(FaultCause cause, double t_s, int index, double value, double limit, const char* fmt, ...) {
  if (fault_.active()) return;
  fault_.cause = cause;
  fault_.index = index;
  fault_.value = value;
  fault_.limit = limit;
  fault_.t_s = t_s;
  std::va_list ap;
  va_start(ap, fmt);
  const int n = std::vsnprintf(fault_.text, sizeof fault_.text, fmt, ap);
  va_end(ap);
  if (n >= 0 && static_cast<std::size_t>(n) < sizeof fault_.text - 24)
    std::snprintf(fault_.text + n, sizeof fault_.text - static_cast<std::size_t>(n), " (t = %.3f s)", t_s);
}

bool SafetyMonitor::checkWrench(double t_s, const model::Wrench& w, Warning& warning) {
  warning.raised = false;
  if (!w.force_N.allFinite() || !w.torque_Nm.allFinite()) {
    raise(FaultCause::kNonFinite, t_s, -1, 0.0, 0.0, "non_finite: wrench in A is not finite");
    return false;
  }
  const double f_norm = w.force_N.norm();
  const double t_norm = w.torque_Nm.norm();
  max_force_N_ = std::max(max_force_N_, f_norm);
  for (int a = 0; a < 4; ++a) {
    const double f = a < 3 ? w.force_N[a] : f_norm;
    if (std::abs(f) > cfg_.force_stop_N) {
      raise(FaultCause::kForce, t_s, a, f, cfg_.force_stop_N, "force_limit: F%s = %.1f N beyond %.1f N", kAxis[a], f,
            cfg_.force_stop_N);
      return false;
    }
    const double t = a < 3 ? w.torque_Nm[a] : t_norm;
    if (std::abs(t) > cfg_.torque_stop_Nm) {
      raise(FaultCause::kTorque, t_s, a, t, cfg_.torque_stop_Nm, "torque_limit: T%s = %.2f N m beyond %.2f N m", kAxis[a],
            t, cfg_.torque_stop_Nm);
      return false;
    }
  }
  const bool over_f = f_norm > cfg_.force_warn_N;
  const bool over_t = t_norm > cfg_.torque_warn_Nm;
  // One warning per tick: a torque crossing in the same tick as a force crossing is reported on
  // the next tick (it stays pending while the torque is above its level).
  if (over_f && !warned_force_) {
    warning.raised = true;
    std::snprintf(warning.text, sizeof warning.text, "force_warning: |F| = %.1f N above %.1f N (t = %.3f s)", f_norm,
                  cfg_.force_warn_N, t_s);
    warned_force_ = true;
  } else if (over_t && !warned_torque_) {
    warning.raised = true;
    std::snprintf(warning.text, sizeof warning.text, "torque_warning: |T| = %.2f N m above %.2f N m (t = %.3f s)",
                  t_norm, cfg_.torque_warn_Nm, t_s);
    warned_torque_ = true;
  }
  if (!over_f) warned_force_ = false;
  if (!over_t) warned_torque_ = false;
  return true;
}

bool SafetyMonitor::checkTargets(double t_s, const model::LegVector& x, bool check_accel) {
  if (!x.allFinite()) {
    raise(FaultCause::kNonFinite, t_s, -1, 0.0, 0.0, "non_finite: leg targets are not finite");
    return false;
  }
  for (int i = 0; i < model::kNumLegs; ++i) {
    if (x[i] < min_[i] || x[i] > max_[i]) {
      const double lim = x[i] < min_[i] ? min_[i] : max_[i];
      raise(FaultCause::kLegStroke, t_s, i, x[i], lim, "leg_stroke: leg %d target %.5f m beyond %.5f m (stroke minus %.1f mm margin)",
            i + 1, x[i], lim, cfg_.stroke_margin_m * 1e3);
      return false;
    }
  }
  diff_.push(x);
  if (diff_.hasRate()) {
    const model::LegVector rate = diff_.rate();
    for (int i = 0; i < model::kNumLegs; ++i) {
      if (std::abs(rate[i]) > v_max_) {
        raise(FaultCause::kLegVelocity, t_s, i, rate[i], v_max_, "leg_velocity: leg %d at %.4f m/s beyond %.4f m/s", i + 1,
              rate[i], v_max_);
        return false;
      }
    }
  }
  // Acceleration and jerk over the fixed window (exec::LegDifferences): the same physical limit
  // at any loop rate; at 1 kHz the per-period differences themselves.
  if (check_accel && diff_.hasAccel()) {
    const model::LegVector accel = diff_.accel();
    for (int i = 0; i < model::kNumLegs; ++i) {
      if (std::abs(accel[i]) > cfg_.leg_accel_mps2) {
        raise(FaultCause::kLegAcceleration, t_s, i, accel[i], cfg_.leg_accel_mps2,
              "leg_acceleration: leg %d at %.3f m/s^2 beyond %.3f m/s^2", i + 1, accel[i], cfg_.leg_accel_mps2);
        return false;
      }
    }
  }
  if (check_accel && diff_.hasJerk()) {
    const model::LegVector jerk = diff_.jerk();
    for (int i = 0; i < model::kNumLegs; ++i) {
      if (std::abs(jerk[i]) > cfg_.leg_jerk_mps3) {
        raise(FaultCause::kLegJerk, t_s, i, jerk[i], cfg_.leg_jerk_mps3, "leg_jerk: leg %d at %.1f m/s^3 beyond %.1f m/s^3",
              i + 1, jerk[i], cfg_.leg_jerk_mps3);
        return false;
      }
    }
  }
  return true;
}

bool SafetyMonitor::observe(double t_s, const model::Wrench& w, const model::Pose& P_in_A) {
  if (!have_prev_P_) {  // the first step of a run starts from here
    prev_P_in_A_ = P_in_A;
    have_prev_P_ = true;
    return true;
  }
  // Work of the contact on the simulated bodies over the step: the load on A is -F on P.
  const model::Vec3 dp = P_in_A.position_m - prev_P_in_A_.position_m;
  const model::Vec3 dtheta = model::rotationVector(prev_P_in_A_.orientation.conjugate() * P_in_A.orientation);
  const model::Vec3 dtheta_A = prev_P_in_A_.orientation * dtheta;
  // The torque is about A's origin; the rotation is P's: move the torque to P's origin.
  const model::Vec3 torque_about_P = w.torque_Nm - prev_P_in_A_.position_m.cross(w.force_N);
  const double work = -w.force_N.dot(dp) - torque_about_P.dot(dtheta_A);
  prev_P_in_A_ = P_in_A;
  if (!std::isfinite(work)) {
    raise(FaultCause::kNonFinite, t_s, -1, 0.0, 0.0, "non_finite: relative pose is not finite");
    return false;
  }
  work_J_ += work;
  absorbed_J_ = std::max(absorbed_J_, -work_J_);
  const double allowed = std::max(cfg_.energy_growth_rel * absorbed_J_, cfg_.energy_floor_J);
  if (energy_stop_ && work_J_ > allowed) {
    raise(FaultCause::kEnergy, t_s, -1, work_J_, allowed,
          "energy_growth: the loop injected %.3g J into the contact (allowed %.3g J: %.0f %% of the %.3g J absorbed, at least the floor)",
          work_J_, allowed, cfg_.energy_growth_rel * 100, absorbed_J_);
    return false;
  }
  return true;
}

}  // namespace dockhil::exec
