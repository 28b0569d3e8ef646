#pragma once
/// @file scenario.h
/// Docking scenarios in six degrees of freedom (config/scenarios/*.yaml, docs/scenarios.md): a
/// scenario file names a rig configuration (`rig:`, plus `set:` overrides of its keys), the two
/// spacecraft (masses, inertias, thrust), the initial relative state, the duration, the
/// mechanisms' geometry and contact law (the geometric contact, contact::GeometricContact), the
/// capture condition and the published figures to compare with. It runs like the seed-002
/// validation: the executive on a rig through the loop runner (auto arm and start, the tare,
/// homing skipped at the start pose, the passivity observer reporting), in process on the
/// PlantRig or on any rig that paces the loop. Every other safety limit applies: a limit the
/// scenario hits (workspace, stroke, force or torque stop) ends the run as the fault it is.
///
/// What is reported comes from the executive's records (the measured, tared wrench in A and the
/// simulated relative state), as on the real rig; the plant's truth only adds series.

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dockhil/config/rig_config.h"
#include "dockhil/model/plant.h"
#include "dockhil/rig/rig.h"

namespace dockhil::validation {

/// Capture: the point fixed in A comes within radius_m of the point fixed in P (e.g. the probe
/// tip in the latch behind the cone's throat, the jaws' grip point at the passive fitting), and
/// with dwell_s > 0 stays within it for dwell_s (CaptureDwell).
struct CaptureSpec {
  bool enabled = false;
  model::Vec3 point_in_A = model::Vec3::Zero();
  model::Vec3 point_in_P = model::Vec3::Zero();
  double radius_m = 0.0;
  /// How long the points must stay within radius_m, continuously, for the capture to count (s,
  /// >= 0; 0: the first sample within it). The capture time is the start of that stay.
  double dwell_s = 0.0;
  /// The run ends this long after capture with the executive's safe stop (its smooth return
  /// home).
  double end_after_s = 0.05;
  /// With a latch (capture.latch, model::PlantParams::latch): its hold time, < end_after_s, so
  /// that it is open before the stop; 0 without one.
  double release_after_s = 0.0;
};

/// The capture test on time, shared by the executive's runs (one sample per loop tick) and the
/// rig-less reference (one per sub-step, of varying length): a stay begins at the first sample
/// with the points within the radius and ends at the first sample without; the capture counts
/// at the first sample of a stay that is dwell_s (less 1 ns, the samples' rounding) or more after
/// the stay's first sample, and its time is that first sample's. With dwell_s 0 it is the first
/// sample within the radius. Real-time safe (no allocation).
class CaptureDwell {
 public:
  /// What one sample did.
  enum class Step {
    kOutside,   ///< not captured, the points outside the radius (no stay)
    kStaying,   ///< within the radius, the stay not yet dwell_s long
    kBroken,    ///< the points left the radius before dwell_s: the stay is over, no capture
    kCaptured,  ///< this sample completed the dwell: captured, at the stay's start
    kHeld,      ///< captured before this sample (whatever the points do now)
  };
  explicit CaptureDwell(double dwell_s) noexcept : dwell_s_(dwell_s) {}
  /// One sample at time t (s, non-decreasing): whether the points are within the radius.
  Step update(double t, bool inside) noexcept;
  [[nodiscard]] bool captured() const noexcept { return captured_; }
  /// The start of the stay in progress (or of the one that captured).
  [[nodiscard]] double stayStart() const noexcept { return start_; }
  [[nodiscard]] bool staying() const noexcept { return staying_; }
  /// The capture time: the start of the stay that lasted dwell_s (valid once captured()).
  [[nodiscard]] double captureTime() const noexcept { return start_; }

 private:
  double dwell_s_;
  double start_ = 0.0;
  bool staying_ = false;
  bool captured_ = false;
};

/// One published figure: `quantity` (a key of ScenarioResult::quantities) compared as stated.
struct Figure {
  enum class Kind { kMax, kMin, kNear, kGreaterThan, kTrue };
  std::string quantity;
  Kind kind = Kind::kMax;
  double value = 0.0;        ///< kMax: quantity <= value; kMin: >=; kNear: |q/value - 1| <= tolerance
  double tolerance = 0.0;
  std::string other;         ///< kGreaterThan: the id of the scenario whose same quantity must be smaller
  std::string source;        ///< where the figure is published, e.g. "seed 001 §4: capture time < 1 s"
  /// The limit is dockhil's own criterion, not a published figure (figure key `criterion:
  /// dockhil`): printed "dockhil's criterion" instead of "published".
  bool dockhil_criterion = false;
  /// kNear: the tolerance is dockhil's, around a published value (figure key `tolerance_source:
  /// dockhil`): printed "published 280, tolerance +- 25 % (dockhil's)".
  bool dockhil_tolerance = false;
};

struct ScenarioSpec {
  std::string file;
  std::string id;            ///< file name without directory and extension
  std::string source;        ///< the seed's table the scenario comes from
  config::RigConfig cfg;     ///< the rig with the scenario applied (A_in_base: see resolveScenario)
  bool home_given = false;
  model::Pose home_P_in_A;   ///< P in A with the top at its home pose (platform_home_P_in_A)
  CaptureSpec capture;
  std::vector<Figure> figures;
  std::string initial_at;    ///< "file:line:col: initial.P_in_A", for the start pose's errors
};

/// Loads a scenario file; `overrides` (`key=value`, the rig's keys) follow the file's `set:`.
/// ConfigError names the file, line and key; refused too: a `greater_than:` partner that names
/// no scenario file beside this one, and a start pose (initial.P_in_A) with the mechanisms
/// already in contact (the contact geometry evaluated there).
[[nodiscard]] ScenarioSpec loadScenario(const std::string& path, const std::vector<std::string>& overrides = {});

/// Loads the platform and fixes the mounting: with platform_home_P_in_A, A_in_base puts the top
/// at home for that relative pose; otherwise the rig's own platform.active_port_mounting.
[[nodiscard]] model::StewartGeometry resolveScenario(ScenarioSpec& spec);

/// Refuses (ConfigError at initial.P_in_A, file:line:col) a scenario whose platform start pose
/// puts the mechanisms in contact. The rig does not start at initial.P_in_A but at the
/// compensator's first command for the initial relative state (config::scenarioStartPose; with
/// prediction, ahead of it by the initial twist and acceleration over the horizon, the jerk term
/// 0 at reset; without, compensation mode none or lead, the initial pose itself), and holds the top there
/// through the tare: a contact there loads the sensor while it is tared (the tare takes the load
/// for its bias, or the sensor saturates before the run). Decided before any run, for the rig
/// backends (in process and CAN; the rig-less reference starts at initial.P_in_A itself, which
/// loadScenario checks). Call after resolveScenario (it needs the mounting).
void refuseStartInContactOnTheRig(const ScenarioSpec& spec, const model::StewartKinematics& kinematics);

/// Per-tick signals of a scenario run (the running phase).
struct ScenarioSeries {
  std::vector<double> t_s;
  std::vector<std::array<double, 6>> wrench;           ///< measured, A, about A's origin: Fx Fy Fz Tx Ty Tz
  std::vector<std::array<double, 3>> true_force_N;     ///< plant truth (in process only)
  std::vector<std::array<double, 6>> relative_pose;    ///< P in A: x y z (m), roll pitch yaw (rad, fixed XYZ)
  std::vector<std::array<double, 6>> relative_twist;   ///< P in A: v (m/s), w (rad/s)
  std::vector<std::array<double, 6>> leg_m;            ///< measured leg lengths
  std::vector<std::array<double, 6>> leg_target_m;     ///< leg targets sent to the drives
  /// The commanded top in the base frame (after compensation), x y z (m), quaternion w x y z.
  std::vector<std::array<double, 7>> cmd_top_in_base;
  std::vector<double> gap_m;                           ///< plant truth: gap while apart (in process only)
  std::vector<double> latch_force_N;                   ///< plant truth: |F| of the capture latch (in process only)
  // The executive's stop after the run (its brake, separation and return home), every tick.
  std::vector<double> stop_t_s;                        ///< same clock as t_s
  /// exec::StopPhase the tick's command came from (Executive::commandPhase()): 0 home, 1 brake,
  /// 2 separate, 3 centre.
  std::vector<int> stop_phase;
  std::vector<std::array<double, 6>> stop_wrench;      ///< measured, A, about A's origin
  std::vector<std::array<double, 3>> stop_true_force_N;  ///< plant truth (in process only)
  std::vector<double> stop_gap_m;                      ///< plant truth: gap (0 in contact; in process only)
  std::vector<std::array<double, 6>> stop_leg_target_m; ///< leg targets sent to the drives
  std::vector<std::array<double, 7>> stop_cmd_top_in_base;  ///< the commanded top, as cmd_top_in_base
  std::vector<std::array<double, 7>> stop_true_P_in_A; ///< plant truth: P in A, x y z (m), quaternion w x y z
  /// The stop lasted longer than the stop series' reserved 60 s: its later ticks are not in the
  /// series (the tick never allocates); the JSON says so ("stop": {"truncated": true}).
  bool stop_truncated = false;
  /// Reserves n ticks in the run's series (not the stop's): t_s, wrench, relative pose and twist,
  /// with `legs` the leg series, with `truth` the plant-truth series.
  void reserveRun(std::size_t n, bool legs, bool truth) {
    t_s.reserve(n);
    wrench.reserve(n);
    relative_pose.reserve(n);
    relative_twist.reserve(n);
    if (legs) {
      leg_m.reserve(n);
      leg_target_m.reserve(n);
      cmd_top_in_base.reserve(n);
    }
    if (truth) {
      true_force_N.reserve(n);
      gap_m.reserve(n);
      latch_force_N.reserve(n);
    }
  }
};

struct FigureOutcome {
  Figure figure;
  double measured = 0.0;
  bool available = true;
  bool passed = false;
  /// false when the figure could not be judged in this batch (a comparison whose partner scenario
  /// did not run): NOT CHECKED, neither a pass nor a failure, and it does not decide the result.
  bool judged = true;
  /// Why there is no measured value (the run did not produce it, e.g. "not captured"): a FAIL.
  std::string reason;
  std::string text;          ///< the plain line: figure, published value, dockhil's value, PASS/FAIL
};

struct ScenarioResult {
  std::string id, name, source, backend;
  bool captured = false;
  double capture_time_s = -1.0;            ///< from the start of the running phase
  std::map<std::string, double> quantities;
  std::string failure;                     ///< the fault that ended the run, when one did
  bool rig_fault = false;
  /// The executive's run began (a running tick came). false: the session faulted before it (in
  /// the tare or the arming): no run quantity is reported (none was measured), only captured 0.
  bool run_started = true;
  /// A load before the run, during the tare or the arming: the plant's true contact force was
  /// non-zero (in process), the sensor saturated, or the executive's own measurement shows it (on
  /// every backend, CAN included, from the readings alone): the tare's untared readings drift
  /// between its two halves by more than the contact threshold plus 6 standard errors of the
  /// noise the tare's own successive differences show (quantities tare_drift_N,
  /// tare_drift_limit_N), or the tared reading after the tare exceeds the threshold plus 6 of that
  /// noise (peak_force_after_tare_before_run_N). A load steady through the whole tare is the bias
  /// to any measurement: the start pose's refusal at load decides that case. A load in the tare is in the bias (every measured
  /// figure is offset by it); one after it starts the run loaded: the run fails (rig_fault,
  /// failure says which). peak_force_before_run_N (the untared |F| in S, the sensor's bias
  /// included) and peak_true_force_before_run_N (in process) with their times say how much and when.
  bool loaded_before_run = false;
  std::string final_state;
  /// With an interference check: its two parts at the smallest clearance of the session (the
  /// clearance itself is quantities["min_clearance_m"]); empty without the check.
  std::string min_clearance_parts;
  long fk_failures = 0;
  std::vector<FigureOutcome> figures;
  bool passed = false;                     ///< no fault and every judged figure passed (a NOT CHECKED comparison does not count)
  ScenarioSeries series;
};

/// Runs the scenario in process (sim::PlantRig at the scenario's start pose), after
/// refuseStartInContactOnTheRig().
[[nodiscard]] ScenarioResult runScenario(const ScenarioSpec& spec, const model::StewartKinematics& kinematics,
                                         bool record_series = true);
/// The same on `rig` (configure()d, pacing the loop; the caller has refused a start in contact,
/// refuseStartInContactOnTheRig, before it set the rig up); `truth` for the series and the
/// plant's true force before the run.
[[nodiscard]] ScenarioResult runScenario(const ScenarioSpec& spec, const model::StewartKinematics& kinematics,
                                         rig::RigInterface& rig, bool record_series, const model::Plant* truth = nullptr);

/// Compares the figures (kGreaterThan against the other results of the same batch by id). A
/// quantity the run did not produce fails, with its reason (FigureOutcome::reason, e.g. "not
/// captured"); only a comparison whose partner is not in the batch is not judged (NOT CHECKED).
void judgeFigures(std::vector<ScenarioResult>& results);

/// JSON of a result (quantities, figures, fault and, when asked, the series).
[[nodiscard]] nlohmann::json toJsonValue(const ScenarioResult& result, bool with_series);

}  // namespace dockhil::validation
