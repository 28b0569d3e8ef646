#include "dockhil/core/docking_model.h"

#include <algorithm>

namespace dockhil::core {

DockingModel::DockingModel(const DockingModelParams& params, const model::StewartKinematics& kinematics)
    : params_(params),
      kin_(kinematics),
      dynamics_(params.active, params.passive, params.dynamics),
      compensator_(params.compensation),
      trim_(params.online_trim),
      lost_motion_(params.lost_motion),
      P_in_top_inv_(params.P_in_top.inverse()) {}

model::Pose DockingModel::reset(double t_s, const model::BodyState& active, const model::BodyState& passive) {
  dynamics_.reset(t_s, active, passive);
  out_ = TickOutput{};
  out_.t_s = t_s;
  out_.relative = dynamics_.relative();
  ramp_start_s_ = t_s;
  ramp_v0_ = out_.relative.twist_in_A;
  const model::RelativeState input = rampIn(out_.relative, t_s);
  compensator_.reset(input);
  trim_.reset();
  command(compensator_.update(input));
  lost_motion_.reset(out_.leg_targets_m);
  return out_.top_in_base_command;
}

model::RelativeState DockingModel::rampIn(const model::RelativeState& state, double t_s) const {
  const double tr = params_.approach_ramp_s;
  const double tau = t_s - ramp_start_s_;
  if (tr <= 0.0 || tau >= tr) return state;
  const double x = std::max(0.0, tau / tr);
  const double x2 = x * x, x3 = x2 * x;
  const double phi = x3 * x3 - 3.0 * x3 * x2 + 2.5 * x2 * x2;   // Φ(x), Φ(1) = 1/2
  const double s = x3 * (10.0 + x * (-15.0 + 6.0 * x));         // Φ'(x): smootherstep
  const double ds = 30.0 * x2 * (1.0 - x) * (1.0 - x);          // Φ''(x)
  const double lag = tr * (phi - x + 0.5);                       // Δ = v0 · lag
  model::RelativeState r = state;
  r.P_in_A.position_m += ramp_v0_.linear_mps * lag;
  r.P_in_A.orientation = (model::quatFromRotationVector(ramp_v0_.angular_radps * lag) * state.P_in_A.orientation).normalized();
  r.twist_in_A.linear_mps += ramp_v0_.linear_mps * (s - 1.0);
  r.twist_in_A.angular_radps += ramp_v0_.angular_radps * (s - 1.0);
  r.accel_in_A.linear_mps2 += ramp_v0_.linear_mps * (ds / tr);
  r.accel_in_A.angular_radps2 += ramp_v0_.angular_radps * (ds / tr);
  return r;
}

model::Wrench DockingModel::toActivePort(const model::Wrench& raw_in_S) const {
  const model::Wrench unbiased{raw_in_S.force_N - bias_in_S_.force_N, raw_in_S.torque_Nm - bias_in_S_.torque_Nm};
  return model::transformWrench(unbiased, params_.S_in_A);
}

void DockingModel::command(const model::Pose& P_in_A_command) {
  out_.P_in_A_command = P_in_A_command;
  out_.top_in_base_command = params_.A_in_base * P_in_A_command * P_in_top_inv_;
  // One pass for the workspace check and the leg targets (the leg vectors computed once).
  out_.limit = kin_.checkPose(out_.top_in_base_command, params_.max_condition, out_.leg_targets_m, condition_);
}

const char* toString(TickStatus status) noexcept {
  switch (status) {
    case TickStatus::kOk: return "ok";
    case TickStatus::kNonFiniteInput: return "non_finite_input";
    case TickStatus::kDynamics: return "dynamics";
  }
  return "unknown";
}

const TickOutput& DockingModel::tick(const model::Wrench& raw_in_S) {
  if (!raw_in_S.force_N.allFinite() || !raw_in_S.torque_Nm.allFinite()) {
    out_.status = TickStatus::kNonFiniteInput;
    out_.error = "the F/T sample is not finite";
    return out_;
  }
  const model::Wrench w = toActivePort(raw_in_S);
  if (dynamics_.step(params_.period_s, w) != model::StepStatus::kOk) {
    out_.status = TickStatus::kDynamics;
    out_.error = dynamics_.stepError();
    return out_;
  }
  out_.status = TickStatus::kOk;
  out_.error = "";
  out_.wrench_in_A = w;
  out_.t_s = dynamics_.time();
  out_.relative = dynamics_.relative();
  // The trim sees the relative state (it acts in contact, after any ramp-in); the ramp-in acts on
  // the compensator's input only.
  command(compensator_.update(rampIn(trim_.advance(w, out_.relative), out_.t_s)));  // the state itself unless online_trim is on
  lost_motion_.apply(out_.leg_targets_m);  // untouched unless compensation.lost_motion is on
  return out_;
}

}  // namespace dockhil::core
