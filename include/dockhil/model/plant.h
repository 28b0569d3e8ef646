#pragma once
/// @file plant.h
/// Model of the physical rig, shared by the in-process software-in-the-loop run and the virtual
/// rig: six leg actuators (second-order lag, transport delay, quantised targets and encoders,
/// stroke limits) → forward kinematics → the passive mechanism's pose → the spring–rebound contact
/// device or the mechanisms' geometric contact (FCL) → the 6-axis force/torque sensor (sample rate, delay, noise, bias, quantisation,
/// saturation). Deterministic for a given seed. Allocation-free after construction.
///
/// Frames: base (platform base), top (moving plate), A (active port; fixed to the rig frame through
/// the F/T sensor), P (passive port; carried by the top plate), S (sensor measuring frame).

#include <array>
#include <cstdint>
#include <optional>
#include <random>
#include <memory>
#include <stdexcept>

#include "dockhil/contact/capture_latch.h"
#include "dockhil/contact/geometric_contact.h"
#include "dockhil/model/following_error.h"
#include "dockhil/model/leg_effects.h"
#include "dockhil/model/sensor_mount.h"
#include "dockhil/model/stewart.h"
#include "dockhil/model/types.h"

namespace dockhil::model {

/// Per-leg drive and actuator response: the nominal servo response of every leg, its per-leg
/// spread and the detailed leg's effects (leg_effects.h; both off by default).
struct ActuatorParams {
  double natural_frequency_hz = 15.0;
  double damping_ratio = 0.7;
  double delay_s = 0.003;       ///< transport delay from target to motion
  double resolution_m = 1e-7;   ///< target and encoder quantum (one count)
  LegSpread spread;             ///< per-leg spread (applied by legActuatorParams)
  LegEffects effects;           ///< friction, backlash, payload, resonance (LegDrivetrain)
  /// The drive's following-error supervision (0x6065 window, 0x6066 time out; following_error.h):
  /// checked by the in-process rig's drives (sim::PlantRig) and the emulated CANopen drives.
  double following_error_window_m = kDefaultFollowingErrorWindow_m;
  double following_error_timeout_s = kDefaultFollowingErrorTimeout_s;
};

/// The actuator parameters of leg `leg` (0..5): the spread applied to the nominal response (the
/// result's spread is neutral). PlantError when the spread gives a non-positive frequency or
/// damping, or a negative delay.
[[nodiscard]] ActuatorParams legActuatorParams(const ActuatorParams& params, int leg);

enum class ContactMode { kUnilateral, kBilateral };

/// Spring–rebound device along A's z axis (the docking axis).
struct ContactParams {
  ContactMode mode = ContactMode::kUnilateral;
  double stiffness_N_per_m = 1e5;
  double damping_Ns_per_m = 0.0;
  double free_z_m = 0.0;  ///< z of P's origin in A at which the spring is at its free length
};

/// Emulated 6-axis force/torque sensor.
struct FtSensorParams {
  double sample_rate_hz = 1000.0;
  double delay_s = 0.001;            ///< from sampling to availability
  double noise_force_N = 0.0;        ///< standard deviation per axis
  double noise_torque_Nm = 0.0;
  double quantum_force_N = 0.02;     ///< one count
  double quantum_torque_Nm = 0.0005;
  double range_force_N = 2000.0;     ///< saturation level per axis
  double range_torque_Nm = 200.0;
  Wrench bias;                       ///< offset added to every sample (sensor frame)
  double mount_frequency_hz = 0.0;   ///< compliant mount's mode (sensor_mount.h); 0: rigid
  double mount_damping_ratio = 0.1;
  std::uint64_t seed = 1;
  Pose S_in_A;                       ///< sensor frame in the active port frame
};

/// Which contact the platform mechanics computes: the spring–rebound device (ContactDevice, the
/// reference) or the mechanisms' geometry (contact::GeometricContact, FCL).
enum class ContactModel { kDevice, kGeometric };

struct PlantParams {
  ActuatorParams actuator;
  ContactParams contact;
  ContactModel contact_model = ContactModel::kDevice;
  contact::GeometricContactParams geometric;  ///< used when contact_model is kGeometric
  contact::LatchParams latch;  ///< the capture latch (optional, off by default), beside either contact
  FtSensorParams sensor;
  Pose A_in_base;           ///< mounting of the active port (on the sensor) in the base frame
  Pose P_in_top;            ///< mounting of the passive port on the top plate
  double substep_s = 1e-4;  ///< integration sub-step of the plant
};

class PlantError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// The compliant mount's stability at its step (the plant's sub-step / mount.substeps;
/// contact::mountStability) with the
/// contact's tangent stiffness on the mounted body at the F/T sensor's force range shared evenly
/// by the active mechanism's shapes (each on its stiffest passive shape), its lever the farthest
/// active shape from the mount's centre. Zeros without a mount. PlatformMechanics refuses an
/// unstable one.
[[nodiscard]] contact::MountStability mountStabilityAtRange(const PlantParams& params);
/// The refusal's text for an unstable mount (the figures and what to change).
[[nodiscard]] std::string mountStabilityMessage(const PlantParams& params, const contact::MountStability& m);

/// One leg actuator: x'' = wn^2 (u - x) - 2 zeta wn x', u the quantised target taking effect
/// delay_s after it was commanded (zero-order hold), RK4 sub-steps, hard stops at min/max. With
/// any of params.effects on, the leg is a LegDrivetrain driven by the same delayed target. The
/// spread is not applied here (legActuatorParams does, per leg).
/// A braked axis does not move (v = 0) and discards pending targets. Real-time safe.
class AxisActuator {
 public:
  AxisActuator(const ActuatorParams& params, double min_length_m, double max_length_m);
  /// Places the axis at rest at x_m.
  void reset(double t_s, double x_m);
  /// Target commanded at t_s, effective at t_s + delay_s. Ignored while braked.
  void command(double t_s, double target_m);
  /// Drops pending targets and makes x_m the target now (no transport delay: drive reaction).
  void holdAt(double x_m);
  /// Brake on: the axis stops where it is. Brake off: it is held at its position by the servo.
  void setBraked(bool braked);
  /// Mechanical blockage (fault injection): the axis does not move while jammed.
  void setJammed(bool jammed) { jammed_ = jammed; }
  /// Integrates to t_to_s with sub-steps no longer than max_substep_s.
  void advance(double t_to_s, double max_substep_s);

  [[nodiscard]] double position() const { return x_; }      ///< m
  [[nodiscard]] double velocity() const { return v_; }      ///< m/s
  [[nodiscard]] double measured() const;                    ///< encoder reading, quantised, m
  [[nodiscard]] double time() const { return t_; }
  [[nodiscard]] bool braked() const { return braked_; }
  [[nodiscard]] bool atLimit() const { return x_ <= min_ || x_ >= max_; }

 private:
  struct Command {
    double t_effective_s;
    double target_m;
  };
  static constexpr int kQueue = 512;
  [[nodiscard]] double quantise(double x) const;
  void integrate(double h);

  ActuatorParams params_;
  double min_, max_;
  double wn_, zeta_;
  std::optional<LegDrivetrain> detailed_;
  double t_ = 0.0, x_ = 0.0, v_ = 0.0, u_ = 0.0;
  bool braked_ = true, jammed_ = false;
  std::array<Command, kQueue> queue_{};
  int head_ = 0, size_ = 0;
};

/// Six AxisActuators (one per leg, released from the brake) with a shared transport delay.
/// Targets are time-stamped and quantised to the resolution; a target takes effect delay_s after
/// it was commanded and is held until the next one (zero-order hold, as a CSP drive without
/// interpolation). Legs stop at the stroke limits.
class LegActuators {
 public:
  LegActuators(const ActuatorParams& params, const StewartGeometry& geometry);
  void reset(double t_s, const LegVector& lengths_m);
  void command(double t_s, const LegVector& target_m);
  /// Integrates to t_to_s with sub-steps no longer than max_substep_s (RK4, exact input timing).
  void advance(double t_to_s, double max_substep_s);
  [[nodiscard]] const LegVector& position() const { return x_; }
  [[nodiscard]] const LegVector& velocity() const { return v_; }
  /// Encoder reading: position quantised to the resolution.
  [[nodiscard]] LegVector measured() const;
  [[nodiscard]] double time() const { return t_; }

 private:
  std::array<AxisActuator, kNumLegs> axes_;
  LegVector x_ = LegVector::Zero(), v_ = LegVector::Zero();
  double t_ = 0.0;
};

/// Spring along A's z acting between the passive and active mechanisms.
class ContactDevice {
 public:
  explicit ContactDevice(const ContactParams& params);
  /// Load exerted by the passive mechanism on the active one, in A about A's origin, for the
  /// pose and twist of P in A. The spring acts at P's origin along A's z.
  [[nodiscard]] Wrench onActive(const Pose& P_in_A, const Twist& P_twist_in_A) const;
  /// Elastic energy stored for the pose, J.
  [[nodiscard]] double potentialEnergy(const Pose& P_in_A) const;
  [[nodiscard]] const ContactParams& params() const { return params_; }

 private:
  ContactParams params_;
};

/// Emulated F/T sensor: samples the true load at its rate, releases each sample delay_s later.
class FtSensorModel {
 public:
  explicit FtSensorModel(const FtSensorParams& params);
  void reset(double t_s);
  /// Feeds the true load on the active mechanism (in A) over [t_prev, t_s]; call at every plant
  /// sub-step. Samples are taken at the sample instants falling in the interval.
  void observe(double t_s, const Wrench& on_active_in_A);
  /// Newest sample whose availability time is <= t_s.
  [[nodiscard]] FtSample latest(double t_s) const;
  [[nodiscard]] const FtSensorParams& params() const { return params_; }
  /// The noise generator's seed from the next reset() on (sensor.seed at construction).
  void setSeed(std::uint64_t seed) { params_.seed = seed; }

 private:
  static constexpr int kQueue = 256;
  FtSample makeSample(double t_sample, const Wrench& on_active_in_A);

  FtSensorParams params_;
  SensorMount mount_;
  double t_last_ = 0.0;
  bool mount_primed_ = false;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  double period_s_;
  double next_sample_s_ = 0.0;
  std::uint32_t counter_ = 0;
  std::array<FtSample, kQueue> queue_{};  // ring of samples, newest at head_
  int head_ = -1, size_ = 0;
};

/// Everything of the rig downstream of the legs: forward kinematics of the top, the mounting
/// chain to the passive port, the contact device and the F/T sensor. Fed with the legs' state at
/// every sub-step, by Plant (in process) or by the virtual rig (whose legs are emulated drives).
class PlatformMechanics {
 public:
  PlatformMechanics(const PlantParams& params, const StewartKinematics& kinematics);
  /// Places the top at a pose (legs at rest) and restarts the sensor at t_s.
  void reset(double t_s, const Pose& top_in_base);
  /// Legs' lengths and rates at t_s → top pose (FK from the last pose), twist, contact load,
  /// and the sensor's observation of it. Real-time safe.
  void update(double t_s, const LegVector& lengths_m, const LegVector& rates_mps);
  /// Restarts the sensor at t_s (counter 0, noise generator re-seeded, first sample taken now
  /// from the current load), as when a sensor's stream is (re)started; the geometric contact's
  /// prescribed shape motions count from t_s from then on (GeometricContact::setMotionOrigin).
  /// Real-time safe.
  void restartSensor(double t_s);
  /// The F/T noise's seed from the next sensor restart on (sensor.seed at construction).
  void setSensorSeed(std::uint64_t seed) { sensor_.setSeed(seed); }

  [[nodiscard]] FtSample sensorSample(double t_s) const { return sensor_.latest(t_s); }
  [[nodiscard]] const Pose& topInBase() const { return top_in_base_; }
  [[nodiscard]] Pose passiveInActive() const;
  [[nodiscard]] const Twist& passiveTwistInActive() const { return P_twist_in_A_; }
  /// The true load on the active mechanism (contact and latch), in A about A's origin. With a
  /// compliant mount (contact.mount) it acts on the mounted body; the sensor reads sensedWrench().
  [[nodiscard]] const Wrench& trueWrenchOnActive() const { return wrench_on_A_; }
  /// The load the F/T sensor observes, in A about A's origin: trueWrenchOnActive(), or with a
  /// compliant mount the wrench the mount transmits (contact::CompliantMount).
  [[nodiscard]] const Wrench& sensedWrench() const { return mount_.enabled() ? mount_.state().transmitted_in_A : wrench_on_A_; }
  /// The compliant mount of the active mechanism (disabled without contact.mount).
  [[nodiscard]] const contact::CompliantMount& mount() const { return mount_; }
  [[nodiscard]] const ContactDevice& contact() const { return contact_; }
  /// The geometric contact (its last contact points, gap), or null with the contact device.
  [[nodiscard]] const contact::GeometricContact* geometricContact() const { return geometric_.get(); }
  /// The capture latch's state (its force is part of trueWrenchOnActive()); open and zero when
  /// none is configured.
  [[nodiscard]] const contact::LatchState& latch() const { return latch_.state(); }
  /// Top pose that puts P at the given pose in A (the mounting chain inverted).
  [[nodiscard]] Pose topForPassiveInActive(const Pose& P_in_A) const;
  /// Forward-kinematics failures seen (non-convergence); the last good pose is kept.
  [[nodiscard]] long fkFailures() const { return fk_failures_; }
  /// With a compliant mount: the true contact force on the mounted body beyond the force the
  /// mount's stability check assumes (the sensor's range, mountStabilityAtRange()), the
  /// simulation out of its validity (the explicit coupling may be diverging; the sensor, reading
  /// the mount's filtered wrench, need not saturate). Counts the mount steps beyond it since
  /// reset(); the first one's time and force. The in-process rig ends the session on it
  /// (sim::PlantRig: a rig fault naming it).
  struct MountOverload {
    long count = 0;
    double first_time_s = -1.0;
    double first_force_N = 0.0;
    double limit_N = 0.0;
  };
  [[nodiscard]] const MountOverload& mountOverload() const { return mount_overload_; }
  [[nodiscard]] const StewartKinematics& kinematics() const { return kin_; }

 private:
  PlantParams params_;
  const StewartKinematics& kin_;
  ContactDevice contact_;
  std::unique_ptr<contact::GeometricContact> geometric_;  ///< built at construction when selected
  contact::CaptureLatch latch_;
  contact::CompliantMount mount_;
  double t_mount_ = 0.0;  ///< the mount's state time
  Pose P_prev_;           ///< P in A and its twist at t_mount_ (the mount's sub-steps interpolate from there)
  Twist P_twist_prev_;
  FtSensorModel sensor_;
  Pose A_in_base_inv_;
  Pose top_in_base_;
  Twist P_twist_in_A_;
  Wrench wrench_on_A_;
  long fk_failures_ = 0;
  MountOverload mount_overload_;
};

/// The whole rig in process: leg actuators driving the platform mechanics.
class Plant {
 public:
  Plant(const PlantParams& params, const StewartKinematics& kinematics);
  /// Places the top at a pose at rest (legs at the matching lengths).
  void reset(double t_s, const Pose& top_in_base);
  /// Sends leg targets (what the drives receive at SYNC).
  void commandLegs(double t_s, const LegVector& target_m);
  /// Advances the rig to t_to_s in sub-steps of params.substep_s.
  void advance(double t_to_s);
  /// Restarts the F/T sensor at t_s (counter 0, noise re-seeded), as a stream start does.
  void restartSensor(double t_s) { mech_.restartSensor(t_s); }

  [[nodiscard]] double time() const { return legs_.time(); }
  [[nodiscard]] FtSample sensorSample(double t_s) const { return mech_.sensorSample(t_s); }
  [[nodiscard]] const Pose& topInBase() const { return mech_.topInBase(); }
  [[nodiscard]] Pose passiveInActive() const { return mech_.passiveInActive(); }
  [[nodiscard]] const Twist& passiveTwistInActive() const { return mech_.passiveTwistInActive(); }
  [[nodiscard]] const Wrench& trueWrenchOnActive() const { return mech_.trueWrenchOnActive(); }
  [[nodiscard]] const LegActuators& legs() const { return legs_; }
  [[nodiscard]] const PlatformMechanics& mechanics() const { return mech_; }
  [[nodiscard]] const PlantParams& params() const { return params_; }
  [[nodiscard]] Pose topForPassiveInActive(const Pose& P_in_A) const { return mech_.topForPassiveInActive(P_in_A); }
  [[nodiscard]] long fkFailures() const { return mech_.fkFailures(); }

 private:
  PlantParams params_;
  const StewartKinematics& kin_;
  LegActuators legs_;
  PlatformMechanics mech_;
};

}  // namespace dockhil::model
