#pragma once
/// @file executive.h
/// The daemon's state machine, safety and moves: what the executive decides each tick, and
/// nothing about how the tick is clocked (exec::LoopRunner), what the rig is (rig::RigInterface:
/// the CAN rig, real or virtual, or the in-process plant) or where telemetry goes (TelemetrySink).
///
/// States: connect (drives booted and enabled by the rig, F/T stream started) → home (smooth
/// move of the top from where it is to the scenario's start pose) → tare (sensor bias averaged at
/// rest) → ready (waiting for "arm") → armed (waiting for "start") → running (the docking
/// scenario: DockingModel tick per period) → stopping (smooth move back to the platform's home
/// pose) → done. Any fault → fault: quick stop of every drive, latched until "reset", which
/// re-runs connect.
///
/// One tick (tick()): rig.read(t) → commands → the rig's own faults and the overrun streak →
/// state work (model tick while running) → safety on the wrench, the targets and the energy →
/// rig.write(t, targets) → the tick's record (telemetry::TelemetrySample, the one record type
/// from the tick to the wire), handed to the sink by publish(). tick() and publish() never
/// allocate, lock, block, throw or write to disk; commands and stop requests arrive through
/// atomics. Faults are values (Fault: cause, offending value, limit, text).

#include <atomic>
#include <cstdint>

#include "dockhil/config/rig_config.h"
#include "dockhil/core/docking_model.h"
#include "dockhil/exec/command_auth.h"
#include "dockhil/exec/safety.h"
#include "dockhil/rig/rig.h"
#include "dockhil/telemetry/records.h"

namespace dockhil::exec {

enum class State : std::uint8_t { kConnect, kHome, kTare, kReady, kArmed, kRunning, kStopping, kDone, kFault };
[[nodiscard]] const char* toString(State s);
inline constexpr int kNumStates = 9;

/// Where the stopping state is: the move home (the whole stop without a separation), or first
/// the brake to rest, the centring (ExecutiveOptions::separation_centre) and the separation
/// along the docking axis (executive.motion.separation_m).
enum class StopPhase : std::uint8_t { kHome, kBrake, kSeparate, kCentre };
[[nodiscard]] const char* toString(StopPhase p);

/// Operator commands (the words of dockhil_lcm::command_t; see command_auth.h).
using Command = CommandKind;

/// What the loop runner knows of a tick before it runs (stamped into the tick's record).
struct TickStamp {
  std::int64_t utime_us = 0;        ///< wall clock (CLOCK_REALTIME, µs since the epoch) at the wake-up
  double wakeup_latency_us = 0.0;   ///< wake-up minus the tick's deadline (0 when the rig paces the loop)
  std::uint64_t overruns = 0;       ///< deadlines missed since the loop started
  int consecutive_overruns = 0;     ///< current streak (checked against safety.overrun_fault_streak)
  std::uint64_t loop_ticks = 0;     ///< ticks the runner has executed, this one included
};

/// Where the executive hands telemetry. Implementations must not block or allocate.
class TelemetrySink {
 public:
  virtual ~TelemetrySink() = default;
  virtual void onTick(const telemetry::TelemetrySample& record) noexcept = 0;
  virtual void onEvent(const telemetry::TelemetryEvent& event) noexcept = 0;
};

/// A leg trajectory that a session runs in place of the docking scenario (e.g. the bounded
/// excitation of `dockhil identify`): leg targets as a function of the time since "start". The
/// running state then commands these targets (every stroke, velocity, acceleration and jerk limit
/// applies from the first tick, there is no run-in), checks the wrench against the force limits,
/// and ends the run after duration() with the usual smooth stop. The program that owns it checks
/// it against the limits before the session (the executive only stops one that leaves them).
class LegTrajectory {
 public:
  virtual ~LegTrajectory() = default;
  /// Leg targets, m, at t_s since the run started. Real-time safe.
  virtual void targets(double t_s, model::LegVector& out) const noexcept = 0;
  /// Run length, s.
  [[nodiscard]] virtual double duration() const noexcept = 0;
};

/// Options of the executive that are not rig configuration (set by the program that runs it).
struct ExecutiveOptions {
  /// Not null: the running state runs this trajectory instead of the docking model (not owned).
  const LegTrajectory* trajectory = nullptr;
  /// Skip homing when the measured legs already stand at the scenario's start pose (within
  /// home_tolerance_m on every leg): the software-in-the-loop run starts at rest there. A rig
  /// whose legs are elsewhere is homed as usual.
  bool skip_homing_at_start = false;
  double home_tolerance_m = 1e-5;
  /// The passivity observer's energy-growth fault (off: integrated and reported only).
  bool energy_stop = true;
  /// A separating stop (executive.motion.separation_m > 0) first centres the mechanisms: a
  /// translation of P across its docking axis (in P's x-y plane) that puts the point fixed in A
  /// (e.g. the probe head's capture point) on P's axis through the point fixed in P (the capture
  /// point behind the cone's throat), so that backing out along the axis clears the throat. The
  /// scenario runner sets them from the scenario's capture points (design geometry, not the
  /// plant's state); off: the separation backs out from where the brake came to rest.
  bool separation_centre = false;
  model::Vec3 centre_point_in_A = model::Vec3::Zero();
  model::Vec3 centre_point_in_P = model::Vec3::Zero();
};

/// What a session did, for the run summary.
struct RunSummary {
  State final_state = State::kConnect;
  Fault fault;
  std::int64_t ticks = 0;
  double t_s = 0.0;
  double run_started_s = -1.0, run_ended_s = -1.0;
  double peak_force_N = 0.0;
  double injected_energy_J = 0.0, absorbed_energy_J = 0.0;
  model::Wrench bias_in_S;
  int tare_samples = 0;
  /// The F/T force noise over the same tare samples (the platform at rest): per axis of S the
  /// sample standard deviation, their rms over the three axes, N. 0 with fewer than 2 samples.
  double tare_force_noise_N = 0.0;
  std::uint64_t sensor_samples = 0, sensor_malformed = 0, sensor_missed = 0;
  std::uint64_t sensor_device_errors = 0;    ///< critical reports of the F/T device (samples refused)
  std::uint64_t sensor_device_warnings = 0;  ///< samples the F/T device flagged with a warning
  std::uint64_t unknown_frames = 0;
  std::uint64_t commands_accepted = 0;
  std::uint64_t commands_rejected = 0;
  bool visited[kNumStates] = {};  ///< states entered (index = State)
  model::LegVector legs_at_fault_m = model::LegVector::Zero();  ///< measured lengths when the fault latched
  model::LegVector legs_final_m = model::LegVector::Zero();     ///< measured lengths at the last tick
};

class Executive {
 public:
  /// The executive activates the rig on its first tick. `rig` must be configure()d.
  Executive(const config::RigConfig& cfg, const model::StewartKinematics& kinematics, rig::RigInterface& rig,
            TelemetrySink* sink = nullptr, const ExecutiveOptions& options = {});

  /// One period (see the file comment). Real-time safe.
  void tick(const TickStamp& stamp = {});
  /// Hands this tick's record, with its compute time (µs, measured by the runner), to the sink.
  /// Real-time safe.
  void publish(double compute_us);

  /// Thread-safe, lock-free: queued for the next tick.
  void command(Command c);
  /// Thread-safe, lock-free: a command was refused (by the wire decoder or the verifier; reason
  /// any CommandReject but kNone). Counted in the summary at the next tick and reported as a
  /// `command_rejected` event: at most one per second of executive time, with the number refused
  /// since the previous event and the last reason.
  void commandRejected(CommandReject reason);
  /// Thread-safe (signal handlers too): a safe stop (smooth return, then done); `quick` latches
  /// an operator fault with a quick stop at once.
  void requestStop(bool quick);
  /// Orderly end of a session: shutdown (controlword 0x06, brakes on) to every drive; keep
  /// ticking a few periods so that it reaches them. Not for a moving platform.
  void shutdownDrives();
  /// The rig stopped pacing the loop (lockstep acknowledgement lost): latches a bus fault with
  /// `why` and quick-stops. Real-time safe.
  void linkLost(const char* why);

  [[nodiscard]] State state() const { return state_; }
  /// The stop's phase (meaningful in State::kStopping): the phase the next command comes from
  /// (a phase that ended this tick has already handed over to the next one).
  [[nodiscard]] StopPhase stopPhase() const { return stop_phase_; }
  /// The state whose work made this tick's command (the leg targets written this tick): state()
  /// is the state after the tick, which differs on the tick of a transition (e.g. the run's last
  /// command, when the run ends after it, is a running command in a tick that ends stopping);
  /// State::kFault in a tick that latched a fault (its targets were refused).
  [[nodiscard]] State commandState() const { return command_state_; }
  /// The stop phase whose move made this tick's command (meaningful when commandState() is
  /// State::kStopping): the brake's last command (its rest pose) is the brake's, even though the
  /// centring (or separation) takes over from the next tick on. What a record of the tick labels.
  [[nodiscard]] StopPhase commandPhase() const { return command_phase_; }
  [[nodiscard]] bool finished() const;
  [[nodiscard]] const Fault& fault() const { return safety_.fault(); }
  /// The safety monitor (its limits, the interference check's smallest clearance).
  [[nodiscard]] const SafetyMonitor& safety() const { return safety_; }
  [[nodiscard]] const RunSummary& summary() const { return summary_; }
  [[nodiscard]] double time() const { return t_; }
  [[nodiscard]] const telemetry::TelemetrySample& record() const { return record_; }
  [[nodiscard]] const core::DockingModel& model() const { return model_; }
  [[nodiscard]] const config::RigConfig& config() const { return cfg_; }

 private:
  struct Move {  ///< quintic move of the top between two poses, starting at velocity v0 (and w0)
    model::Pose from, to;
    model::Vec3 v0 = model::Vec3::Zero();  ///< m/s, base frame (a stop from a moving command)
    /// rad/s, base frame: the brake of a separating stop carries the command's rate too (zero
    /// for every other move, whose attitude is the slerp from `from` to `to`).
    model::Vec3 w0 = model::Vec3::Zero();
    /// m/s^2 and rad/s^2, base frame: the brake's start continues the command's acceleration and
    /// angular acceleration (p''(0); zero for every other move).
    model::Vec3 a0 = model::Vec3::Zero();
    model::Vec3 alpha0 = model::Vec3::Zero();
    double t0 = 0.0, duration = 0.0;
    /// A stop from a run with compensation.lost_motion on: the stage's offset continued from
    /// the stop on the IK targets (a transition under way finishes, then the offset fades out:
    /// model::LostMotionInverse::fade()), for fade_s (its duration); none (fade_s 0) for every
    /// other move.
    model::LostMotionFade fade;
    double fade_s = 0.0;
    bool active = false;
  };
  void enter(State s);
  void event(telemetry::Severity severity, const char* code, std::initializer_list<double> values, const char* fmt,
             ...) __attribute__((format(printf, 5, 6)));
  void latch();  ///< fault just raised: quick stop, event, state fault
  void raiseRigFault(const rig::RigFault& f);
  void startMove(const model::Pose& from, const model::Pose& to, const model::Vec3& v0 = model::Vec3::Zero());
  /// Smooth move to the home pose from the current command (and its velocity); from a docking
  /// run with executive.motion.separation_m > 0: brake, separation, then home (StopPhase).
  void startStop(bool before_this_tick);
  /// The separating stop's first phase: from the command `from` moving at v0 (m/s) and w0
  /// (rad/s) and accelerating at a0 (m/s^2) and alpha0 (rad/s^2), to rest at
  /// from + T (v0 / 2 + a0 T / 12) (the attitude turned likewise by w0, alpha0): a velocity of
  /// v0 (1 - 3 tau^2 + 2 tau^3) + a0 T (tau - 2 tau^2 + tau^3), the acceleration continuous at
  /// the start (no step for the legs' jerk limit), T chosen for half the legs' jerk limit and an
  /// acceleration within max(half the legs' limit, the command's own) (executive.cpp).
  void startBrake(const model::Pose& from, const model::Vec3& v0, const model::Vec3& w0, const model::Vec3& a0,
                  const model::Vec3& alpha0);
  /// The separating stop's second phase: rest to rest from `from` by separation_m along the
  /// passive port's +z (the docking axis), within separation_speed_mps and half the legs'
  /// acceleration and jerk limits.
  void startSeparation(const model::Pose& from);
  /// The separating stop's centring (options_.separation_centre): rest to rest from `from`.
  void startCentre(const model::Pose& from);
  /// A rest-to-rest translation of the top by `delta_in_base` from `from`, at the separation's
  /// speed and within half the legs' acceleration and jerk limits.
  void startTranslation(const model::Pose& from, const model::Vec3& delta_in_base);
  void beginTare();
  [[nodiscard]] model::Pose movePose() const;
  [[nodiscard]] bool moveDone() const;
  [[nodiscard]] model::Pose actualTopPose(const model::LegVector& legs_m);
  void handleCommands();
  void stepState(const rig::RigInput& in);
  /// A commanded top pose of a move or a trajectory, checked as every commanded pose is (the
  /// workspace: a fault "workspace: <who> <what> refused: ..."; the clearance); false once
  /// faulted, else it becomes the last commanded pose.
  bool acceptTopCommand(const model::Pose& top_in_base, const char* who, const char* what);
  /// The commanded top pose's history (last, one and two ticks earlier) moved on by one tick.
  void pushTopCommand(const model::Pose& top_in_base);
  bool commandLegs(const model::LegVector& targets);
  void fillRecord(const rig::RigInput& in);

  config::RigConfig cfg_;
  const model::StewartKinematics& kin_;
  rig::RigInterface& rig_;
  TelemetrySink* sink_;
  ExecutiveOptions options_;
  core::DockingModel model_;
  SafetyMonitor safety_;
  double period_s_;
  double run_s_;
  double run_in_s_ = 0.0;  ///< acceleration limit suspended this long after a run starts
  State state_ = State::kConnect;
  double t_ = 0.0;
  std::int64_t tick_ = 0;
  TickStamp stamp_;
  double state_since_s_ = 0.0;
  bool activated_ = false;
  bool streaming_ = false;
  bool first_connect_ = true;  ///< skip_homing_at_start applies to the first connect only
  model::Pose start_pose_;     ///< scenario start pose of the top (homing target)
  model::LegVector start_legs_ = model::LegVector::Zero();
  model::LimitViolation start_limit_;  ///< the start pose's first violated limit (none: ok)
  model::Pose home_pose_;      ///< the platform's geometric home (stopping target)
  model::ConditionCache condition_;  ///< acceptTopCommand()'s workspace bound along the commanded poses
  model::Pose last_top_cmd_;
  model::Pose prev_top_cmd_;   ///< the command one tick earlier (velocity at a stop)
  model::Pose prev2_top_cmd_;  ///< two ticks earlier (the brake's start acceleration)
  model::Pose top_uncompensated_;  ///< the dynamics' relative pose carried to the top (before compensation)
  model::LegVector legs_now_ = model::LegVector::Zero();  ///< measured lengths of this tick
  model::LegVector hold_m_ = model::LegVector::Zero();
  bool have_hold_ = false;
  model::LegVector done_hold_ = model::LegVector::Zero();  ///< what done holds
  bool have_done_hold_ = false;
  bool auto_spent_ = false;  ///< auto arm/start apply to the first run only
  Move move_;
  StopPhase stop_phase_ = StopPhase::kHome;
  State command_state_ = State::kConnect;         ///< commandState()
  StopPhase command_phase_ = StopPhase::kHome;    ///< commandPhase()
  // Processed wrench and relative state of the current tick.
  model::Wrench wrench_in_A_;
  model::RelativeState relative_;
  // Tare.
  model::Vec6 tare_sum_ = model::Vec6::Zero();
  model::Vec3 tare_force_mean_ = model::Vec3::Zero();  ///< Welford's running mean and M2 of the tare's force
  model::Vec3 tare_force_m2_ = model::Vec3::Zero();
  int tare_count_ = 0;
  // Mailboxes.
  std::atomic<std::uint32_t> commands_{0};
  std::atomic<int> stop_request_{0};  ///< 1 safe stop, 2 quick stop
  std::atomic<std::uint64_t> rejected_{0};
  std::atomic<int> last_reject_{0};
  std::uint64_t rejected_reported_ = 0;
  std::uint32_t sensor_warning_seq_ = 0;  ///< the rig's sensor_warning.seq already published
  static constexpr double kRejectedEventInterval_s = 1.0;  ///< at most one command_rejected event per interval
  double rejected_event_t_ = -1e300;  ///< executive time of the last command_rejected event
  telemetry::TelemetrySample record_;
  RunSummary summary_;
};

}  // namespace dockhil::exec
