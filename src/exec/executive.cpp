#include "dockhil/exec/executive.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <initializer_list>
#include <limits>


namespace dockhil::exec {

const char* toString(State s) {
  switch (s) {
    case State::kConnect: return "connect";
    case State::kHome: return "home";
    case State::kTare: return "tare";
    case State::kReady: return "ready";
    case State::kArmed: return "armed";
    case State::kRunning: return "running";
    case State::kStopping: return "stopping";
    case State::kDone: return "done";
    case State::kFault: return "fault";
  }
  return "unknown";
}

const char* toString(StopPhase p) {
  switch (p) {
    case StopPhase::kHome: return "home";
    case StopPhase::kBrake: return "brake";
    case StopPhase::kSeparate: return "separate";
    case StopPhase::kCentre: return "centre";
  }
  return "unknown";
}

namespace {

template <std::size_t N>
void put3(std::array<double, N>& dst, const model::Vec3& v) {
  for (int i = 0; i < 3; ++i) dst[static_cast<std::size_t>(i)] = v[i];
}
void putQuat(std::array<double, 4>& dst, const model::Quat& q) { dst = {q.w(), q.x(), q.y(), q.z()}; }
void putBody(telemetry::BodySample& b, const model::BodyState& s) {
  put3(b.position_m, s.position_m);
  put3(b.velocity_mps, s.velocity_mps);
  putQuat(b.attitude_wxyz, s.attitude);
  put3(b.body_rate_radps, s.rate_radps);
}
void putPose(std::array<double, 3>& p, std::array<double, 4>& q, const model::Pose& pose) {
  put3(p, pose.position_m);
  putQuat(q, pose.orientation);
}

FaultCause causeOf(rig::RigFaultKind k) {
  switch (k) {
    case rig::RigFaultKind::kDrive: return FaultCause::kDrive;
    case rig::RigFaultKind::kBus: return FaultCause::kBus;
    case rig::RigFaultKind::kSensorStale: return FaultCause::kSensorStale;
    case rig::RigFaultKind::kSensorSaturated: return FaultCause::kSensorSaturated;
    case rig::RigFaultKind::kClock: return FaultCause::kBus;
    case rig::RigFaultKind::kSensorDisorder: return FaultCause::kSensorDisorder;
    case rig::RigFaultKind::kSensorDevice: return FaultCause::kSensorDevice;
    case rig::RigFaultKind::kNone: break;
  }
  return FaultCause::kNone;
}

}  // namespace

Executive::Executive(const config::RigConfig& cfg, const model::StewartKinematics& kinematics, rig::RigInterface& rig,
                     TelemetrySink* sink, const ExecutiveOptions& options)
    : cfg_(cfg),
      kin_(kinematics),
      rig_(rig),
      sink_(sink),
      options_(options),
      model_(config::dockingModelParams(cfg), kinematics),
      safety_(cfg.executive.safety, kinematics.geometry(), cfg.period_s,
              cfg.plant.contact_model == model::ContactModel::kGeometric
                  ? MountedMechanisms{&cfg.plant.geometric.active, cfg.plant.A_in_base, &cfg.plant.geometric.passive,
                                      cfg.plant.P_in_top}
                  : MountedMechanisms{}),
      period_s_(cfg.period_s),
      run_s_(cfg.executive.run_s > 0.0 ? cfg.executive.run_s : cfg.scenario.duration_s) {
  model::BodyState active, passive;
  config::initialStates(cfg, active, passive);
  start_pose_ = model_.reset(0.0, active, passive);
  start_legs_ = model_.last().leg_targets_m;
  start_limit_ = model_.last().limit;
  home_pose_ = kinematics.geometry().home_top_in_base;
  run_in_s_ = model_.compensator().predictionHorizon() + safety_.differenceSpan();  // 3 periods at 1 kHz
  last_top_cmd_ = start_pose_;
  prev_top_cmd_ = start_pose_;
  prev2_top_cmd_ = start_pose_;
  top_uncompensated_ = start_pose_;
  safety_.setEnergyStop(options.energy_stop);
  summary_.visited[static_cast<int>(State::kConnect)] = true;
  record_.loop.period_s = period_s_;
  telemetry::copyText(record_.state.name, toString(state_));
}

bool Executive::finished() const { return state_ == State::kDone && cfg_.executive.exit_when_done; }

void Executive::command(Command c) { commands_.fetch_or(1u << static_cast<unsigned>(c), std::memory_order_acq_rel); }

void Executive::commandRejected(CommandReject reason) {
  last_reject_.store(static_cast<int>(reason), std::memory_order_relaxed);
  rejected_.fetch_add(1, std::memory_order_acq_rel);
}

void Executive::requestStop(bool quick) {
  int expected = stop_request_.load(std::memory_order_relaxed);
  const int want = quick ? 2 : 1;
  while (expected < want && !stop_request_.compare_exchange_weak(expected, want, std::memory_order_acq_rel)) {
  }
}

void Executive::shutdownDrives() { rig_.shutdown(); }

void Executive::linkLost(const char* why) {
  if (state_ == State::kFault) return;
  safety_.raise(FaultCause::kBus, t_, -1, 0.0, 0.0, "bus: %s", why);
  latch();
  summary_.final_state = state_;
  summary_.fault = safety_.fault();
}

void Executive::event(telemetry::Severity severity, const char* code, std::initializer_list<double> values,
                      const char* fmt, ...) {
  telemetry::TelemetryEvent e;
  e.utime_us = stamp_.utime_us;
  e.tick = tick_;
  e.t_s = t_;
  e.severity = severity;
  telemetry::copyText(e.code, code);
  telemetry::copyText(e.state, toString(state_));
  std::va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(e.text.data(), e.text.size(), fmt, ap);
  va_end(ap);
  std::size_t n = 0;
  for (double v : values) {
    if (n == e.values.size()) break;
    e.values[n++] = v;
  }
  e.n_values = static_cast<std::uint32_t>(n);
  if (sink_ != nullptr) sink_->onEvent(e);
}

void Executive::enter(State s) {
  if (s == state_) return;
  event(s == State::kFault ? telemetry::Severity::kFault : telemetry::Severity::kInfo, "state",
        {static_cast<double>(state_), static_cast<double>(s)}, "%s -> %s (t = %.3f s)", toString(state_), toString(s),
        t_);
  state_ = s;
  state_since_s_ = t_;
  summary_.visited[static_cast<int>(s)] = true;
}

void Executive::latch() {
  const Fault& f = safety_.fault();
  rig_.quickStop();
  summary_.legs_at_fault_m = legs_now_;
  event(telemetry::Severity::kFault, toString(f.cause), {f.value, f.limit, static_cast<double>(f.index)}, "%s", f.text);
  move_.active = false;
  enter(State::kFault);
}

void Executive::raiseRigFault(const rig::RigFault& f) {
  safety_.raise(causeOf(f.kind), t_, f.index, f.value, f.limit, "%s", f.text);
}

// ---------------------------------------------------------------------------------------------
void Executive::startStop(bool before_this_tick) {
  const bool moving = state_ == State::kRunning || state_ == State::kHome;
  const model::Vec3 v0 = (last_top_cmd_.position_m - prev_top_cmd_.position_m) / period_s_;
  // A docking run's stop separates the mechanisms first (the probe may sit in the drogue): brake
  // the command to rest, back out along the docking axis, then home. Trajectory runs and stops
  // outside a run go home at once, as without the separation.
  const bool separate =
      cfg_.executive.motion.separation_m > 0.0 && state_ == State::kRunning && options_.trajectory == nullptr;
  if (separate) {
    // The command's rate, and its acceleration and angular acceleration (backward differences
    // of the last three commands): the brake continues both, no step in the legs' acceleration.
    const model::Vec3 w0 = model::rotationVector(last_top_cmd_.orientation * prev_top_cmd_.orientation.conjugate()) / period_s_;
    const model::Vec3 v_prev = (prev_top_cmd_.position_m - prev2_top_cmd_.position_m) / period_s_;
    const model::Vec3 w_prev =
        model::rotationVector(prev_top_cmd_.orientation * prev2_top_cmd_.orientation.conjugate()) / period_s_;
    startBrake(last_top_cmd_, v0, w0, (v0 - v_prev) / period_s_, (w0 - w_prev) / period_s_);
    stop_phase_ = StopPhase::kBrake;
  } else {
    startMove(last_top_cmd_, home_pose_, moving ? v0 : model::Vec3::Zero());
    stop_phase_ = StopPhase::kHome;
  }
  // The running targets carried the lost-motion offset (last_top_cmd_ is the pose without it):
  // the stop continues it (a transition under way keeps its rate) and fades it out instead of
  // dropping it in one tick (a leg step of d) or fading it from a standstill (a velocity step).
  const model::LostMotionInverse& lm = model_.lostMotion();
  if (state_ == State::kRunning && options_.trajectory == nullptr && lm.enabled()) {
    move_.fade = lm.fade();
    move_.fade_s = move_.fade.duration();
  }
  // Stopped before this tick's command: the move starts at the last command (one period ago),
  // so this tick already advances along it instead of repeating that pose.
  if (before_this_tick) move_.t0 -= period_s_;
  enter(State::kStopping);
}

void Executive::startBrake(const model::Pose& from, const model::Vec3& v0, const model::Vec3& w0, const model::Vec3& a0,
                           const model::Vec3& alpha0) {
  const auto& lim = cfg_.executive.safety;
  // The fastest point of the top plate (an anchor at radius r) moves at most |v0| + |w0| r and
  // accelerates at most |a0| + |alpha0| r; a leg's length changes no faster than its anchor, and
  // accelerates no faster than it plus v^2 / L (small at these speeds: half the limits are used).
  double r = 0.0;
  for (const auto& leg : kin_.geometry().legs) r = std::max(r, leg.top_anchor_m.norm());
  const double v = v0.norm() + w0.norm() * r;
  const double a = a0.norm() + alpha0.norm() * r;
  // Velocity v0 h00(tau) + a0 T h10(tau) (cubic Hermite, to rest with zero acceleration):
  // acceleration [-6 v0 tau (1 - tau) + a0 (1 - tau)(1 - 3 tau)] / T, at most (1 - tau)(a + k tau)
  // with k = 6 v / T, whose peak (k + a)^2 / 4k (k > a; else a at tau = 0) stays within
  // m = max(half the limit, a) for k <= 2m - a + 2 sqrt(m (m - a)); jerk
  // [v0 (12 tau - 6) + a0 T (6 tau - 4)] / T^2, at most (6 v + 4 a T) / T^2 (at tau = 0), within
  // half the limit for T >= (4 a + sqrt(16 a^2 + 12 J v)) / J. Without an acceleration (a = 0):
  // 1.5 v / T and 6 v / T^2, the brake from rest acceleration.
  const double m = std::max(0.5 * lim.leg_accel_mps2, a);
  const double k_max = 2.0 * m - a + 2.0 * std::sqrt(m * (m - a));
  const double J = lim.leg_jerk_mps3;
  const double T = std::max({2.0 * period_s_, k_max > 0.0 ? 6.0 * v / k_max : 0.0,
                             (4.0 * a + std::sqrt(16.0 * a * a + 12.0 * J * v)) / J});
  // At rest at from + T (v0 / 2 + a0 T / 12) (the attitude turned by T (w0 / 2 + alpha0 T / 12)).
  model::Pose to;
  to.position_m = from.position_m + T * (0.5 * v0 + (T / 12.0) * a0);
  to.orientation = (model::quatFromRotationVector(T * (0.5 * w0 + (T / 12.0) * alpha0)) * from.orientation).normalized();
  startMove(from, to, v0);
  move_.w0 = w0;
  move_.a0 = a0;
  move_.alpha0 = alpha0;
  move_.duration = T;
}

void Executive::startTranslation(const model::Pose& from, const model::Vec3& delta_in_base) {
  const auto& m = cfg_.executive.motion;
  const auto& lim = cfg_.executive.safety;
  const double d = delta_in_base.norm();
  const double v = m.separation_speed_mps > 0.0 ? m.separation_speed_mps : m.max_speed_mps;
  // The quintic's peaks: speed 1.875 d / T, acceleration 5.77 d / T^2, jerk 60 d / T^3. A pure
  // translation moves every leg no faster than the top (half the legs' limits for the rest).
  const double T = std::max({m.min_duration_s, 1.875 * d / v, std::sqrt(5.7735 * d / (0.5 * lim.leg_accel_mps2)),
                             std::cbrt(60.0 * d / (0.5 * lim.leg_jerk_mps3))});
  model::Pose to = from;
  to.position_m += delta_in_base;
  startMove(from, to);
  move_.duration = T;
}

void Executive::startSeparation(const model::Pose& from) {
  // The passive port's +z in the base frame: P in base is top * P_in_top.
  const model::Vec3 axis = from.orientation * (model_.params().P_in_top.orientation * model::Vec3::UnitZ());
  startTranslation(from, cfg_.executive.motion.separation_m * axis);
}

void Executive::startCentre(const model::Pose& from) {
  // P in A for this top pose (the mountings the dynamics use), the point of A seen from P, and its
  // offset across P's axis from the point of P: moving P by that offset in its own x-y plane puts
  // the point of A on the axis through the point of P.
  const auto& mp = model_.params();
  const model::Pose P_in_A = mp.A_in_base.inverse() * from * mp.P_in_top;
  const model::Vec3 q_in_P = P_in_A.inverse() * options_.centre_point_in_A;
  model::Vec3 e = q_in_P - options_.centre_point_in_P;
  e.z() = 0.0;
  const model::Vec3 delta_in_base = (from * mp.P_in_top).orientation * e;
  startTranslation(from, delta_in_base);
}

void Executive::startMove(const model::Pose& from, const model::Pose& to, const model::Vec3& v0) {
  const auto& m = cfg_.executive.motion;
  const double dist = (to.position_m - from.position_m).norm();
  const double angle = from.orientation.angularDistance(to.orientation);
  // The quintic's peak speed is 1.875 x the mean speed.
  move_.duration = std::max({m.min_duration_s, 1.875 * dist / m.max_speed_mps, 1.875 * angle / m.max_rate_radps});
  move_.from = from;
  move_.to = to;
  move_.v0 = v0;
  move_.w0.setZero();
  move_.a0.setZero();
  move_.alpha0.setZero();
  move_.t0 = t_;
  move_.fade = model::LostMotionFade{};
  move_.fade_s = 0.0;
  move_.active = true;
}

model::Pose Executive::movePose() const {
  const double tau = std::clamp((t_ - move_.t0) / move_.duration, 0.0, 1.0);
  const double tau2 = tau * tau, tau3 = tau2 * tau;
  const double s = tau3 * (10.0 + tau * (-15.0 + 6.0 * tau));
  // Quintic with p(0) = from, p'(0) = v0, p''(0) = a0 and p(1) = to, p'(1) = p''(1) = 0.
  const double b = tau - 6.0 * tau3 + 8.0 * tau3 * tau - 3.0 * tau3 * tau2;
  const double one_minus = 1.0 - tau;
  const double c = 0.5 * tau2 * one_minus * one_minus * one_minus;  // c(0) = c'(0) = 0, c''(0) = 1, c = c' = c'' = 0 at 1
  const double T = move_.duration;
  model::Pose p;
  p.position_m = move_.from.position_m + s * (move_.to.position_m - move_.from.position_m) + (b * T) * move_.v0 +
                 (c * T * T) * move_.a0;
  if (move_.w0.isZero(0.0) && move_.alpha0.isZero(0.0)) {
    p.orientation = move_.from.orientation.slerp(s, move_.to.orientation);
  } else {
    // The same boundary conditions on the rotation vector (base frame) from `from`.
    const model::Vec3 theta = model::rotationVector(move_.to.orientation * move_.from.orientation.conjugate());
    p.orientation =
        (model::quatFromRotationVector(s * theta + (b * T) * move_.w0 + (c * T * T) * move_.alpha0) * move_.from.orientation)
            .normalized();
  }
  return p;
}

bool Executive::moveDone() const {
  return t_ - move_.t0 >= std::max(move_.duration + cfg_.executive.motion.settle_s, move_.fade_s);
}

model::Pose Executive::actualTopPose(const model::LegVector& legs_m) {
  const model::FkResult fk = kin_.forward(legs_m, home_pose_);
  if (!fk.converged) {
    safety_.raise(FaultCause::kWorkspace, t_, -1, fk.residual_m, 0.0,
                  "workspace: forward kinematics of the measured leg lengths did not converge (residual %.3g m)",
                  fk.residual_m);
    return home_pose_;
  }
  return fk.top_in_base;
}

bool Executive::commandLegs(const model::LegVector& targets) {
  // Run-in: the scenario's initial relative velocity (and the predictor's lead on it) is a
  // velocity step for the platform at the start of a run; the acceleration limit applies after
  // the prediction horizon plus a few periods. Stroke and velocity limits always apply.
  const bool run_in = state_ == State::kRunning && options_.trajectory == nullptr && t_ - summary_.run_started_s < run_in_s_;
  if (!safety_.checkTargets(t_, targets, !run_in)) return false;
  hold_m_ = targets;
  have_hold_ = true;
  return true;
}

void Executive::beginTare() {
  tare_sum_.setZero();
  tare_force_mean_.setZero();
  tare_force_m2_.setZero();
  tare_count_ = 0;
  enter(State::kTare);
}

// ---------------------------------------------------------------------------------------------
void Executive::handleCommands() {
  const std::uint32_t bits = commands_.exchange(0, std::memory_order_acq_rel);
  const int stop = stop_request_.exchange(0, std::memory_order_acq_rel);
  if (stop == 2) {
    safety_.raise(FaultCause::kOperator, t_, -1, 0.0, 0.0, "operator_stop: quick stop requested");
    return;
  }
  auto has = [&](Command c) { return (bits & (1u << static_cast<unsigned>(c))) != 0; };
  for (unsigned c = 0; c < 5; ++c) {
    if (bits & (1u << c)) {
      ++summary_.commands_accepted;
      event(telemetry::Severity::kInfo, "command", {static_cast<double>(c)}, "%s in state %s",
            toString(static_cast<Command>(c)), toString(state_));
    }
  }
  // At most one command_rejected event per second of executive time, carrying the count since
  // the previous one: a flood of refused commands must not fill the event rings (and crowd a
  // fault event out) nor the log.
  const std::uint64_t rejected = rejected_.load(std::memory_order_acquire);
  summary_.commands_rejected = rejected;
  if (rejected != rejected_reported_ && t_ - rejected_event_t_ >= kRejectedEventInterval_s) {
    event(telemetry::Severity::kWarning, "command_rejected",
          {static_cast<double>(rejected - rejected_reported_), static_cast<double>(rejected)},
          "%llu command(s) refused, last: %s", static_cast<unsigned long long>(rejected - rejected_reported_),
          toString(static_cast<CommandReject>(last_reject_.load(std::memory_order_relaxed))));
    rejected_reported_ = rejected;
    rejected_event_t_ = t_;
  }
  const bool stop_now = stop == 1 || has(Command::kStop);
  if (stop_now) {
    switch (state_) {
      case State::kConnect:
        have_done_hold_ = false;  // never moved: hold where the legs are, never step to home
        enter(State::kDone);
        break;
      case State::kHome: case State::kTare: case State::kReady: case State::kArmed: case State::kRunning:
        if (state_ == State::kRunning) summary_.run_ended_s = t_;
        startStop(/*before_this_tick=*/true);
        break;
      default: break;
    }
    return;
  }
  if (has(Command::kReset) && state_ == State::kFault) {
    safety_.clear();
    rig_.reset(t_);
    streaming_ = false;  // the stream is restarted once the drives are operational again
    have_hold_ = false;
    enter(State::kConnect);
    return;
  }
  if (has(Command::kTare) && (state_ == State::kReady || state_ == State::kArmed)) beginTare();
  if (has(Command::kArm) && state_ == State::kReady) enter(State::kArmed);
  if (has(Command::kStart) && state_ == State::kArmed) {
    model::BodyState active, passive;
    config::initialStates(cfg_, active, passive);
    last_top_cmd_ = model_.reset(t_, active, passive);
    prev_top_cmd_ = last_top_cmd_;
    prev2_top_cmd_ = last_top_cmd_;
    safety_.resetObserver();
    summary_.run_started_s = t_;
    auto_spent_ = true;  // after a stop or a reset the operator arms and starts again
    enter(State::kRunning);
  }
}

bool Executive::acceptTopCommand(const model::Pose& top_in_base, const char* who, const char* what) {
  model::LegVector legs;
  const model::LimitViolation lim = kin_.checkPose(top_in_base, cfg_.platform.max_condition, legs, condition_);
  if (!lim.ok()) {
    safety_.raise(FaultCause::kWorkspace, t_, lim.leg, lim.value, lim.limit,
                  "workspace: %s %s refused: %s on leg %d (%.5f, limit %.5f)", who, what, model::toString(lim.kind),
                  lim.leg + 1, lim.value, lim.limit);
    return false;
  }
  if (!safety_.checkClearance(t_, top_in_base)) return false;
  pushTopCommand(top_in_base);
  return true;
}

void Executive::pushTopCommand(const model::Pose& top_in_base) {
  prev2_top_cmd_ = prev_top_cmd_;
  prev_top_cmd_ = last_top_cmd_;
  last_top_cmd_ = top_in_base;
}

void Executive::stepState(const rig::RigInput& in) {
  // The state (and stop phase) this tick's command comes from: read before any transition this
  // work makes (the connect's recursion into home overwrites it with home's).
  command_state_ = state_;
  command_phase_ = stop_phase_;
  switch (state_) {
    case State::kConnect:
      if (in.drives == rig::DrivePhase::kOperational && in.leg_actual_m.allFinite()) {
        if (!start_limit_.ok()) {
          safety_.raise(FaultCause::kWorkspace, t_, start_limit_.leg, start_limit_.value, start_limit_.limit,
                        "workspace: initial pose outside the workspace: %s on leg %d (%.5f, limit %.5f)",
                        model::toString(start_limit_.kind), start_limit_.leg + 1, start_limit_.value,
                        start_limit_.limit);
          return;
        }
        rig_.startSensor(t_);
        streaming_ = true;
        safety_.resetTargets();
        const bool at_start = options_.skip_homing_at_start && first_connect_ &&
                              (in.leg_actual_m - start_legs_).cwiseAbs().maxCoeff() <= options_.home_tolerance_m;
        first_connect_ = false;
        if (at_start) {
          last_top_cmd_ = prev_top_cmd_ = prev2_top_cmd_ = start_pose_;
          beginTare();
        } else {
          const model::Pose here = actualTopPose(in.leg_actual_m);
          if (safety_.faulted()) return;
          startMove(here, start_pose_);
          enter(State::kHome);
        }
        stepState(in);
      }
      return;
    case State::kHome:
    case State::kStopping: {
      const model::Pose p = movePose();
      if (!acceptTopCommand(p, toString(state_), "move")) return;
      model::LegVector targets = kin_.inverse(p);
      if (move_.fade_s > 0.0) targets += move_.fade.at(t_ - move_.t0);
      if (!commandLegs(targets)) return;
      if (state_ == State::kStopping && stop_phase_ != StopPhase::kHome) {
        // Brake → (centring →) separation → home: each phase starts where the last one came to rest, at once
        // (the settle only at the end).
        if (t_ - move_.t0 >= std::max(move_.duration, move_.fade_s)) {
          const model::Pose rest = move_.to;
          if (stop_phase_ == StopPhase::kBrake && options_.separation_centre) {
            startCentre(rest);
            stop_phase_ = StopPhase::kCentre;
          } else if (stop_phase_ == StopPhase::kBrake || stop_phase_ == StopPhase::kCentre) {
            startSeparation(rest);
            stop_phase_ = StopPhase::kSeparate;
          } else {
            startMove(rest, home_pose_);
            stop_phase_ = StopPhase::kHome;
          }
        }
        return;
      }
      if (moveDone()) {
        move_.active = false;
        if (state_ == State::kHome) {
          beginTare();
        } else {
          done_hold_ = kin_.inverse(home_pose_);
          have_done_hold_ = true;
          enter(State::kDone);
        }
      }
      return;
    }
    case State::kTare:
      commandLegs(start_legs_);
      // Every new sample of the current stream, at rest: the stream restarted at connect, so a
      // sample read before it never counts.
      if (in.streaming && in.sensor.fresh) {
        tare_sum_ += in.sensor.wrench_in_S.asVector();
        ++tare_count_;
        const model::Vec3 d = in.sensor.wrench_in_S.force_N - tare_force_mean_;
        tare_force_mean_ += d / static_cast<double>(tare_count_);
        tare_force_m2_ += d.cwiseProduct(in.sensor.wrench_in_S.force_N - tare_force_mean_);
      }
      if (t_ - state_since_s_ >= cfg_.executive.tare_s - 1e-9 && tare_count_ >= cfg_.executive.tare_min_samples) {
        // No sample asked for (tare_s 0, tare_min_samples 0): no tare, the bias stays as it is.
        const model::Wrench bias = tare_count_ > 0
                                       ? model::Wrench::fromVector(tare_sum_ / static_cast<double>(tare_count_))
                                       : model_.bias();
        model_.setBias(bias);
        summary_.bias_in_S = bias;
        summary_.tare_samples = tare_count_;
        summary_.tare_force_noise_N =
            tare_count_ >= 2 ? std::sqrt(tare_force_m2_.sum() / (3.0 * static_cast<double>(tare_count_ - 1))) : 0.0;
        event(telemetry::Severity::kInfo, "tare",
              {bias.force_N.x(), bias.force_N.y(), bias.force_N.z(), bias.torque_Nm.x(), bias.torque_Nm.y(),
               bias.torque_Nm.z(), static_cast<double>(tare_count_)},
              "bias Fx %.3f Fy %.3f Fz %.3f N, Tx %.4f Ty %.4f Tz %.4f N m from %d samples", bias.force_N.x(),
              bias.force_N.y(), bias.force_N.z(), bias.torque_Nm.x(), bias.torque_Nm.y(), bias.torque_Nm.z(),
              tare_count_);
        enter(State::kReady);
        if (cfg_.executive.commands.auto_arm && !auto_spent_) command(Command::kArm);
      }
      return;
    case State::kReady:
      commandLegs(start_legs_);
      return;
    case State::kDone:
      if (have_done_hold_) {
        commandLegs(done_hold_);
      } else if (in.drives == rig::DrivePhase::kOperational && in.leg_actual_m.allFinite()) {
        done_hold_ = in.leg_actual_m;
        have_done_hold_ = true;
        commandLegs(done_hold_);
      }
      return;
    case State::kArmed:
      commandLegs(start_legs_);
      if (cfg_.executive.commands.auto_start && !auto_spent_ && t_ - state_since_s_ >= period_s_ * 0.5)
        command(Command::kStart);
      return;
    case State::kRunning: {
      if (options_.trajectory != nullptr) {
        const model::Wrench raw = in.sensor.wrench_in_S;
        if (raw.force_N.allFinite() && raw.torque_Nm.allFinite()) wrench_in_A_ = model_.toActivePort(raw);
        Warning w;
        if (!safety_.checkWrench(t_, wrench_in_A_, w)) return;
        if (w.raised) event(telemetry::Severity::kWarning, "force_warning", {wrench_in_A_.force_N.norm()}, "%s", w.text);
        const double t_run = t_ - summary_.run_started_s;
        model::LegVector targets;
        options_.trajectory->targets(t_run, targets);
        // The commanded top, checked as every other commanded pose is (workspace, interference)
        // before the targets go out; a stop starts from it, with its velocity.
        const model::FkResult fk = kin_.forward(targets, last_top_cmd_);
        if (!fk.converged) {
          safety_.raise(FaultCause::kDynamics, t_, -1, 0.0, 0.0,
                        "dynamics: forward kinematics of the trajectory's leg targets did not converge");
          return;
        }
        if (!acceptTopCommand(fk.top_in_base, "trajectory", "pose")) return;
        if (!commandLegs(targets)) return;
        if (t_run >= options_.trajectory->duration() - 1e-9) {
          summary_.run_ended_s = t_;
          startStop(/*before_this_tick=*/false);
        }
        return;
      }
      const core::TickOutput& out = model_.tick(in.sensor.wrench_in_S);
      if (out.status == core::TickStatus::kNonFiniteInput) {
        safety_.raise(FaultCause::kNonFinite, t_, -1, in.sensor.wrench_in_S.force_N.norm(), 0.0,
                      "non_finite: F/T sample not finite (Fx %g Fy %g Fz %g N, Tx %g Ty %g Tz %g N m, counter %u)",
                      in.sensor.wrench_in_S.force_N.x(), in.sensor.wrench_in_S.force_N.y(),
                      in.sensor.wrench_in_S.force_N.z(), in.sensor.wrench_in_S.torque_Nm.x(),
                      in.sensor.wrench_in_S.torque_Nm.y(), in.sensor.wrench_in_S.torque_Nm.z(),
                      static_cast<unsigned>(in.sensor.counter));
        return;
      }
      if (out.status != core::TickStatus::kOk) {
        safety_.raise(FaultCause::kDynamics, t_, -1, 0.0, 0.0, "dynamics: %s", out.error);
        return;
      }
      wrench_in_A_ = out.wrench_in_A;
      relative_ = out.relative;
      const auto& mp = model_.params();
      top_uncompensated_ = mp.A_in_base * out.relative.P_in_A * mp.P_in_top.inverse();
      Warning w;
      if (!safety_.checkWrench(t_, out.wrench_in_A, w)) return;
      if (w.raised) event(telemetry::Severity::kWarning, "force_warning", {out.wrench_in_A.force_N.norm()}, "%s", w.text);
      if (!out.limit.ok()) {
        safety_.raise(FaultCause::kWorkspace, t_, out.limit.leg, out.limit.value, out.limit.limit,
                      "workspace: commanded pose refused: %s on leg %d (%.5f, limit %.5f)",
                      model::toString(out.limit.kind), out.limit.leg + 1, out.limit.value, out.limit.limit);
        return;
      }
      if (!safety_.observe(t_, out.wrench_in_A, out.relative.P_in_A)) return;
      if (!safety_.checkClearance(t_, out.top_in_base_command)) return;
      pushTopCommand(out.top_in_base_command);
      if (!commandLegs(out.leg_targets_m)) return;
      if (t_ - summary_.run_started_s >= run_s_ - 1e-9) {
        summary_.run_ended_s = t_;
        startStop(/*before_this_tick=*/false);
      }
      return;
    }
    case State::kFault:
      return;
  }
}

// ---------------------------------------------------------------------------------------------
void Executive::tick(const TickStamp& stamp) {
  ++tick_;
  t_ = static_cast<double>(tick_) * period_s_;
  stamp_ = stamp;
  const rig::RigInput& in = rig_.read(t_);
  legs_now_ = in.leg_actual_m;
  if (!activated_) {
    rig_.activate(t_);
    activated_ = true;
  }
  handleCommands();
  command_state_ = state_;  // no state work this tick (a fault): the state it ends in
  command_phase_ = stop_phase_;
  if (in.sensor_warning.seq != sensor_warning_seq_) {
    // A new warning the F/T device reported about itself: published once, the run goes on.
    sensor_warning_seq_ = in.sensor_warning.seq;
    event(telemetry::Severity::kWarning, "sensor_device_warning",
          {static_cast<double>(in.sensor_warning.bits), static_cast<double>(in.counters.sensor_device_warnings)},
          "%s", in.sensor_warning.text);
  }

  if (state_ != State::kFault) {
    if (!safety_.faulted()) {
      const int streak = stamp.consecutive_overruns;
      if (in.fault.active()) {
        raiseRigFault(in.fault);
      } else if (streak >= cfg_.executive.safety.overrun_fault_streak) {
        safety_.raise(FaultCause::kOverrun, t_, -1, streak, cfg_.executive.safety.overrun_fault_streak,
                      "overrun: %d consecutive overruns (limit %d)", streak, cfg_.executive.safety.overrun_fault_streak);
      }
    }
    if (!safety_.faulted()) stepState(in);
    if (safety_.faulted()) {
      latch();
      command_state_ = State::kFault;  // the tick's targets were refused: no command went out
    }
  }
  // Outside a run (or in a trajectory run) the processed wrench is the reading moved to A with the
  // current bias.
  if (state_ != State::kRunning || options_.trajectory != nullptr) {
    const model::Wrench& raw = in.sensor.wrench_in_S;
    if (raw.force_N.allFinite() && raw.torque_Nm.allFinite()) wrench_in_A_ = model_.toActivePort(raw);
  }
  rig_.write(t_, state_ != State::kFault && have_hold_ ? &hold_m_ : nullptr);
  fillRecord(in);

  summary_.final_state = state_;
  summary_.fault = safety_.fault();
  summary_.ticks = tick_;
  summary_.t_s = t_;
  summary_.peak_force_N = safety_.maxForceNorm();
  summary_.injected_energy_J = safety_.injectedEnergy();
  summary_.absorbed_energy_J = safety_.absorbedEnergy();
  summary_.sensor_samples = in.counters.sensor_samples;
  summary_.sensor_malformed = in.counters.sensor_malformed;
  summary_.sensor_missed = in.counters.sensor_missed;
  summary_.sensor_device_errors = in.counters.sensor_device_errors;
  summary_.sensor_device_warnings = in.counters.sensor_device_warnings;
  summary_.unknown_frames = in.counters.unknown_frames;
  summary_.legs_final_m = in.leg_actual_m;
}

void Executive::fillRecord(const rig::RigInput& in) {
  telemetry::TelemetrySample& r = record_;
  r.utime_us = stamp_.utime_us;
  r.tick = tick_;
  r.t_s = t_;
  // State.
  telemetry::copyText(r.state.name, toString(state_));
  telemetry::copyText(r.state.fault_cause, safety_.faulted() ? safety_.fault().text : "");
  r.state.armed = state_ == State::kArmed || state_ == State::kRunning;
  r.state.run_time_s = t_;
  // Spacecraft (the dynamics' state; held outside a run): a tick whose command the run made,
  // also the one whose run ended after the command.
  const bool run_command = command_state_ == State::kRunning;
  if (run_command) {
    const auto& dyn = model_.dynamics();
    r.spacecraft.t_s = dyn.time();
    putBody(r.spacecraft.active, dyn.active());
    putBody(r.spacecraft.passive, dyn.passive());
    put3(r.spacecraft.rel_position_m, relative_.P_in_A.position_m);
    putQuat(r.spacecraft.rel_quat_wxyz, relative_.P_in_A.orientation);
    put3(r.spacecraft.rel_linear_mps, relative_.twist_in_A.linear_mps);
    put3(r.spacecraft.rel_angular_radps, relative_.twist_in_A.angular_radps);
  }
  // Sensor and wrench.
  const rig::SensorReading& s = in.sensor;
  put3(r.wrench.raw_force_N, s.wrench_in_S.force_N);
  put3(r.wrench.raw_torque_Nm, s.wrench_in_S.torque_Nm);
  put3(r.wrench.force_N, wrench_in_A_.force_N);
  put3(r.wrench.torque_Nm, wrench_in_A_.torque_Nm);
  r.wrench.sensor_counter = s.counter;
  r.wrench.status = s.status;
  r.wrench.stale = s.stale;
  r.wrench.saturated = s.saturated;
  // Platform: the top pose from the dynamics before compensation, and what is commanded.
  putPose(r.platform.cmd_position_m, r.platform.cmd_quat_wxyz,
          run_command ? top_uncompensated_ : last_top_cmd_);
  putPose(r.platform.comp_position_m, r.platform.comp_quat_wxyz, last_top_cmd_);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < model::kNumLegs; ++i) {
    const auto k = static_cast<std::size_t>(i);
    r.platform.leg_target_m[k] = have_hold_ && state_ != State::kFault ? hold_m_[i] : nan;
    r.platform.leg_actual_m[k] = in.leg_actual_m[i];
    r.platform.statusword[k] = in.statusword[k];
  }
  // Loop (compute_us is set by publish()).
  r.loop.period_s = period_s_;
  r.loop.wakeup_latency_us = stamp_.wakeup_latency_us;
  r.loop.overruns = static_cast<std::int64_t>(stamp_.overruns);
  r.loop.consecutive_overruns = stamp_.consecutive_overruns;
  r.loop.ticks = static_cast<std::int64_t>(stamp_.loop_ticks);
}

void Executive::publish(double compute_us) {
  record_.loop.compute_us = compute_us;
  if (sink_ != nullptr) sink_->onTick(record_);
}

}  // namespace dockhil::exec
