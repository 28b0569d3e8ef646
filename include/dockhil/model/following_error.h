#pragma once
/// @file following_error.h
/// A position drive's following-error supervision (CiA 402 0x6065 window, 0x6066 time out): the
/// error |demand − actual| beyond the window for longer than the time out trips it (a drive then
/// raises EMCY 0x8611 and faults). One implementation for the emulated CANopen drive
/// (vrig::EmulatedDrive) and the in-process plant's drives (sim::PlantRig), so a scenario over CAN
/// and in process end on the same fault. Plain arithmetic: real-time safe.

namespace dockhil::model {

/// 0x6065 and 0x6066 as a drive ships them (EmulatedDriveOptions, ActuatorParams).
inline constexpr double kDefaultFollowingErrorWindow_m = 0.005;
inline constexpr double kDefaultFollowingErrorTimeout_s = 0.020;

/// See the file comment. Times in s, lengths in m.
class FollowingErrorCheck {
 public:
  FollowingErrorCheck() = default;
  FollowingErrorCheck(double window_m, double timeout_s) : window_m_(window_m), timeout_s_(timeout_s) {}
  void setWindow(double window_m) { window_m_ = window_m; }
  void setTimeout(double timeout_s) { timeout_s_ = timeout_s; }
  /// Forgets an error in progress (servo off, quick stop, new enable).
  void clear() { exceeded_ = false; }
  /// Checks the error at t_s; true when it has been beyond the window for longer than the time out.
  bool update(double t_s, double demand_m, double actual_m) {
    const double e = demand_m - actual_m;
    error_m_ = e < 0.0 ? -e : e;
    if (!(error_m_ > window_m_)) {
      exceeded_ = false;
      return false;
    }
    if (!exceeded_) {
      exceeded_ = true;
      since_s_ = t_s;
      return false;
    }
    return t_s - since_s_ > timeout_s_ + 1e-9;
  }
  [[nodiscard]] double window() const { return window_m_; }
  [[nodiscard]] double timeout() const { return timeout_s_; }
  [[nodiscard]] double lastError() const { return error_m_; }  ///< |demand − actual| of the last update
  /// How long the error has been beyond the window at t_s (s); 0 when it is inside.
  [[nodiscard]] double beyondFor(double t_s) const { return exceeded_ ? t_s - since_s_ : 0.0; }

 private:
  double window_m_ = kDefaultFollowingErrorWindow_m;
  double timeout_s_ = kDefaultFollowingErrorTimeout_s;
  bool exceeded_ = false;
  double since_s_ = 0.0;
  double error_m_ = 0.0;
};

}  // namespace dockhil::model
