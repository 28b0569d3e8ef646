#include "dockhil/contact/compliant_mount.h"

#include <algorithm>
#include <cmath>

#include "dockhil/contact/geometric_contact.h"

namespace dockhil::contact {
namespace {

bool positive3(const Vec3& v) { return v.allFinite() && v.minCoeff() > 0.0; }
bool nonNegative3(const Vec3& v) { return v.allFinite() && v.minCoeff() >= 0.0; }

}  // namespace

MountFrequencies mountFrequencies(const CompliantMountParams& p) {
  MountFrequencies f;
  if (!(p.mass_kg > 0.0)) return f;
  f.translation_radps = (p.stiffness_N_per_m / p.mass_kg).cwiseSqrt();
  if (p.inertia_kgm2.minCoeff() > 0.0) f.rotation_radps = p.stiffness_Nm_per_rad.cwiseQuotient(p.inertia_kgm2).cwiseSqrt();
  return f;
}

MountStability mountStability(const CompliantMountParams& p, double h_s, const MountLoad* loads, std::size_t n_loads) {
  MountStability s;
  if (!p.enabled || !(p.mass_kg > 0.0) || !(p.inertia_kgm2.minCoeff() > 0.0)) return s;
  const MountFrequencies f = mountFrequencies(p);
  const double w_mount = std::max(f.translation_radps.maxCoeff(), f.rotation_radps.maxCoeff());
  s.h_omega_mount = h_s * w_mount;
  double k_w = 0.0, c_w = 0.0;  // Σ k_i w_i, Σ c_i w_i
  for (std::size_t i = 0; i < n_loads; ++i) {
    const double r = loads[i].lever_m;
    const double w = 1.0 / p.mass_kg + r * r / p.inertia_kgm2.minCoeff();
    k_w += loads[i].stiffness_N_per_m * w;
    c_w += loads[i].damping_Ns_per_m * w;
  }
  s.h_omega_contact = std::sqrt(h_s * h_s * k_w + 2.0 * h_s * c_w);
  s.h_omega = std::sqrt(h_s * h_s * (w_mount * w_mount + k_w) + 2.0 * h_s * c_w);
  return s;
}

CompliantMount::CompliantMount(const CompliantMountParams& params) : params_(params) {
  if (!params.enabled) return;
  if (!positive3(params.stiffness_N_per_m)) throw ContactError("mount: stiffness_N_per_m must be three positive values");
  if (!positive3(params.stiffness_Nm_per_rad)) throw ContactError("mount: stiffness_Nm_per_rad must be three positive values");
  if (!nonNegative3(params.damping_Ns_per_m)) throw ContactError("mount: damping_Ns_per_m must be three values >= 0");
  if (!nonNegative3(params.damping_Nms_per_rad)) throw ContactError("mount: damping_Nms_per_rad must be three values >= 0");
  if (!(params.mass_kg > 0.0) || !std::isfinite(params.mass_kg)) throw ContactError("mount: mass_kg must be positive");
  if (!positive3(params.inertia_kgm2)) throw ContactError("mount: inertia_kgm2 must be three positive principal moments");
  const Vec3& I = params.inertia_kgm2;
  if (I.x() > I.y() + I.z() || I.y() > I.x() + I.z() || I.z() > I.x() + I.y())
    throw ContactError("mount: inertia_kgm2 violates the triangle inequality (not a rigid body's)");
  if (!model::allFinite(params.frame_in_A)) throw ContactError("mount: frame_in_A must be finite");
  Rm_ = params.frame_in_A.orientation.normalized().toRotationMatrix();
  c_ = params.frame_in_A.position_m;
  reset();
}

void CompliantMount::reset() noexcept {
  u_.setZero();
  v_.setZero();
  th_.setZero();
  w_.setZero();
  refresh();
}

void CompliantMount::refresh() noexcept {
  const CompliantMountParams& p = params_;
  MountState& s = state_;
  s.displacement_m = Rm_ * u_;
  s.velocity_mps = Rm_ * v_;
  s.rotation_rad = Rm_ * th_;
  s.rate_radps = Rm_ * w_;
  // The spring–damper on the sensor side, about the body's centre c + u, then about A's origin.
  const Vec3 f_M = p.stiffness_N_per_m.cwiseProduct(u_) + p.damping_Ns_per_m.cwiseProduct(v_);
  const Vec3 t_M = p.stiffness_Nm_per_rad.cwiseProduct(th_) + p.damping_Nms_per_rad.cwiseProduct(w_);
  const Vec3 f_A = Rm_ * f_M;
  s.transmitted_in_A.force_N = f_A;
  s.transmitted_in_A.torque_Nm = Rm_ * t_M + (c_ + s.displacement_m).cross(f_A);
  s.energy_J = 0.5 * p.mass_kg * v_.squaredNorm() + 0.5 * w_.dot(p.inertia_kgm2.cwiseProduct(w_)) +
               0.5 * u_.dot(p.stiffness_N_per_m.cwiseProduct(u_)) + 0.5 * th_.dot(p.stiffness_Nm_per_rad.cwiseProduct(th_));
}

const MountState& CompliantMount::step(double h, const Wrench& load_on_body_in_A) noexcept {
  if (!params_.enabled) return state_;
  if (h > 0.0 && std::isfinite(h)) {
    const CompliantMountParams& p = params_;
    // The load in M, its torque about the body's centre c + u.
    const Vec3 centre = c_ + Rm_ * u_;
    const Vec3 F = Rm_.transpose() * load_on_body_in_A.force_N;
    const Vec3 T = Rm_.transpose() * (load_on_body_in_A.torque_Nm - centre.cross(load_on_body_in_A.force_N));
    const double m = p.mass_kg;
    const Vec3& I = p.inertia_kgm2;
    for (int i = 0; i < 3; ++i) {
      v_[i] = (m * v_[i] + h * (F[i] - p.stiffness_N_per_m[i] * u_[i])) / (m + h * p.damping_Ns_per_m[i]);
    }
    u_ += h * v_;
    const Vec3 gyro = w_.cross(I.cwiseProduct(w_));  // workless: ω · (ω × I ω) = 0
    for (int i = 0; i < 3; ++i) {
      w_[i] = (I[i] * w_[i] + h * (T[i] - p.stiffness_Nm_per_rad[i] * th_[i] - gyro[i])) / (I[i] + h * p.damping_Nms_per_rad[i]);
    }
    th_ += h * w_;
  }
  refresh();
  return state_;
}

Pose CompliantMount::bodyInA() const noexcept {
  Pose out;
  if (!params_.enabled) return out;
  out.orientation = model::quatFromRotationVector(state_.rotation_rad);
  // x' = c + u + R (x − c): the body turned about its centre and displaced.
  out.position_m = c_ + state_.displacement_m - (out.orientation * c_);
  return out;
}

Twist CompliantMount::pointTwist(const Vec3& p_in_A) const noexcept {
  Twist t;
  t.angular_radps = state_.rate_radps;
  t.linear_mps = state_.velocity_mps + state_.rate_radps.cross(p_in_A - (c_ + state_.displacement_m));
  return t;
}

}  // namespace dockhil::contact
