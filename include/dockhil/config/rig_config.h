#pragma once
/// @file rig_config.h
/// The rig configuration: one YAML file (plus the platform URDF it names) describing the loop,
/// both spacecraft and the scenario, the platform and its mounting, the plant (actuators, contact
/// device, F/T sensor), the compensation and the validation run. `docs/configuration.md` lists
/// every key. Loading is strict: unknown, missing, mistyped or out-of-range keys are ConfigError.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dockhil/config/can_config.h"
#include "dockhil/config/exec_config.h"
#include "dockhil/config/yaml_reader.h"
#include "dockhil/core/docking_model.h"
#include "dockhil/model/compensation.h"
#include "dockhil/model/online_trim.h"
#include "dockhil/model/lost_motion.h"
#include "dockhil/model/plant.h"
#include "dockhil/model/spacecraft_dynamics.h"
#include "dockhil/model/stewart.h"

namespace dockhil::config {

/// Initial relative state of the passive port P in the active port A; the active spacecraft
/// starts at the inertial origin at rest with identity attitude.
struct ScenarioConfig {
  std::string name;
  model::Pose initial_P_in_A;
  model::Twist initial_twist_in_A;
  double duration_s = 2.0;
  /// Optional scenario.approach_ramp_s (0: off): the platform's command ramps in from rest to the
  /// initial relative velocity over this time at the start of a run (DockingModel, the dynamics
  /// untouched). Only with the device contact, ending before half the time to contact.
  double approach_ramp_s = 0.0;
};

struct PlatformConfig {
  std::string urdf_path;  ///< resolved against the config file's directory
  std::array<model::LoopClosure, model::kNumLegs> closures;
  bool mated_at_home = true;  ///< A_in_base chosen so that P = A puts the top at its home pose
  double max_condition = 1e3;
};

struct ValidationConfig {
  double max_frequency_error = 0.05;  ///< e_f threshold (seed 002 eq. 13)
  double max_rebound_error = 0.05;    ///< e_r threshold (seed 002 eq. 14)
  double contact_threshold_N = 0.5;   ///< compression force that counts as contact
  double tare_s = 0.1;                ///< sensor bias estimated over this time at the start
  /// Unilateral metrics: false "edges" (debounced threshold crossings, validation::analyseUnilateral),
  /// true "fit" (the contact model fitted to the pulse, with confidence intervals: noisy sensors).
  bool metrics_fit = false;
  std::vector<model::CompensationMode> sweep_modes;
  std::vector<double> sweep_kp;
};

struct RigConfig {
  std::string file;
  double rate_hz = 1000.0;
  double period_s = 1e-3;
  model::BodyParams active, passive;
  model::DynamicsOptions dynamics;
  ScenarioConfig scenario;
  PlatformConfig platform;
  model::PlantParams plant;          ///< A_in_base filled in by resolveMounting()
  model::CompensationParams compensation;
  model::OnlineTrimParams online_trim;  ///< optional compensation.online_trim (off when absent)
  model::LostMotionParams lost_motion;  ///< optional compensation.lost_motion (off when absent)
  /// transport_delay_s: auto = compensation.platform.delay_s + the F/T sample's age at the tick,
  /// model::sampledSensorDelay(compensation.sensor_delay_s, period): the latency rounded up to whole
  /// loop periods (the compensator's own knowledge, never the plant's actuator.delay_s / sensor.delay_s).
  bool transport_delay_auto = true;
  double compensation_sensor_delay_s = 0.0;  ///< compensation.sensor_delay_s: the F/T path's delay, s
  /// Optional compensation.measured_force_noise_N: the F/T force noise (1 sigma, N) that
  /// `dockhil identify` measured at rest; -1 when the file records none. The compensator does not
  /// use it; `dockhil calibrate`'s default --repeats follows it (docs/identification.md).
  double measured_force_noise_N = -1.0;
  ValidationConfig validation;
  CanConfig can;                     ///< optional `can:` section (CAN backend and virtual rig)
  ExecConfig executive;              ///< optional `executive:` section (the daemon)
};

/// Reads one spacecraft mapping (mass_kg, inertia_kgm2, port_in_body, optional thrust_N in the
/// body frame); also used by scenario files.
[[nodiscard]] model::BodyParams readBody(Reader r);

/// Parses and validates a rig configuration; `overrides` are `key.sub=value` strings.
[[nodiscard]] RigConfig loadRigConfig(const std::string& path, const std::vector<std::string>& overrides = {});

/// Loads the platform URDF named in the config (GeometryError → ConfigError naming the key).
[[nodiscard]] model::StewartGeometry loadPlatform(const RigConfig& cfg);

/// The platform URDF's collision geometry as an interference block's source of the sizes it
/// leaves out (readInterference); its load() throws ConfigError as loadPlatform does.
[[nodiscard]] PlatformCollisionSource platformCollision(const RigConfig& cfg);

/// The start-up note on the platform URDF's `<collision>` that the interference check does not
/// take (model::uncheckedCollision, less the links interference.frame reads from that URDF) and,
/// with an interference check, on the parts it sizes by a key: their URDF <collision> it cannot
/// take (PlatformCollision's *_error), a key smaller than the URDF's size or a top-plate opening
/// the URDF's solid plate does not have, said to be unchecked;
/// for the programs to print once; "" when there is none. (An interference check that takes a
/// size from the URDF refuses such a URDF instead: readInterference.)
[[nodiscard]] std::string uncheckedCollisionNote(const RigConfig& cfg, const model::StewartGeometry& geometry);

/// Fills cfg.plant.A_in_base from the platform's home pose when platform.mated_at_home.
void resolveMounting(RigConfig& cfg, const model::StewartGeometry& geometry);

/// Initial body states for the scenario (active at rest at the origin).
void initialStates(const RigConfig& cfg, model::BodyState& active, model::BodyState& passive);

/// The model-tick parameters of a rig configuration (cfg.plant.A_in_base resolved).
[[nodiscard]] core::DockingModelParams dockingModelParams(const RigConfig& cfg);

/// The top pose the platform holds before the scenario starts: the compensator's command for the
/// scenario's initial relative state (what DockingModel::reset returns). The virtual and the
/// in-process rigs power up there, so that a software-in-the-loop run starts at rest at it.
[[nodiscard]] model::Pose scenarioStartPose(const RigConfig& cfg, const model::StewartKinematics& kinematics);

/// The rig's own hardware in a configuration as one byte string (the case's key): the plant's
/// parameters a rig case can change — the spring device or the geometric contact (its
/// mechanisms' shapes, poses, motions, materials, series buffer, the contact law; mesh files by
/// content), the capture latch, the actuators (response, spread, friction, play, resonance,
/// payload, following error), the F/T sensor (rate, delay, noise, quanta, ranges, bias, seed,
/// mount, S_in_A), the mountings A_in_base and P_in_top, the plant's sub-step and the platform
/// (its URDF's content, else its path; the loop closures; mated_at_home). Not the simulated
/// spacecraft, the scenario or the compensation: those are the master's. Two configs with equal
/// keys drive the same rig.
[[nodiscard]] std::string rigCaseKey(const RigConfig& cfg);

/// The fingerprint of the rig's own hardware (io/rig_case.h): FNV-1a (32 bit) over rigCaseKey().
/// Two configs with equal fingerprints are taken to drive the same rig; `dockhil calibrate --case
/// --backend can` refuses cases whose keys differ under one fingerprint (a collision).
[[nodiscard]] std::uint32_t rigCaseFingerprint(const RigConfig& cfg);
/// FNV-1a (32 bit) over a key (rigCaseFingerprint(cfg) is rigCaseFingerprintOf(rigCaseKey(cfg))).
[[nodiscard]] std::uint32_t rigCaseFingerprintOf(const std::string& key);
/// The first pair (i < j) of keys that differ but have equal fingerprints; none: nullopt.
[[nodiscard]] std::optional<std::pair<std::size_t, std::size_t>> rigCaseCollision(const std::vector<std::string>& keys);

/// The configuration of an unattended session (validation, scenario, identification): armed and
/// started automatically, the validation tare (every sample of its window counts, at least one
/// when there is a tare), `run_s` seconds of running, exit when done, no LCM telemetry.
[[nodiscard]] RigConfig unattendedSession(const RigConfig& cfg, double run_s);

}  // namespace dockhil::config
