/// @file spacecraft_dynamics.cpp
/// Two-body Newton–Euler dynamics (seed 002, eqs. 3–8) integrated with CVODE (Adams–Moulton,
/// fixed-point corrector). All CVODE memory is created in the constructor; step() only reuses it.
///
/// Every step is a restart (docs/performance.md). The zero-order-hold wrench jumps at every tick,
/// so the multistep history of the last tick belongs to another right-hand side and CVODE has to
/// start again at order 1 (CVodeReInit). Restarted on the state y itself, order 1 needs 5-8 tiny
/// steps per 1 ms tick. Instead each tick integrates the deviation of y from the tick's own Taylor
/// polynomial P(t) = y_k + tau f_k + tau^2/2 s_k + tau^3/6 c_k (tau = t - t_k, f_k = f(y_k, w);
/// s_k ~ y'' and c_k ~ y''' from two more evaluations of f, below): CVODE solves the exact IVP
///     z' = f(P(t) + z, w) - P'(t),   z(t_k) = 0,   y = P + z,
/// whose solution is O(tau^4), so the order-1 start passes its error test with the whole tick as
/// one step. P only has to be close: its errors go into z, which CVODE integrates under the usual
/// error weights of y = P + z (a user weight function), i.e. the error control of integrating y.
/// An unchanged wrench restarts too (one code path and one cost per tick; the quaternions are
/// renormalised at each restart for free).
///
/// DynamicsOptions::taylor_restart = false keeps the plain scheme for reference runs: CVODE on y
/// itself, restarted (with its own first step) only when the wrench changes or a quaternion was
/// renormalised, its history kept otherwise.

#include "dockhil/model/spacecraft_dynamics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <Eigen/Eigenvalues>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_nonlinearsolver.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

namespace dockhil::model {
namespace {

// CVODE state layout: per body [r(3) v(3) q(w,x,y,z)(4) omega(3)], active first.
constexpr int kPos = 0;
constexpr int kVel = 3;
constexpr int kQuat = 6;
constexpr int kRate = 10;
constexpr int kBodySize = 13;
constexpr int kStateSize = 2 * kBodySize;

// Quaternion norm drift tolerated before the state is renormalised (at the next restart).
constexpr double kQuatNormTol = 1e-12;
// Relative asymmetry tolerated in a user inertia (round-off of R D R^T products).
constexpr double kInertiaSymTol = 1e-9;
// Taylor base: s_k = (f(y_k + eps f_k) - f_k) / eps along the tangent (eps a time far below the
// dynamics' time scales, far above the rounding level of f), then c_k from f at the end of the
// tick along the quadratic, c_k = 2 (f(y_k + dt f_k + dt^2/2 s_k) - f_k - dt s_k) / dt^2: P' then
// matches f at both ends of the tick, which keeps z' small over the whole tick (2-3x less error
// than c_k from a short difference). Errors of s_k and c_k only make z larger, never y wrong.
constexpr double kTaylorEpsS = 1e-7;

using State = std::array<double, kStateSize>;

/// Per-body quantities the equations of motion need, precomputed in the constructor.
struct BodyModel {
  double mass = 1.0;
  Mat3 inertia = Mat3::Identity();
  Mat3 inertia_inv = Mat3::Identity();
  Vec3 port_pos = Vec3::Zero();     ///< port origin in body
  Mat3 R_body_port = Mat3::Identity();
  Vec3 thrust = Vec3::Zero();       ///< body frame
};

/// Kinematics of one body decoded from the state vector (rotations from the normalised q).
struct BodyKin {
  Vec3 r, v, w_body, w_I;
  Quat q_raw, q;
  Mat3 R;  ///< R_I,body
};

BodyKin decode(const double* y) {
  BodyKin k;
  k.r = Vec3(y[kPos], y[kPos + 1], y[kPos + 2]);
  k.v = Vec3(y[kVel], y[kVel + 1], y[kVel + 2]);
  k.q_raw = Quat(y[kQuat], y[kQuat + 1], y[kQuat + 2], y[kQuat + 3]);
  k.q = k.q_raw.normalized();
  k.R = k.q.toRotationMatrix();
  k.w_body = Vec3(y[kRate], y[kRate + 1], y[kRate + 2]);
  k.w_I = k.R * k.w_body;
  return k;
}

void encode(const BodyState& s, double* y) {
  for (int i = 0; i < 3; ++i) {
    y[kPos + i] = s.position_m[i];
    y[kVel + i] = s.velocity_mps[i];
    y[kRate + i] = s.rate_radps[i];
  }
  const Quat q = s.attitude.normalized();
  y[kQuat] = q.w();
  y[kQuat + 1] = q.x();
  y[kQuat + 2] = q.y();
  y[kQuat + 3] = q.z();
}

BodyState toBodyState(const double* y) {
  BodyState s;
  s.position_m = Vec3(y[kPos], y[kPos + 1], y[kPos + 2]);
  s.velocity_mps = Vec3(y[kVel], y[kVel + 1], y[kVel + 2]);
  // Raw state quaternion: it is kept unit to kQuatNormTol by step().
  s.attitude = Quat(y[kQuat], y[kQuat + 1], y[kQuat + 2], y[kQuat + 3]);
  s.rate_radps = Vec3(y[kRate], y[kRate + 1], y[kRate + 2]);
  return s;
}

/// Writes r', v', q', w' of one body given the total force (I) and moment about the CoM (body).
void bodyDerivative(const BodyModel& m, const BodyKin& k, const Vec3& force_I, const Vec3& moment_B,
                    double* dy) {
  const Vec3 a = force_I / m.mass;
  const Vec3 w_dot = m.inertia_inv * (moment_B - k.w_body.cross(m.inertia * k.w_body));
  // q' = 1/2 q (x) (0, w): uses the raw q so the exact flow keeps |q| constant.
  const Vec3 qv = k.q_raw.vec();
  const double qw_dot = -0.5 * qv.dot(k.w_body);
  const Vec3 qv_dot = 0.5 * (k.q_raw.w() * k.w_body + qv.cross(k.w_body));
  for (int i = 0; i < 3; ++i) {
    dy[kPos + i] = k.v[i];
    dy[kVel + i] = a[i];
    dy[kRate + i] = w_dot[i];
  }
  dy[kQuat] = qw_dot;
  dy[kQuat + 1] = qv_dot.x();
  dy[kQuat + 2] = qv_dot.y();
  dy[kQuat + 3] = qv_dot.z();
}

std::string bodyFieldError(const char* body, const char* field, const char* why) {
  return std::string("SpacecraftPair: ") + body + " body " + field + " " + why;
}

BodyModel validateBody(const BodyParams& p, const char* body) {
  if (!std::isfinite(p.mass_kg) || p.mass_kg <= 0.0) {
    throw DynamicsError(bodyFieldError(body, "mass_kg", "must be finite and > 0"));
  }
  const Mat3& J = p.inertia_kgm2;
  if (!J.allFinite()) throw DynamicsError(bodyFieldError(body, "inertia_kgm2", "must be finite"));
  const double scale = J.cwiseAbs().maxCoeff();
  if (!(scale > 0.0)) throw DynamicsError(bodyFieldError(body, "inertia_kgm2", "must be positive definite"));
  if ((J - J.transpose()).cwiseAbs().maxCoeff() > kInertiaSymTol * scale) {
    throw DynamicsError(bodyFieldError(body, "inertia_kgm2", "must be symmetric"));
  }
  const Mat3 Js = 0.5 * (J + J.transpose());
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(Js);
  if (eig.info() != Eigen::Success || !(eig.eigenvalues().minCoeff() > 0.0)) {
    throw DynamicsError(bodyFieldError(body, "inertia_kgm2", "must be positive definite"));
  }
  if (!allFinite(p.port_in_body) || std::abs(p.port_in_body.orientation.norm() - 1.0) > 1e-6) {
    throw DynamicsError(bodyFieldError(body, "port_in_body", "must be finite with a unit quaternion"));
  }
  if (!p.thrust_N.allFinite()) throw DynamicsError(bodyFieldError(body, "thrust_N", "must be finite"));

  BodyModel m;
  m.mass = p.mass_kg;
  m.inertia = Js;
  m.inertia_inv = Js.inverse();
  m.port_pos = p.port_in_body.position_m;
  m.R_body_port = p.port_in_body.orientation.normalized().toRotationMatrix();
  m.thrust = p.thrust_N;
  return m;
}

}  // namespace

struct SpacecraftPair::Impl {
  BodyParams params1, params2;
  BodyModel body1, body2;
  DynamicsOptions options;

  SUNContext ctx = nullptr;
  void* cvode = nullptr;
  N_Vector z = nullptr;  ///< CVODE's state: the deviation z = y - P of the current tick
  SUNNonlinearSolver nls = nullptr;

  double t = 0.0;
  State y{};      ///< the state at t (both bodies)
  Wrench wrench;  ///< last applied contact wrench (active, in A, about A)
  bool need_restart = true;  ///< plain scheme: the CVODE history is invalid (reset, renormalisation, failure)

  // The current tick's Taylor polynomial P(t) = base_y + tau base_f + tau^2/2 base_s + tau^3/6 base_c.
  double base_t = 0.0;
  State base_y{}, base_f{}, base_s{}, base_c{}, scratch{};
  double h_next = 0.0;  ///< CVODE's next step size at the end of the last tick (the next h0)

  // Steps of CVODE runs already closed by a ReInit (CVODE resets its own counters there), every
  // evaluation of f (CVODE's and the Taylor bases'), restarts.
  long steps_done = 0;
  long f_evals = 0;
  long reinits = 0;

  char last_error[512] = {0};
  char step_error[768] = {0};  ///< why the last step() failed (fixed buffer: no allocation)

  Impl(const BodyParams& a, const BodyParams& p, const DynamicsOptions& o)
      : params1(a), params2(p), body1(validateBody(a, "active")), body2(validateBody(p, "passive")), options(o) {
    if (!std::isfinite(o.rel_tol) || o.rel_tol <= 0.0 || !std::isfinite(o.abs_tol) || o.abs_tol < 0.0 ||
        o.max_steps_per_tick <= 0) {
      throw DynamicsError("SpacecraftPair: options need rel_tol > 0, abs_tol >= 0, max_steps_per_tick > 0");
    }
    y[kQuat] = 1.0;
    y[kBodySize + kQuat] = 1.0;
    base_y = y;
    try {
      check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create");
      z = N_VNew_Serial(kStateSize, ctx);
      if (z == nullptr) throw DynamicsError("SpacecraftPair: N_VNew_Serial failed");
      N_VConst(0.0, z);
      cvode = CVodeCreate(CV_ADAMS, ctx);
      if (cvode == nullptr) throw DynamicsError("SpacecraftPair: CVodeCreate failed");
      check(CVodeSetErrHandlerFn(cvode, &Impl::errHandler, this), "CVodeSetErrHandlerFn");
      check(CVodeInit(cvode, &Impl::rhs, 0.0, z), "CVodeInit");
      check(CVodeSetUserData(cvode, this), "CVodeSetUserData");
      check(CVodeWFtolerances(cvode, &Impl::errorWeights), "CVodeWFtolerances");
      check(CVodeSetMaxNumSteps(cvode, o.max_steps_per_tick), "CVodeSetMaxNumSteps");
      nls = SUNNonlinSol_FixedPoint(z, 0, ctx);
      if (nls == nullptr) throw DynamicsError("SpacecraftPair: SUNNonlinSol_FixedPoint failed");
      check(CVodeSetNonlinearSolver(cvode, nls), "CVodeSetNonlinearSolver");
    } catch (...) {
      release();
      throw;
    }
  }

  ~Impl() { release(); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void release() noexcept {
    if (cvode != nullptr) CVodeFree(&cvode);
    if (nls != nullptr) SUNNonlinSolFree(nls);
    if (z != nullptr) N_VDestroy(z);
    if (ctx != nullptr) SUNContext_Free(&ctx);
    cvode = nullptr;
    nls = nullptr;
    z = nullptr;
    ctx = nullptr;
  }

  void check(int flag, const char* what) const {
    if (flag < 0) throw error(flag, what, t);
  }

  [[nodiscard]] DynamicsError error(int flag, const char* what, double at_t) const {
    char* name = CVodeGetReturnFlagName(flag);  // malloc'ed by SUNDIALS
    char when[64];
    std::snprintf(when, sizeof(when), "%.9g", at_t);
    std::string msg = std::string("SpacecraftPair: ") + what + " failed with " + (name ? name : "?") +
                      " at t = " + when + " s";
    std::free(name);
    if (last_error[0] != '\0') msg += ": " + std::string(last_error);
    return DynamicsError(msg);
  }

  static void errHandler(int /*code*/, const char* module, const char* function, char* msg, void* data) {
    // Keep CVODE quiet on stderr; the message is reported in the DynamicsError instead.
    auto* self = static_cast<Impl*>(data);
    std::snprintf(self->last_error, sizeof(self->last_error), "[%s %s] %s", module ? module : "",
                  function ? function : "", msg ? msg : "");
  }

  /// State derivative for a given contact wrench; shared by the CVODE RHS and relative().
  void derivative(const double* yv, const Wrench& w, double* dy) const {
    const BodyKin k1 = decode(yv);
    const BodyKin k2 = decode(yv + kBodySize);
    const Mat3 R_IA = k1.R * body1.R_body_port;
    const Vec3 p_A = k1.r + k1.R * body1.port_pos;
    const Vec3 f_I = R_IA * w.force_N;
    const Vec3 t_I = R_IA * w.torque_Nm;
    // Passive body gets the exact opposite load at the same physical point (A's origin).
    const Vec3 m1_I = t_I + (p_A - k1.r).cross(f_I);
    const Vec3 m2_I = -t_I - (p_A - k2.r).cross(f_I);
    bodyDerivative(body1, k1, f_I + k1.R * body1.thrust, k1.R.transpose() * m1_I, dy);
    bodyDerivative(body2, k2, -f_I + k2.R * body2.thrust, k2.R.transpose() * m2_I, dy + kBodySize);
  }

  /// y = P(t) + z of the current IVP.
  void stateAt(double tt, const double* zv, double* out) const noexcept {
    const double tau = tt - base_t;
    for (int i = 0; i < kStateSize; ++i) {
      const auto u = static_cast<std::size_t>(i);
      out[i] = base_y[u] + tau * (base_f[u] + tau * (0.5 * base_s[u] + tau * (base_c[u] / 6.0))) + zv[i];
    }
  }

  static int rhs(sunrealtype tt, N_Vector zv, N_Vector zdot, void* data) {
    auto* self = static_cast<Impl*>(data);
    const double* zd = N_VGetArrayPointer(zv);
    double* dd = N_VGetArrayPointer(zdot);
    if (self->options.taylor_restart && tt == self->base_t && atBase(zd)) {
      // z'(t_k) = f(y_k) - f_k = 0 exactly: CVODE's first call after a restart needs no f.
      for (int i = 0; i < kStateSize; ++i) dd[i] = 0.0;
      return 0;
    }
    double* yv = self->scratch.data();
    self->stateAt(tt, zd, yv);
    self->derivative(yv, self->wrench, dd);
    ++self->f_evals;
    const double tau = tt - self->base_t;
    for (int i = 0; i < kStateSize; ++i) {
      const auto u = static_cast<std::size_t>(i);
      dd[i] -= self->base_f[u] + tau * (self->base_s[u] + tau * (0.5 * self->base_c[u]));  // z' = f(P + z) - P'
      if (!std::isfinite(dd[i])) return 1;  // recoverable: CVODE retries with a smaller step
    }
    return 0;
  }

  static bool atBase(const double* zd) noexcept {
    for (int i = 0; i < kStateSize; ++i) {
      if (zd[i] != 0.0) return false;
    }
    return true;
  }

  /// CVODE's own weights 1 / (rtol |y_i| + atol) of y = P + z: the error test is that of y.
  static int errorWeights(N_Vector zv, N_Vector ewt, void* data) {
    auto* self = static_cast<Impl*>(data);
    sunrealtype tc = self->base_t;
    CVodeGetCurrentTime(self->cvode, &tc);
    double* yv = self->scratch.data();
    self->stateAt(tc, N_VGetArrayPointer(zv), yv);
    double* w = N_VGetArrayPointer(ewt);
    for (int i = 0; i < kStateSize; ++i) {
      const double tol = self->options.rel_tol * std::abs(yv[i]) + self->options.abs_tol;
      if (!(tol > 0.0)) return -1;
      w[i] = 1.0 / tol;
    }
    return 0;
  }

  /// Starts the tick's IVP at (t, y) for the current wrench: Taylor base, z = 0, CVODE restarted
  /// with the step size the last tick ended with (at most dt). The plain scheme: P = 0, z = y,
  /// CVODE's own first step.
  int restart(double dt) noexcept {
    long nst = 0;
    CVodeGetNumSteps(cvode, &nst);
    steps_done += nst;
    base_t = t;
    if (!options.taylor_restart) {
      base_y.fill(0.0);
      base_f.fill(0.0);
      base_s.fill(0.0);
      base_c.fill(0.0);
      double* zd = N_VGetArrayPointer(z);
      for (std::size_t i = 0; i < y.size(); ++i) zd[i] = y[i];
      return reinit(0.0);
    }
    base_y = y;
    base_c.fill(0.0);
    derivative(base_y.data(), wrench, base_f.data());
    for (std::size_t i = 0; i < base_y.size(); ++i) scratch[i] = base_y[i] + kTaylorEpsS * base_f[i];
    derivative(scratch.data(), wrench, base_s.data());
    for (std::size_t i = 0; i < base_y.size(); ++i) base_s[i] = (base_s[i] - base_f[i]) / kTaylorEpsS;
    for (std::size_t i = 0; i < base_y.size(); ++i) scratch[i] = base_y[i] + dt * (base_f[i] + 0.5 * dt * base_s[i]);
    derivative(scratch.data(), wrench, base_c.data());
    bool finite = true;
    for (std::size_t i = 0; i < base_y.size(); ++i) {
      base_c[i] = 2.0 * (base_c[i] - base_f[i] - dt * base_s[i]) / (dt * dt);
      finite = finite && std::isfinite(base_c[i]) && std::isfinite(base_s[i]);
    }
    if (!finite) {  // a long dt far from any polynomial: fall back to the tangent (z takes the rest)
      base_s.fill(0.0);
      base_c.fill(0.0);
    }
    f_evals += 3;
    N_VConst(0.0, z);
    return reinit(h_next > 0.0 ? std::min(h_next, dt) : dt);
  }

  int reinit(double h0) noexcept {
    const int flag = CVodeReInit(cvode, t, z);
    if (flag < 0) return flag;
    ++reinits;
    need_restart = false;
    return CVodeSetInitStep(cvode, h0);
  }

  /// Renormalises both quaternions of y if they drifted; true if the state was changed.
  bool renormalise() noexcept {
    bool changed = false;
    for (int b = 0; b < 2; ++b) {
      double* q = y.data() + b * kBodySize + kQuat;
      const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (std::abs(n - 1.0) > kQuatNormTol) {
        for (int i = 0; i < 4; ++i) q[i] /= n;
        changed = true;
      }
    }
    return changed;
  }

  StepStatus step(double dt, const Wrench& w) noexcept {
    if (!std::isfinite(dt) || dt <= 0.0) {
      std::snprintf(step_error, sizeof step_error, "SpacecraftPair::step: dt = %g s must be finite and > 0", dt);
      return StepStatus::kBadStep;
    }
    if (!w.force_N.allFinite() || !w.torque_Nm.allFinite()) {
      std::snprintf(step_error, sizeof step_error,
                    "SpacecraftPair::step: contact wrench is not finite (F %g %g %g N, T %g %g %g N m)", w.force_N.x(),
                    w.force_N.y(), w.force_N.z(), w.torque_Nm.x(), w.torque_Nm.y(), w.torque_Nm.z());
      return StepStatus::kNonFiniteInput;
    }
    last_error[0] = '\0';
    const Wrench saved_wrench = wrench;
    // Exact comparison on purpose: any change is an input discontinuity for the multistep method.
    if (w.force_N != wrench.force_N || w.torque_Nm != wrench.torque_Nm) need_restart = true;
    wrench = w;
    int flag = 0;
    if (options.taylor_restart || need_restart) flag = restart(dt);
    const double t_out = t + dt;
    if (flag >= 0) flag = CVodeSetStopTime(cvode, t_out);
    sunrealtype t_ret = t;
    if (flag >= 0) flag = CVode(cvode, t_out, z, &t_ret, CV_NORMAL);
    if (flag < 0) {
      // Leave the pair exactly as it was before the failed step (y is only written on success);
      // the text goes to a fixed buffer.
      std::snprintf(step_error, sizeof step_error, "SpacecraftPair: CVode failed with %s (%d) at t = %.9g s%s%s",
                    flagName(flag), flag, static_cast<double>(t_ret), last_error[0] != '\0' ? ": " : "", last_error);
      wrench = saved_wrench;
      h_next = 0.0;
      need_restart = true;
      return StepStatus::kSolverFailure;
    }
    t = t_out;  // CVODE returns exactly at tstop
    stateAt(t, N_VGetArrayPointer(z), y.data());
    if (renormalise()) need_restart = true;
    sunrealtype h = 0.0;
    if (CVodeGetCurrentStep(cvode, &h) >= 0 && std::isfinite(h) && h > 0.0) h_next = h;
    step_error[0] = '\0';
    return StepStatus::kOk;
  }

  /// CVODE return flags by name without SUNDIALS' malloc'ed CVodeGetReturnFlagName.
  static const char* flagName(int flag) noexcept {
    switch (flag) {
      case CV_TOO_MUCH_WORK: return "CV_TOO_MUCH_WORK";
      case CV_TOO_MUCH_ACC: return "CV_TOO_MUCH_ACC";
      case CV_ERR_FAILURE: return "CV_ERR_FAILURE";
      case CV_CONV_FAILURE: return "CV_CONV_FAILURE";
      case CV_RHSFUNC_FAIL: return "CV_RHSFUNC_FAIL";
      case CV_FIRST_RHSFUNC_ERR: return "CV_FIRST_RHSFUNC_ERR";
      case CV_REPTD_RHSFUNC_ERR: return "CV_REPTD_RHSFUNC_ERR";
      case CV_UNREC_RHSFUNC_ERR: return "CV_UNREC_RHSFUNC_ERR";
      case CV_NLS_FAIL: return "CV_NLS_FAIL";
      case CV_MEM_NULL: return "CV_MEM_NULL";
      case CV_ILL_INPUT: return "CV_ILL_INPUT";
      case CV_TOO_CLOSE: return "CV_TOO_CLOSE";
      default: return "CV_FAILURE";
    }
  }

  void reset(double t0, const BodyState& a, const BodyState& p) {
    const auto finite = [](const BodyState& s) {
      return s.position_m.allFinite() && s.velocity_mps.allFinite() && s.rate_radps.allFinite() &&
             s.attitude.coeffs().allFinite() && s.attitude.norm() > 0.0;
    };
    if (!std::isfinite(t0)) throw DynamicsError("SpacecraftPair::reset: time is not finite");
    if (!finite(a)) throw DynamicsError("SpacecraftPair::reset: active state is not finite (or zero quaternion)");
    if (!finite(p)) throw DynamicsError("SpacecraftPair::reset: passive state is not finite (or zero quaternion)");
    encode(a, y.data());
    encode(p, y.data() + kBodySize);
    t = t0;
    wrench = Wrench{};
    // Every step restarts CVODE at its own (t, y); this ReInit only zeroes CVODE's counters.
    base_t = t0;
    base_y = y;
    base_f.fill(0.0);
    base_s.fill(0.0);
    base_c.fill(0.0);
    N_VConst(0.0, z);
    check(CVodeReInit(cvode, t, z), "CVodeReInit");
    need_restart = true;
    h_next = 0.0;
    steps_done = 0;
    f_evals = 0;
    reinits = 0;
  }

  [[nodiscard]] RelativeState relative() const {
    const double* yd = y.data();
    State dy{};
    derivative(yd, wrench, dy.data());
    const BodyKin k1 = decode(yd);
    const BodyKin k2 = decode(yd + kBodySize);
    const Vec3 a1(dy[kVel], dy[kVel + 1], dy[kVel + 2]);
    const Vec3 a2(dy[kBodySize + kVel], dy[kBodySize + kVel + 1], dy[kBodySize + kVel + 2]);
    // Body-frame and inertial angular accelerations coincide up to R (w x w = 0).
    const Vec3 wd1_I = k1.R * Vec3(dy[kRate], dy[kRate + 1], dy[kRate + 2]);
    const Vec3 wd2_I = k2.R * Vec3(dy[kBodySize + kRate], dy[kBodySize + kRate + 1], dy[kBodySize + kRate + 2]);

    const Vec3 rho1 = k1.R * body1.port_pos;  // CoM -> port origin, inertial
    const Vec3 rho2 = k2.R * body2.port_pos;
    const Vec3 d = (k2.r + rho2) - (k1.r + rho1);
    const Vec3 d_dot = (k2.v + k2.w_I.cross(rho2)) - (k1.v + k1.w_I.cross(rho1));
    const Vec3 d_ddot = (a2 + wd2_I.cross(rho2) + k2.w_I.cross(k2.w_I.cross(rho2))) -
                        (a1 + wd1_I.cross(rho1) + k1.w_I.cross(k1.w_I.cross(rho1)));
    const Mat3 R_AI = (k1.R * body1.R_body_port).transpose();
    const Vec3& w1 = k1.w_I;
    const Vec3 w_rel = k2.w_I - k1.w_I;

    RelativeState rel;
    rel.P_in_A = (Pose{k1.r, k1.q} * params1.port_in_body).inverse() * (Pose{k2.r, k2.q} * params2.port_in_body);
    // Derivatives seen from the rotating frame A (angular velocity w1), seed eqs. 7–8.
    rel.twist_in_A.linear_mps = R_AI * (d_dot - w1.cross(d));
    rel.twist_in_A.angular_radps = R_AI * w_rel;
    rel.accel_in_A.linear_mps2 = R_AI * (d_ddot - wd1_I.cross(d) - 2.0 * w1.cross(d_dot) + w1.cross(w1.cross(d)));
    rel.accel_in_A.angular_radps2 = R_AI * ((wd2_I - wd1_I) - w1.cross(w_rel));
    return rel;
  }

  [[nodiscard]] Pose portInInertial(int b) const {
    const BodyKin k = decode(y.data() + b * kBodySize);
    return Pose{k.r, k.q} * (b == 0 ? params1.port_in_body : params2.port_in_body);
  }
};

SpacecraftPair::SpacecraftPair(const BodyParams& active, const BodyParams& passive, const DynamicsOptions& options)
    : impl_(std::make_unique<Impl>(active, passive, options)) {}

SpacecraftPair::~SpacecraftPair() = default;

void SpacecraftPair::reset(double t_s, const BodyState& active, const BodyState& passive) {
  impl_->reset(t_s, active, passive);
}

StepStatus SpacecraftPair::step(double dt_s, const Wrench& contact_on_active_in_A) noexcept {
  return impl_->step(dt_s, contact_on_active_in_A);
}
const char* SpacecraftPair::stepError() const noexcept { return impl_->step_error; }

const char* toString(StepStatus s) noexcept {
  switch (s) {
    case StepStatus::kOk: return "ok";
    case StepStatus::kBadStep: return "bad_step";
    case StepStatus::kNonFiniteInput: return "non_finite_input";
    case StepStatus::kSolverFailure: return "solver_failure";
  }
  return "unknown";
}

double SpacecraftPair::time() const { return impl_->t; }
BodyState SpacecraftPair::active() const { return toBodyState(impl_->y.data()); }
BodyState SpacecraftPair::passive() const { return toBodyState(impl_->y.data() + kBodySize); }
const BodyParams& SpacecraftPair::activeParams() const { return impl_->params1; }
const BodyParams& SpacecraftPair::passiveParams() const { return impl_->params2; }
RelativeState SpacecraftPair::relative() const { return impl_->relative(); }
Pose SpacecraftPair::activePortInInertial() const { return impl_->portInInertial(0); }
Pose SpacecraftPair::passivePortInInertial() const { return impl_->portInInertial(1); }

Vec3 SpacecraftPair::linearMomentum() const {
  const BodyState a = active();
  const BodyState p = passive();
  return impl_->body1.mass * a.velocity_mps + impl_->body2.mass * p.velocity_mps;
}

Vec3 SpacecraftPair::angularMomentum() const {
  const double* yd = impl_->y.data();
  Vec3 h = Vec3::Zero();
  for (int b = 0; b < 2; ++b) {
    const BodyModel& m = b == 0 ? impl_->body1 : impl_->body2;
    const BodyKin k = decode(yd + b * kBodySize);
    h += k.r.cross(m.mass * k.v) + k.R * (m.inertia * k.w_body);
  }
  return h;
}

double SpacecraftPair::kineticEnergy() const {
  const double* yd = impl_->y.data();
  double e = 0.0;
  for (int b = 0; b < 2; ++b) {
    const BodyModel& m = b == 0 ? impl_->body1 : impl_->body2;
    const BodyKin k = decode(yd + b * kBodySize);
    e += 0.5 * m.mass * k.v.squaredNorm() + 0.5 * k.w_body.dot(m.inertia * k.w_body);
  }
  return e;
}

DynamicsStats SpacecraftPair::stats() const {
  long nst = 0;
  CVodeGetNumSteps(impl_->cvode, &nst);
  return {impl_->steps_done + nst, impl_->f_evals, impl_->reinits};
}

}  // namespace dockhil::model
