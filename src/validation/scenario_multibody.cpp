/// @file scenario_multibody.cpp
/// The rig-less reference backend of `dockhil scenario run` (scenario_multibody.h).
#include "dockhil/validation/scenario_multibody.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include "dockhil/model/multibody.h"

namespace dockhil::validation {
namespace {

using model::Pose;
using model::Vec3;

// As the executive's run (scenario.cpp): with a latch end_after_s longer than duration_s.
double runningTime(const ScenarioSpec& spec) {
  return spec.cfg.scenario.duration_s + (spec.cfg.plant.latch.enabled ? spec.capture.end_after_s : 0.0);
}

std::array<double, 3> rpy(const model::Quat& q) {
  // Fixed XYZ (roll about x, then pitch about y, then yaw about z), as the rig backends' series.
  const model::Mat3 R = q.normalized().toRotationMatrix();
  return {std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)), std::atan2(R(1, 0), R(0, 0))};
}

struct Peaks {
  double contact = 0, lateral = 0, axial = 0, buffer = 0, torque_com = 0, torque_port = 0;
  double after_force = 0, after_torque = 0, latch = 0;
  double whole = 0;  ///< |F| over the whole run, before and after capture
  bool after_seen = false;
  // Fold another's approach peaks (to_after false) or its after-capture ones (true) into these.
  void fold(const Peaks& o, bool to_after) {
    if (to_after) {
      if (!o.after_seen) return;
      after_force = std::max(after_force, o.after_force);
      after_torque = std::max(after_torque, o.after_torque);
      after_seen = true;
      return;
    }
    contact = std::max(contact, o.contact);
    lateral = std::max(lateral, o.lateral);
    axial = std::max(axial, o.axial);
    buffer = std::max(buffer, o.buffer);
    torque_com = std::max(torque_com, o.torque_com);
    torque_port = std::max(torque_port, o.torque_port);
  }
};

// One run at one contact sub-step.
ScenarioResult runOnce(const ScenarioSpec& spec, const MultibodyOptions& o, double contact_step_s, bool record_series) {
  const config::RigConfig& cfg = spec.cfg;
  ScenarioResult r;
  r.id = spec.id;
  r.name = cfg.scenario.name;
  r.source = spec.source;
  r.backend = "multibody";
  model::MultibodyParams mp;
  mp.active = cfg.active;
  mp.passive = cfg.passive;
  mp.geometry = cfg.plant.geometric;
  mp.latch = cfg.plant.latch;
  mp.contact_step_s = contact_step_s;
  mp.max_step_s = std::max(contact_step_s, o.max_step_s > 0.0 ? o.max_step_s : cfg.period_s);
  mp.dynamics = cfg.dynamics;
  mp.dynamics.max_steps_per_tick = std::max<long>(mp.dynamics.max_steps_per_tick, 100000);
  model::MultibodyModel m(mp);
  model::BodyState a, p;
  config::initialStates(cfg, a, p);
  m.reset(0.0, a, p);
  // The scenario's shape motions count from the start of the run, to which loadScenario added
  // the rig's tare (the executive's runs start after it): here the run starts at t = 0.
  m.setMotionOrigin(-cfg.validation.tare_s);

  const Pose& port = cfg.active.port_in_body;
  const Vec3 com_to_port_in_A = port.orientation.conjugate() * port.position_m;
  const CaptureSpec& c = spec.capture;
  const double t_run = runningTime(spec);
  double t_end = cfg.scenario.duration_s;
  const double period = mp.max_step_s;
  Peaks pk;
  Peaks pending;  // a stay's sub-steps while it is shorter than capture.dwell_s
  CaptureDwell dwell(c.dwell_s);
  auto& ser = r.series;
  double next_record = 0.0;
  Vec3 period_peak_f = Vec3::Zero(), period_peak_t = Vec3::Zero();
  auto record = [&](double t) {
    const model::RelativeState rel = m.relative();
    ser.t_s.push_back(t);
    ser.wrench.push_back({period_peak_f.x(), period_peak_f.y(), period_peak_f.z(), period_peak_t.x(), period_peak_t.y(),
                          period_peak_t.z()});
    ser.true_force_N.push_back({period_peak_f.x(), period_peak_f.y(), period_peak_f.z()});
    const Vec3& x = rel.P_in_A.position_m;
    const auto ang = rpy(rel.P_in_A.orientation);
    ser.relative_pose.push_back({x.x(), x.y(), x.z(), ang[0], ang[1], ang[2]});
    const Vec3& v = rel.twist_in_A.linear_mps;
    const Vec3& w = rel.twist_in_A.angular_radps;
    ser.relative_twist.push_back({v.x(), v.y(), v.z(), w.x(), w.y(), w.z()});
    ser.gap_m.push_back(m.contactState().num_points > 0 ? 0.0 : m.contactState().gap_m);
    ser.latch_force_N.push_back(m.latchState().force_on_active_N.norm());
    period_peak_f.setZero();
    period_peak_t.setZero();
  };
  if (record_series) {
    const auto n = static_cast<std::size_t>(std::ceil(t_run / period)) + 4;
    ser.reserveRun(n, false, true);
    record(0.0);
  }
  next_record = period;
  try {
    while (m.time() < t_end - 1e-12) {
      // Sub-steps end on the period boundaries (and the run's end), with or without the series:
      // the same sub-steps, the same figures.
      const double limit = std::min(t_end, next_record);
      m.step(limit);
      const double t = m.time();
      const Vec3 f = m.load().force_N;
      const Vec3 tau_A = m.load().torque_Nm;
      if (f.norm() > period_peak_f.norm()) {
        period_peak_f = f;
        period_peak_t = tau_A;
      }
      pk.whole = std::max(pk.whole, f.norm());
      // The sub-step's load belongs to the approach up to the capture's sample, after it to the
      // capture; within a stay not yet dwell_s long it waits (pending) for the stay's outcome.
      Peaks* into = r.captured ? nullptr : &pk;
      const model::RelativeState rel = m.relative();
      if (c.enabled && !r.captured) {
        const CaptureDwell::Step step = dwell.update(t, (rel.P_in_A * c.point_in_P - c.point_in_A).norm() <= c.radius_m);
        if (step == CaptureDwell::Step::kCaptured) {
          r.captured = true;
          r.capture_time_s = dwell.captureTime();
          t_end = std::min(t_run, r.capture_time_s + c.end_after_s);
          pk.fold(pending, true);
          pending = Peaks{};
          if (t > r.capture_time_s) into = nullptr;  // the dwell's last sample: the capture's
        } else if (step == CaptureDwell::Step::kBroken) {
          pk.fold(pending, false);
          pending = Peaks{};
        } else if (step == CaptureDwell::Step::kStaying && t > dwell.stayStart()) {
          into = &pending;
        }
      }
      if (into != nullptr) {
        into->contact = std::max(into->contact, f.norm());
        into->lateral = std::max(into->lateral, f.head<2>().norm());
        into->axial = std::max(into->axial, std::abs(f.z()));
        into->buffer = std::max(into->buffer, std::max(0.0, -f.z()));
        into->torque_com = std::max(into->torque_com, (tau_A + com_to_port_in_A.cross(f)).norm());
        into->torque_port = std::max(into->torque_port, tau_A.norm());
      }
      if (into == nullptr || into == &pending) {
        Peaks& held = into == nullptr ? pk : pending;
        held.after_force = std::max(held.after_force, f.norm());
        held.after_torque = std::max(held.after_torque, tau_A.norm());
        held.after_seen = true;
      }
      pk.latch = std::max(pk.latch, m.latchState().force_on_active_N.norm());
      if (t >= next_record - 1e-12) {
        if (record_series) record(t);
        next_record += period;
      }
    }
  } catch (const model::MultibodyError& e) {
    r.failure = e.what();
    r.rig_fault = true;
  }
  // A stay still shorter than dwell_s at the run's end: no capture, its sub-steps the approach's.
  if (!r.captured) pk.fold(pending, false);
  // The run's end between two period boundaries (a capture's end_after_s): its last state too.
  if (record_series && !ser.t_s.empty() && m.time() > ser.t_s.back() + 1e-12) record(m.time());
  auto& q = r.quantities;
  q["peak_contact_force_N"] = pk.contact;
  q["peak_true_contact_force_N"] = pk.contact;
  q["peak_contact_force_whole_run_N"] = pk.whole;
  q["peak_lateral_force_N"] = pk.lateral;
  q["peak_axial_force_N"] = pk.axial;
  q["peak_buffer_force_N"] = pk.buffer;
  q["peak_contact_torque_Nm"] = pk.torque_com;
  q["peak_torque_about_port_Nm"] = pk.torque_port;
  q["peak_buffer_torque_Nm"] = pk.torque_port;
  if (r.captured) {
    q["peak_force_after_capture_N"] = pk.after_force;
    q["peak_torque_after_capture_Nm"] = pk.after_torque;
    q["capture_time_s"] = r.capture_time_s;
  }
  if (cfg.plant.latch.enabled) q["peak_true_latch_force_N"] = pk.latch;
  q["captured"] = r.captured ? 1.0 : 0.0;
  const model::RelativeState rel = m.relative();
  q["final_offset_m"] = rel.P_in_A.position_m.head<2>().norm();
  q["final_z_m"] = rel.P_in_A.position_m.z();
  q["final_angle_deg"] = model::rotationVector(rel.P_in_A.orientation).norm() * 180.0 / M_PI;
  q["final_speed_mps"] = rel.twist_in_A.linear_mps.norm();
  q["final_rate_degps"] = rel.twist_in_A.angular_radps.norm() * 180.0 / M_PI;
  q["final_time_s"] = m.time();
  q["multibody_substeps"] = static_cast<double>(m.steps());
  q["multibody_contact_substeps"] = static_cast<double>(m.contactSteps());
  q["multibody_max_step_s"] = mp.max_step_s;
  r.final_state = r.failure.empty() ? "done" : "failed";
  for (const Figure& f : spec.figures) {
    FigureOutcome fo;
    fo.figure = f;
    r.figures.push_back(fo);
  }
  return r;
}

std::string fmtPct(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g %%", 100.0 * x);
  return b;
}

}  // namespace

ScenarioResult runScenarioMultibody(const ScenarioSpec& spec, const MultibodyOptions& o, bool record_series) {
  if (spec.cfg.plant.contact_model != model::ContactModel::kGeometric) {
    ScenarioResult r;
    r.id = spec.id;
    r.backend = "multibody";
    r.failure = "the multibody backend needs the scenario's geometric contact (contact.model: geometric)";
    r.rig_fault = true;
    return r;
  }
  double h = o.contact_step_s;
  ScenarioResult coarse = runOnce(spec, o, h, false);
  if (!coarse.failure.empty()) return coarse;
  for (int k = 0; k < o.max_halvings; ++k) {
    ScenarioResult fine = runOnce(spec, o, 0.5 * h, record_series);
    if (!fine.failure.empty()) return fine;
    // Both peaks: to capture and over the whole run (seed 000's figures use the latter).
    auto changeOf = [&](const char* key) {
      const double pf = fine.quantities.at(key), pc = coarse.quantities.at(key);
      return pf > 0.0 ? std::abs(pf - pc) / pf : (pc > 0.0 ? 1.0 : 0.0);
    };
    const double pc = coarse.quantities.at("peak_contact_force_N");
    const double change = std::max(changeOf("peak_contact_force_N"), changeOf("peak_contact_force_whole_run_N"));
    fine.quantities["multibody_step_s"] = 0.5 * h;
    fine.quantities["multibody_coarse_step_s"] = h;
    fine.quantities["multibody_peak_change"] = change;
    fine.quantities["multibody_coarse_peak_contact_force_N"] = pc;
    fine.quantities["multibody_coarse_peak_contact_force_whole_run_N"] = coarse.quantities.at("peak_contact_force_whole_run_N");
    if (change < o.tolerance) return fine;
    if (k + 1 == o.max_halvings) {
      char b[64];
      std::snprintf(b, sizeof b, "%.3g s", 0.5 * h);
      fine.failure = "multibody: the peak contact force did not converge: halving the contact sub-step to " + std::string(b) +
                     " still changed it by " + fmtPct(change) + " (tolerance " + fmtPct(o.tolerance) + ")";
      fine.rig_fault = true;
      return fine;
    }
    coarse = std::move(fine);
    h *= 0.5;
  }
  coarse.failure = "multibody: no halving allowed (max_halvings 0): the sub-step is not verified";
  coarse.rig_fault = true;
  return coarse;
}

}  // namespace dockhil::validation
