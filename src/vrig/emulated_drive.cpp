#include "dockhil/vrig/emulated_drive.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <cstring>
#include <string>

namespace dockhil::vrig {

// The drive speaks the bus's CANopen codecs, frames and constants throughout.
using namespace io;

namespace {

constexpr double kTimeEps = 1e-9;                      // s; tick times are sums of doubles
constexpr std::uint32_t kDeviceType402 = 0x00020192;   // servo drive (0x0002), profile 402 (0x0192)
constexpr double kStandstillMps = 1e-4;                // quick stop "halted" threshold
constexpr std::array<std::uint32_t, 2> kRpdoFixedMap{kMapControlword, kMapTargetPosition};
constexpr std::array<std::uint32_t, 2> kTpdoFixedMap{kMapStatusword, kMapPositionActual};

bool pdoValid(std::uint32_t cob) { return (cob & kPdoCobIdInvalid) == 0; }
std::uint32_t pdoId(std::uint32_t cob) { return cob & 0x7FFu; }

/// Size check of an SDO download: 0 = not indicated (accepted).
bool sizeOk(std::uint8_t indicated, std::uint8_t expected) { return indicated == 0 || indicated == expected; }

}  // namespace

// ---------------------------------------------------------------------------------------------
EmulatedDrive::EmulatedDrive(std::uint8_t node_id, const model::ActuatorParams& actuator, double min_length_m,
                             double max_length_m, const LegScaling& scaling, CanPort& port,
                             const EmulatedDriveOptions& options)
    : node_(node_id),
      scaling_(scaling),
      options_(options),
      port_(port),
      axis_(actuator, min_length_m, max_length_m),
      min_m_(min_length_m),
      max_m_(max_length_m) {
  if (!isValidNodeId(node_id))
    throw std::invalid_argument("emulated drive: node id must be 1..127, got " + std::to_string(node_id));
  validateScaling(scaling);
  if (!(options.following_error_window_m > 0.0) || !std::isfinite(options.following_error_window_m))
    throw std::invalid_argument("emulated drive: following_error_window_m must be positive");
  if (!(options.substep_s > 0.0) || !std::isfinite(options.substep_s))
    throw std::invalid_argument("emulated drive: substep_s must be positive");
  switch (options.quick_stop_option) {
    case 1: case 2: case 5: case 6: break;
    default: throw std::invalid_argument("emulated drive: quick_stop_option must be 1, 2, 5 or 6");
  }
  std::int32_t window = 0;
  if (!tryLengthToCounts(LegScaling{scaling.counts_per_m, 0.0, 1}, options.following_error_window_m, window) ||
      window <= 0)
    throw std::invalid_argument("emulated drive: following_error_window_m is not representable in counts");
}

double EmulatedDrive::encoder() const { return options_.external_axis ? ext_position_m_ : axis_.measured(); }
double EmulatedDrive::speed() const { return options_.external_axis ? ext_velocity_mps_ : axis_.velocity(); }
bool EmulatedDrive::atLimit() const {
  return options_.external_axis ? (ext_position_m_ <= min_m_ || ext_position_m_ >= max_m_) : axis_.atLimit();
}
double EmulatedDrive::actualLength() const { return options_.external_axis ? ext_position_m_ : axis_.position(); }
double EmulatedDrive::velocity() const { return speed(); }
double EmulatedDrive::measuredLength() const { return encoder(); }

void EmulatedDrive::setExternalPosition(double length_m, double velocity_mps) {
  ext_position_m_ = length_m;
  ext_velocity_mps_ = velocity_mps;
}

void EmulatedDrive::send(const CanFrame& frame) {
  if (silent_ || !powered_) return;
  (void)port_.send(frame);  // a full queue drops the frame, as a real controller would
}

std::int32_t EmulatedDrive::positionActualCounts() const {
  std::int32_t c = 0;
  if (tryLengthToCounts(scaling_, encoder(), c)) return c;
  return static_cast<double>(scaling_.sign) * (encoder() - scaling_.offset_m) > 0.0
             ? std::numeric_limits<std::int32_t>::max()
             : std::numeric_limits<std::int32_t>::min();
}

std::uint16_t EmulatedDrive::statusword() const {
  std::uint16_t sw = 0;
  switch (state_) {
    case Cia402State::kNotReadyToSwitchOn: sw = 0x0000; break;
    case Cia402State::kSwitchOnDisabled: sw = kSwSwitchOnDisabled; break;
    case Cia402State::kReadyToSwitchOn: sw = kSwReadyToSwitchOn | kSwVoltageEnabled | kSwQuickStop; break;
    case Cia402State::kSwitchedOn:
      sw = kSwReadyToSwitchOn | kSwSwitchedOn | kSwVoltageEnabled | kSwQuickStop;
      break;
    case Cia402State::kOperationEnabled:
      sw = kSwReadyToSwitchOn | kSwSwitchedOn | kSwOperationEnabled | kSwVoltageEnabled | kSwQuickStop;
      break;
    case Cia402State::kQuickStopActive:
      sw = kSwReadyToSwitchOn | kSwSwitchedOn | kSwOperationEnabled | kSwVoltageEnabled;
      break;
    case Cia402State::kFaultReactionActive:
      sw = kSwReadyToSwitchOn | kSwSwitchedOn | kSwOperationEnabled | kSwFault;
      break;
    case Cia402State::kFault: sw = kSwFault; break;
    case Cia402State::kUnknown: break;
  }
  sw = static_cast<std::uint16_t>(sw | kSwRemote);
  if (state_ == Cia402State::kOperationEnabled) {
    if (std::fabs(demand_m_ - encoder()) <= options_.position_window_m) sw |= kSwTargetReached;
    if (mode_display_ == kModeCyclicSynchronousPosition) sw |= kSwFollowsCommand;
  } else if (state_ == Cia402State::kQuickStopActive && std::fabs(speed()) < kStandstillMps) {
    sw |= kSwTargetReached;
  }
  if (atLimit()) sw |= kSwInternalLimit;
  if (following_error_) sw |= kSwFollowingError;
  return sw;
}

// ---------------------------------------------------------------------------------------------
void EmulatedDrive::powerOn(double t_s, double length_m) {
  powered_ = true;
  t_ = t_s;
  axis_.reset(t_s, length_m);
  axis_.setBraked(true);
  ext_position_m_ = length_m;
  ext_velocity_mps_ = 0.0;
  resetApplication();
  resetCommunication();
}

void EmulatedDrive::powerOff() {
  axis_.setBraked(true);
  powered_ = false;
  nmt_ = NmtState::kBootUp;
  state_ = Cia402State::kNotReadyToSwitchOn;
}

void EmulatedDrive::resetApplication() {
  // Application objects (0x6000..) to their power-on values; the leg stays where it is.
  axis_.setBraked(true);
  state_ = Cia402State::kNotReadyToSwitchOn;
  controlword_ = 0;
  mode_ = 0;
  mode_display_ = 0;
  quick_stop_option_ = options_.quick_stop_option;
  std::int32_t window = 1;
  (void)tryLengthToCounts(LegScaling{scaling_.counts_per_m, 0.0, 1}, options_.following_error_window_m, window);
  fe_window_counts_ = static_cast<std::uint32_t>(std::max<std::int32_t>(window, 1));
  fe_timeout_ms_ = options_.following_error_timeout_ms;
  interp_value_ = 1;
  interp_index_ = -3;
  target_counts_ = positionActualCounts();
  demand_m_ = encoder();
  error_code_ = 0;
  error_register_ = 0;
  following_error_ = false;
  fe_check_.clear();
  fault_reaction_pending_ = false;
  // Self-test done: automatic transition 1.
  state_ = Cia402State::kSwitchOnDisabled;
}

void EmulatedDrive::resetCommunication() {
  setNmt(NmtState::kBootUp);  // leaving Operational may fault the drive (abort connection)
  hb_producer_ms_ = 0;
  consumer_entry_ = 0;
  consumer_armed_ = false;
  rpdo_cob_ = kCobRpdo1Base + node_;
  tpdo_cob_ = kCobTpdo1Base + node_;
  rpdo_type_ = 1;
  tpdo_type_ = 1;
  rpdo_map_ = kRpdoFixedMap;
  tpdo_map_ = kTpdoFixedMap;
  rpdo_map_count_ = 2;
  tpdo_map_count_ = 2;
  syncs_since_tpdo_ = 0;
  rpdo_pending_ = false;
  sync_overflow_ = 0;
  seg_ = Segmented::kNone;
  send(encodeHeartbeat(node_, NmtState::kBootUp));
  setNmt(NmtState::kPreOperational);
}

void EmulatedDrive::setNmt(NmtState next) {
  if (nmt_ == NmtState::kOperational && next != NmtState::kOperational &&
      (state_ == Cia402State::kOperationEnabled || state_ == Cia402State::kQuickStopActive)) {
    raiseFault(kEmcyCommunication);
  }
  nmt_ = next;
}

void EmulatedDrive::handleNmt(const NmtMessage& message) {
  switch (message.command) {
    case NmtCommand::kStart: setNmt(NmtState::kOperational); break;
    case NmtCommand::kStop: setNmt(NmtState::kStopped); break;
    case NmtCommand::kEnterPreOperational: setNmt(NmtState::kPreOperational); break;
    case NmtCommand::kResetNode:
      nmt_ = NmtState::kBootUp;  // a full reset: no abort-connection fault, the power stage is reset
      resetApplication();
      resetCommunication();
      break;
    case NmtCommand::kResetCommunication: resetCommunication(); break;
  }
}

// ---------------------------------------------------------------------------------------------
void EmulatedDrive::advance(double t_s) {
  if (!(t_s > t_)) return;
  if (!options_.external_axis) axis_.advance(t_s, options_.substep_s);
  t_ = t_s;
  if (!powered_) return;

  if (fault_reaction_pending_) {  // fault reaction (brake) completes within one step
    fault_reaction_pending_ = false;
    if (state_ == Cia402State::kFaultReactionActive) state_ = Cia402State::kFault;
  }

  if (hb_producer_ms_ > 0 && nmt_ != NmtState::kBootUp) {
    const double period = hb_producer_ms_ * 1e-3;
    while (t_ >= next_heartbeat_s_ - kTimeEps) {
      if (!heartbeat_stopped_) send(encodeHeartbeat(node_, nmt_));
      next_heartbeat_s_ += period;
    }
  }

  const std::uint16_t consumer_ms = static_cast<std::uint16_t>(consumer_entry_ & 0xFFFF);
  if (consumer_armed_ && consumer_ms > 0 && t_ - last_consumed_hb_s_ > consumer_ms * 1e-3 + kTimeEps) {
    consumer_armed_ = false;  // re-armed by the next heartbeat of the monitored node
    raiseFault(kEmcyHeartbeat);
  }

  if (state_ == Cia402State::kOperationEnabled && mode_display_ == kModeCyclicSynchronousPosition) {
    fe_check_.setWindow(static_cast<double>(fe_window_counts_) / scaling_.counts_per_m);
    fe_check_.setTimeout(fe_timeout_ms_ * 1e-3);
    if (fe_check_.update(t_, demand_m_, encoder())) {
      fe_at_fault_m_ = fe_check_.lastError();
      fe_duration_at_fault_s_ = fe_check_.beyondFor(t_);
      following_error_ = true;
      raiseFault(kEmcyFollowingError);
    }
  } else {
    fe_check_.clear();
  }

  if (state_ == Cia402State::kQuickStopActive && (quick_stop_option_ == 1 || quick_stop_option_ == 2) &&
      std::fabs(speed()) < kStandstillMps) {
    leavePowerStage(Cia402State::kSwitchOnDisabled);  // transition 12 once halted
  }
}

void EmulatedDrive::onFrame(const CanFrame& frame) {
  if (!powered_ || frame.extended || frame.rtr || frame.fd || frame.error) return;
  const std::uint32_t id = frame.id;
  if (id == kCobNmt) {
    NmtMessage m;
    if (decodeNmt(frame, m) && (m.node == 0 || m.node == node_)) handleNmt(m);
    return;
  }
  if (nmt_ == NmtState::kBootUp) return;
  if (id == kCobSync) {
    // CiA 301 7.2.5.3.3 / 0x1019: a SYNC without data when the counter is off, with one byte when
    // it is on; any other length is answered with EMCY 0x8240 and not acted on.
    if (frame.len != (sync_overflow_ == 0 ? 0 : 1)) {
      if (nmt_ != NmtState::kStopped) {
        EmcyMessage e;
        e.node = node_;
        e.error_code = kEmcySyncLength;
        e.error_register = static_cast<std::uint8_t>(error_register_ | errorRegisterFor(kEmcySyncLength));
        e.manufacturer[0] = frame.len;
        send(encodeEmcy(e));
      }
      return;
    }
    if (nmt_ == NmtState::kOperational) handleSync();
    return;
  }
  if (id == kCobSdoRequestBase + node_) {
    std::uint8_t node = 0;
    SdoMessage m;
    if (nmt_ != NmtState::kStopped && decodeSdoRequest(frame, node, m)) handleSdo(m);
    return;
  }
  if (pdoValid(rpdo_cob_) && id == pdoId(rpdo_cob_)) {
    if (nmt_ == NmtState::kOperational) handleRpdo(frame);
    return;
  }
  const auto consumer_node = static_cast<std::uint8_t>((consumer_entry_ >> 16) & 0xFF);
  if (consumer_node != 0 && id == kCobHeartbeatBase + consumer_node && frame.len >= 1) {
    last_consumed_hb_s_ = t_;
    consumer_armed_ = (consumer_entry_ & 0xFFFF) != 0;
  }
}

void EmulatedDrive::handleRpdo(const CanFrame& frame) {
  if (rpdo_map_count_ != 2) return;  // mapping disabled: nothing to write
  if (frame.len < 6) {
    EmcyMessage e;
    e.node = node_;
    e.error_code = kEmcyPdoLength;
    e.error_register = static_cast<std::uint8_t>(error_register_ | errorRegisterFor(kEmcyPdoLength));
    send(encodeEmcy(e));
    return;
  }
  rpdo_.controlword = getU16Le(&frame.data[0]);
  rpdo_.target_position = getI32Le(&frame.data[2]);
  rpdo_pending_ = true;
  if (rpdo_type_ >= 254) applyControlword(rpdo_.controlword);  // asynchronous: act on reception
}

void EmulatedDrive::handleSync() {
  ++syncs_seen_;
  if (rpdo_pending_) {
    rpdo_pending_ = false;
    if (rpdo_type_ < 254) applyControlword(rpdo_.controlword);
    target_counts_ = rpdo_.target_position;
  }
  if (state_ == Cia402State::kOperationEnabled && mode_display_ == kModeCyclicSynchronousPosition) {
    demand_m_ = countsToLength(scaling_, target_counts_);
    axis_.command(t_, demand_m_);
  }
  if (pdoValid(tpdo_cob_) && tpdo_map_count_ == 2 && ++syncs_since_tpdo_ >= tpdo_type_) {
    syncs_since_tpdo_ = 0;
    CanFrame f = encodeTpdo1(node_, Tpdo1{statusword(), positionActualCounts()});
    f.id = pdoId(tpdo_cob_);
    send(f);
  }
}

// ---------------------------------------------------------------------------------------------
void EmulatedDrive::leavePowerStage(Cia402State next) {
  axis_.setBraked(true);
  demand_m_ = encoder();
  fe_check_.clear();
  state_ = next;
}

void EmulatedDrive::enterOperationEnabled() {
  axis_.setBraked(false);
  demand_m_ = encoder();
  axis_.holdAt(demand_m_);
  target_counts_ = positionActualCounts();  // a stale 0x607A must not make the leg jump
  fe_check_.clear();
  state_ = Cia402State::kOperationEnabled;
}

void EmulatedDrive::enterQuickStop() {
  // Decelerate and hold where the quick stop was commanded (servo stays on).
  demand_m_ = encoder();
  axis_.holdAt(demand_m_);
  fe_check_.clear();
  state_ = Cia402State::kQuickStopActive;
}

void EmulatedDrive::applyControlword(std::uint16_t controlword) {
  const bool rising_reset = (controlword & kCwFaultReset) != 0 && (controlword_ & kCwFaultReset) == 0;
  controlword_ = controlword;
  const Cia402Command cmd = decodeControlword(controlword);
  switch (state_) {
    case Cia402State::kFault:
      if (rising_reset) {  // transition 15
        error_code_ = 0;
        error_register_ = 0;
        following_error_ = false;
        state_ = Cia402State::kSwitchOnDisabled;
        EmcyMessage e;
        e.node = node_;
        e.error_code = kEmcyErrorReset;
        send(encodeEmcy(e));
      }
      break;
    case Cia402State::kSwitchOnDisabled:
      if (cmd == Cia402Command::kShutdown) state_ = Cia402State::kReadyToSwitchOn;  // 2
      break;
    case Cia402State::kReadyToSwitchOn:
      if (cmd == Cia402Command::kDisableVoltage || cmd == Cia402Command::kQuickStop)
        state_ = Cia402State::kSwitchOnDisabled;  // 7
      else if (cmd == Cia402Command::kSwitchOn)
        state_ = Cia402State::kSwitchedOn;  // 3
      else if (cmd == Cia402Command::kEnableOperation)
        enterOperationEnabled();  // 3 + 4
      break;
    case Cia402State::kSwitchedOn:
      if (cmd == Cia402Command::kShutdown) state_ = Cia402State::kReadyToSwitchOn;  // 6
      else if (cmd == Cia402Command::kDisableVoltage || cmd == Cia402Command::kQuickStop)
        state_ = Cia402State::kSwitchOnDisabled;  // 10
      else if (cmd == Cia402Command::kEnableOperation)
        enterOperationEnabled();  // 4
      break;
    case Cia402State::kOperationEnabled:
      if (cmd == Cia402Command::kSwitchOn) leavePowerStage(Cia402State::kSwitchedOn);          // 5
      else if (cmd == Cia402Command::kShutdown) leavePowerStage(Cia402State::kReadyToSwitchOn);  // 8
      else if (cmd == Cia402Command::kDisableVoltage) leavePowerStage(Cia402State::kSwitchOnDisabled);  // 9
      else if (cmd == Cia402Command::kQuickStop) enterQuickStop();  // 11
      break;
    case Cia402State::kQuickStopActive:
      if (cmd == Cia402Command::kDisableVoltage) leavePowerStage(Cia402State::kSwitchOnDisabled);  // 12
      else if (cmd == Cia402Command::kEnableOperation && quick_stop_option_ >= 5)
        enterOperationEnabled();  // 16
      break;
    case Cia402State::kNotReadyToSwitchOn:
    case Cia402State::kFaultReactionActive:
    case Cia402State::kUnknown:
      break;
  }
}

void EmulatedDrive::raiseFault(std::uint16_t emcy_code) {
  error_code_ = emcy_code;
  error_register_ = static_cast<std::uint8_t>(error_register_ | errorRegisterFor(emcy_code));
  if (state_ != Cia402State::kFault && state_ != Cia402State::kFaultReactionActive) {
    leavePowerStage(Cia402State::kFaultReactionActive);  // transition 13; brake as the fault reaction
    fault_reaction_pending_ = true;                      // 14 at the next advance()
  }
  EmcyMessage e;
  e.node = node_;
  e.error_code = emcy_code;
  e.error_register = error_register_;
  send(encodeEmcy(e));
}

void EmulatedDrive::injectFault(std::uint16_t emcy_code) {
  if (powered_) raiseFault(emcy_code);
}

// ---------------------------------------------------------------------------------------------
const char* EmulatedDrive::stringObject(std::uint16_t index, std::uint8_t sub) const {
  if (sub != 0) return nullptr;
  switch (index) {
    case 0x1008: return options_.device_name;
    case 0x1009: return options_.hardware_version;
    case 0x100A: return options_.software_version;
    default: return nullptr;
  }
}

void EmulatedDrive::sdoAbort(std::uint16_t index, std::uint8_t sub, std::uint32_t code) {
  seg_ = Segmented::kNone;
  send(encodeSdoAbort(node_, index, sub, code, true));
}

void EmulatedDrive::handleSdo(const SdoMessage& request) {
  switch (request.kind) {
    case SdoKind::kUploadRequest: {
      seg_ = Segmented::kNone;  // a new initiate ends any transfer in progress
      if (const char* text = stringObject(request.index, request.subindex)) {
        const auto len = static_cast<std::uint32_t>(std::strlen(text));
        if (len <= 4) {  // expedited
          std::uint32_t v = 0;
          for (std::uint32_t i = 0; i < len; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(text[i])) << (8 * i);
          send(encodeSdoUploadResponse(node_, request.index, request.subindex, v, static_cast<std::uint8_t>(len ? len : 1)));
          return;
        }
        seg_ = Segmented::kUpload;
        seg_index_ = request.index;
        seg_sub_ = request.subindex;
        seg_toggle_ = false;
        seg_text_ = text;
        seg_len_ = len;
        seg_offset_ = 0;
        send(encodeSdoUploadInitiateSegmented(node_, request.index, request.subindex, len));
        return;
      }
      std::uint32_t value = 0;
      std::uint8_t size = 0;
      const std::uint32_t abort = readObject(request.index, request.subindex, value, size);
      if (abort != 0) sdoAbort(request.index, request.subindex, abort);
      else send(encodeSdoUploadResponse(node_, request.index, request.subindex, value, size));
      return;
    }
    case SdoKind::kUploadSegmentRequest: {
      if (seg_ != Segmented::kUpload) return sdoAbort(0, 0, kSdoAbortCommand);
      if (request.toggle != seg_toggle_) return sdoAbort(seg_index_, seg_sub_, kSdoAbortToggle);
      const std::uint32_t n = std::min<std::uint32_t>(7, seg_len_ - seg_offset_);
      const bool last = seg_offset_ + n >= seg_len_;
      send(encodeSdoUploadSegment(node_, seg_toggle_, reinterpret_cast<const std::uint8_t*>(seg_text_) + seg_offset_,
                                  static_cast<std::uint8_t>(n), last));
      seg_offset_ += n;
      seg_toggle_ = !seg_toggle_;
      if (last) seg_ = Segmented::kNone;
      return;
    }
    case SdoKind::kDownloadRequest: {
      seg_ = Segmented::kNone;
      const std::uint32_t abort = stringObject(request.index, request.subindex) != nullptr
                                      ? kSdoAbortReadOnly
                                      : writeObject(request.index, request.subindex, request.value, request.size);
      if (abort != 0) sdoAbort(request.index, request.subindex, abort);
      else send(encodeSdoDownloadResponse(node_, request.index, request.subindex));
      return;
    }
    case SdoKind::kDownloadInitiateSegmented: {
      seg_ = Segmented::kNone;
      std::uint32_t probe = 0;
      std::uint8_t probe_size = 0;
      if (stringObject(request.index, request.subindex) != nullptr)
        return sdoAbort(request.index, request.subindex, kSdoAbortReadOnly);
      const std::uint32_t exists = readObject(request.index, request.subindex, probe, probe_size);
      if (exists != 0) return sdoAbort(request.index, request.subindex, exists);
      if (request.value > 4) return sdoAbort(request.index, request.subindex, kSdoAbortLength);
      seg_ = Segmented::kDownload;
      seg_index_ = request.index;
      seg_sub_ = request.subindex;
      seg_toggle_ = false;
      seg_len_ = request.value;  // 0: not indicated
      seg_offset_ = 0;
      seg_buf_.fill(0);
      send(encodeSdoDownloadResponse(node_, request.index, request.subindex));
      return;
    }
    case SdoKind::kDownloadSegment: {
      if (seg_ != Segmented::kDownload) return sdoAbort(0, 0, kSdoAbortCommand);
      if (request.toggle != seg_toggle_) return sdoAbort(seg_index_, seg_sub_, kSdoAbortToggle);
      if (seg_offset_ + request.segment_len > seg_buf_.size())
        return sdoAbort(seg_index_, seg_sub_, kSdoAbortLength);
      for (std::uint8_t i = 0; i < request.segment_len; ++i) seg_buf_[seg_offset_ + i] = request.segment[i];
      seg_offset_ += request.segment_len;
      const bool toggle = seg_toggle_;
      seg_toggle_ = !seg_toggle_;
      if (request.last) {
        seg_ = Segmented::kNone;
        if (seg_len_ != 0 && seg_offset_ != seg_len_) return sdoAbort(seg_index_, seg_sub_, kSdoAbortLength);
        const std::uint32_t abort =
            writeObject(seg_index_, seg_sub_, getU32Le(seg_buf_.data()), static_cast<std::uint8_t>(seg_offset_));
        if (abort != 0) return sdoAbort(seg_index_, seg_sub_, abort);
      }
      send(encodeSdoDownloadSegmentResponse(node_, toggle));
      return;
    }
    case SdoKind::kAbort: seg_ = Segmented::kNone; return;  // the client gave up
    default:
      sdoAbort(request.index, request.subindex, kSdoAbortCommand);
      return;
  }
}

std::uint32_t EmulatedDrive::readObject(std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                                        std::uint8_t& size) const {
  auto u8 = [&](std::uint32_t v) { value = v & 0xFF; size = 1; return 0u; };
  auto u16 = [&](std::uint32_t v) { value = v & 0xFFFF; size = 2; return 0u; };
  auto u32 = [&](std::uint32_t v) { value = v; size = 4; return 0u; };
  auto s32 = [&](std::int32_t v) { value = static_cast<std::uint32_t>(v); size = 4; return 0u; };
  const bool s0 = sub == 0;
  switch (index) {
    case 0x1000: return s0 ? u32(kDeviceType402) : kSdoAbortNoSubindex;
    case 0x1001: return s0 ? u8(error_register_) : kSdoAbortNoSubindex;
    case 0x1016: return s0 ? u8(1) : sub == 1 ? u32(consumer_entry_) : kSdoAbortNoSubindex;
    case 0x1017: return s0 ? u16(hb_producer_ms_) : kSdoAbortNoSubindex;
    case 0x1018:
      switch (sub) {
        case 0: return u8(4);
        case 1: return u32(options_.vendor_id);
        case 2: return u32(options_.product_code);
        case 3: return u32(options_.revision);
        case 4: return u32(options_.serial != 0 ? options_.serial : node_);
        default: return kSdoAbortNoSubindex;
      }
    case 0x1019: return s0 ? u8(sync_overflow_) : kSdoAbortNoSubindex;
    case 0x6502: return s0 ? u32(options_.supports_csp ? 1u << 7 : 0u) : kSdoAbortNoSubindex;
    case 0x608F:
    case 0x6091:
    case 0x6092: {
      const std::uint32_t a = index == 0x608F ? options_.encoder_increments : index == 0x6091 ? 1u : options_.feed;
      const std::uint32_t b = index == 0x608F ? options_.encoder_revolutions : index == 0x6091 ? 1u : options_.shaft_revolutions;
      if (s0) return u8(2);
      if (sub == 1) return u32(a);
      if (sub == 2) return u32(b);
      return kSdoAbortNoSubindex;
    }
    case 0x1400:
    case 0x1800: {
      const bool rx = index == 0x1400;
      if (s0) return u8(2);
      if (sub == 1) return u32(rx ? rpdo_cob_ : tpdo_cob_);
      if (sub == 2) return u8(rx ? rpdo_type_ : tpdo_type_);
      return kSdoAbortNoSubindex;
    }
    case 0x1600:
    case 0x1A00: {
      const bool rx = index == 0x1600;
      if (s0) return u8(rx ? rpdo_map_count_ : tpdo_map_count_);
      if (sub == 1 || sub == 2) return u32((rx ? rpdo_map_ : tpdo_map_)[static_cast<std::size_t>(sub - 1)]);
      return kSdoAbortNoSubindex;
    }
    case 0x603F: return s0 ? u16(error_code_) : kSdoAbortNoSubindex;
    case 0x6040: return s0 ? u16(controlword_) : kSdoAbortNoSubindex;
    case 0x6041: return s0 ? u16(statusword()) : kSdoAbortNoSubindex;
    case 0x605A: return s0 ? u16(static_cast<std::uint16_t>(quick_stop_option_)) : kSdoAbortNoSubindex;
    case 0x6060: return s0 ? u8(static_cast<std::uint8_t>(mode_)) : kSdoAbortNoSubindex;
    case 0x6061: return s0 ? u8(static_cast<std::uint8_t>(mode_display_)) : kSdoAbortNoSubindex;
    case 0x6064: return s0 ? s32(positionActualCounts()) : kSdoAbortNoSubindex;
    case 0x6065: return s0 ? u32(fe_window_counts_) : kSdoAbortNoSubindex;
    case 0x6066: return s0 ? u16(fe_timeout_ms_) : kSdoAbortNoSubindex;
    case 0x607A: return s0 ? s32(target_counts_) : kSdoAbortNoSubindex;
    case 0x60C2:
      if (s0) return u8(2);
      if (sub == 1) return u8(interp_value_);
      if (sub == 2) return u8(static_cast<std::uint8_t>(interp_index_));
      return kSdoAbortNoSubindex;
    default: return kSdoAbortNoObject;
  }
}

std::uint32_t EmulatedDrive::writePdoCobId(std::uint32_t& cob, std::uint32_t value) {
  if (value & 0x20000000u) return kSdoAbortValueRange;             // 29-bit ids not supported
  if ((value & 0x1FFFF800u) != 0) return kSdoAbortValueRange;      // 11-bit id only
  const std::uint32_t id = value & 0x7FFu;
  if ((value & kPdoCobIdInvalid) == 0 && id == 0) return kSdoAbortValueRange;
  // CiA 301: the id of a valid PDO may only be changed after invalidating it.
  if (pdoValid(cob) && pdoValid(value) && pdoId(cob) != id) return kSdoAbortValueRange;
  cob = value & (kPdoCobIdInvalid | 0x40000000u | 0x7FFu);
  return 0;
}

std::uint32_t EmulatedDrive::writeMapping(std::uint32_t cob, std::uint8_t& count, std::array<std::uint32_t, 2>& map,
                                          const std::array<std::uint32_t, 2>& fixed, std::uint8_t sub,
                                          std::uint32_t value) {
  if (sub > 2) return kSdoAbortNoSubindex;
  if (pdoValid(cob)) return kSdoAbortDeviceState;  // the PDO must be invalidated first
  if (sub == 0) {
    if (value != 0 && value != 2) return kSdoAbortValueRange;
    if (value == 2 && (map[0] != fixed[0] || map[1] != fixed[1])) return kSdoAbortCannotMap;
    count = static_cast<std::uint8_t>(value);
    return 0;
  }
  if (count != 0) return kSdoAbortDeviceState;  // sub 0 must be 0 while the entries change
  if (value != fixed[static_cast<std::size_t>(sub - 1)]) return kSdoAbortCannotMap;
  map[static_cast<std::size_t>(sub - 1)] = value;
  return 0;
}

std::uint32_t EmulatedDrive::writeObject(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                         std::uint8_t size) {
  const bool s0 = sub == 0;
  switch (index) {
    case 0x1000:
    case 0x1001:
    case 0x6502:
    case 0x603F:
    case 0x6041:
    case 0x6061:
    case 0x6064:
      return s0 ? kSdoAbortReadOnly : kSdoAbortNoSubindex;
    case 0x1016: {
      if (s0) return kSdoAbortReadOnly;
      if (sub != 1) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 4)) return kSdoAbortLength;
      const std::uint32_t node = (value >> 16) & 0xFF;
      if ((value & 0xFF000000u) != 0 || (node != 0 && !isValidNodeId(node))) return kSdoAbortValueRange;
      consumer_entry_ = value;
      consumer_armed_ = false;  // monitoring starts with the first heartbeat received
      return 0;
    }
    case 0x1018:
    case 0x608F:
    case 0x6091:
    case 0x6092: {
      std::uint32_t v = 0;
      std::uint8_t n = 0;
      const std::uint32_t exists = readObject(index, sub, v, n);
      return exists != 0 ? exists : kSdoAbortReadOnly;
    }
    case 0x1019: {
      if (!s0) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 1)) return kSdoAbortLength;
      if (value == 1 || value > 240) return kSdoAbortValueRange;
      if (nmt_ == NmtState::kOperational) return kSdoAbortDeviceState;  // SYNC consumers change in pre-op only
      sync_overflow_ = static_cast<std::uint8_t>(value);
      return 0;
    }
    case 0x1017:
      if (!s0) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 2)) return kSdoAbortLength;
      hb_producer_ms_ = static_cast<std::uint16_t>(value & 0xFFFF);
      next_heartbeat_s_ = t_ + hb_producer_ms_ * 1e-3;
      return 0;
    case 0x1400:
    case 0x1800: {
      const bool rx = index == 0x1400;
      if (s0) return kSdoAbortReadOnly;
      if (sub == 1) {
        if (!sizeOk(size, 4)) return kSdoAbortLength;
        return writePdoCobId(rx ? rpdo_cob_ : tpdo_cob_, value);
      }
      if (sub == 2) {
        if (!sizeOk(size, 1)) return kSdoAbortLength;
        if (value > 0xFF) return kSdoAbortValueRange;
        if (rx) {
          if (value > 240 && value < 254) return kSdoAbortValueRange;
          rpdo_type_ = static_cast<std::uint8_t>(value);
        } else {
          if (value < 1 || value > 240) return kSdoAbortValueRange;  // only synchronous cyclic TPDOs
          tpdo_type_ = static_cast<std::uint8_t>(value);
          syncs_since_tpdo_ = 0;
        }
        return 0;
      }
      return kSdoAbortNoSubindex;
    }
    case 0x1600:
    case 0x1A00: {
      const bool rx = index == 0x1600;
      if (!sizeOk(size, sub == 0 ? 1 : 4)) return sub > 2 ? kSdoAbortNoSubindex : kSdoAbortLength;
      return rx ? writeMapping(rpdo_cob_, rpdo_map_count_, rpdo_map_, kRpdoFixedMap, sub, value)
                : writeMapping(tpdo_cob_, tpdo_map_count_, tpdo_map_, kTpdoFixedMap, sub, value);
    }
    case 0x6040:
      if (!s0) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 2)) return kSdoAbortLength;
      applyControlword(static_cast<std::uint16_t>(value & 0xFFFF));
      return 0;
    case 0x605A: {
      if (!s0) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 2)) return kSdoAbortLength;
      const auto v = static_cast<std::int16_t>(value & 0xFFFF);
      if (v != 1 && v != 2 && v != 5 && v != 6) return kSdoAbortValueRange;
      quick_stop_option_ = v;
      return 0;
    }
    case 0x6060: {
      if (!s0) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 1)) return kSdoAbortLength;
      const auto mode = static_cast<std::int8_t>(value & 0xFF);
      if (mode != kModeCyclicSynchronousPosition || !options_.supports_csp) return kSdoAbortValueRange;
      mode_ = mode;
      mode_display_ = mode;
      return 0;
    }
    case 0x6065:
      if (!s0) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 4)) return kSdoAbortLength;
      if (value == 0 || value > 0x7FFFFFFFu) return kSdoAbortValueRange;
      fe_window_counts_ = value;
      return 0;
    case 0x6066:
      if (!s0) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 2)) return kSdoAbortLength;
      fe_timeout_ms_ = static_cast<std::uint16_t>(value & 0xFFFF);
      return 0;
    case 0x607A:
      if (!s0) return kSdoAbortNoSubindex;
      if (!sizeOk(size, 4)) return kSdoAbortLength;
      target_counts_ = static_cast<std::int32_t>(value);
      return 0;
    case 0x60C2:
      if (s0) return kSdoAbortReadOnly;
      if (sub == 1) {
        if (!sizeOk(size, 1)) return kSdoAbortLength;
        if (value == 0 || value > 0xFF) return kSdoAbortValueRange;
        interp_value_ = static_cast<std::uint8_t>(value);
        return 0;
      }
      if (sub == 2) {
        if (!sizeOk(size, 1)) return kSdoAbortLength;
        const auto idx = static_cast<std::int8_t>(value & 0xFF);
        if (idx > 63) return kSdoAbortValueRange;  // CiA 402: -128 .. +63
        interp_index_ = idx;
        return 0;
      }
      return kSdoAbortNoSubindex;
    default:
      return kSdoAbortNoObject;
  }
}

}  // namespace dockhil::vrig
