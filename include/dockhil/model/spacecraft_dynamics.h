#pragma once
/// @file spacecraft_dynamics.h
/// Newton–Euler dynamics of the two docking spacecraft (seed 002, eqs. 3–8), integrated with
/// SUNDIALS CVODE, advancing exactly one loop period per call.
///
/// Frames: I = inertial (right-handed, fixed); B1/B2 = body frames of the active (1) and
/// passive (2) spacecraft, origin at the centre of mass; A = active docking port frame (fixed in
/// B1), P = passive docking port frame (fixed in B2). Port frames are defined so that A and P
/// coincide when the spacecraft are mated; the docking axis is A's +z, pointing from the active
/// towards the passive spacecraft.

#include "dockhil/error.h"
#include <cstdint>
#include <memory>
#include <stdexcept>

#include "dockhil/model/types.h"

namespace dockhil::model {

/// Constant parameters of one rigid spacecraft.
struct BodyParams {
  double mass_kg = 1.0;
  Mat3 inertia_kgm2 = Mat3::Identity();  ///< about the CoM, in the body frame; symmetric positive definite
  Pose port_in_body;                     ///< docking port frame in the body frame
  Vec3 thrust_N = Vec3::Zero();          ///< constant thrust through the CoM, body frame
};

/// Kinematic state of one rigid spacecraft.
struct BodyState {
  Vec3 position_m = Vec3::Zero();    ///< CoM in I
  Vec3 velocity_mps = Vec3::Zero();  ///< CoM velocity in I
  Quat attitude = Quat::Identity();  ///< body → inertial (B_in_I orientation), unit
  Vec3 rate_radps = Vec3::Zero();    ///< angular velocity of B relative to I, in B
};

/// Pose, twist and acceleration of the passive port P relative to the active port A, as seen by
/// an observer fixed in A (seed 002 eqs. 7–8): position of P's origin in A, its first and second
/// time derivatives taken in A, and the angular velocity/acceleration of P relative to A
/// expressed in A.
struct RelativeState {
  Pose P_in_A;
  Twist twist_in_A;
  Accel accel_in_A;
};

/// Solver settings. Tolerances are relative/absolute on the state (SI), CVODE's usual error
/// weights 1 / (rel_tol |y_i| + abs_tol).
struct DynamicsOptions {
  double rel_tol = 1e-11;
  double abs_tol = 1e-13;
  long max_steps_per_tick = 5000;
  /// true: every step restarts CVODE on the deviation from the tick's Taylor polynomial (one
  /// order-1 step per tick where the tolerance allows; docs/performance.md). false: the plain
  /// scheme, CVODE on the state itself, restarted when the wrench changes (several small steps
  /// per tick) and continued while it does not; an independent reference for tests and benchmarks.
  bool taylor_restart = true;
};

/// Solver work counters since the last reset.
struct DynamicsStats {
  long steps = 0;      ///< CVODE steps
  long rhs_evals = 0;  ///< evaluations of the right-hand side f (CVODE's and the Taylor bases')
  long reinits = 0;    ///< CVODE restarts
};

/// Outcome of one SpacecraftPair::step (the tick path reports failures as values, never throws).
enum class StepStatus : std::uint8_t {
  kOk,
  kBadStep,         ///< dt not finite or <= 0
  kNonFiniteInput,  ///< the contact wrench has a NaN or an infinity: nothing was integrated
  kSolverFailure,   ///< CVODE failed (CV_TOO_MUCH_WORK, ...): the state is left as before the step
};
[[nodiscard]] const char* toString(StepStatus status) noexcept;

/// Thrown for invalid parameters or states at construction and reset (never by step()); the
/// message names the cause.
class DynamicsError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

/// The coupled two-body system. CVODE memory is created once in the constructor and reused.
/// The contact wrench is the load exerted by the passive mechanism on the active one, expressed
/// in A and taken about A's origin (the contact point); the passive body receives the exact
/// opposite load at the same point, so total momentum is conserved by construction.
class SpacecraftPair {
 public:
  SpacecraftPair(const BodyParams& active, const BodyParams& passive, const DynamicsOptions& options = {});
  ~SpacecraftPair();
  SpacecraftPair(const SpacecraftPair&) = delete;
  SpacecraftPair& operator=(const SpacecraftPair&) = delete;

  /// Sets time and states (not real-time safe only in that it reinitialises CVODE; no allocation).
  void reset(double t_s, const BodyState& active, const BodyState& passive);

  /// Advances exactly dt_s with the contact wrench held constant over the step (zero-order hold):
  /// a new initial-value problem from the current state, so the held wrench is exact (CVODE
  /// restarted, see DynamicsOptions::taylor_restart). Real-time safe: no allocation, never
  /// throws. On any status but kOk the pair is left exactly as before the call and stepError()
  /// says why (with the CVODE flag and time).
  StepStatus step(double dt_s, const Wrench& contact_on_active_in_A) noexcept;
  /// Text of the last failed step() (fixed buffer, valid until the next step()); "" after kOk.
  [[nodiscard]] const char* stepError() const noexcept;

  [[nodiscard]] double time() const;
  [[nodiscard]] BodyState active() const;
  [[nodiscard]] BodyState passive() const;
  [[nodiscard]] const BodyParams& activeParams() const;
  [[nodiscard]] const BodyParams& passiveParams() const;

  /// Relative state of P in A, with the acceleration computed for the last applied wrench.
  [[nodiscard]] RelativeState relative() const;

  /// Pose of a port frame in I.
  [[nodiscard]] Pose activePortInInertial() const;
  [[nodiscard]] Pose passivePortInInertial() const;

  /// Conserved quantities for tests and telemetry: total linear momentum (I), total angular
  /// momentum about I's origin (I), total kinetic energy.
  [[nodiscard]] Vec3 linearMomentum() const;
  [[nodiscard]] Vec3 angularMomentum() const;
  [[nodiscard]] double kineticEnergy() const;

  [[nodiscard]] DynamicsStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dockhil::model
