#include "dockhil/io/ft_sensor.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include <Eigen/LU>

namespace dockhil::io {

namespace {

constexpr std::uint32_t kMaxStdId = 0x7FF;

std::string hex(std::uint32_t v) {
  static constexpr char kDigits[] = "0123456789ABCDEF";
  std::string s;
  do {
    s.insert(s.begin(), kDigits[v & 0xF]);
    v >>= 4;
  } while (v != 0);
  while (s.size() < 3) s.insert(s.begin(), '0');
  return "0x" + s;
}

/// Rounds a value in counts to int16, clipping (and flagging) what does not fit.
std::int16_t toCounts(double counts, bool& clipped) {
  if (std::isnan(counts)) {
    clipped = true;
    return 0;
  }
  const double r = std::round(counts);
  if (r > 32767.0) {
    clipped = true;
    return std::numeric_limits<std::int16_t>::max();
  }
  if (r < -32768.0) {
    clipped = true;
    return std::numeric_limits<std::int16_t>::min();
  }
  clipped = false;
  return static_cast<std::int16_t>(r);
}

CanFrame classicFrame(std::uint32_t id) {
  CanFrame f;
  f.id = id;
  f.len = 8;
  return f;
}

}  // namespace

void validate(const FtProtocolConfig& c) {
  if (c.data_base_id + kFtIdBlockSize - 1 > kMaxStdId) {
    throw FtConfigError("ft sensor: data_base_id " + hex(c.data_base_id) +
                        " leaves no room for its 4-id block below 0x7FF");
  }
  if (c.command_id > kMaxStdId) {
    throw FtConfigError("ft sensor: command_id " + hex(c.command_id) + " is not an 11-bit id (<= 0x7FF)");
  }
  if (c.command_id >= c.data_base_id && c.command_id < c.data_base_id + kFtIdBlockSize) {
    throw FtConfigError("ft sensor: command_id lies inside the data id block data_base_id..data_base_id+3");
  }
  if (!(c.counts_per_N > 0.0) || !std::isfinite(c.counts_per_N)) {
    throw FtConfigError("ft sensor: counts_per_N must be positive and finite");
  }
  if (!(c.counts_per_Nm > 0.0) || !std::isfinite(c.counts_per_Nm)) {
    throw FtConfigError("ft sensor: counts_per_Nm must be positive and finite");
  }
  if (!c.calibration.allFinite()) throw FtConfigError("ft sensor: calibration matrix has non-finite entries");
  if (!c.calibration.fullPivLu().isInvertible()) throw FtConfigError("ft sensor: calibration matrix is singular");
  if (c.stale_after_periods < 0) throw FtConfigError("ft sensor: stale_after_periods must be >= 0");
  if (c.saturation_counts < 1 || c.saturation_counts > 32768) {
    throw FtConfigError("ft sensor: saturation_counts must be in 1..32768");
  }
  if (c.disorder_limit < 0 || c.disorder_limit > kFtMaxDisorderLimit) {
    throw FtConfigError("ft sensor: disorder_limit must be in 0.." + std::to_string(kFtMaxDisorderLimit));
  }
  if (c.disorder_window_periods < 1 || c.disorder_window_periods > kFtMaxDisorderWindow) {
    throw FtConfigError("ft sensor: disorder_window_periods must be in 1.." + std::to_string(kFtMaxDisorderWindow));
  }
}

void encodeSample(const model::FtSample& sample, const FtProtocolConfig& config, CanFrame out[2]) {
  model::Vec6 w = sample.wrench_in_S.asVector();
  if (!config.calibration.isIdentity(0.0)) w = config.calibration.partialPivLu().solve(w);
  std::array<std::int16_t, 6> raw{};
  std::uint8_t status = sample.saturated ? kFtStatusOverload : 0;
  for (int i = 0; i < 6; ++i) {
    const double scale = i < 3 ? config.counts_per_N : config.counts_per_Nm;
    bool clipped = false;
    raw[static_cast<std::size_t>(i)] = toCounts(w[i] * scale, clipped);
    if (clipped) status = static_cast<std::uint8_t>(status | (1U << i));
  }
  const auto counter = static_cast<std::uint8_t>(sample.counter & 0xFFU);

  out[0] = classicFrame(config.data_base_id);
  out[1] = classicFrame(config.data_base_id + 1);
  for (std::size_t i = 0; i < 3; ++i) {
    putI16Be(&out[0].data[2 * i], raw[i]);
    putI16Be(&out[1].data[2 * i], raw[3 + i]);
  }
  out[0].data[6] = counter;
  out[0].data[7] = status;
  out[1].data[6] = counter;
  out[1].data[7] = 0x00;
}

CanFrame makeFtCommandFrame(const FtProtocolConfig& config, std::uint8_t command, std::uint16_t rate_hz) {
  CanFrame f = classicFrame(config.command_id);
  f.data[0] = command;
  if (command == kFtCmdSetRate) {
    f.data[1] = static_cast<std::uint8_t>(rate_hz >> 8);
    f.data[2] = static_cast<std::uint8_t>(rate_hz & 0xFF);
  }
  return f;
}

FtCommand decodeFtCommand(const CanFrame& frame, const FtProtocolConfig& config) {
  FtCommand cmd;
  if (frame.error || frame.extended || frame.id != config.command_id) return cmd;
  cmd.kind = FtCommand::Kind::kUnknown;
  if (frame.fd || frame.rtr || frame.len != 8) return cmd;
  switch (frame.data[0]) {
    case kFtCmdStart: cmd.kind = FtCommand::Kind::kStart; break;
    case kFtCmdStop: cmd.kind = FtCommand::Kind::kStop; break;
    case kFtCmdSetRate:
      cmd.kind = FtCommand::Kind::kSetRate;
      cmd.rate_hz = static_cast<std::uint16_t>((frame.data[1] << 8) | frame.data[2]);
      break;
    default: break;
  }
  return cmd;
}

FtSensorDriver::FtSensorDriver(const FtProtocolConfig& config) : config_(config) { validate(config_); }

bool FtSensorDriver::onFrame(const CanFrame& frame) {
  if (frame.error || frame.extended) return false;
  if (frame.id < config_.data_base_id || frame.id >= config_.data_base_id + kFtIdBlockSize) return false;
  ++stats_.frames;
  const std::uint32_t offset = frame.id - config_.data_base_id;
  if (frame.fd || frame.rtr || frame.len != 8 || offset >= 2) {
    ++stats_.malformed_frames;
    return true;
  }
  const std::uint8_t counter = frame.data[6];
  if (offset == 0) {
    if (have_pending_) ++stats_.incomplete_pairs;  // the previous A never got its B
    have_pending_ = true;
    pending_counter_ = counter;
    pending_status_ = frame.data[7];
    for (std::size_t i = 0; i < 3; ++i) pending_force_[i] = getI16Be(&frame.data[2 * i]);
    return true;
  }
  if (!have_pending_) {
    ++stats_.incomplete_pairs;  // B without A
    return true;
  }
  if (counter != pending_counter_) {
    ++stats_.counter_mismatches;  // keep waiting for the B that matches the pending A
    return true;
  }
  complete(frame);
  return true;
}

void FtSensorDriver::complete(const CanFrame& frame_b) {
  have_pending_ = false;
  const std::uint8_t counter = pending_counter_;
  if (have_last_counter_) {
    // Ahead by 1..127 (mod 256, so 255 -> 0 is +1) is new; 0 repeats the newest; 128..255 is an
    // older sample arriving late. Neither of the last two may replace the newest.
    const auto ahead = static_cast<std::uint8_t>(counter - reading_.counter);
    if (ahead == 0 || ahead >= 128) {
      refuse(counter, ahead != 0);
      return;
    }
    stats_.missed_samples += static_cast<std::uint64_t>(ahead - 1);
  }
  have_last_counter_ = true;

  std::array<std::int16_t, 6> raw{};
  for (std::size_t i = 0; i < 3; ++i) {
    raw[i] = pending_force_[i];
    raw[3 + i] = getI16Be(&frame_b.data[2 * i]);
  }
  model::Vec6 scaled;
  bool over = false;
  for (std::size_t i = 0; i < 6; ++i) {
    scaled[static_cast<Eigen::Index>(i)] =
        static_cast<double>(raw[i]) / (i < 3 ? config_.counts_per_N : config_.counts_per_Nm);
    if (std::abs(static_cast<int>(raw[i])) >= config_.saturation_counts) over = true;
  }
  calibrated_ = config_.calibration * scaled;

  reading_.raw = raw;
  reading_.counter = counter;
  reading_.status = pending_status_;
  reading_.saturated = over || (pending_status_ & kFtStatusSaturationMask) != 0;
  reading_.valid = true;
  reading_.fresh = true;
  reading_.stale = false;
  reading_.age_ticks = 0;
  reading_.timestamp_ns = frame_b.timestamp_ns;
  ++stats_.samples;
}

void FtSensorDriver::refuse(std::uint8_t counter, bool late) {
  if (late) {
    ++stats_.late_samples;
  } else {
    ++stats_.duplicate_samples;
  }
  // The ring holds the tick stamps of the last limit + 1 refusals; when it is full, its oldest
  // entry is the one about to be overwritten.
  const int size = config_.disorder_limit + 1;
  refused_at_[static_cast<std::size_t>(refused_head_)] = ticks_;
  refused_head_ = (refused_head_ + 1) % size;
  if (refused_count_ < size) ++refused_count_;
  if (disorder_.latched || refused_count_ < size) return;
  const std::uint64_t span = ticks_ - refused_at_[static_cast<std::size_t>(refused_head_)];
  if (span >= static_cast<std::uint64_t>(config_.disorder_window_periods)) return;
  disorder_.latched = true;
  disorder_.refused = static_cast<std::uint32_t>(size);
  disorder_.within_ticks = static_cast<std::uint32_t>(span);
  disorder_.counter = counter;
  disorder_.newest = reading_.counter;
  disorder_.late = late;
}

void FtSensorDriver::tick() {
  ++ticks_;
  reading_.fresh = false;
  if (reading_.age_ticks < std::numeric_limits<std::uint32_t>::max()) ++reading_.age_ticks;
  reading_.stale = !reading_.valid || reading_.age_ticks > static_cast<std::uint32_t>(config_.stale_after_periods);
}

FtReading FtSensorDriver::latest() const {
  FtReading r = reading_;
  r.wrench_in_S = reading_.valid ? model::Wrench::fromVector(calibrated_) : model::Wrench{};
  return r;
}

void FtSensorDriver::reset() {
  have_pending_ = false;
  have_last_counter_ = false;
  reading_ = FtReading{};
  calibrated_.setZero();
  refused_head_ = 0;
  refused_count_ = 0;
  disorder_ = FtDisorder{};
}

}  // namespace dockhil::io
