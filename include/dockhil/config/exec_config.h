#pragma once
/// @file exec_config.h
/// The `executive:` section of a rig configuration: what the daemon (dockhild) needs beyond the
/// model and the buses — real-time set-up, safety limits, homing and stopping moves, the tare,
/// telemetry and commands. Units SI; forces in the active port frame A, torques about A's origin.

#include <functional>
#include <string>
#include <vector>

#include "dockhil/contact/geometric_contact.h"
#include "dockhil/model/stewart.h"

namespace dockhil::config {

class Reader;

struct RealtimeConfig {
  bool enforce = true;          ///< refuse to run when a setting below cannot be applied (the rig)
  bool lock_memory = true;      ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  int priority = 80;            ///< SCHED_FIFO priority 1..99 (0: leave the scheduler alone)
  int cpu = -1;                 ///< CPU the loop is pinned to (-1: no affinity)
  int prefault_stack_kib = 256; ///< stack touched once at start so the tick never page-faults
  /// Optional: >= 0 holds /dev/cpu_dma_latency at this many µs while the process runs (a PM QoS
  /// request: idle CPUs stay in states that wake within it; 0 = poll, what cyclictest does);
  /// -1 leaves the kernel's default (docs/performance.md, "The loop's wake-up latency").
  int cpu_dma_latency_us = -1;
  /// Optional: CPU the daemon's helper threads (publisher, command listener, CAN record writer)
  /// are pinned to (-1: no affinity). Must differ from `cpu` when both are set.
  int helper_cpu = -1;
  /// Optional: the loop's sleep ends this many µs before each deadline and it spins on the clock
  /// for the rest (exec::SystemClock), so the kernel's wake-up latency falls before the deadline;
  /// costs that much CPU per period. 0: plain clock_nanosleep to the deadline. < half the period.
  int wake_ahead_us = 0;
};

struct SafetyConfig {
  double force_warn_N = 200.0;    ///< per axis and norm: warning event when crossed
  double force_stop_N = 400.0;    ///< per axis and norm: latched fault
  double torque_warn_Nm = 20.0;
  double torque_stop_Nm = 40.0;
  double leg_velocity_mps = 0.0;  ///< |dL/dt| of any leg target; 0: the URDF's velocity limit
  double leg_accel_mps2 = 20.0;   ///< |d2L/dt2| of any leg target
  double leg_jerk_mps3 = 3.5e4;  ///< |d3L/dt3| of any leg target (optional key; docs/safety.md)
  double stroke_margin_m = 0.002; ///< targets kept this far inside the URDF stroke
  double energy_growth_rel = 0.05;  ///< passivity observer: net energy injected into the contact
  double energy_floor_J = 2e-4;     ///< above max(rel x absorbed, floor) is a fault
  double contact_threshold_N = 0.5; ///< |F| above this counts as contact (observer bookkeeping)
  int overrun_fault_streak = 10;  ///< consecutive overruns that latch a fault
  /// Optional executive.safety.interference: clearance of legs and plates (exec/interference.h).
  bool interference = false;
  double min_clearance_m = 0.02;
  double leg_radius_m = 0.03;
  double top_plate_radius_m = 0.65, top_plate_thickness_m = 0.04;
  double top_plate_opening_radius_m = 0.0;  ///< optional top_plate.opening_radius_m (0: solid; exec/interference.h)
  double base_plate_radius_m = 1.05, base_plate_thickness_m = 0.05;
  /// Optional interference.frame: the rig's fixed structure, shapes posed in the platform base
  /// frame (bounded primitives only; a URDF link's posed by its fixed joints up to the URDF's
  /// root, base_link in the platform URDF, one below a moving joint refused); empty = none.
  std::vector<contact::ShapeSpec> frame_shapes;
  /// The link interference.frame reads when its `urdf` is the platform URDF (its <collision> is
  /// then checked, model::uncheckedCollision); empty otherwise.
  std::vector<std::string> frame_platform_links;
  /// Optional interference.mechanisms: the contact's mechanisms (contact.model: geometric) in the
  /// check, the passive one carried by the top (P_in_top), the active one fixed (A_in_base).
  bool interference_mechanisms = false;
};

struct MotionConfig {
  double max_speed_mps = 0.02;     ///< homing / stopping: peak speed of the top's origin
  double max_rate_radps = 0.05;    ///< ... and angular rate
  double min_duration_s = 0.5;     ///< no move shorter than this
  double settle_s = 0.1;           ///< hold after a move before the next state
  /// Optional: a stop from a docking run separates the mechanisms before the return home: it
  /// brakes the command to rest (within half the legs' acceleration and jerk limits), backs the
  /// passive port out by separation_m along its own docking axis (+z of P, away from the active
  /// port: the reverse of the approach) at a peak speed of separation_speed_mps, rest to rest,
  /// then returns home. 0: off (the stop is one move home).
  double separation_m = 0.0;
  double separation_speed_mps = 0.0;  ///< peak speed of the centring and separation (0: max_speed_mps)
};

struct TelemetryConfig {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";  ///< LCM provider URL ("" = no LCM)
  std::string channel_prefix = "DOCKHIL_";
  int decimation = 1;            ///< spacecraft / wrench / platform channels: every Nth tick
  int stats_decimation = 100;    ///< loop statistics and state: every Nth tick
  /// Complete LCM log written by the publisher itself, every message of every channel
  /// (telemetry::PublisherConfig::log_path). Optional key; "" = no log. A relative path is
  /// relative to the daemon's working directory (not to the config file).
  std::string log_file;
};

struct CommandConfig {
  std::string key_file;          ///< HMAC key (hex, mode 0600, owned by the daemon's user or root); "" = commands over LCM refused
  std::string channel = "DOCKHIL_COMMAND";
  /// This rig's name, bound into every command's MAC (exec/command_auth.h): 1..64 printable
  /// ASCII bytes, required when key_file is set. Optional key.
  std::string rig_id;
  /// Where the daemon keeps the last accepted command counter of each sender (file
  /// command-counters); must exist when key_file is set. Optional key; dockhild --state-dir
  /// overrides. The systemd unit's StateDirectory=dockhil makes the default.
  std::string state_dir = "/var/lib/dockhil";
  bool auto_arm = false;         ///< arm by itself after the tare (CI, demos)
  bool auto_start = false;       ///< start by itself once armed
};

struct ExecConfig {
  bool present = false;          ///< the file has an `executive:` section
  RealtimeConfig realtime;
  SafetyConfig safety;
  MotionConfig motion;
  TelemetryConfig telemetry;
  CommandConfig commands;
  double tare_s = 0.2;           ///< sensor bias averaged over this time at rest
  int tare_min_samples = 50;
  double run_s = 0.0;            ///< scenario time before the automatic stop (0: scenario.duration_s), <= kMaxRunS
  bool exit_when_done = true;    ///< leave the loop in done (after stopping) instead of holding
  std::string summary_file;      ///< run summary (JSON) written at the end ("" = none)
  /// Optional: record of every CAN frame the daemon sends and receives, candump log format
  /// ("" = none); dockhild --can-log overrides it. A bad path is refused before any bus opens.
  std::string can_log_file;
};

/// Upper bound of executive.run_s: the daemon keeps the run's force and velocity signals for the
/// contact metrics (2 doubles per tick), as scenario.duration_s bounds the validation run's.
inline constexpr double kMaxRunS = 3600.0;

/// Upper bound of executive.tare_s and validation.tare_s: a tare is a fraction of a second at
/// rest; the bound keeps the sample counts derived from it (tare_s x sample rate) inside an int.
inline constexpr double kMaxTareS = 60.0;

/// Where an interference block finds the sizes it does not give: the platform URDF's collision
/// geometry (model::PlatformCollision), loaded on first use by `load` (throws ConfigError). An
/// empty `load`: no URDF, every size must be given.
struct PlatformCollisionSource {
  std::string urdf_path;  ///< for the errors
  std::function<model::PlatformCollision()> load;
};

/// Reads the `executive:` section. Throws ConfigError naming file, line, key and expectation.
/// Relative file names (interference.frame.urdf) resolve against base_dir; `geometric` is the
/// contact's geometry when contact.model is geometric (null otherwise), which
/// interference.mechanisms needs; `platform` the URDF's collision geometry (readInterference).
[[nodiscard]] ExecConfig readExecConfig(Reader section, const std::string& base_dir = {},
                                        const contact::GeometricContactParams* geometric = nullptr,
                                        const PlatformCollisionSource& platform = {});

/// Reads an interference block (executive.safety.interference, or a scenario file's
/// `interference:`) into p's interference fields, replacing what they held: min_clearance_m,
/// leg_radius_m?, top_plate? {radius_m?, thickness_m?, opening_radius_m?}, base_plate?
/// {radius_m?, thickness_m?}, frame?, mechanisms? (needs `geometric`). A size not given comes
/// from the platform URDF's `<collision>` of that part (`platform`); a key given overrides it.
/// Throws ConfigError naming file, line and key (a size neither given nor in the URDF included).
void readInterference(Reader block, const std::string& base_dir, const contact::GeometricContactParams* geometric,
                      const PlatformCollisionSource& platform, SafetyConfig& p);

}  // namespace dockhil::config
