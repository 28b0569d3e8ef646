#pragma once
/// @file emulated_drive.h
/// An emulated CANopen CiA 402 servo drive in cyclic synchronous position (CSP) mode, driving one
/// leg of the Stewart platform. Part of the virtual rig (it needs the actuator model, so it lives
/// here and not in dockhil::io, which knows no physics): the virtual rig runs six of them behind a
/// CAN port; the unit tests run them on an in-memory bus. The drive is clocked by its owner (advance()); it never reads the
/// wall clock. All methods after construction are allocation-free and real-time safe.
///
/// Emulated behaviour:
/// - NMT slave: boot-up message after power-on / reset node / reset communication; pre-operational
///   -> operational on NMT start; stopped; heartbeat producer (0x1017); heartbeat consumer
///   (0x1016:01, monitoring starts at the first heartbeat of the monitored node; a miss raises
///   EMCY 0x8130 and a CiA 402 fault).
/// - SDO server (expedited and segmented, CiA 301 7.2.4.3) for the objects listed on
///   EmulatedDrive; unknown objects are aborted with 0x06020000, unknown sub-indices with
///   0x06090011, bad values with 0x06090030, a wrong toggle bit with 0x05030000. A segmented
///   download writes the same objects as an expedited one (at most 4 bytes).
/// - CiA 402 state machine driven by the controlword (RPDO1 or SDO 0x6040); fault reset on the
///   rising edge of bit 7; quick stop holds the position at which it was commanded.
/// - CSP: RPDO1 (controlword + target) is latched when received and actuated at the next SYNC
///   (transmission type 0..240); at each SYNC TPDO1 (statusword + position actual, sampled at the
///   SYNC) is sent every `transmission type` SYNCs and the target goes to the axis model.
/// - Following error: |demand - actual| > 0x6065 for longer than 0x6066 -> EMCY 0x8611 + fault.
/// - When NMT leaves Operational while Operation Enabled / Quick Stop Active the drive faults with
///   EMCY 0x8100 (abort connection option code 1).
///
/// The axis is model::AxisActuator (second-order lag, transport delay, quantised targets and
/// encoder, hard end stops): the very code each leg of the in-process model::LegActuators runs,
/// so the virtual rig over CAN and the in-process plant follow identical trajectories.

#include <array>
#include <cstdint>

#include "dockhil/io/can_port.h"
#include "dockhil/io/canopen.h"
#include "dockhil/model/following_error.h"
#include "dockhil/model/plant.h"

namespace dockhil::vrig {

/// Drive parameters beyond the actuator model. Lengths in metres, converted to counts with the
/// drive's io::LegScaling for 0x6065.
struct EmulatedDriveOptions {
  double following_error_window_m = model::kDefaultFollowingErrorWindow_m;  ///< default of 0x6065
  std::uint16_t following_error_timeout_ms = 20;  ///< default of 0x6066 (model::kDefaultFollowingErrorTimeout_s)
  double position_window_m = 1e-4;                ///< "target reached" band (statusword bit 10)
  double substep_s = 1e-4;                        ///< axis integration sub-step
  bool supports_csp = true;                       ///< false: 0x6060 = 8 is aborted (wrong drive/firmware)
  std::int16_t quick_stop_option = 6;             ///< 0x605A: 1/2 -> switch on disabled when stopped, 5/6 -> stay
  /// false: the drive integrates its own AxisActuator. true: the owner's actuator model (e.g.
  /// model::Plant's legs) moves the leg: the owner applies demandLength() to it and reports the
  /// encoder reading with setExternalPosition() before delivering each SYNC; jam() has no effect.
  bool external_axis = false;
  // Identity (0x1018, 0x1008..0x100A) and the factor group (0x608F, 0x6091, 0x6092), as listed
  // in config/dockhil_emulated_drive.eds. The factor group is informative: positions are in
  // encoder increments (feed constant = encoder increments x gear ratio); the counts of a leg
  // follow io::LegScaling.
  std::uint32_t vendor_id = 0x00000000;      ///< 0x1018:01 (0: no CiA vendor id assigned)
  std::uint32_t product_code = 0x00D0C402;   ///< 0x1018:02
  std::uint32_t revision = 0x00010000;       ///< 0x1018:03 (major 1, minor 0)
  std::uint32_t serial = 0;                  ///< 0x1018:04 (0: the node id)
  const char* device_name = "dockhil emulated CiA 402 drive";  ///< 0x1008 (segmented upload)
  const char* hardware_version = "virtual";  ///< 0x1009
  const char* software_version = "dockhil 1.0";  ///< 0x100A
  std::uint32_t encoder_increments = 50000;  ///< 0x608F:01 per encoder_revolutions
  std::uint32_t encoder_revolutions = 1;     ///< 0x608F:02
  std::uint32_t feed = 50000;                ///< 0x6092:01 position units per shaft_revolutions
  std::uint32_t shaft_revolutions = 1;       ///< 0x6092:02 (0x6091 gear ratio 1:1)
};

/// The emulated drive. Object dictionary (access, type):
///   0x1000 device type (ro u32 0x00020192), 0x1001 error register (ro u8),
///   0x1008/0x1009/0x100A device name / hardware / software version (const strings, segmented
///   upload), 0x1018:01..04 identity (ro u32), 0x1019 synchronous counter overflow (rw u8: 0 = SYNC
///   without data, 2..240 = SYNC with a counter byte; a SYNC of the other length raises EMCY
///   0x8240 and is not acted on), 0x6502 supported drive modes (ro u32, bit 7 = CSP),
///   0x608F/0x6091/0x6092 position encoder resolution / gear ratio / feed constant (ro u32 pairs),
///   0x1016:01 consumer heartbeat (rw u32: node << 16 | ms), 0x1017 producer heartbeat (rw u16 ms),
///   0x1400:01/02 RPDO1 COB-ID (u32) / type (u8), 0x1600:00..02 RPDO1 mapping (fixed mapping only),
///   0x1800:01/02 TPDO1 COB-ID / type (1..240), 0x1A00:00..02 TPDO1 mapping (fixed mapping only),
///   0x603F error code (ro u16), 0x6040 controlword (rw u16), 0x6041 statusword (ro u16),
///   0x605A quick stop option code (rw i16), 0x6060 modes of operation (rw i8, only 8),
///   0x6061 modes of operation display (ro i8), 0x6064 position actual (ro i32),
///   0x6065 following error window (rw u32 counts), 0x6066 following error timeout (rw u16 ms),
///   0x607A target position (rw i32), 0x60C2:01/02 interpolation period value (u8) / index (i8).
/// Mapping objects accept writes only while the PDO's COB-ID is invalid (bit 31) and, for the
/// entries, only while sub 0 is 0 (abort 0x08000022 otherwise); entries other than the fixed
/// mapping are aborted with 0x06040041.
class EmulatedDrive {
 public:
  /// Powered off until powerOn(). Throws ScalingError / std::invalid_argument on bad arguments
  /// (not real-time safe).
  EmulatedDrive(std::uint8_t node_id, const model::ActuatorParams& actuator, double min_length_m,
                double max_length_m, const io::LegScaling& scaling, io::CanPort& port,
                const EmulatedDriveOptions& options = {});

  /// Powers the drive on at t_s with the leg at rest at length_m: object dictionary to defaults,
  /// CiA 402 state switch on disabled, boot-up message, NMT pre-operational.
  void powerOn(double t_s, double length_m);
  /// Powers off: silent, brake on, ignores frames until powerOn().
  void powerOff();

  /// Advances the drive to t_s (s, monotonic): axis, heartbeat producer/consumer, following-error
  /// monitor. Call it with the time of the frames about to be delivered before onFrame().
  void advance(double t_s);
  /// Consumes one received frame (frames for other nodes are ignored), at the current time().
  void onFrame(const io::CanFrame& frame);

  // Fault injection (explicit; never triggered by magic values).
  /// Raises a fault now: fault reaction, EMCY with this code, statusword fault.
  void injectFault(std::uint16_t emcy_code);
  /// Stops (true) or resumes the heartbeat producer; everything else keeps working.
  void stopHeartbeat(bool stopped) { heartbeat_stopped_ = stopped; }
  /// Sends nothing at all while true (frames are still received and processed).
  void goSilent(bool silent) { silent_ = silent; }
  /// Blocks the axis mechanically while true (e.g. to provoke a following error).
  void jam(bool jammed) { axis_.setJammed(jammed); }

  /// External-axis mode only: the leg's encoder reading (m) and velocity (m/s) now.
  void setExternalPosition(double length_m, double velocity_mps = 0.0);

  // Observation (for the rig's forward kinematics and for tests).
  [[nodiscard]] double actualLength() const;     ///< true leg length, m (external: as reported)
  [[nodiscard]] double velocity() const;         ///< m/s
  [[nodiscard]] double measuredLength() const;   ///< encoder (quantised), m
  [[nodiscard]] std::int32_t positionActualCounts() const;  ///< 0x6064
  /// Position demand, m: the target latched at the last SYNC in Operation Enabled (CSP); the hold
  /// position in every other state (where the leg stopped). In external-axis mode the owner
  /// commands its actuator model with this value after each SYNC.
  [[nodiscard]] double demandLength() const { return demand_m_; }
  [[nodiscard]] std::uint16_t statusword() const;                         ///< 0x6041
  [[nodiscard]] std::uint16_t controlword() const { return controlword_; }
  [[nodiscard]] io::Cia402State state() const { return state_; }
  [[nodiscard]] io::NmtState nmtState() const { return nmt_; }
  [[nodiscard]] std::int8_t modeDisplay() const { return mode_display_; }
  [[nodiscard]] std::uint16_t errorCode() const { return error_code_; }  ///< 0x603F, 0 when none
  [[nodiscard]] std::uint8_t errorRegister() const { return error_register_; }
  [[nodiscard]] std::uint8_t nodeId() const { return node_; }
  [[nodiscard]] bool powered() const { return powered_; }
  [[nodiscard]] double time() const { return t_; }
  [[nodiscard]] std::uint16_t producerHeartbeatMs() const { return hb_producer_ms_; }
  [[nodiscard]] std::uint32_t consumerHeartbeat() const { return consumer_entry_; }  ///< 0x1016:01
  [[nodiscard]] std::uint8_t interpolationPeriodValue() const { return interp_value_; }
  [[nodiscard]] std::int8_t interpolationPeriodIndex() const { return interp_index_; }
  [[nodiscard]] std::uint64_t syncsSeen() const { return syncs_seen_; }
  /// The last following-error fault (EMCY 0x8611): |demand − leg| when it was raised (m) and how
  /// long it had been beyond the window then (s, ≥ the time out; a stalled rig's step shows here
  /// as a long time). 0 while none was raised.
  [[nodiscard]] double followingErrorAtFault() const { return fe_at_fault_m_; }
  [[nodiscard]] double followingErrorDurationAtFault() const { return fe_duration_at_fault_s_; }

 private:
  void send(const io::CanFrame& frame);
  [[nodiscard]] double encoder() const;
  [[nodiscard]] double speed() const;
  [[nodiscard]] bool atLimit() const;
  void resetApplication();
  void resetCommunication();
  void setNmt(io::NmtState next);
  void handleNmt(const io::NmtMessage& message);
  void handleSdo(const io::SdoMessage& request);
  /// String objects (0x1008..0x100A): text, or nullptr for other objects.
  [[nodiscard]] const char* stringObject(std::uint16_t index, std::uint8_t sub) const;
  void sdoAbort(std::uint16_t index, std::uint8_t sub, std::uint32_t code);
  void handleSync();
  void handleRpdo(const io::CanFrame& frame);
  void applyControlword(std::uint16_t controlword);
  void raiseFault(std::uint16_t emcy_code);
  void enterOperationEnabled();
  void enterQuickStop();
  void leavePowerStage(io::Cia402State next);  ///< to a state without torque: brake on
  [[nodiscard]] std::uint32_t readObject(std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                                         std::uint8_t& size) const;
  [[nodiscard]] std::uint32_t writeObject(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                          std::uint8_t size);
  [[nodiscard]] std::uint32_t writePdoCobId(std::uint32_t& cob, std::uint32_t value);
  [[nodiscard]] std::uint32_t writeMapping(std::uint32_t cob, std::uint8_t& count,
                                           std::array<std::uint32_t, 2>& map,
                                           const std::array<std::uint32_t, 2>& fixed, std::uint8_t sub,
                                           std::uint32_t value);

  // Identity and environment.
  std::uint8_t node_;
  io::LegScaling scaling_;
  EmulatedDriveOptions options_;
  io::CanPort& port_;
  model::AxisActuator axis_;
  double min_m_, max_m_;
  double ext_position_m_ = 0.0, ext_velocity_mps_ = 0.0;

  // Power, time, fault injection.
  bool powered_ = false;
  bool silent_ = false;
  bool heartbeat_stopped_ = false;
  double t_ = 0.0;

  // NMT and communication objects.
  io::NmtState nmt_ = io::NmtState::kBootUp;
  std::uint16_t hb_producer_ms_ = 0;
  double next_heartbeat_s_ = 0.0;
  std::uint32_t consumer_entry_ = 0;  ///< 0x1016:01
  bool consumer_armed_ = false;       ///< first heartbeat of the monitored node seen
  double last_consumed_hb_s_ = 0.0;
  std::uint32_t rpdo_cob_ = 0, tpdo_cob_ = 0;
  std::uint8_t rpdo_type_ = 1, tpdo_type_ = 1;
  std::uint8_t rpdo_map_count_ = 2, tpdo_map_count_ = 2;
  std::array<std::uint32_t, 2> rpdo_map_{}, tpdo_map_{};
  unsigned syncs_since_tpdo_ = 0;
  std::uint64_t syncs_seen_ = 0;
  bool rpdo_pending_ = false;
  io::Rpdo1 rpdo_{};
  std::uint8_t sync_overflow_ = 0;  ///< 0x1019

  // Segmented SDO transfer in progress (one at a time, as CiA 301 allows per server).
  enum class Segmented : std::uint8_t { kNone, kUpload, kDownload };
  Segmented seg_ = Segmented::kNone;
  std::uint16_t seg_index_ = 0;
  std::uint8_t seg_sub_ = 0;
  bool seg_toggle_ = false;
  const char* seg_text_ = nullptr;  ///< upload source
  std::uint32_t seg_len_ = 0, seg_offset_ = 0;
  std::array<std::uint8_t, 4> seg_buf_{};  ///< download data

  // CiA 402.
  io::Cia402State state_ = io::Cia402State::kNotReadyToSwitchOn;
  std::uint16_t controlword_ = 0;
  std::int8_t mode_ = 0, mode_display_ = 0;
  std::int16_t quick_stop_option_ = 6;
  std::uint32_t fe_window_counts_ = 0;
  std::uint16_t fe_timeout_ms_ = 20;
  std::uint8_t interp_value_ = 1;
  std::int8_t interp_index_ = -3;
  std::int32_t target_counts_ = 0;  ///< 0x607A
  double demand_m_ = 0.0;
  std::uint16_t error_code_ = 0;
  std::uint8_t error_register_ = 0;
  bool following_error_ = false;
  model::FollowingErrorCheck fe_check_;  ///< 0x6065/0x6066 supervision (shared with sim::PlantRig)
  double fe_at_fault_m_ = 0.0, fe_duration_at_fault_s_ = 0.0;
  bool fault_reaction_pending_ = false;
};

}  // namespace dockhil::vrig
