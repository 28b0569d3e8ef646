#pragma once
/// @file safety.h
/// The executive's safety monitor: every limit the tick checks, the first violation latched as a
/// Fault with its cause and values, warnings reported once per crossing. Limits:
/// - force and torque of the processed wrench (active port frame A), per axis and norm;
/// - leg targets: stroke (URDF limits minus a margin), velocity (first difference of consecutive
///   targets over T), acceleration and jerk (second and third differences over a fixed 1 ms
///   window, exec::LegDifferences: the same limit at any loop rate, the per-period differences
///   at 1 kHz), so the limit holds for what the drives are told;
/// - workspace / singularity of the commanded pose (from the docking model's check);
/// - non-finite values anywhere in the wrench, the model state or the targets;
/// - energy growth: a passivity observer integrates the power the measured contact force
///   does on the simulated bodies over each step, W = sum(-F·Δp - T_P·Δθ) (T_P the torque moved
///   from A's origin to P's, T_A - p × F; Δp, Δθ: the
///   step's change of P's position and orientation in A, so the work is exact for the force held
///   over the step; F·v·T would be off by F·a·T²/2 per step), over a run; a passive
///   contact returns at most what it absorbed, so W > max(energy_growth_rel·absorbed, floor) is a
///   fault (the loop's delays are injecting energy: seed 002's R > 1).
/// Sensor, drive, bus and overrun faults come from elsewhere and are latched through raise().
/// All methods are real-time safe (no allocation; texts go to a fixed buffer).

#include <cstdint>
#include <limits>
#include <memory>

#include "dockhil/config/exec_config.h"
#include "dockhil/exec/interference.h"
#include "dockhil/exec/leg_differences.h"
#include "dockhil/model/stewart.h"
#include "dockhil/model/types.h"

namespace dockhil::exec {

enum class FaultCause : std::uint8_t {
  kNone,
  kForce,            ///< |F| per axis or norm above force_stop_N
  kTorque,
  kLegStroke,        ///< target outside the stroke minus margin
  kLegVelocity,
  kLegAcceleration,
  kWorkspace,        ///< commanded pose refused (stroke, velocity, singular)
  kNonFinite,
  kSensorStale,
  kSensorSaturated,
  kDrive,            ///< CiA 402 master fault: EMCY, heartbeat loss, drive fault, boot errors
  kBus,              ///< bus-off, error-passive, bus silence, lockstep acknowledgement lost
  kEnergy,           ///< passivity observer
  kOverrun,          ///< overrun streak
  kOperator,         ///< operator quick stop (second signal, or a stop while not running)
  kDynamics,         ///< solver failure
  kSensorDisorder,   ///< persistent late or duplicate F/T samples (rig::RigFaultKind::kSensorDisorder)
  kLegJerk,          ///< third difference of consecutive targets / T³ above leg_jerk_mps3
  kInterference,     ///< two parts of the platform closer than executive.safety.interference.min_clearance_m
  kSensorDevice,     ///< the F/T device reported a critical condition (rig::RigFaultKind::kSensorDevice)
};
[[nodiscard]] const char* toString(FaultCause cause);

/// A latched fault: plain data, text in a fixed buffer.
struct Fault {
  FaultCause cause = FaultCause::kNone;
  int index = -1;        ///< axis (0..2 x/y/z, 3 = norm) or leg (0..5), -1 when none
  double value = 0.0;    ///< offending value (SI)
  double limit = 0.0;
  double t_s = 0.0;      ///< executive time
  char text[192] = {};   ///< "force_limit: Fz = -412.0 N beyond 400.0 N (t = 1.234 s)"
  [[nodiscard]] bool active() const { return cause != FaultCause::kNone; }
};

/// A warning crossing (reported once until the value falls back below the level).
struct Warning {
  bool raised = false;
  char text[160] = {};
};

/// The docking mechanisms for executive.safety.interference.mechanisms (the contact's geometry
/// and the rig's mounting): the active one fixed to the frame, the passive one on the top.
/// Prescribed shape motions (jaws) are not followed: the shapes stay at their start poses.
struct MountedMechanisms {
  const contact::MechanismSpec* active = nullptr;   ///< shapes posed in A
  model::Pose A_in_base;
  const contact::MechanismSpec* passive = nullptr;  ///< shapes posed in P
  model::Pose P_in_top;
};

/// The interference check's sizes as the configuration gives them (executive.safety.interference:
/// enabled, min_clearance_m, the legs' radius, the plates and the top plate's opening), without
/// parts: the frame and mechanism shapes SafetyMonitor adds. Not real-time safe (start-up).
[[nodiscard]] InterferenceConfig interferenceSizes(const config::SafetyConfig& cfg);

class SafetyMonitor {
 public:
  /// Builds the interference check when cfg.interference (its frame shapes, and the mechanisms
  /// when cfg.interference_mechanisms: then `mechanisms` must name both); throws
  /// InterferenceError for a part the check cannot take.
  SafetyMonitor(const config::SafetyConfig& cfg, const model::StewartGeometry& geometry, double period_s,
                const MountedMechanisms& mechanisms = {});

  /// Forgets the previous targets (after a stop / reset) and the observer.
  void resetTargets();
  /// Starts a new run of the passivity observer.
  void resetObserver();

  /// Checks the processed wrench; latches kForce/kTorque/kNonFinite. Warning: `warning` set.
  bool checkWrench(double t_s, const model::Wrench& wrench_in_A, Warning& warning);
  /// Checks leg targets (stroke with margin, velocity, acceleration, jerk, finiteness). The
  /// acceleration and jerk checks are skipped when `check_accel` is false (the executive's
  /// run-in: a scenario starting with a relative velocity is a velocity step for the platform);
  /// the differences are still tracked, so the checks resume on the next call with true.
  bool checkTargets(double t_s, const model::LegVector& targets_m, bool check_accel = true);
  /// Interference check of a commanded top pose (when executive.safety.interference is set):
  /// latches kInterference naming the two parts and their distance. Real-time safe.
  bool checkClearance(double t_s, const model::Pose& top_in_base);
  /// The last clearance checkClearance() computed, m (infinity when the check is off).
  [[nodiscard]] double lastClearance() const { return last_clearance_m_; }
  /// The smallest clearance checkClearance() has computed since construction or the last
  /// clear(), and its two parts (clearance infinity and parts -1 while none was computed).
  struct ClearanceMinimum {
    double clearance_m = std::numeric_limits<double>::infinity();
    int part_a = -1, part_b = -1;
  };
  [[nodiscard]] const ClearanceMinimum& minClearance() const { return min_clearance_; }
  /// Name of an interference part (InterferenceCheck::name; "?" when the check is off).
  [[nodiscard]] const char* interferencePartName(int part) const;
  /// Passivity observer step: the wrench on the active mechanism applied over the step and P's
  /// pose in A at the end of the step.
  bool observe(double t_s, const model::Wrench& wrench_in_A, const model::Pose& P_in_A);
  /// The observer's energy-growth fault on (default) or off. Off, the work is still integrated
  /// and reported (the validation experiment measures an uncompensated R > 1 on purpose).
  void setEnergyStop(bool on) { energy_stop_ = on; }
  /// Latches an external fault (first one wins). printf-style text.
  void raise(FaultCause cause, double t_s, int index, double value, double limit, const char* fmt, ...)
      __attribute__((format(printf, 7, 8)));
  void clear();

  [[nodiscard]] const Fault& fault() const { return fault_; }
  [[nodiscard]] bool faulted() const { return fault_.active(); }
  [[nodiscard]] double injectedEnergy() const { return work_J_; }
  [[nodiscard]] double absorbedEnergy() const { return absorbed_J_; }
  /// The largest |F| (norm of all three axes) checkWrench() has seen since construction, N.
  [[nodiscard]] double maxForceNorm() const { return max_force_N_; }
  [[nodiscard]] double legVelocityLimit() const { return v_max_; }
  /// The time the jerk check looks back over the targets (3 windows), s: the run-in needs it.
  [[nodiscard]] double differenceSpan() const { return diff_.span(); }

 private:
  config::SafetyConfig cfg_;
  model::LegVector min_, max_;
  double v_max_;
  double period_s_;
  LegDifferences diff_;  ///< the targets' history: velocity per period, acceleration and jerk over 1 ms
  bool warned_force_ = false, warned_torque_ = false;
  double work_J_ = 0.0, absorbed_J_ = 0.0, max_force_N_ = 0.0;
  model::Pose prev_P_in_A_;
  bool have_prev_P_ = false;
  bool energy_stop_ = true;
  std::shared_ptr<InterferenceCheck> interference_;  ///< null when off
  double last_clearance_m_ = std::numeric_limits<double>::infinity();
  ClearanceMinimum min_clearance_;
  Fault fault_;
};

}  // namespace dockhil::exec
