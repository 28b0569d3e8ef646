#pragma once
/// @file docking_model.h
/// The model work of one loop tick, shared by the software-in-the-loop validation run, the
/// virtual-rig runs and the real-time executive:
///   raw F/T sample (sensor frame S) → bias removal → wrench moved to the active port frame A →
///   both spacecraft advanced one period (CVODE) → relative state of P in A → compensation
///   (prediction + D(s)) → commanded top pose through the rig's mounting → Stewart IK → leg
///   targets, with the workspace/stroke check of the commanded pose → the legs' lost-motion
///   inverse (lost_motion.h; off unless compensation.lost_motion gives a half width).
/// tick() is real-time safe: no allocation, no locks, no I/O.

#include <cstdint>

#include "dockhil/model/compensation.h"
#include "dockhil/model/lost_motion.h"
#include "dockhil/model/online_trim.h"
#include "dockhil/model/spacecraft_dynamics.h"
#include "dockhil/model/stewart.h"

namespace dockhil::core {

struct DockingModelParams {
  model::BodyParams active, passive;
  model::DynamicsOptions dynamics;
  model::CompensationParams compensation;
  model::OnlineTrimParams online_trim;  ///< optional online correction (off by default)
  model::LostMotionParams lost_motion;  ///< optional leg-space lost-motion inverse (off by default)
  model::Pose A_in_base;  ///< active port in the platform base frame
  model::Pose P_in_top;   ///< passive port on the top plate
  model::Pose S_in_A;     ///< F/T sensor frame in the active port frame
  double period_s = 1e-3;
  double max_condition = 1e3;
  /// Approach ramp-in t_r, s (0: off). A run starts at rest while the dynamics start at the
  /// scenario's relative velocity v0: handed to the compensator as it is, that velocity step
  /// comes out of D(s) amplified by its high-frequency gain (≈ 13 at the reference: 0.57 m/s of
  /// leg rate at 50 mm/s). With t_r > 0 the compensator's input is, for τ = t − t_start < t_r,
  /// the relative state plus Δ(τ) = v0 t_r (Φ(τ/t_r) − τ/t_r + 1/2), Φ(x) = x⁶ − 3x⁵ + 5x⁴/2
  /// (the integral of the smootherstep 6x⁵ − 15x⁴ + 10x³): its velocity rises from 0 to v0 with
  /// continuous acceleration and jerk (peak |v0|·1.875/t_r), its position starts v0 t_r/2 ahead
  /// and meets the relative state at t_r, from where Δ = 0. The dynamics and what the executive
  /// records are untouched; the contact must begin after t_r (config::checkApproachRamp).
  double approach_ramp_s = 0.0;
};

/// Why a tick produced no new command (the tick path reports failures as values).
enum class TickStatus : std::uint8_t {
  kOk,
  kNonFiniteInput,  ///< the raw F/T sample has a NaN or an infinity: the dynamics never saw it
  kDynamics,        ///< the spacecraft integrator failed (the state is left as before the tick)
};
[[nodiscard]] const char* toString(TickStatus status) noexcept;

/// Everything a tick produced (valid until the next tick).
struct TickOutput {
  TickStatus status = TickStatus::kOk;    ///< kOk: the fields below are this tick's
  const char* error = "";                 ///< why not (fixed text owned by the model), "" when kOk
  double t_s = 0.0;                       ///< dynamics time the command represents (end of the step)
  model::Wrench wrench_in_A;              ///< load on the active mechanism used for the step
  model::RelativeState relative;          ///< of P in A, at t_s
  model::Pose P_in_A_command;             ///< after compensation
  model::Pose top_in_base_command;
  model::LegVector leg_targets_m = model::LegVector::Zero();  ///< IK of the command plus the lost-motion offset
  model::LimitViolation limit;            ///< first violated limit of the commanded pose
};

class DockingModel {
 public:
  DockingModel(const DockingModelParams& params, const model::StewartKinematics& kinematics);

  /// Sets both spacecraft and resets the compensator on the initial relative state (no bump).
  /// Returns the top pose the platform should hold before the first tick.
  model::Pose reset(double t_s, const model::BodyState& active, const model::BodyState& passive);

  /// Sensor bias in S (from a tare at rest), subtracted from every raw sample.
  void setBias(const model::Wrench& bias_in_S) { bias_in_S_ = bias_in_S; }
  [[nodiscard]] const model::Wrench& bias() const { return bias_in_S_; }

  /// Raw sensor reading → load on the active mechanism in A. Real-time safe.
  [[nodiscard]] model::Wrench toActivePort(const model::Wrench& raw_in_S) const;

  /// One tick (see file comment). Real-time safe, never throws: a non-finite sample or a solver
  /// failure comes back as TickOutput::status with the text in TickOutput::error, and leaves the
  /// dynamics, the compensator and the previous command as they were.
  const TickOutput& tick(const model::Wrench& raw_in_S);

  [[nodiscard]] const model::SpacecraftPair& dynamics() const { return dynamics_; }
  [[nodiscard]] const model::Compensator& compensator() const { return compensator_; }
  [[nodiscard]] const model::OnlineTrim& onlineTrim() const { return trim_; }
  [[nodiscard]] const model::LostMotionInverse& lostMotion() const { return lost_motion_; }
  [[nodiscard]] const TickOutput& last() const { return out_; }
  [[nodiscard]] const DockingModelParams& params() const { return params_; }

 private:
  void command(const model::Pose& P_in_A_command);
  /// The compensator's input: the state plus the approach ramp-in's Δ at time t_s (see
  /// DockingModelParams::approach_ramp_s); the state itself after the ramp or without one.
  [[nodiscard]] model::RelativeState rampIn(const model::RelativeState& state, double t_s) const;

  DockingModelParams params_;
  const model::StewartKinematics& kin_;
  model::SpacecraftPair dynamics_;
  model::Compensator compensator_;
  model::OnlineTrim trim_;
  model::LostMotionInverse lost_motion_;
  model::Wrench bias_in_S_;
  model::Pose P_in_top_inv_;
  double ramp_start_s_ = 0.0;  ///< time of the last reset(): the ramp-in's τ = 0
  model::Twist ramp_v0_;       ///< relative twist at the last reset(), in A
  model::ConditionCache condition_;  ///< the workspace check's bound along the commanded poses
  TickOutput out_;
};

}  // namespace dockhil::core
