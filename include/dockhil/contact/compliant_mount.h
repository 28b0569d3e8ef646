#pragma once
/// @file compliant_mount.h
/// A six-axis compliant mount of the active docking mechanism on the F/T sensor (a compliant
/// wrist, as HIL docking rigs put a passive compliance in the load path of stiff metal contacts:
/// DLR's EPOS; docs/scenarios.md). The mechanism is a rigid body of mass m and principal moments
/// (I_x, I_y, I_z) about the axes of the mount frame M (posed in A; its origin is the mount's
/// elastic centre and the body's centre of mass), held on the sensor side (the rig's fixed frame)
/// by a linear spring–damper per axis of M:
///   translation u (the body's displacement, in M):   m u'' = F − K_t u − C_t u'
///   rotation θ (rotation vector, in M):              I θ'' = T − K_r θ − C_r θ' − ω × I ω
/// F and T the external load on the body (the contact, about its centre), K and C diagonal in M.
/// Small deflections: the rotation is the rotation vector θ (θ' = ω), the body posed at
/// A'_in_A = [c + u] · exp(θ) · [−c] (c the mount point in A). The wrench the mount transmits to
/// the sensor side (what the sensor reads) is the spring–damper's, K u + C u' and K_r θ + C_r ω,
/// about the body's centre c + u: a massless element, so it equals the load on the body when the
/// body is at rest.
///
/// Integration (step()): semi-implicit (symplectic) Euler per sub-step h, the external load held
/// (explicit, from the contact at the body's pose before the step), the spring explicit and the
/// damper implicit: v' = (m v + h (F − K u)) / (m + h C), u' = u + h v'. Undamped, its energy is
/// bounded (no drift) with a relative error of order h ω, its frequency exact to (h ω)²/24.
/// Stability: the mount's own stiffness and the explicit contact coupling together (the contact's
/// tangent stiffness, damping and friction slope, the latch's, at their levers) in one bound
/// (mountStability(); the configuration and the plant check it at the mount's step).
///
/// Shared by the in-process plant and the virtual rig (model::PlatformMechanics). SI units.
/// step() is real-time safe (no allocation, never throws).

#include <cstddef>
#include <string>

#include "dockhil/model/types.h"

namespace dockhil::contact {

using model::Pose;
using model::Twist;
using model::Vec3;
using model::Wrench;

/// The mount's configuration (`contact.mount`, docs/configuration.md). Off by default.
struct CompliantMountParams {
  bool enabled = false;
  Pose frame_in_A;                               ///< M: the elastic centre (= the body's centre of mass) and the axes
  Vec3 stiffness_N_per_m = Vec3::Zero();         ///< K_t along M's x, y, z (> 0)
  Vec3 stiffness_Nm_per_rad = Vec3::Zero();      ///< K_r about M's x, y, z (> 0)
  Vec3 damping_Ns_per_m = Vec3::Zero();          ///< C_t (>= 0)
  Vec3 damping_Nms_per_rad = Vec3::Zero();       ///< C_r (>= 0)
  double mass_kg = 0.0;                          ///< m > 0: the mounted mechanism
  Vec3 inertia_kgm2 = Vec3::Zero();              ///< principal moments about M's axes at its origin (> 0)
  /// Steps of the mount (and of the contact on it) per plant sub-step (>= 1): the explicit
  /// coupling's stability bound holds for the sub-step / substeps (P interpolated in between).
  int substeps = 1;
};

/// The mount's state after the last step, in A.
struct MountState {
  Vec3 displacement_m = Vec3::Zero();    ///< u (A)
  Vec3 velocity_mps = Vec3::Zero();      ///< u' (A)
  Vec3 rotation_rad = Vec3::Zero();      ///< θ (A)
  Vec3 rate_radps = Vec3::Zero();        ///< ω (A)
  Wrench transmitted_in_A;               ///< the spring–damper's wrench on the sensor side, A, about A's origin
  double energy_J = 0.0;                 ///< kinetic + elastic
};

/// The natural frequencies of the mount's six axes, rad/s: sqrt(K_t/m) and sqrt(K_r/I) per axis of M.
struct MountFrequencies {
  Vec3 translation_radps = Vec3::Zero();
  Vec3 rotation_radps = Vec3::Zero();
};
[[nodiscard]] MountFrequencies mountFrequencies(const CompliantMountParams& p);

/// See the file comment. Throws ContactError (geometric_contact.h) on invalid parameters.
class CompliantMount {
 public:
  explicit CompliantMount(const CompliantMountParams& params);
  /// The body at rest at its rest pose (no deflection). Real-time safe.
  void reset() noexcept;
  /// Advances by h under the external load on the body (A, about A's origin) and returns the
  /// state, with the wrench transmitted to the sensor side. h <= 0 only recomputes the wrench.
  const MountState& step(double h, const Wrench& load_on_body_in_A) noexcept;
  /// The body's pose in A (A'_in_A: the active port frame carried by the deflected body).
  [[nodiscard]] Pose bodyInA() const noexcept;
  /// Velocity of a point of the body at p_in_A (A) and the body's angular velocity (A).
  [[nodiscard]] Twist pointTwist(const Vec3& p_in_A) const noexcept;
  [[nodiscard]] const MountState& state() const { return state_; }
  [[nodiscard]] const CompliantMountParams& params() const { return params_; }
  [[nodiscard]] bool enabled() const { return params_.enabled; }

 private:
  void refresh() noexcept;
  CompliantMountParams params_;
  model::Mat3 Rm_ = model::Mat3::Identity();  // M's axes in A
  Vec3 c_ = Vec3::Zero();                     // M's origin in A
  // State in M.
  Vec3 u_ = Vec3::Zero(), v_ = Vec3::Zero(), th_ = Vec3::Zero(), w_ = Vec3::Zero();
  MountState state_;
};

/// One explicit load path on the mounted body for the stability check: a stiffness k (N/m) and a
/// damping c (N s/m, the contact's damper or the slope μ F_n / v_ε of its regularised friction)
/// acting at a point at most lever_m from the mount's centre.
struct MountLoad {
  double stiffness_N_per_m = 0.0;
  double damping_Ns_per_m = 0.0;
  double lever_m = 0.0;
};

/// The stability of the mount at its step h. Symplectic Euler on M x'' = −K x − C x' (the loads
/// explicit) is stable for h² λ_K + 2 h λ_C < 4, λ the largest eigenvalue of M⁻¹K and M⁻¹C. A
/// load at lever r moves its point through the translation and the rotation together: its
/// M⁻¹-weighted stiffness is at most k (1/m + r²/I_min) (J M⁻¹ Jᵀ of a point load), and the
/// eigenvalues of a sum are at most the sum of theirs (Weyl), so the check bounds
///   (h ω)² = h² (ω_mount² + Σ k_i w_i) + 2 h Σ c_i w_i,   w_i = 1/m + r_i²/I_min,
/// ω_mount the mount's own stiffest axis (its damper is implicit: not counted). Stable when < 2.
struct MountStability {
  double h_omega_mount = 0.0;    ///< h ω of the mount's own stiffest axis
  double h_omega_contact = 0.0;  ///< sqrt(h² Σ k_i w_i + 2 h Σ c_i w_i): the loads alone
  double h_omega = 0.0;          ///< the combined figure the verdict is on
  [[nodiscard]] bool stable() const { return h_omega < 2.0; }
};
[[nodiscard]] MountStability mountStability(const CompliantMountParams& p, double h_s, const MountLoad* loads, std::size_t n_loads);

}  // namespace dockhil::contact
