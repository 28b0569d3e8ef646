#pragma once
/// @file virtual_rig.h
/// The virtual rig: what the real rig is, seen from the CAN bus. Six emulated CiA 402 drives
/// (EmulatedDrive, vrig/emulated_drive.h, one per leg, on the buses the config names) whose axes
/// move the platform mechanics (forward kinematics, spring–rebound device) and an emulated F/T
/// sensor speaking the wire format of can.sensor.profile (io/ft_sensor.h, io/ft_profiles.h):
/// dockhil's protocol or a Robotous RFT streaming at its set output rate, both sent after each
/// period; an ATI Net CAN OEM board answering each request at once (with its own calibration
/// matrix and counts per unit, which the driver must read); a CANopen device sending its mapped
/// TPDOs on each SYNC once NMT-started. The executive cannot tell it from the real rig except by
/// the lockstep acknowledgement frame.
///
/// Clocking:
/// - Lockstep (default): rig time advances by one period when a SYNC has arrived on every bus
///   that carries drives (frames behind a bus's SYNC wait for the next round). The drives handle
///   the SYNC at the current rig time t_k (latching the CSP target, sending TPDO1); the rig then
///   integrates to t_k+1, sends the newest F/T sample and an acknowledgement frame on the ack
///   bus: id can.lockstep_ack_id, DLC 8, bytes 0–3 the number of SYNC rounds u32 LE, bytes 4–7
///   the rig time in µs u32 LE. The acknowledgement is the simulation clock, not a rig message:
///   it is sent even while the rig is "silent". Deterministic whatever the machine's speed.
/// - Free: the owner calls advanceTo(t) from a real-time clock; frames act at the current time.
///
/// Times are rig time in seconds since powerOn(). Faults are injected through the explicit
/// Fault API (scheduled at a rig time), never through magic values. Nothing here allocates after
/// construction; poll() and advanceTo() are real-time safe.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "dockhil/config/rig_config.h"
#include "dockhil/io/can_port.h"
#include "dockhil/io/fd_framing.h"
#include "dockhil/io/ft_sensor.h"
#include "dockhil/model/plant.h"
#include "dockhil/vrig/emulated_drive.h"

namespace dockhil::vrig {

/// A fault the rig can be told to produce, from a rig time on.
struct Fault {
  enum class Kind {
    kSensorDrop,      ///< stop sending F/T frames
    kSensorDelay,     ///< send each F/T sample `value` periods late
    kSensorCorrupt,   ///< F/T frame A sent with a wrong length (7 bytes)
    kSensorFreeze,    ///< repeat the last sample's frames (same counter, same values)
    kSensorSaturate,  ///< full-scale compression on Fz with the overload bit set
    kDriveEmcy,       ///< drive `index` faults: EMCY `value` (0x2310 over-current), statusword fault
    kHeartbeatStop,   ///< drive `index` stops its heartbeat
    kDriveJam,        ///< drive `index` axis blocked (ends in a following error)
    kSilent,          ///< the rig stops sending anything but the lockstep acknowledgement
    kSensorStatus,    ///< the F/T device reports status `value` (ATI status word; RFT overload byte; status byte)
    kSensorEmcy,      ///< the CANopen F/T device sends one EMCY with error code `value`
  };
  Kind kind = Kind::kSensorDrop;
  double at_s = 0.0;  ///< rig time at which the fault starts, s
  int index = 0;      ///< drive index (0-based) for drive faults
  int value = 0;      ///< delay periods (sensor-delay) / EMCY code (drive-emcy) / status (sensor-status)
};

/// Parses "KIND[@T][:ARG]": T the rig time in s (default 0), ARG the leg 1..6 for drive faults
/// (default 1), the delay in periods for sensor-delay (default 5, 1..60) or the status for
/// sensor-status (0..0xFFFF, decimal or 0x hex, default 0x8020) or the EMCY error code for
/// sensor-emcy (same form, default 0x5000 device hardware), e.g. "sensor-freeze@1.0",
/// "drive-emcy@0.5:3", "sensor-delay@0.2:5", "sensor-status@0.5:0x8040", "silent@2". Throws
/// std::invalid_argument naming what was wrong.
[[nodiscard]] Fault parseFault(const std::string& spec);
/// The kinds parseFault accepts, one per line with their meaning, for --help.
[[nodiscard]] const char* faultKindsHelp();
[[nodiscard]] const char* toString(Fault::Kind kind);

struct RigStats {
  std::uint64_t ticks = 0;                ///< lockstep rounds (periods advanced on SYNC)
  std::uint64_t frames_received = 0;
  std::uint64_t error_frames = 0;
  std::uint64_t sensor_samples_sent = 0;
  std::uint64_t sensor_commands = 0;      ///< frames for the sensor (commands, requests, NMT to its node)
  std::uint64_t sensor_bad_commands = 0;  ///< command id with a bad length or unknown command
  std::uint64_t acks_sent = 0;
  std::uint64_t tx_dropped = 0;           ///< sends refused by a port (queue full)
  std::uint64_t faults_fired = 0;
  double stream_started_s = -1.0;         ///< rig time of the last sensor start command, -1: never
};

class VirtualRig {
 public:
  static constexpr int kMaxFaults = 16;

  /// ports[i] is the bus cfg.can.buses[i]; the rig keeps the pointers (on a bus with fd_frames
  /// its cyclic frames go through an io::FdFramingPort over ports[i]). The platform starts at
  /// rest at start_top_in_base (legs at its inverse kinematics). Throws std::invalid_argument on
  /// a configuration without a `can:` section or with ports missing. Not real-time safe.
  VirtualRig(const config::RigConfig& cfg, const model::StewartKinematics& kinematics,
             std::span<io::CanPort* const> ports, const model::Pose& start_top_in_base);
  ~VirtualRig();
  VirtualRig(const VirtualRig&) = delete;
  VirtualRig& operator=(const VirtualRig&) = delete;

  /// Which legs' drives the rig emulates (default all). A leg left out is another device's (a
  /// real or third-party drive on the same bus): the rig sends nothing for it and takes its
  /// length from that drive's TPDO1 (position actual, with the leg's scaling) for the platform's
  /// kinematics. In lockstep a bus whose drives are all left out is not waited on for SYNC. Call
  /// before powerOn(). Not real-time safe.
  void emulateOnly(const std::array<bool, model::kNumLegs>& emulated);
  [[nodiscard]] bool emulated(int leg) const { return emulated_[static_cast<std::size_t>(leg)]; }
  /// Powers the emulated drives on at rig time 0 (each sends its boot-up message) with the
  /// platform at the start pose. Call again to power-cycle.
  void powerOn();
  /// Drains the ports and handles the frames. Lockstep: advances one period per complete SYNC
  /// round (and acknowledges it). Free: frames act at the current rig time. Returns the number
  /// of frames handled. Lockstep, a new master session: the master's boot-up message (heartbeat
  /// id of can.master_node_id, state 0; hil::CanRig::configure sends it) after at least one
  /// round power-cycles the rig (powerOn(): drives re-booted, the platform at rest at the start
  /// pose, the spring device released, rig time and round count 0, scheduled faults re-armed),
  /// so that every session against one rig process is the one a fresh rig gives. A real rig's
  /// platform stays where the last session left it (the executive homes it).
  int poll();
  /// Master sessions that restarted the rig (see poll()); not reset by powerOn().
  [[nodiscard]] int sessionRestarts() const { return session_restarts_; }
  /// On: the F/T noise of the rig's n-th master session (n = sessionRestarts(), 0 the first) is
  /// seeded with sensor.seed + n, new noise every session as on a real rig (dockhil calibrate
  /// --repeats: the search's k-th run on sensor.seed + k, as in process). Off (default): every
  /// session re-seeds with sensor.seed, the same noise each. `sessions_before`: the master
  /// sessions other rigs of the same process ran before this one (dockhil-vrig --case: a case
  /// change mounts a new rig), so that n counts every session of the process: the n-th on this
  /// rig's sensor.seed + sessions_before + n, from the next powerOn() (dockhil calibrate --case
  /// --repeats: the joint search's k-th run on its case's sensor.seed + k).
  void setSessionSeeds(bool on, int sessions_before = 0);
  /// Lockstep: the newest rig-case request since the last call (io/rig_case.h), its expected
  /// fingerprint in `fingerprint`. The rig itself cannot change its hardware: its owner (dockhil-vrig
  /// with a case list) answers, with io::encodeRigCaseReply on the acknowledgement's bus.
  [[nodiscard]] bool takeCaseRequest(std::uint32_t& fingerprint);

  /// Free clock: advances drives and mechanics to t_s, fires due faults and sends the F/T
  /// samples that became available. Lockstep rounds call it themselves.
  void advanceTo(double t_s);
  /// Schedules a fault. Throws std::invalid_argument when the table is full, the drive index
  /// is out of range or sensor-emcy is asked of a sensor that is not a CANopen device (not
  /// real-time safe).
  void schedule(const Fault& fault);

  [[nodiscard]] double time() const { return t_; }
  [[nodiscard]] bool lockstep() const { return lockstep_; }
  [[nodiscard]] const model::PlatformMechanics& mechanics() const { return mech_; }
  [[nodiscard]] const EmulatedDrive& drive(int i) const { return *drives_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] bool streaming() const { return streaming_; }
  /// The emulated ATI board's calibration matrix (float32 as on the wire) and counts per unit:
  /// the sensor's data, which the executive's driver reads over the bus at start-up.
  [[nodiscard]] const std::array<std::array<float, 6>, 6>& atiMatrix() const { return ati_matrix_; }
  static constexpr std::uint32_t kAtiCountsPerForce = 1000000;
  static constexpr std::uint32_t kAtiCountsPerTorque = 1000000;
  [[nodiscard]] const RigStats& stats() const { return stats_; }
  /// True leg lengths, m.
  [[nodiscard]] model::LegVector legLengths() const;

 private:
  void handle(int bus, const io::CanFrame& frame);
  void lockstepRound();
  void fireDueFaults();
  /// One sample's frames in the profile's wire format.
  struct SensorFrames {
    std::array<io::CanFrame, 4> f{};
    int n = 0;
  };
  bool handleSensor(const io::CanFrame& frame);
  void startStream();
  void sendSensor();
  void answerSample();
  [[nodiscard]] bool encodeSensor(model::FtSample s, SensorFrames& out);
  void deliver(SensorFrames frames);
  void transmit(const SensorFrames& frames);
  void send(int bus, const io::CanFrame& frame);

  config::RigConfig cfg_;
  const model::StewartKinematics& kin_;
  io::FdFramedPorts framed_;  ///< ports of buses with fd_frames wrapped (io/fd_framing.h)
  std::vector<io::CanPort*> ports_;
  model::PlatformMechanics mech_;
  model::Pose start_pose_;
  model::LegVector start_legs_;
  std::array<std::unique_ptr<EmulatedDrive>, model::kNumLegs> drives_;
  std::array<bool, model::kNumLegs> emulated_{true, true, true, true, true, true};
  model::LegVector foreign_m_ = model::LegVector::Zero();  ///< lengths of legs not emulated
  std::vector<char> drive_bus_;   ///< bus carries at least one emulated drive
  std::vector<char> sync_seen_;   ///< lockstep: this round's SYNC arrived on the bus
  bool lockstep_ = true;
  double period_s_ = 1e-3;
  double substep_s_ = 1e-4;
  double t_ = 0.0;
  int session_restarts_ = 0;
  bool session_seeds_ = false;
  int sessions_before_ = 0;  ///< setSessionSeeds: sessions of earlier rigs
  bool case_request_ = false;        ///< a rig-case request arrived (takeCaseRequest)
  std::uint32_t case_request_fp_ = 0;

  // Sensor emulation.
  bool streaming_ = false;
  bool have_sample_ = false;
  std::uint32_t last_counter_ = 0;
  SensorFrames last_frames_{};
  static constexpr int kDelayRing = 64;
  std::array<SensorFrames, kDelayRing> delay_ring_{};
  std::uint64_t delay_written_ = 0;
  // Robotous RFT: output rate, decimation, the sensor's own bias.
  std::uint8_t rft_rate_code_ = 0;  ///< 0: the sensor's default 200 Hz
  std::uint64_t rft_new_samples_ = 0;
  model::Vec6 rft_bias_ = model::Vec6::Zero();
  // ATI Net CAN OEM: the board's calibration (sensor-side data).
  std::array<std::array<float, 6>, 6> ati_matrix_{};
  model::Mat6 ati_inverse_ = model::Mat6::Identity();
  bool ati_restart_pending_ = false;  ///< calibration selected: the next poll starts the sequence

  // Faults.
  std::array<Fault, kMaxFaults> faults_{};
  std::array<bool, kMaxFaults> fired_{};
  int fault_count_ = 0;
  bool sensor_drop_ = false, sensor_corrupt_ = false, sensor_freeze_ = false, sensor_saturate_ = false;
  bool silent_ = false;
  int sensor_delay_ = 0;
  std::uint16_t sensor_status_ = 0;  ///< sensor-status: the device status every sample carries

  RigStats stats_;
};

}  // namespace dockhil::vrig
