/// @file multibody.cpp
/// The rig-less multibody reference (multibody.h): midpoint-load sub-steps of the spacecraft pair
/// with the geometric contact and the latch, conservative advancement while apart.
#include "dockhil/model/multibody.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace dockhil::model {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Largest distance of a point of the shape from its mechanism's port origin, over its
/// prescribed motion (and a series buffer's stroke); infinite for a halfspace or a mesh (whose
/// vertices are only known to the contact).
double shapeExtent(const contact::ShapeSpec& s, double extra_m) {
  using contact::ShapeType;
  double r = kInf;
  switch (s.type) {
    case ShapeType::kSphere: r = s.radius_m; break;
    case ShapeType::kBox: r = 0.5 * s.box_size_m.norm(); break;
    case ShapeType::kCylinder:
    case ShapeType::kCone: r = std::hypot(s.radius_m, 0.5 * s.length_m); break;
    case ShapeType::kCapsule: r = 0.5 * s.length_m + s.radius_m; break;
    case ShapeType::kConeShell: r = std::hypot(std::max(s.radius_m, s.throat_radius_m), s.length_m); break;
    case ShapeType::kHalfspace:
    case ShapeType::kMesh: return kInf;
  }
  return s.pose.position_m.norm() + r + s.motion.stroke_m + extra_m;
}

double mechanismExtent(const contact::MechanismSpec& m) {
  const double extra = m.buffer.enabled ? m.buffer.stroke_m : 0.0;
  double r = 0.0;
  for (const auto& s : m.shapes) r = std::max(r, shapeExtent(s, extra));
  return r;
}

}  // namespace

MultibodyModel::MultibodyModel(const MultibodyParams& params)
    : params_(params),
      pair_(params.active, params.passive, params.dynamics),
      contact_(params.geometry),
      latch_(params.latch) {
  if (!(params.contact_step_s > 0.0) || !std::isfinite(params.contact_step_s))
    throw MultibodyError("multibody: contact_step_s must be positive and finite, got " + std::to_string(params.contact_step_s));
  if (!(params.max_step_s >= params.contact_step_s) || !std::isfinite(params.max_step_s))
    throw MultibodyError("multibody: max_step_s (" + std::to_string(params.max_step_s) +
                         " s) must be finite and at least contact_step_s (" + std::to_string(params.contact_step_s) + " s)");
  // The series buffer's explicit coupling is evaluated once per sub-step (SeriesBuffer): the
  // contact sub-step has to keep it stable too.
  const contact::SeriesBufferStability b = contact::seriesBufferStability(params.geometry, params.contact_step_s);
  if (!b.stable())
    throw MultibodyError("multibody: the series buffer is unstable at the contact sub-step " + std::to_string(params.contact_step_s) +
                         " s (h sqrt(k/m) = " + std::to_string(b.h_omega) + ", must be < 2)");
  extent_active_ = mechanismExtent(params.geometry.active);
  extent_passive_ = mechanismExtent(params.geometry.passive);
  for (const auto* m : {&params.geometry.active, &params.geometry.passive}) {
    for (const auto& s : m->shapes) {
      if (s.motion.stroke_m > 0.0) max_shape_speed_ = std::max(max_shape_speed_, s.motion.velocity_mps.norm());
      // The contact's distance query skips halfspaces (unbounded: no gap), so its gap is no bound.
      if (s.type == contact::ShapeType::kHalfspace) gap_is_bound_ = false;
    }
  }
  gap_is_bound_ = gap_is_bound_ && params.geometry.distance_query;
}

void MultibodyModel::reset(double t_s, const BodyState& active, const BodyState& passive) {
  pair_.reset(t_s, active, passive);
  contact_.resetBuffer(t_s);
  latch_.reset();
  load_ = Wrench{};
  last_h_ = 0.0;
  steps_ = 0;
  contact_steps_ = 0;
}

double MultibodyModel::nextStep(const RelativeState& rel) const {
  const double hc = params_.contact_step_s, hmax = params_.max_step_s;
  const contact::ContactState& cs = contact_.state();
  // In contact, before the first evaluation, without the distance query or a latch holding: the
  // contact sub-step.
  if (steps_ == 0 || cs.num_points > 0 || !gap_is_bound_ || !std::isfinite(cs.gap_m) || latch_.state().latched) return hc;
  // Any point of the active shapes lies within R_A of A's origin; a point r of P there moves
  // relative to A at v + w x (r - p), |r - p| <= R_A + |p| (or, with unbounded active shapes,
  // within R_P of P's origin: |r - p| <= R_P). The shapes' own motions add their speed.
  const Vec3& p = rel.P_in_A.position_m;
  const double lever = std::isfinite(extent_active_) ? extent_active_ + p.norm() : extent_passive_;
  if (!std::isfinite(lever)) return hc;
  const double v = rel.twist_in_A.linear_mps.norm() + rel.twist_in_A.angular_radps.norm() * lever + max_shape_speed_ +
                   (rel.accel_in_A.linear_mps2.norm() + rel.accel_in_A.angular_radps2.norm() * lever) * hmax;
  // The gap was measured at the last sub-step's midpoint, half of it ago.
  const double gap = cs.gap_m - v * 0.5 * last_h_;
  if (!(gap > 0.0) || !(v > 0.0)) return gap > 0.0 ? hmax : hc;
  return std::clamp(0.5 * gap / v, hc, hmax);
}

double MultibodyModel::step(double t_limit_s) {
  const double t = pair_.time();
  const RelativeState rel = pair_.relative();
  double h = nextStep(rel);
  if (t + h > t_limit_s) h = t_limit_s - t;
  if (!(h > 0.0)) return 0.0;
  // The relative state at the midpoint, extrapolated with the last load's acceleration.
  const double hm = 0.5 * h;
  Pose mid;
  mid.position_m = rel.P_in_A.position_m + hm * rel.twist_in_A.linear_mps + 0.5 * hm * hm * rel.accel_in_A.linear_mps2;
  mid.orientation = (quatFromRotationVector(hm * rel.twist_in_A.angular_radps + 0.5 * hm * hm * rel.accel_in_A.angular_radps2) *
                     rel.P_in_A.orientation)
                        .normalized();
  Twist tw;
  tw.linear_mps = rel.twist_in_A.linear_mps + hm * rel.accel_in_A.linear_mps2;
  tw.angular_radps = rel.twist_in_A.angular_radps + hm * rel.accel_in_A.angular_radps2;
  Wrench w = contact_.evaluate(t + hm, mid, tw).on_active_in_A;
  if (params_.latch.enabled) {
    const Wrench& l = latch_.evaluate(t + hm, mid, tw).on_active_in_A;
    w.force_N += l.force_N;
    w.torque_Nm += l.torque_Nm;
  }
  const StepStatus s = pair_.step(h, w);
  if (s != StepStatus::kOk) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "multibody: sub-step of %.3g s at t = %.9g s failed (%s): ", h, t, toString(s));
    throw MultibodyError(buf + std::string(pair_.stepError()));
  }
  load_ = w;
  last_h_ = h;
  ++steps_;
  if (h <= params_.contact_step_s * (1.0 + 1e-12)) ++contact_steps_;
  return h;
}

}  // namespace dockhil::model
