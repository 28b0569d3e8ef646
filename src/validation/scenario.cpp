#include "dockhil/validation/scenario.h"

#include <array>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <cstdint>
#include <filesystem>
#include <memory>

#include "dockhil/core/docking_model.h"
#include "dockhil/config/contact_config.h"
#include "dockhil/contact/geometric_contact.h"
#include "dockhil/exec/executive.h"
#include "dockhil/exec/loop_runner.h"
#include "dockhil/sim/plant_rig.h"
#include "dockhil/validation/validation_run.h"

namespace dockhil::validation {
namespace {

using config::Range;
using config::Reader;
using model::Pose;
using model::Vec3;

// The executive's running time: the scenario's duration, and with a latch end_after_s more.
double runningTime(const ScenarioSpec& spec) {
  return spec.cfg.scenario.duration_s + (spec.cfg.plant.latch.enabled ? spec.capture.end_after_s : 0.0);
}

std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// The quantities a figure may name (docs/scenarios.md).
const std::vector<std::string>& knownQuantities() {
  static const std::vector<std::string> q = {
      "captured",                    "capture_time_s",          "peak_contact_force_N",   "peak_lateral_force_N",
      "peak_axial_force_N",          "peak_buffer_force_N",     "peak_contact_torque_Nm", "peak_torque_about_port_Nm",
      "peak_buffer_torque_Nm",       "final_offset_m",          "final_angle_deg",        "final_speed_mps",
      "final_rate_degps",            "peak_true_contact_force_N", "peak_force_after_capture_N",
      "peak_torque_after_capture_Nm", "peak_true_latch_force_N", "peak_contact_force_whole_run_N"};
  return q;
}

Figure readFigure(Reader f) {
  Figure out;
  out.quantity = f.choice("quantity", knownQuantities());
  out.source = f.string("source");
  int kinds = 0;
  if (f.has("max")) {
    out.kind = Figure::Kind::kMax;
    out.value = f.number("max");
    ++kinds;
  }
  if (f.has("min")) {
    out.kind = Figure::Kind::kMin;
    out.value = f.number("min");
    ++kinds;
  }
  if (f.has("near")) {
    out.kind = Figure::Kind::kNear;
    out.value = f.number("near");
    out.tolerance = f.number("tolerance", Range::positive());
    if (out.value == 0.0) f.fail("near", "expected a published value other than 0 (the tolerance is relative)");
    ++kinds;
  }
  if (f.has("greater_than")) {
    out.kind = Figure::Kind::kGreaterThan;
    out.other = f.string("greater_than");
    ++kinds;
  }
  if (f.has("equals")) {
    if (!f.boolean("equals")) f.fail("equals", "only 'equals: true' (the quantity is a yes/no one) is meaningful");
    out.kind = Figure::Kind::kTrue;
    ++kinds;
  }
  if (kinds != 1) f.fail("", "a figure needs exactly one of max, min, near (+ tolerance), greater_than, equals");
  // Where the limit comes from (optional; published by default): dockhil's own criterion, or
  // with near a published value and dockhil's tolerance around it.
  if (f.has("criterion")) {
    out.dockhil_criterion = f.choice("criterion", {"published", "dockhil"}) == "dockhil";
    if (out.kind == Figure::Kind::kGreaterThan || out.kind == Figure::Kind::kTrue)
      f.fail("criterion", "only a max, min or near figure has a limit whose source can be dockhil's");
  }
  if (f.has("tolerance_source")) {
    if (out.kind != Figure::Kind::kNear) f.fail("tolerance_source", "only a near figure has a tolerance");
    out.dockhil_tolerance = f.choice("tolerance_source", {"published", "dockhil"}) == "dockhil";
  }
  f.finish();
  return out;
}

std::array<double, 3> rpy(const model::Quat& q) {
  const Vec3 ypr = q.toRotationMatrix().eulerAngles(2, 1, 0);  // R = Rz(yaw) Ry(pitch) Rx(roll)
  // eulerAngles keeps the first angle in [0, pi]; bring small rotations to the short branch.
  Vec3 a(ypr[2], ypr[1], ypr[0]);
  const model::Mat3 R = q.toRotationMatrix();
  if (std::abs(a[1]) > M_PI / 2.0 || std::abs(a[0]) > M_PI / 2.0 || std::abs(a[2]) > M_PI / 2.0) {
    a = Vec3(std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)), std::atan2(R(1, 0), R(0, 0)));
  }
  return {a[0], a[1], a[2]};
}

// The mechanisms' contact with P at P_in_A, before any prescribed motion: empty when apart, else
// "penetration 0.845 mm (A.shape on P.shape, n contact points)".
std::string contactAt(const contact::GeometricContactParams& params, const Pose& P_in_A) {
  contact::GeometricContact gc(params);
  const contact::ContactState& st = gc.evaluate(0.0, P_in_A, model::Twist{});
  if (st.num_points <= 0) return {};
  const contact::ContactPoint* deepest = &st.points[0];
  for (int i = 1; i < st.num_points; ++i)
    if (st.points[static_cast<std::size_t>(i)].depth_m > deepest->depth_m) deepest = &st.points[static_cast<std::size_t>(i)];
  const auto shape = [](const contact::MechanismSpec& m, int i) {
    return m.name + "." + (i >= 0 && static_cast<std::size_t>(i) < m.shapes.size() ? m.shapes[static_cast<std::size_t>(i)].name : "?");
  };
  char depth[64];
  std::snprintf(depth, sizeof depth, "%.3g mm", 1e3 * st.max_depth_m);
  return std::string("penetration ") + depth + " (" + shape(params.active, deepest->active_shape) + " on " +
         shape(params.passive, deepest->passive_shape) + ", " + std::to_string(st.num_points) + " contact point" +
         (st.num_points == 1 ? "" : "s") + ")";
}

class ScenarioSink final : public exec::TelemetrySink {
 public:
  ScenarioSink(const ScenarioSpec& spec, bool series, const model::Plant* truth, ScenarioResult& r)
      : dwell_(spec.capture.dwell_s), spec_(spec), series_(series), truth_(truth), r_(r) {
    // From B1 to A, in A: the port's position in the body, rotated into A.
    const Pose& port = spec.cfg.active.port_in_body;
    com_to_port_in_A_ = port.orientation.conjugate() * port.position_m;
    // The tare's successive differences, one per sample (reserved here: the tick never allocates).
    tare_diffs_abs_.reserve(static_cast<std::size_t>(std::ceil(spec.cfg.validation.tare_s / spec.cfg.period_s)) + 16);
    if (series_) {
      const auto n = static_cast<std::size_t>(std::ceil(runningTime(spec) / spec.cfg.period_s)) + 16;
      auto& ser = r_.series;
      ser.reserveRun(n, true, truth_ != nullptr);
      // The stop: its moves last seconds (a separation, the return home); 60 s of ticks.
      const auto n_stop = static_cast<std::size_t>(std::ceil(60.0 / spec.cfg.period_s));
      stop_capacity_ = n_stop;
      ser.stop_t_s.reserve(n_stop);
      ser.stop_phase.reserve(n_stop);
      ser.stop_wrench.reserve(n_stop);
      ser.stop_leg_target_m.reserve(n_stop);
      ser.stop_cmd_top_in_base.reserve(n_stop);
      if (truth_ != nullptr) {
        ser.stop_true_force_N.reserve(n_stop);
        ser.stop_gap_m.reserve(n_stop);
        ser.stop_true_P_in_A.reserve(n_stop);
      }
    }
  }
  void onTick(const telemetry::TelemetrySample& s) noexcept override {
    // A tick belongs to the run or to the stop by the state its command came from (the record's
    // state is the one the tick ended in: the run's last command ends a tick in stopping when the
    // run ends after it).
    const bool running = ex_ != nullptr ? ex_->commandState() == exec::State::kRunning
                                        : telemetry::textView(s.state.name) == "running";
    bool stopping = ex_ != nullptr ? ex_->commandState() == exec::State::kStopping
                                   : telemetry::textView(s.state.name) == "stopping";
    // The tick that latches a fault sent no command, but its F/T sample was read and is in the
    // record: it belongs to the run (or the stop) it ended, often with the largest force of all.
    const bool fault_tick = ex_ != nullptr && ex_->commandState() == exec::State::kFault;
    const bool ends_run = fault_tick && last_tick_ == TickKind::kRun;
    const bool ends_stop = fault_tick && last_tick_ == TickKind::kStop;
    // Before the run: the tare, then the arming (ready, armed) that follows it until the start.
    const exec::State cs = ex_ != nullptr ? ex_->commandState() : exec::State::kConnect;
    const bool tare = ex_ != nullptr ? cs == exec::State::kTare : telemetry::textView(s.state.name) == "tare";
    const bool arming = ex_ != nullptr ? cs == exec::State::kReady || cs == exec::State::kArmed
                                       : telemetry::textView(s.state.name) == "ready" || telemetry::textView(s.state.name) == "armed";
    const bool ends_before_run = fault_tick && (last_tick_ == TickKind::kTare || last_tick_ == TickKind::kArming);
    if (ends_before_run) fault_before_run_ = last_tick_;
    const TickKind previous = last_tick_;
    last_tick_ = running  ? TickKind::kRun
                 : stopping ? TickKind::kStop
                 : tare     ? TickKind::kTare
                 : arming   ? TickKind::kArming
                            : TickKind::kOther;
    if (tare || arming || ends_before_run) {
      onBeforeRunTick(s, tare || (ends_before_run && previous == TickKind::kTare));
      return;
    }
    stopping = stopping || ends_stop;
    if (stopping && t0_ >= 0.0) {
      onStopTick(s);
      return;
    }
    if (!running && !ends_run) return;
    if (t0_ < 0.0) t0_ = s.t_s;
    const double t = s.t_s - t0_;
    const Vec3 f(s.wrench.force_N[0], s.wrench.force_N[1], s.wrench.force_N[2]);
    const Vec3 tau_A(s.wrench.torque_Nm[0], s.wrench.torque_Nm[1], s.wrench.torque_Nm[2]);
    const Vec3 tau_com = tau_A + com_to_port_in_A_.cross(f);
    const Vec3 p(s.spacecraft.rel_position_m[0], s.spacecraft.rel_position_m[1], s.spacecraft.rel_position_m[2]);
    const model::Quat q(s.spacecraft.rel_quat_wxyz[0], s.spacecraft.rel_quat_wxyz[1], s.spacecraft.rel_quat_wxyz[2],
                        s.spacecraft.rel_quat_wxyz[3]);
    const Vec3 v(s.spacecraft.rel_linear_mps[0], s.spacecraft.rel_linear_mps[1], s.spacecraft.rel_linear_mps[2]);
    const Vec3 w(s.spacecraft.rel_angular_radps[0], s.spacecraft.rel_angular_radps[1], s.spacecraft.rel_angular_radps[2]);
    const CaptureSpec& c = spec_.capture;
    // The capture (CaptureDwell): with dwell_s, the ticks of a stay after its first are held
    // apart until the stay decides whether they are the approach's (it broke off) or the
    // capture's (it lasted dwell_s; the capture time is its start).
    bool pending = false;
    if (c.enabled && !r_.captured) {
      const CaptureDwell::Step step = dwell_.update(t, (Pose{p, q} * c.point_in_P - c.point_in_A).norm() <= c.radius_m);
      if (step == CaptureDwell::Step::kCaptured) {
        r_.captured = true;
        r_.capture_time_s = dwell_.captureTime();
        foldPending(kForceAfterCapture, kTorqueAfterCapture);
      } else if (step == CaptureDwell::Step::kBroken) {
        foldPending(kContactForce, kTrueContactForce);
      }
      pending = step == CaptureDwell::Step::kStaying && t > dwell_.stayStart();
    }
    if (r_.captured && !stop_requested_ && ex_ != nullptr && t >= r_.capture_time_s + c.end_after_s) {
      ex_->requestStop(false);  // captured (and a latch released): end the run
      stop_requested_ = true;
    }
    // With a latch the executive's run is end_after_s longer (runningTime): a capture near the
    // end still has its hold and release before the stop; without one by duration_s, it ends there.
    if (spec_.cfg.plant.latch.enabled && !r_.captured && !stop_requested_ && ex_ != nullptr &&
        t >= spec_.cfg.scenario.duration_s - 0.5 * spec_.cfg.period_s) {
      ex_->requestStop(false);
      stop_requested_ = true;
    }
    // The whole running phase, before and after capture (seed 000's maximum impacting force of
    // the docking, the matching-surface impact included).
    peak(kContactForceWholeRun, f.norm());
    // The figures cover the approach up to capture (the latch takes over then) or the whole run.
    if (pending) {
      // A stay not yet dwell_s long: the tick's values wait for both outcomes.
      pend(kContactForce, f.norm());
      pend(kLateralForce, f.head<2>().norm());
      pend(kAxialForce, std::abs(f.z()));
      pend(kBufferForce, std::max(0.0, -f.z()));
      pend(kContactTorque, tau_com.norm());
      pend(kTorqueAboutPort, tau_A.norm());
      pend(kBufferTorque, tau_A.norm());
      if (truth_ != nullptr) pend(kTrueContactForce, truth_->trueWrenchOnActive().force_N.norm());
      pend(kForceAfterCapture, f.norm());
      pend(kTorqueAfterCapture, tau_A.norm());
    } else if (!r_.captured || t <= r_.capture_time_s) {
      peak(kContactForce, f.norm());
      peak(kLateralForce, f.head<2>().norm());
      peak(kAxialForce, std::abs(f.z()));
      peak(kBufferForce, std::max(0.0, -f.z()));
      peak(kContactTorque, tau_com.norm());
      peak(kTorqueAboutPort, tau_A.norm());
      peak(kBufferTorque, tau_A.norm());
      if (truth_ != nullptr) peak(kTrueContactForce, truth_->trueWrenchOnActive().force_N.norm());
    } else {
      // After capture (the hold, and with a latch its release), until the stop.
      peak(kForceAfterCapture, f.norm());
      peak(kTorqueAfterCapture, tau_A.norm());
    }
    if (truth_ != nullptr && truth_->params().latch.enabled)
      peak(kTrueLatchForce, truth_->mechanics().latch().force_on_active_N.norm());
    last_p_ = p;
    last_q_ = q;
    last_v_ = v;
    last_w_ = w;
    if (!series_) return;
    auto& ser = r_.series;
    ser.t_s.push_back(t);
    ser.wrench.push_back({f.x(), f.y(), f.z(), tau_A.x(), tau_A.y(), tau_A.z()});
    const auto a = rpy(q);
    ser.relative_pose.push_back({p.x(), p.y(), p.z(), a[0], a[1], a[2]});
    ser.relative_twist.push_back({v.x(), v.y(), v.z(), w.x(), w.y(), w.z()});
    std::array<double, 6> legs{};
    for (std::size_t i = 0; i < 6; ++i) legs[i] = s.platform.leg_actual_m[i];
    ser.leg_m.push_back(legs);
    for (std::size_t i = 0; i < 6; ++i) legs[i] = s.platform.leg_target_m[i];
    ser.leg_target_m.push_back(legs);
    ser.cmd_top_in_base.push_back(commandedTop(s));
    if (truth_ != nullptr) {
      const Vec3 tf = truth_->trueWrenchOnActive().force_N;
      ser.true_force_N.push_back({tf.x(), tf.y(), tf.z()});
      const auto* gc = truth_->mechanics().geometricContact();
      ser.gap_m.push_back(gc != nullptr ? gc->state().gap_m : 0.0);
      ser.latch_force_N.push_back(truth_->mechanics().latch().force_on_active_N.norm());
    }
  }
  // A tick before the run (the tare, or the arming after it; `in_tare` which), and the fault tick
  // that ends either: the sensor's reading there is untared (raw, in S, its own bias included: the
  // tare is what measures the bias), and whatever load it carries is taken for the bias by the
  // tare, or faults before the run. The peaks of both (the plant's true contact force too, in
  // process), with their times from the tare's start, say so in the report (finish()).
  void onBeforeRunTick(const telemetry::TelemetrySample& s, bool in_tare) noexcept {
    if (tare_t0_ < 0.0) tare_t0_ = s.t_s;
    const double t = s.t_s - tare_t0_;
    const double f = Vec3(s.wrench.raw_force_N[0], s.wrench.raw_force_N[1], s.wrench.raw_force_N[2]).norm();
    if (!before_seen_ || f > before_force_) {
      before_force_ = f;
      before_force_t_ = t;
    }
    before_seen_ = true;
    before_saturated_ = before_saturated_ || s.wrench.saturated;
    if (in_tare) {
      const bool fresh = !s.wrench.stale && (!tare_counter_seen_ || s.wrench.sensor_counter != tare_counter_);
      if (fresh) {
        // The tare's untared readings, in its two halves (by time): a load that comes or goes
        // during the tare moves one half's mean from the other's far beyond their own scatter.
        // Each of the sensor's samples once, as the tare takes them: not a stale or invalid
        // reading (the zeros before the first sample would put the whole bias into a difference),
        // not a held one (a repeat's difference of 0 would shrink the noise).
        tare_counter_seen_ = true;
        tare_counter_ = s.wrench.sensor_counter;
        TareHalf& h = t < 0.5 * spec_.cfg.validation.tare_s ? tare_first_ : tare_second_;
        const Vec3 raw(s.wrench.raw_force_N[0], s.wrench.raw_force_N[1], s.wrench.raw_force_N[2]);
        h.n += 1.0;
        h.sum += raw;
        if (tare_first_.n + tare_second_.n > 1.0 && tare_diffs_abs_.size() < tare_diffs_abs_.capacity())
          tare_diffs_abs_.push_back((raw - tare_prev_).cwiseAbs());
        tare_prev_ = raw;
      }
    } else {
      // After the tare the executive's own tared reading (bias removed): a load there is seen
      // by the executive itself, on any backend, with or without plant truth.
      const double ft = Vec3(s.wrench.force_N[0], s.wrench.force_N[1], s.wrench.force_N[2]).norm();
      if (!arming_seen_ || ft > arming_force_) {
        arming_force_ = ft;
        arming_force_t_ = t;
      }
      arming_seen_ = true;
    }
    if (truth_ == nullptr) return;
    const double ft = truth_->trueWrenchOnActive().force_N.norm();
    if (ft > 0.0 && !before_contact_) {
      before_contact_ = true;
      before_contact_t_ = t;
      before_contact_in_tare_ = in_tare;
    }
    if (ft > before_true_force_) {
      before_true_force_ = ft;
      before_true_force_t_ = t;
    }
  }
  // The executive's stop after the run: the measured wrench's peaks (in every phase, and in the
  // return home alone) and, with series, the stop's own series.
  void onStopTick(const telemetry::TelemetrySample& s) noexcept {
    const Vec3 f(s.wrench.force_N[0], s.wrench.force_N[1], s.wrench.force_N[2]);
    const Vec3 tau_A(s.wrench.torque_Nm[0], s.wrench.torque_Nm[1], s.wrench.torque_Nm[2]);
    // The phase this tick's command came from (stopPhase() is already the next one on the last
    // tick of a phase).
    const exec::StopPhase phase = ex_ != nullptr ? ex_->commandPhase() : exec::StopPhase::kHome;
    peak(kStopForce, f.norm());
    peak(kStopTorque, tau_A.norm());
    if (phase == exec::StopPhase::kHome) peak(kHomeForce, f.norm());
    const auto* gc = truth_ != nullptr ? truth_->mechanics().geometricContact() : nullptr;
    if (gc != nullptr && phase == exec::StopPhase::kHome && !home_seen_) {
      // The separation's end, as the plant sees it: the mechanisms' distance when the return home begins.
      home_seen_ = true;
      gap_at_home_ = gc->state().gap_m;
    }
    if (truth_ != nullptr) peak(kTrueStopForce, truth_->trueWrenchOnActive().force_N.norm());
    if (!series_) return;
    auto& ser = r_.series;
    if (ser.stop_t_s.size() >= stop_capacity_) {  // beyond the reserve: never allocate in the tick
      ser.stop_truncated = true;
      return;
    }
    ser.stop_t_s.push_back(s.t_s - t0_);
    ser.stop_phase.push_back(static_cast<int>(phase));
    ser.stop_wrench.push_back({f.x(), f.y(), f.z(), tau_A.x(), tau_A.y(), tau_A.z()});
    std::array<double, 6> legs{};
    for (std::size_t i = 0; i < 6; ++i) legs[i] = s.platform.leg_target_m[i];
    ser.stop_leg_target_m.push_back(legs);
    ser.stop_cmd_top_in_base.push_back(commandedTop(s));
    if (truth_ != nullptr) {
      const Vec3 tf = truth_->trueWrenchOnActive().force_N;
      ser.stop_true_force_N.push_back({tf.x(), tf.y(), tf.z()});
      ser.stop_gap_m.push_back(gc != nullptr ? gc->state().gap_m : 0.0);
      const Pose P = truth_->mechanics().passiveInActive();
      ser.stop_true_P_in_A.push_back({P.position_m.x(), P.position_m.y(), P.position_m.z(), P.orientation.w(),
                                      P.orientation.x(), P.orientation.y(), P.orientation.z()});
    }
  }
  // The record's commanded top (after compensation): x y z, quaternion w x y z.
  static std::array<double, 7> commandedTop(const telemetry::TelemetrySample& s) {
    const auto& p = s.platform.comp_position_m;
    const auto& q = s.platform.comp_quat_wxyz;
    return {p[0], p[1], p[2], q[0], q[1], q[2], q[3]};
  }
  // What happened before the run, in words, for the result's failure (after the run: it
  // allocates): where a fault before the run came, what the sensor read (untared) and the
  // plant's true contact force there. Empty when there is nothing to say.
  [[nodiscard]] std::string beforeRunText() const {
    if (fault_before_run_ == TickKind::kOther && !loadedBeforeRun()) return {};
    char b[512];
    std::string out;
    if (fault_before_run_ != TickKind::kOther) {
      std::snprintf(b, sizeof b, "; this fault came %s, before the run started (the tare's first tick at t = %.3f s): the run produced no quantity",
                    fault_before_run_ == TickKind::kTare ? "during the tare" : "during the arming after the tare", tare_t0_);
      out += b;
    }
    std::snprintf(b, sizeof b, "; before the run the F/T sensor read up to %.1f N (untared, in S, its bias included)%s %.3f s into the tare",
                  before_force_, before_saturated_ ? ", saturated," : "", before_force_t_);
    out += b;
    if (tare_drift_known_) {
      std::snprintf(b, sizeof b, "; the tare's readings drifted %.2f N between its halves (limit %.2f N)%s", tare_drift_N_,
                    tare_drift_limit_N_, measured_in_tare_ ? ", a load during the tare" : "");
      out += b;
    }
    if (arming_seen_) {
      std::snprintf(b, sizeof b, "; after the tare the executive's tared reading rose to %.1f N %.3f s into the tare (limit %.2f N)%s",
                    arming_force_, arming_force_t_, arming_limit_N_,
                    !measured_after_tare_ ? ""
                    : measured_in_tare_ ? ", the tare's bias holding a load that had gone (or one that came after it)"
                                        : ", a load that came after the tare, or one steady through the tare that went (its bias holds it)");
      out += b;
    }
    if (truth_ != nullptr) {
      if (before_contact_) {
        std::snprintf(b, sizeof b, "; plant truth: the mechanisms were in contact from %.3f s into the tare (%s), peak %.1f N %.3f s into it",
                      before_contact_t_, before_contact_in_tare_ ? "during the tare" : "in the arming after it",
                      before_true_force_, before_true_force_t_);
      } else {
        std::snprintf(b, sizeof b, "; plant truth: no contact before the run");
      }
      out += b;
    }
    return out;
  }
  /// A load before the run: plant truth (in process), the sensor's saturation, or the
  /// executive's own measurement (finish(): the tared bias, the tared reading after the tare).
  [[nodiscard]] bool loadedBeforeRun() const {
    return before_contact_ || before_saturated_ || measured_in_tare_ || measured_after_tare_;
  }
  /// The load was on the sensor during the tare (so its bias includes it): plant truth's first
  /// contact came on a tare tick, or the tare's readings drifted between its halves. false: the
  /// load came only after the tare, in the arming, and the bias is clean.
  [[nodiscard]] bool taredUnderLoad() const {
    return (before_contact_ && before_contact_in_tare_) || measured_in_tare_;
  }
  void onEvent(const telemetry::TelemetryEvent& /*e*/) noexcept override {}
  void attach(exec::Executive* ex) { ex_ = ex; }

  void finish() {
    // A stay still shorter than dwell_s when the run ended: no capture, its ticks the approach's.
    if (!r_.captured) foldPending(kContactForce, kTrueContactForce);
    auto& q = r_.quantities;
    // Before the run (the tare and the arming): what the sensor read, untared, and in process the
    // plant's true contact force; a load there is named, never hidden behind the run's peaks.
    if (before_seen_) {
      q["peak_force_before_run_N"] = before_force_;
      q["peak_force_before_run_time_s"] = before_force_t_;
      if (before_saturated_) q["sensor_saturated_before_run"] = 1.0;
    }
    // The executive's own measurement, the same on every backend (no plant truth, no plant
    // parameter): the drift of the tare's readings between its two halves (a load that came or
    // went during the tare is in the bias), and the tared reading after the tare (a load that
    // came after it). The limits: the contact threshold (validation.contact_threshold_N) above 6
    // standard errors on the 3 axes, the sensor's noise taken from the tare's own successive
    // differences, robustly: sigma = 1.4826 median|d| / sqrt 2 per axis (a Gaussian noise's
    // difference has sd sigma sqrt 2, and 1.4826 median|x| is a Gaussian's sd), the largest
    // axis's. A load's step is one difference among the tare's and moves the median by at most
    // one rank. A load there through the whole tare is the bias to any measurement: the start
    // pose's refusal at load (refuseStartInContactOnTheRig) decides that case.
    const double thr = spec_.cfg.validation.contact_threshold_N;
    double sigma = 0.0;
    if (!tare_diffs_abs_.empty()) {
      const std::size_t mid = tare_diffs_abs_.size() / 2;
      for (int axis = 0; axis < 3; ++axis) {
        std::nth_element(tare_diffs_abs_.begin(), tare_diffs_abs_.begin() + static_cast<std::ptrdiff_t>(mid), tare_diffs_abs_.end(),
                         [axis](const Vec3& a, const Vec3& b) { return a[axis] < b[axis]; });
        sigma = std::max(sigma, 1.4826 * tare_diffs_abs_[mid][axis] / std::sqrt(2.0));
      }
    }
    if (tare_first_.n >= 1.0 && tare_second_.n >= 1.0) {
      tare_drift_known_ = true;
      tare_drift_N_ = (tare_second_.sum / tare_second_.n - tare_first_.sum / tare_first_.n).norm();
      tare_drift_limit_N_ = thr + std::sqrt(3.0) * 6.0 * sigma * std::sqrt(1.0 / tare_first_.n + 1.0 / tare_second_.n);
      measured_in_tare_ = tare_drift_N_ > tare_drift_limit_N_;
      q["tare_drift_N"] = tare_drift_N_;
      q["tare_drift_limit_N"] = tare_drift_limit_N_;
    }
    if (arming_seen_) {
      arming_limit_N_ = thr + std::sqrt(3.0) * 6.0 * sigma;
      measured_after_tare_ = arming_force_ > arming_limit_N_;
      q["peak_force_after_tare_limit_N"] = arming_limit_N_;
      q["peak_force_after_tare_before_run_N"] = arming_force_;
      q["peak_force_after_tare_before_run_time_s"] = arming_force_t_;
    }
    if (before_seen_ && truth_ != nullptr) {
      q["peak_true_force_before_run_N"] = before_true_force_;
      if (before_contact_) {
        q["peak_true_force_before_run_time_s"] = before_true_force_t_;
        q["first_contact_before_run_time_s"] = before_contact_t_;
      }
    }
    // The interference check's smallest clearance over the session (homing, tare, run and stop).
    if (ex_ != nullptr && ex_->config().executive.safety.interference) {
      const auto& m = ex_->safety().minClearance();
      if (m.part_a >= 0) {
        q["min_clearance_m"] = m.clearance_m;
        r_.min_clearance_parts = std::string(ex_->safety().interferencePartName(m.part_a)) + " and " +
                                 ex_->safety().interferencePartName(m.part_b);
      }
    }
    r_.run_started = t0_ >= 0.0;
    r_.loaded_before_run = loadedBeforeRun();
    if (!r_.run_started) {
      // No running tick came (a fault before the run, in the tare or the arming): no run
      // quantity exists. None is reported (a peak of 0 N or a final state at the origin would
      // be invented), only the capture's "no"; a figure on them fails as not produced.
      q["captured"] = 0.0;
      return;
    }
    // The peaks (0 when no running tick of theirs came); the plant's true force only when it was seen.
    for (int i = 0; i < kNumPeaks; ++i) {
      if ((i == kTrueContactForce || i == kTrueLatchForce) && !peak_seen_[i]) continue;
      if ((i == kForceAfterCapture || i == kTorqueAfterCapture) && !r_.captured) continue;
      if ((i == kStopForce || i == kStopTorque || i == kHomeForce || i == kTrueStopForce) && !peak_seen_[i]) continue;
      q[kPeakNames[i]] = peak_seen_[i] ? peaks_[i] : 0.0;
    }
    q["captured"] = r_.captured ? 1.0 : 0.0;
    if (r_.captured) q["capture_time_s"] = r_.capture_time_s;
    q["final_offset_m"] = last_p_.head<2>().norm();
    q["final_angle_deg"] = model::rotationVector(last_q_).norm() * 180.0 / M_PI;
    q["final_speed_mps"] = last_v_.norm();
    q["final_rate_degps"] = last_w_.norm() * 180.0 / M_PI;
    q["final_z_m"] = last_p_.z();
    if (home_seen_) q["gap_at_return_home_m"] = gap_at_home_;
  }

 private:
  // Peaks are plain members (onTick runs inside the loop: no map insertion, no allocation);
  // finish() names them in the result.
  enum Peak { kContactForce, kLateralForce, kAxialForce, kBufferForce, kContactTorque, kTorqueAboutPort,
              kBufferTorque, kTrueContactForce, kForceAfterCapture, kTorqueAfterCapture, kTrueLatchForce,
              kStopForce, kStopTorque, kHomeForce, kTrueStopForce, kContactForceWholeRun, kNumPeaks };
  static constexpr const char* kPeakNames[kNumPeaks] = {
      "peak_contact_force_N",   "peak_lateral_force_N",      "peak_axial_force_N",    "peak_buffer_force_N",
      "peak_contact_torque_Nm", "peak_torque_about_port_Nm", "peak_buffer_torque_Nm", "peak_true_contact_force_N",
      "peak_force_after_capture_N", "peak_torque_after_capture_Nm", "peak_true_latch_force_N",
      "peak_stop_force_N",      "peak_stop_torque_Nm",       "peak_home_force_N",     "peak_true_stop_force_N",
      "peak_contact_force_whole_run_N"};
  void peak(Peak i, double v) {
    peaks_[i] = peak_seen_[i] ? std::max(peaks_[i], v) : v;
    peak_seen_[i] = true;
  }
  // A tick of a stay that has not yet lasted capture.dwell_s.
  void pend(Peak i, double v) {
    pending_[i] = pending_seen_[i] ? std::max(pending_[i], v) : v;
    pending_seen_[i] = true;
  }
  // The stay decided: its held ticks go to the peaks first..last (the approach's or the
  // capture's); the others are dropped, and nothing is held any more.
  void foldPending(Peak first, Peak last) {
    for (int i = first; i <= last; ++i)
      if (pending_seen_[i]) peak(static_cast<Peak>(i), pending_[i]);
    pending_seen_.fill(false);
  }
  std::array<double, kNumPeaks> peaks_{};
  std::array<bool, kNumPeaks> peak_seen_{};
  std::array<double, kNumPeaks> pending_{};
  std::array<bool, kNumPeaks> pending_seen_{};
  CaptureDwell dwell_;

  const ScenarioSpec& spec_;
  bool series_;
  const model::Plant* truth_;
  ScenarioResult& r_;
  Vec3 com_to_port_in_A_;
  exec::Executive* ex_ = nullptr;
  bool stop_requested_ = false;
  bool home_seen_ = false;
  enum class TickKind { kOther, kTare, kArming, kRun, kStop };
  TickKind last_tick_ = TickKind::kOther;  ///< what the previous tick was (a fault tick ends it)
  /// Where a fault before the run came: kTare, kArming (kOther: none before the run).
  TickKind fault_before_run_ = TickKind::kOther;
  // Before the run (onBeforeRunTick), times from the tare's start.
  double tare_t0_ = -1.0;
  bool before_seen_ = false;
  double before_force_ = 0.0, before_force_t_ = 0.0;  ///< untared |F| in S, its largest and when
  bool before_saturated_ = false;                      ///< the sensor flagged saturation
  bool before_contact_ = false;                        ///< plant truth: a contact force before the run
  bool before_contact_in_tare_ = false;                ///< ... first seen on a tare tick
  bool arming_seen_ = false;
  double arming_force_ = 0.0, arming_force_t_ = 0.0;   ///< tared |F| after the tare, its largest and when
  // The executive's own measurement of a load before the run (finish()): the tared bias off the
  // tare's drift between its halves, the tared reading in the arming, each above its limit.
  bool measured_in_tare_ = false, measured_after_tare_ = false;
  double tare_drift_N_ = 0.0, tare_drift_limit_N_ = 0.0, arming_limit_N_ = 0.0;
  struct TareHalf {
    double n = 0.0;
    Vec3 sum = Vec3::Zero();  ///< of the untared readings, per axis (N)
  };
  TareHalf tare_first_, tare_second_;  ///< the tare's two halves by time
  Vec3 tare_prev_ = Vec3::Zero();
  std::vector<Vec3> tare_diffs_abs_;  ///< |successive differences| of the tare's samples, per axis (N)
  bool tare_counter_seen_ = false, tare_drift_known_ = false;
  std::int64_t tare_counter_ = 0;  ///< the last tare sample's sensor_counter
  double before_contact_t_ = 0.0;
  double before_true_force_ = 0.0, before_true_force_t_ = 0.0;
  double gap_at_home_ = 0.0;
  std::size_t stop_capacity_ = 0;  ///< ticks reserved in every stop series
  double t0_ = -1.0;
  Vec3 last_p_ = Vec3::Zero(), last_v_ = Vec3::Zero(), last_w_ = Vec3::Zero();
  model::Quat last_q_ = model::Quat::Identity();
};

}  // namespace

CaptureDwell::Step CaptureDwell::update(double t, bool inside) noexcept {
  if (captured_) return Step::kHeld;
  if (!inside) {
    if (!staying_) return Step::kOutside;
    staying_ = false;
    return Step::kBroken;
  }
  if (!staying_) {
    staying_ = true;
    start_ = t;
  }
  // 1 ns below dwell_s: a stay of exactly dwell_s between samples whose times carry rounding.
  if (t - start_ >= dwell_s_ - 1e-9) {
    captured_ = true;
    staying_ = false;
    return Step::kCaptured;
  }
  return Step::kStaying;
}

ScenarioSpec loadScenario(const std::string& path, const std::vector<std::string>& overrides) {
  auto doc = std::make_shared<const config::Document>(config::loadDocument(path));
  Reader root = Reader::root(doc);
  ScenarioSpec spec;
  std::string initial_at;  // initial.P_in_A's file:line:col, for the start pose's contact check
  spec.file = path;
  spec.id = std::filesystem::path(path).stem().string();
  const std::string dir = std::filesystem::path(path).parent_path().string();
  const std::string name = root.string("name");
  spec.source = root.string("source");
  const std::string rig_file = root.string("rig");
  const std::string rig_path = std::filesystem::path(rig_file).is_absolute() ? rig_file : (std::filesystem::path(dir) / rig_file).string();
  std::vector<std::string> sets = root.has("set") ? root.strings("set") : std::vector<std::string>{};
  sets.insert(sets.end(), overrides.begin(), overrides.end());
  // The scenario replaces these sections of the rig: an override of them would not act.
  for (const std::string& o : sets) {
    for (const char* section : {"spacecraft.", "scenario.", "contact."}) {
      if (o.rfind(section, 0) == 0) {
        throw config::ConfigError(path + ": set " + o + ": the scenario file gives the rig's " +
                                  std::string(section, std::strlen(section) - 1) +
                                  " section itself; change it in the scenario file");
      }
    }
    // A scenario's interference block replaces the rig's: an override of it would not act.
    if (root.has("interference") && o.rfind("executive.safety.interference", 0) == 0) {
      throw config::ConfigError(path + ": set " + o +
                                ": the scenario file gives the interference check itself (its interference: block); "
                                "change it in the scenario file");
    }
  }
  spec.cfg = config::loadRigConfig(rig_path, sets);
  config::RigConfig& cfg = spec.cfg;
  cfg.scenario.name = name;
  cfg.scenario.approach_ramp_s = 0.0;  // the rig file's experiment ramp is not the scenario's (its contact is geometric)
  {
    Reader sc = root.child("spacecraft");
    cfg.active = config::readBody(sc.child("active"));
    cfg.passive = config::readBody(sc.child("passive"));
    sc.finish();
  }
  {
    Reader in = root.child("initial");
    cfg.scenario.initial_P_in_A = in.pose("P_in_A");
    initial_at = in.locate("P_in_A");
    Reader tw = in.child("twist_in_A");
    cfg.scenario.initial_twist_in_A.linear_mps = tw.vec3("linear_mps");
    cfg.scenario.initial_twist_in_A.angular_radps = tw.vec3("angular_radps");
    tw.finish();
    in.finish();
  }
  cfg.scenario.duration_s = root.number("duration_s", Range{0.0, 600.0, true, false});
  if (root.has("platform_home_P_in_A")) {
    spec.home_given = true;
    spec.home_P_in_A = root.pose("platform_home_P_in_A");
  }
  std::string mount_at;  // contact.mount.mass_kg, for the mount's stability check once the latch is read
  {
    Reader c = root.child("contact");
    if (c.choice("model", {"geometric"}) == "geometric") {
      cfg.plant.contact_model = model::ContactModel::kGeometric;
      cfg.plant.geometric = config::readGeometricContact(c, dir, cfg.plant.substep_s);
      if (cfg.plant.geometric.mount.enabled) mount_at = c.child("mount").locate("mass_kg");
    }
    c.finish();
    // Prescribed shape motions count from the start of the run, which follows the tare.
    for (auto* m : {&cfg.plant.geometric.active, &cfg.plant.geometric.passive}) {
      for (auto& s : m->shapes) s.motion.start_s += cfg.validation.tare_s;
    }
  }
  // The mechanisms must start apart: a start pose in contact would load the sensor during the
  // tare (and fault there, with no run to report). The same contact geometry as the plant's, at
  // the initial relative pose, before any prescribed motion.
  spec.initial_at = initial_at;
  if (cfg.plant.contact_model == model::ContactModel::kGeometric) {
    if (const std::string c = contactAt(cfg.plant.geometric, cfg.scenario.initial_P_in_A); !c.empty())
      throw config::ConfigError(initial_at + ": the mechanisms are already in contact at the start pose: " + c +
                                "; start them apart (the tare needs an unloaded sensor)");
  }
  // Optional: the scenario's own interference check (the keys of executive.safety.interference,
  // replacing the rig's), read once the contact is: `mechanisms: true` mounts this scenario's
  // mechanisms, which the rig file cannot name (docs/scenarios.md).
  if (root.has("interference")) {
    config::readInterference(root.child("interference"), dir,
                             cfg.plant.contact_model == model::ContactModel::kGeometric ? &cfg.plant.geometric : nullptr,
                             config::platformCollision(cfg), cfg.executive.safety);
  }
  if (root.has("capture")) {
    Reader c = root.child("capture");
    spec.capture.enabled = true;
    spec.capture.point_in_A = c.vec3("point_in_A");
    spec.capture.point_in_P = c.vec3("point_in_P");
    spec.capture.radius_m = c.number("radius_m", Range::positive());
    spec.capture.end_after_s = c.numberOr("end_after_s", 0.05, Range::closed(0.0, 600.0));
    // The dwell (optional, 0: the first sample within the radius): the capture counts once the
    // points have stayed within radius_m for dwell_s, at the stay's start.
    spec.capture.dwell_s = c.numberOr("dwell_s", 0.0, Range::nonNegative());
    if (spec.capture.dwell_s > 0.0) {
      if (spec.capture.dwell_s >= cfg.scenario.duration_s)
        c.fail("dwell_s", "a stay of " + fmt(spec.capture.dwell_s) + " s cannot be completed within the run's duration_s " +
                              fmt(cfg.scenario.duration_s) + " s: expected dwell_s below duration_s");
      if (spec.capture.end_after_s < spec.capture.dwell_s)
        c.fail("dwell_s", "capture.end_after_s " + fmt(spec.capture.end_after_s) + " s" +
                              (c.has("end_after_s") ? "" : " (the default)") + " is below dwell_s " +
                              fmt(spec.capture.dwell_s) +
                              " s: the run ends end_after_s after the capture's start, and the capture is known only "
                              "once the stay has lasted dwell_s; expected end_after_s >= dwell_s");
      if (c.has("release_after_s") || c.has("latch"))
        c.fail("dwell_s", "a dwell cannot be combined with a latch (capture.latch, release_after_s): the plant's latch "
                          "closes at the first sample within radius_m and then holds the points there, so every touch "
                          "would become a stay of any length; use dwell_s 0 with a latch");
    }
    // The latch (optional): it closes at capture in the plant (the in-process plant and the
    // virtual rig), holds for release_after_s and opens before the executive's stop.
    if (c.has("release_after_s") || c.has("latch")) {
      if (!c.has("release_after_s")) c.fail("latch", "a latch needs capture.release_after_s (its hold time)");
      if (!c.has("latch")) c.fail("release_after_s", "a release needs the capture.latch section (stiffness_N_per_m)");
      contact::LatchParams& l = cfg.plant.latch;
      l.enabled = true;
      l.point_in_A = spec.capture.point_in_A;
      l.point_in_P = spec.capture.point_in_P;
      l.radius_m = spec.capture.radius_m;
      l.release_after_s = c.number("release_after_s", Range::positive());
      if (l.release_after_s >= spec.capture.end_after_s) {
        c.fail("release_after_s", "the latch must open before the run ends: release_after_s " + fmt(l.release_after_s) +
                                      " s is not below capture.end_after_s " + fmt(spec.capture.end_after_s) +
                                      " s (the executive's stop would drag the latched mechanisms home)");
      }
      Reader lr = c.child("latch");
      l.stiffness_N_per_m = lr.number("stiffness_N_per_m", Range::positive());
      l.damping_Ns_per_m = lr.numberOr("damping_Ns_per_m", 0.0, Range::nonNegative());
      l.ramp_s = lr.numberOr("ramp_s", 0.0, Range::closed(0.0, 0.5 * l.release_after_s));
      lr.finish();
      spec.capture.release_after_s = l.release_after_s;
    }
    c.finish();
  }
  // The compliant mount's explicit coupling to the contact and the latch (PlatformMechanics
  // refuses it too).
  if (const contact::MountStability ms = model::mountStabilityAtRange(cfg.plant); !mount_at.empty() && !ms.stable())
    throw config::ConfigError(mount_at + ": " + model::mountStabilityMessage(cfg.plant, ms));
  if (root.has("figures")) {
    for (auto& f : root.sequenceOfMaps("figures")) {
      spec.figures.push_back(readFigure(f));
      // A comparison's partner is another scenario of the batch, by id (its file name without
      // extension): it must name a scenario file beside this one.
      if (const Figure& g = spec.figures.back(); g.kind == Figure::Kind::kGreaterThan) {
        if (g.other == spec.id) f.fail("greater_than", "compares the scenario with itself");
        const std::filesystem::path beside = std::filesystem::path(dir) / (g.other + ".yaml");
        if (!std::filesystem::exists(beside) && !std::filesystem::exists(std::filesystem::path(dir) / (g.other + ".yml")))
          f.fail("greater_than", "'" + g.other + "' names no scenario file beside this one (" + beside.string() +
                                     " does not exist; the partner is a scenario file's name without .yaml: copy it beside this file, or drop the figure)");
      }
      if ((spec.figures.back().quantity == "captured" || spec.figures.back().quantity == "capture_time_s") &&
          !spec.capture.enabled) {
        f.fail("quantity", "a capture figure needs the scenario's capture: section");
      }
    }
  }
  root.finish();
  return spec;
}

model::StewartGeometry resolveScenario(ScenarioSpec& spec) {
  model::StewartGeometry g = config::loadPlatform(spec.cfg);
  if (spec.home_given) {
    spec.cfg.platform.mated_at_home = false;
    spec.cfg.plant.A_in_base = g.home_top_in_base * spec.cfg.plant.P_in_top * spec.home_P_in_A.inverse();
  } else {
    config::resolveMounting(spec.cfg, g);
  }
  return g;
}

void refuseStartInContactOnTheRig(const ScenarioSpec& spec, const model::StewartKinematics& kinematics) {
  const config::RigConfig& cfg = spec.cfg;
  if (cfg.plant.contact_model != model::ContactModel::kGeometric) return;
  // P in A where the rig puts the top at the start and holds it through the tare.
  const Pose top = config::scenarioStartPose(cfg, kinematics);
  const Pose P_in_A = cfg.plant.A_in_base.inverse() * top * cfg.plant.P_in_top;
  const std::string c = contactAt(cfg.plant.geometric, P_in_A);
  if (c.empty()) return;
  const Pose& p0 = cfg.scenario.initial_P_in_A;
  const double ahead_m = (P_in_A.position_m - p0.position_m).norm();
  const double turned_deg = model::rotationVector(p0.orientation.conjugate() * P_in_A.orientation).norm() * 180.0 / M_PI;
  char b[256];
  std::snprintf(b, sizeof b, "%.3g mm and %.3f deg from initial.P_in_A", 1e3 * ahead_m, turned_deg);
  const std::string at = spec.initial_at.empty() ? spec.file + ": initial.P_in_A" : spec.initial_at;
  // What puts the first command where it is, from the compensation's mode and predictor order.
  std::string why;
  const core::DockingModel dm(config::dockingModelParams(cfg), kinematics);
  const double horizon_s = dm.compensator().predictionHorizon();
  const model::CompensationMode mode = cfg.compensation.mode;
  if ((mode == model::CompensationMode::kPredict || mode == model::CompensationMode::kLeadPredict) && horizon_s > 0.0) {
    char h[200];
    std::snprintf(h, sizeof h, "the initial state predicted over the %.3g ms horizon: its twist and acceleration (predictor_order %d%s)",
                  1e3 * horizon_s, cfg.compensation.predictor_order,
                  cfg.compensation.predictor_order == 3 ? ", whose jerk term starts at 0" : "");
    why = h;
  } else {
    why = "no prediction: the initial pose itself through the mountings";
  }
  throw config::ConfigError(
      at + ": the platform's start pose puts the mechanisms in contact: " + c +
      ". The rig starts the top at the compensator's first command for the initial state (compensation.mode " +
      model::toString(cfg.compensation.mode) + ": P " + b + ", " + why +
      ") and holds it there through the tare (validation.tare_s " + fmt(cfg.validation.tare_s) +
      " s), so the sensor would be tared under that load (or saturate before the run); start the mechanisms further apart "
      "(by more than the penetration) or closing more slowly");
}

ScenarioResult runScenario(const ScenarioSpec& spec, const model::StewartKinematics& kinematics, bool record_series) {
  refuseStartInContactOnTheRig(spec, kinematics);
  sim::PlantRig rig(plantRigParams(spec.cfg), kinematics, config::scenarioStartPose(spec.cfg, kinematics));
  rig.configure();
  ScenarioResult r = runScenario(spec, kinematics, rig, record_series, &rig.plant());
  r.backend = "inprocess";
  return r;
}

ScenarioResult runScenario(const ScenarioSpec& spec, const model::StewartKinematics& kinematics, rig::RigInterface& rig,
                           bool record_series, const model::Plant* truth) {
  ScenarioResult r;
  r.id = spec.id;
  r.name = spec.cfg.scenario.name;
  r.source = spec.source;
  r.backend = "rig";
  if (!rig.pacesLoop()) {
    r.failure = "a scenario run needs a rig that paces the loop (in process, or can.clock: lockstep)";
    r.rig_fault = true;
    return r;
  }
  const config::RigConfig c = config::unattendedSession(spec.cfg, runningTime(spec));
  ScenarioSink sink(spec, record_series, truth, r);
  exec::ExecutiveOptions eo;
  eo.skip_homing_at_start = true;
  eo.energy_stop = false;
  // A separating stop centres the capture point of A on P's axis through the capture point of P.
  if (spec.capture.enabled) {
    eo.separation_centre = true;
    eo.centre_point_in_A = spec.capture.point_in_A;
    eo.centre_point_in_P = spec.capture.point_in_P;
  }
  exec::Executive ex(c, kinematics, rig, &sink, eo);
  sink.attach(&ex);
  exec::SystemClock clock;
  exec::RunnerOptions ro;
  ro.exit_on_fault = true;
  ro.fault_hold_s = 0.0;
  ro.max_time_s = c.validation.tare_s + c.scenario.duration_s + 60.0;
  exec::LoopRunner runner(ex, rig, clock, ro);
  const exec::RunEnd end = runner.run();
  sink.finish();
  r.final_state = exec::toString(ex.state());
  if (truth != nullptr) r.fk_failures = truth->fkFailures();
  if (end != exec::RunEnd::kDone || ex.state() == exec::State::kFault) {
    r.rig_fault = true;
    r.failure = ex.state() == exec::State::kFault ? std::string(ex.fault().text)
                                                  : std::string("the session did not end in done (") + exec::toString(end) +
                                                        ", state " + exec::toString(ex.state()) + ")";
    if (end == exec::RunEnd::kClockLost && ex.fault().text[0] == '\0') r.failure = rig.why();
    r.failure += sink.beforeRunText();
  } else if (sink.loadedBeforeRun()) {
    // No fault, but a load before the run: in the tare, it is in the bias and offsets every
    // measured figure; after it (the arming), the bias is clean but the run began loaded, not
    // from the scenario's initial state.
    r.rig_fault = true;
    r.failure = sink.taredUnderLoad()
                    ? "the tare was taken under load: the sensor was loaded before the run (a contact, or whatever loads it), "
                      "so its bias includes that load and every measured figure of the run is offset by it" +
                          sink.beforeRunText()
                    : "the sensor's tared reading moved after the tare, in the arming before the run: a load came after the "
                      "tare (its bias clean, the run begun under that load, not from the scenario's initial state), or one "
                      "steady through the tare went (its bias holds it)" +
                          sink.beforeRunText();
  }
  for (const Figure& f : spec.figures) {
    FigureOutcome o;
    o.figure = f;
    r.figures.push_back(o);
  }
  return r;
}

namespace {

// Why a run has no value of `quantity`: the run did not produce it (it failed what the quantity
// needs, or its backend does not measure it). A figure without a value is a FAIL with this reason.
std::string missingReason(const ScenarioResult& r, const std::string& quantity) {
  const bool after_capture = quantity == "capture_time_s" || quantity == "peak_force_after_capture_N" ||
                             quantity == "peak_torque_after_capture_Nm";
  if (!r.run_started) return "the run never started (a fault before it)";
  if (after_capture && !r.captured) return "not captured";
  if (quantity.rfind("peak_true_", 0) == 0) return "no plant truth on the " + r.backend + " backend";
  if (r.rig_fault) return "the run ended on a fault before producing it";
  return "the run did not produce it";
}

}  // namespace

void judgeFigures(std::vector<ScenarioResult>& results) {
  for (ScenarioResult& r : results) {
    bool all = !r.rig_fault;
    for (FigureOutcome& o : r.figures) {
      const Figure& f = o.figure;
      const auto it = r.quantities.find(f.quantity);
      o.available = it != r.quantities.end();
      o.measured = o.available ? it->second : 0.0;
      o.judged = true;
      o.reason = o.available ? std::string() : missingReason(r, f.quantity);
      // Where the limit comes from: the seed's figure, or dockhil's own criterion.
      const std::string label = f.dockhil_criterion ? "dockhil's criterion " : "published ";
      std::string published;
      switch (f.kind) {
        case Figure::Kind::kMax:
          o.passed = o.available && o.measured <= f.value;
          published = label + "<= " + fmt(f.value);
          break;
        case Figure::Kind::kMin:
          o.passed = o.available && o.measured >= f.value;
          published = label + ">= " + fmt(f.value);
          break;
        case Figure::Kind::kNear:
          o.passed = o.available && std::abs(o.measured / f.value - 1.0) <= f.tolerance;
          published = f.dockhil_tolerance && !f.dockhil_criterion
                          ? label + fmt(f.value) + ", tolerance +- " + fmt(100.0 * f.tolerance) + " % (dockhil's)"
                          : label + fmt(f.value) + " +- " + fmt(100.0 * f.tolerance) + " %";
          break;
        case Figure::Kind::kTrue:
          o.passed = o.available && o.measured == 1.0;
          published = label + "yes";
          break;
        case Figure::Kind::kGreaterThan: {
          const auto other = std::find_if(results.begin(), results.end(), [&](const ScenarioResult& x) { return x.id == f.other; });
          if (other == results.end() && !o.available) {
            // This run did not produce the value (e.g. no capture): a FAIL whatever the partner.
            published = label + "> " + f.other + " (not run in this batch)";
            o.passed = false;
            break;
          }
          if (other == results.end()) {
            o.judged = false;  // the partner did not run: NOT CHECKED (the figure's own value stays shown)
            published = label + "> " + f.other + " (not run in this batch)";
            break;
          }
          const auto q = other->quantities.find(f.quantity);
          if (q == other->quantities.end()) {
            published = label + "> " + f.other + " (no value there: " + missingReason(*other, f.quantity) + ")";
            if (o.reason.empty()) o.reason = "no value in " + f.other;
            o.passed = false;
            break;
          }
          o.passed = o.available && o.measured > q->second;
          published = label + "> " + fmt(q->second) + " (" + f.other + ")";
          break;
        }
      }
      const std::string value = !o.available ? "n/a (" + o.reason + ")"
                                : f.kind == Figure::Kind::kTrue ? std::string(o.measured == 1.0 ? "yes" : "no")
                                                                : fmt(o.measured);
      o.text = f.quantity + ": " + published + ", dockhil " + value + "  [" + f.source + "]  " +
               (!o.judged ? "NOT CHECKED" : o.passed ? "PASS" : "FAIL");
      all = all && (o.passed || !o.judged);
    }
    r.passed = all;
  }
}

nlohmann::json toJsonValue(const ScenarioResult& r, bool with_series) {
  nlohmann::json figures = nlohmann::json::array();
  for (const auto& o : r.figures) {
    figures.push_back({{"quantity", o.figure.quantity},
                       {"source", o.figure.source},
                       {"measured", o.available ? nlohmann::json(o.measured) : nlohmann::json()},
                       {"passed", o.passed},
                       {"judged", o.judged},
                       {"limit_source", o.figure.dockhil_criterion ? "dockhil" : "published"},
                       {"tolerance_source", o.figure.kind != Figure::Kind::kNear ? nlohmann::json()
                                            : o.figure.dockhil_tolerance || o.figure.dockhil_criterion ? nlohmann::json("dockhil")
                                                                                                       : nlohmann::json("published")},
                       {"reason", o.reason},
                       {"line", o.text}});
  }
  nlohmann::json j = {{"scenario", r.id},       {"name", r.name},
                      {"source", r.source},     {"backend", r.backend},
                      {"captured", r.captured}, {"capture_time_s", r.captured ? nlohmann::json(r.capture_time_s) : nlohmann::json()},
                      {"quantities", r.quantities}, {"figures", figures},
                      {"passed", r.passed},     {"rig_fault", r.rig_fault},
                      {"failure", r.failure},   {"final_state", r.final_state},
                      {"run_started", r.run_started}, {"loaded_before_run", r.loaded_before_run},
                      {"fk_failures", r.fk_failures}};
  if (!r.min_clearance_parts.empty()) j["min_clearance_parts"] = r.min_clearance_parts;
  if (with_series && !r.series.t_s.empty()) {
    const auto& s = r.series;
    j["series"] = {{"t_s", s.t_s},
                   {"wrench_in_A", s.wrench},
                   {"true_force_N", s.true_force_N},
                   {"relative_pose", s.relative_pose},
                   {"relative_twist", s.relative_twist},
                   {"leg_m", s.leg_m},
                   {"leg_target_m", s.leg_target_m},
                   {"cmd_top_in_base", s.cmd_top_in_base},
                   {"gap_m", s.gap_m},
                   {"latch_force_N", s.latch_force_N},
                   {"stop", {{"t_s", s.stop_t_s},
                             {"phase", s.stop_phase},
                             {"wrench_in_A", s.stop_wrench},
                             {"leg_target_m", s.stop_leg_target_m},
                             {"cmd_top_in_base", s.stop_cmd_top_in_base},
                             {"true_force_N", s.stop_true_force_N},
                             {"gap_m", s.stop_gap_m},
                             {"true_P_in_A", s.stop_true_P_in_A},
                             {"truncated", s.stop_truncated}}}};
  }
  return j;
}

}  // namespace dockhil::validation
