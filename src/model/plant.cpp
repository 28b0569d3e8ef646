#include "dockhil/model/plant.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace dockhil::model {
namespace {

constexpr double kTimeEps = 1e-9;  // s; tick times are sums of doubles

double roundTo(double x, double quantum) { return quantum > 0.0 ? std::round(x / quantum) * quantum : x; }

void requirePositive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) throw PlantError(std::string(name) + " must be positive and finite, got " + std::to_string(v));
}
void requireNonNegative(double v, const char* name) {
  if (!(v >= 0.0) || !std::isfinite(v)) throw PlantError(std::string(name) + " must be >= 0 and finite, got " + std::to_string(v));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
AxisActuator::AxisActuator(const ActuatorParams& params, double min_length_m, double max_length_m)
    : params_(params), min_(min_length_m), max_(max_length_m) {
  if (!(params.natural_frequency_hz > 0.0) || !std::isfinite(params.natural_frequency_hz))
    throw PlantError("actuator.natural_frequency_hz must be positive and finite");
  if (!(params.damping_ratio > 0.0) || !std::isfinite(params.damping_ratio))
    throw PlantError("actuator.damping_ratio must be positive and finite");
  if (!(params.delay_s >= 0.0) || !std::isfinite(params.delay_s))
    throw PlantError("actuator.delay_s must be >= 0 and finite");
  if (!(params.resolution_m >= 0.0) || !std::isfinite(params.resolution_m))
    throw PlantError("actuator.resolution_m must be >= 0 and finite");
  if (!(min_length_m < max_length_m) || !std::isfinite(min_length_m) || !std::isfinite(max_length_m))
    throw PlantError("leg stroke: min_length_m must be below max_length_m (both finite), got " +
                                std::to_string(min_length_m) + " .. " + std::to_string(max_length_m));
  wn_ = 2.0 * M_PI * params.natural_frequency_hz;
  zeta_ = params.damping_ratio;
  if (params.effects.any()) {
    try {
      detailed_.emplace(wn_, zeta_, params.effects);
    } catch (const std::invalid_argument& e) {
      throw PlantError(e.what());
    }
  }
}

ActuatorParams legActuatorParams(const ActuatorParams& params, int leg) {
  if (leg < 0 || leg >= kNumLegs) throw PlantError("legActuatorParams: leg index out of range");
  const auto i = static_cast<std::size_t>(leg);
  ActuatorParams p = params;
  p.natural_frequency_hz *= params.spread.frequency_scale[i];
  p.damping_ratio *= params.spread.damping_scale[i];
  p.delay_s += params.spread.delay_offset_s[i];
  p.spread = LegSpread{};
  // Bad nominal values are AxisActuator's to name; here only what the spread made of good ones.
  const bool nominal_ok = params.natural_frequency_hz > 0.0 && params.damping_ratio > 0.0 && params.delay_s >= 0.0;
  if (nominal_ok && (!(p.natural_frequency_hz > 0.0) || !(p.damping_ratio > 0.0) || !(p.delay_s >= 0.0) ||
                     !std::isfinite(p.natural_frequency_hz + p.damping_ratio + p.delay_s)))
    throw PlantError("actuator.per_leg: leg " + std::to_string(leg + 1) +
                     " gets a non-positive frequency or damping, or a negative delay");
  return p;
}

double AxisActuator::quantise(double x) const {
  return params_.resolution_m > 0.0 ? std::round(x / params_.resolution_m) * params_.resolution_m : x;
}

double AxisActuator::measured() const { return quantise(x_); }

void AxisActuator::reset(double t_s, double x_m) {
  t_ = t_s;
  x_ = std::clamp(x_m, min_, max_);
  v_ = 0.0;
  if (detailed_) detailed_->reset(x_);
  u_ = quantise(x_);
  head_ = 0;
  size_ = 0;
}

void AxisActuator::command(double t_s, double target_m) {
  if (braked_) return;
  if (size_ == kQueue) {  // cannot happen with delay << kQueue ticks; drop the oldest rather than block
    head_ = (head_ + 1) % kQueue;
    --size_;
  }
  queue_[static_cast<std::size_t>((head_ + size_) % kQueue)] = {t_s + params_.delay_s, quantise(target_m)};
  ++size_;
}

void AxisActuator::holdAt(double x_m) {
  head_ = 0;
  size_ = 0;
  u_ = quantise(x_m);
}

void AxisActuator::setBraked(bool braked) {
  braked_ = braked;
  head_ = 0;
  size_ = 0;
  if (braked) {
    v_ = 0.0;
    if (detailed_) {
      detailed_->stop();
      x_ = detailed_->length();
    }
  }
  u_ = quantise(detailed_ ? detailed_->motor() : x_);
}

void AxisActuator::integrate(double h) {
  if (detailed_) {
    detailed_->step(h, u_, min_, max_);
    x_ = detailed_->length();
    v_ = detailed_->rate();
    return;
  }
  // x'' = wn^2 (u - x) - 2 zeta wn x', classical RK4 with the input held over the sub-step

  const double w2 = wn_ * wn_, c = 2.0 * zeta_ * wn_;
  auto acc = [&](double x, double v) { return w2 * (u_ - x) - c * v; };
  const double k1x = v_, k1v = acc(x_, v_);
  const double k2x = v_ + 0.5 * h * k1v, k2v = acc(x_ + 0.5 * h * k1x, v_ + 0.5 * h * k1v);
  const double k3x = v_ + 0.5 * h * k2v, k3v = acc(x_ + 0.5 * h * k2x, v_ + 0.5 * h * k2v);
  const double k4x = v_ + h * k3v, k4v = acc(x_ + h * k3x, v_ + h * k3v);
  x_ += (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
  v_ += (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  if (x_ < min_) {  // hard end stops: the leg stays at the limit
    x_ = min_;
    v_ = std::max(v_, 0.0);
  } else if (x_ > max_) {
    x_ = max_;
    v_ = std::min(v_, 0.0);
  }
}

void AxisActuator::advance(double t_to_s, double max_substep_s) {
  if (braked_ || jammed_) {
    v_ = 0.0;
    if (detailed_) detailed_->stop();
    // Targets keep maturing while jammed so the servo resumes with the newest one.
    while (size_ > 0 && queue_[static_cast<std::size_t>(head_)].t_effective_s <= t_to_s + kTimeEps) {
      u_ = queue_[static_cast<std::size_t>(head_)].target_m;
      head_ = (head_ + 1) % kQueue;
      --size_;
    }
    t_ = std::max(t_, t_to_s);
    return;
  }
  while (t_ < t_to_s - kTimeEps) {
    while (size_ > 0 && queue_[static_cast<std::size_t>(head_)].t_effective_s <= t_ + kTimeEps) {
      u_ = queue_[static_cast<std::size_t>(head_)].target_m;
      head_ = (head_ + 1) % kQueue;
      --size_;
    }
    double t_next = std::min(t_to_s, t_ + max_substep_s);
    if (size_ > 0) t_next = std::min(t_next, queue_[static_cast<std::size_t>(head_)].t_effective_s);
    if (t_next <= t_) t_next = std::min(t_to_s, t_ + max_substep_s);  // guard against stale entries
    integrate(t_next - t_);
    t_ = t_next;
  }
  t_ = std::max(t_, t_to_s);
}

// ---------------------------------------------------------------------------------------------
namespace {
std::array<AxisActuator, kNumLegs> makeAxes(const ActuatorParams& params, const StewartGeometry& g) {
  auto axis = [&](std::size_t i) {
    return AxisActuator(legActuatorParams(params, static_cast<int>(i)), g.legs[i].min_length_m, g.legs[i].max_length_m);
  };
  return {axis(0), axis(1), axis(2), axis(3), axis(4), axis(5)};
}
}  // namespace

LegActuators::LegActuators(const ActuatorParams& params, const StewartGeometry& geometry)
    : axes_(makeAxes(params, geometry)) {}

void LegActuators::reset(double t_s, const LegVector& lengths_m) {
  t_ = t_s;
  for (int i = 0; i < kNumLegs; ++i) {
    auto& a = axes_[static_cast<std::size_t>(i)];
    a.reset(t_s, lengths_m[i]);
    a.setBraked(false);
    x_[i] = a.position();
  }
  v_.setZero();
}

void LegActuators::command(double t_s, const LegVector& target_m) {
  for (int i = 0; i < kNumLegs; ++i) axes_[static_cast<std::size_t>(i)].command(t_s, target_m[i]);
}

LegVector LegActuators::measured() const {
  LegVector m;
  for (int i = 0; i < kNumLegs; ++i) m[i] = axes_[static_cast<std::size_t>(i)].measured();
  return m;
}

void LegActuators::advance(double t_to_s, double max_substep_s) {
  for (int i = 0; i < kNumLegs; ++i) {
    auto& a = axes_[static_cast<std::size_t>(i)];
    a.advance(t_to_s, max_substep_s);
    x_[i] = a.position();
    v_[i] = a.velocity();
  }
  t_ = std::max(t_, t_to_s);
}

// ---------------------------------------------------------------------------------------------
ContactDevice::ContactDevice(const ContactParams& params) : params_(params) {
  requirePositive(params.stiffness_N_per_m, "contact.stiffness_N_per_m");
  requireNonNegative(params.damping_Ns_per_m, "contact.damping_Ns_per_m");
  if (!std::isfinite(params.free_z_m)) throw PlantError("contact.free_z_m must be finite");
}

Wrench ContactDevice::onActive(const Pose& P_in_A, const Twist& P_twist_in_A) const {
  const double compression = params_.free_z_m - P_in_A.position_m.z();
  const double compression_rate = -P_twist_in_A.linear_mps.z();
  double push = 0.0;  // force pushing the mechanisms apart, N
  if (params_.mode == ContactMode::kBilateral) {
    push = params_.stiffness_N_per_m * compression + params_.damping_Ns_per_m * compression_rate;
  } else if (compression > 0.0) {
    // A unilateral contact only pushes: damping cannot pull the mechanisms together.
    push = std::max(0.0, params_.stiffness_N_per_m * compression + params_.damping_Ns_per_m * compression_rate);
  }
  Wrench w;
  w.force_N = Vec3(0.0, 0.0, -push);  // the passive pushes the active towards -z
  w.torque_Nm = P_in_A.position_m.cross(w.force_N);
  return w;
}

double ContactDevice::potentialEnergy(const Pose& P_in_A) const {
  const double compression = params_.free_z_m - P_in_A.position_m.z();
  if (params_.mode == ContactMode::kUnilateral && compression <= 0.0) return 0.0;
  return 0.5 * params_.stiffness_N_per_m * compression * compression;
}

// ---------------------------------------------------------------------------------------------
FtSensorModel::FtSensorModel(const FtSensorParams& params)
    : params_(params), mount_(0.0, 1.0), rng_(params.seed), period_s_(0.0) {
  try {
    mount_ = SensorMount(params.mount_frequency_hz, params.mount_damping_ratio);
  } catch (const std::invalid_argument& e) {
    throw PlantError(e.what());
  }
  requirePositive(params.sample_rate_hz, "sensor.sample_rate_hz");
  requireNonNegative(params.delay_s, "sensor.delay_s");
  requireNonNegative(params.noise_force_N, "sensor.noise_force_N");
  requireNonNegative(params.noise_torque_Nm, "sensor.noise_torque_Nm");
  requireNonNegative(params.quantum_force_N, "sensor.quantum_force_N");
  requireNonNegative(params.quantum_torque_Nm, "sensor.quantum_torque_Nm");
  requirePositive(params.range_force_N, "sensor.range_force_N");
  requirePositive(params.range_torque_Nm, "sensor.range_torque_Nm");
  period_s_ = 1.0 / params.sample_rate_hz;
}

void FtSensorModel::reset(double t_s) {
  rng_.seed(params_.seed);
  normal_.reset();
  next_sample_s_ = t_s;
  t_last_ = t_s;
  mount_primed_ = false;  // the mount starts at rest under the first load it sees
  counter_ = 0;
  head_ = -1;
  size_ = 0;
}

FtSample FtSensorModel::makeSample(double t_sample, const Wrench& on_active_in_A) {
  const Wrench w_S = transformWrench(on_active_in_A, params_.S_in_A.inverse());
  FtSample s;
  s.t_sampled_s = t_sample;
  s.counter = counter_++;
  s.valid = true;
  for (int i = 0; i < 3; ++i) {
    double f = w_S.force_N[i] + params_.bias.force_N[i] + params_.noise_force_N * normal_(rng_);
    double t = w_S.torque_Nm[i] + params_.bias.torque_Nm[i] + params_.noise_torque_Nm * normal_(rng_);
    if (std::abs(f) > params_.range_force_N) {
      f = std::copysign(params_.range_force_N, f);
      s.saturated = true;
    }
    if (std::abs(t) > params_.range_torque_Nm) {
      t = std::copysign(params_.range_torque_Nm, t);
      s.saturated = true;
    }
    s.wrench_in_S.force_N[i] = roundTo(f, params_.quantum_force_N);
    s.wrench_in_S.torque_Nm[i] = roundTo(t, params_.quantum_torque_Nm);
  }
  return s;
}

void FtSensorModel::observe(double t_s, const Wrench& on_active_in_A) {
  // A compliant mount: the sensor reads the load through the mount's mode (rigid: the load).
  if (!mount_primed_) {
    mount_.reset(on_active_in_A);
    mount_primed_ = true;
  }
  const Wrench& load = mount_.rigid() ? on_active_in_A : mount_.step(t_s - t_last_, on_active_in_A);
  t_last_ = std::max(t_last_, t_s);
  while (next_sample_s_ <= t_s + kTimeEps) {
    head_ = (head_ + 1) % kQueue;
    queue_[static_cast<std::size_t>(head_)] = makeSample(next_sample_s_, load);
    size_ = std::min(size_ + 1, kQueue);
    next_sample_s_ += period_s_;
  }
}

FtSample FtSensorModel::latest(double t_s) const {
  for (int k = 0; k < size_; ++k) {
    const FtSample& s = queue_[static_cast<std::size_t>((head_ - k + kQueue) % kQueue)];
    if (s.t_sampled_s + params_.delay_s <= t_s + kTimeEps) return s;
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
PlatformMechanics::PlatformMechanics(const PlantParams& params, const StewartKinematics& kinematics)
    : params_(params),
      kin_(kinematics),
      contact_(params.contact),
      geometric_(params.contact_model == ContactModel::kGeometric ? std::make_unique<contact::GeometricContact>(params.geometric)
                                                                  : nullptr),
      latch_(params.latch),
      mount_(params.contact_model == ContactModel::kGeometric ? params.geometric.mount : contact::CompliantMountParams{}),
      sensor_(params.sensor),
      A_in_base_inv_(params.A_in_base.inverse()) {
  // The series buffer's explicit contact coupling is evaluated once per sub-step (see SeriesBuffer).
  if (geometric_) {
    const contact::SeriesBufferStability b = contact::seriesBufferStability(params.geometric, params.substep_s);
    if (!b.stable())
      throw PlantError("contact geometry " + params.geometric.active.name + ": buffer: unstable, sub-step h " +
                       std::to_string(params.substep_s) + " s, contact stiffness " + std::to_string(b.contact_stiffness_N_per_m) +
                       " N/m (" + b.active_shape + " on " + b.passive_shape + "), mass " +
                       std::to_string(params.geometric.active.buffer.mass_kg) + " kg: h sqrt(k/m) = " +
                       std::to_string(b.h_omega) + ", must be < 2");
    if (mount_.enabled()) {
      const contact::MountStability m = mountStabilityAtRange(params);
      if (!m.stable()) throw PlantError("contact.mount: " + mountStabilityMessage(params, m));
    }
  }
}

std::string mountStabilityMessage(const PlantParams& params, const contact::MountStability& m) {
  const auto g = [](double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", x);
    return std::string(b);
  };
  return "the compliant mount is unstable at its step h = " + g(params.substep_s / std::max(1, params.geometric.mount.substeps)) +
         " s: h omega " + g(m.h_omega) + " (the mount's own " + g(m.h_omega_mount) +
         ", the contact, its friction and the latch on the mounted body " + g(m.h_omega_contact) +
         ", at the sensor's force range shared by the active shapes), must be < 2: raise mass_kg / inertia_kgm2 or "
         "substeps, or soften the mount";
}

namespace {

// The farthest point of a shape from its own frame's origin (a bounding radius): the box's
// half-diagonal, a mesh's farthest vertex, a halfspace's extent (0 without one: see below).
double shapeBound(const contact::ShapeSpec& s) {
  using contact::ShapeType;
  switch (s.type) {
    case ShapeType::kSphere: return s.radius_m;
    case ShapeType::kBox: return 0.5 * s.box_size_m.norm();
    case ShapeType::kCylinder:
    case ShapeType::kCone: return std::hypot(s.radius_m, 0.5 * s.length_m);
    case ShapeType::kCapsule: return s.radius_m + 0.5 * s.length_m;
    case ShapeType::kHalfspace: return s.extent_radius_m;
    case ShapeType::kConeShell: return std::hypot(std::max(s.radius_m, s.throat_radius_m), s.length_m);
    case ShapeType::kMesh: {
      double r = 0.0;
      for (const Vec3& v : contact::loadMesh(s.mesh_file, s.mesh_scale).vertices) r = std::max(r, v.norm());
      return r;
    }
  }
  return 0.0;
}

}  // namespace

contact::MountStability mountStabilityAtRange(const PlantParams& params) {
  const contact::GeometricContactParams& g = params.geometric;
  if (!g.mount.enabled) return {};
  // The contact on the mounted body at the sensor's force range (the plant ends the run beyond
  // it: PlatformMechanics::mountOverload()) shared evenly by the active shapes; each active shape
  // on every passive shape it can touch (a jaw in a V-groove touches both faces) at that share:
  // the tangent stiffness n K^(1/n) F^((n-1)/n) of a power law, its damping (Hunt–Crossley's
  // α F), and the regularised friction's slope μ F / v_ε, at the shape's bounding lever about the
  // mount's centre (its frame's distance + its bounding radius + its prescribed stroke; an active
  // halfspace without an extent: the reach of the passive shape it touches about P's origin).
  // The latch (on the mechanism) at its point's lever.
  const contact::ContactLaw& law = g.law;
  const double n = law.law == contact::NormalLaw::kLinear ? 1.0 : law.exponent;
  const auto n_active = static_cast<double>(g.active.shapes.size());
  const double f_each = params.sensor.range_force_N / std::max(1.0, n_active);
  const Vec3 c = g.mount.frame_in_A.position_m;
  std::vector<contact::MountLoad> loads;
  std::vector<double> passive_bound;
  for (const contact::ShapeSpec& sp : g.passive.shapes) passive_bound.push_back(sp.pose.position_m.norm() + shapeBound(sp) + sp.motion.stroke_m);
  const auto curvature = [](const contact::ShapeSpec& s) {
    if (s.curvature_radius_m > 0.0) return s.curvature_radius_m;
    return s.type == contact::ShapeType::kSphere || s.type == contact::ShapeType::kCapsule ? s.radius_m : 0.0;
  };
  for (const contact::ShapeSpec& sa : g.active.shapes) {
    const double lever_a = (sa.pose.position_m - c).norm() + shapeBound(sa) + sa.motion.stroke_m;
    for (std::size_t q = 0; q < g.passive.shapes.size(); ++q) {
      const contact::ShapeSpec& sp = g.passive.shapes[q];
      if (sa.type == contact::ShapeType::kHalfspace && sp.type == contact::ShapeType::kHalfspace) continue;
      const double K = law.stiffness > 0.0 ? law.stiffness
                                           : contact::hertzStiffness(g.active.material, curvature(sa), g.passive.material, curvature(sp));
      if (!std::isfinite(K) || !(K > 0.0)) continue;
      contact::MountLoad l;
      l.stiffness_N_per_m = n == 1.0 ? K : n * std::pow(K, 1.0 / n) * std::pow(f_each, (n - 1.0) / n);
      l.damping_Ns_per_m = law.law == contact::NormalLaw::kHuntCrossley ? law.hc_alpha_s_per_m * f_each : law.damping_Ns_per_m;
      if (law.friction_mu > 0.0 && law.friction_v_eps_mps > 0.0) l.damping_Ns_per_m += law.friction_mu * f_each / law.friction_v_eps_mps;
      l.lever_m = lever_a;
      if (sa.type == contact::ShapeType::kHalfspace && sa.extent_radius_m <= 0.0) l.lever_m += passive_bound[q];
      loads.push_back(l);
    }
  }
  if (params.latch.enabled) loads.push_back({params.latch.stiffness_N_per_m, params.latch.damping_Ns_per_m, (params.latch.point_in_A - c).norm()});
  return contact::mountStability(g.mount, params.substep_s / std::max(1, g.mount.substeps), loads.data(), loads.size());
}

Pose PlatformMechanics::topForPassiveInActive(const Pose& P_in_A) const {
  return params_.A_in_base * P_in_A * params_.P_in_top.inverse();
}

Pose PlatformMechanics::passiveInActive() const { return A_in_base_inv_ * top_in_base_ * params_.P_in_top; }

void PlatformMechanics::reset(double t_s, const Pose& top_in_base) {
  top_in_base_ = top_in_base;
  sensor_.reset(t_s);
  if (geometric_) geometric_->resetBuffer(t_s);
  latch_.reset();
  mount_.reset();
  mount_overload_ = MountOverload{};
  mount_overload_.limit_N = params_.sensor.range_force_N;
  t_mount_ = t_s;
  // The mount's interpolation starts at the new pose (top_in_base_ is already the new top; and
  // update() at h = 0 evaluates at P itself: no interpolated pose reaches the stateful latch).
  P_prev_ = passiveInActive();
  P_twist_prev_ = Twist{};
  update(t_s, kin_.inverse(top_in_base), LegVector::Zero());
}

void PlatformMechanics::restartSensor(double t_s) {
  // The F/T stream starts where the executive begins its tare on every rig (in process at the
  // first tick, over CAN after the boot rounds): prescribed shape motions count from here.
  if (geometric_) geometric_->setMotionOrigin(t_s);
  sensor_.reset(t_s);
  sensor_.observe(t_s, sensedWrench());
}

void PlatformMechanics::update(double t_s, const LegVector& lengths_m, const LegVector& rates_mps) {
  const FkResult fk = kin_.forward(lengths_m, top_in_base_);
  if (fk.converged) {
    top_in_base_ = fk.top_in_base;
  } else {
    ++fk_failures_;
  }
  // Top twist from leg rates: J [v; w] = Ldot.
  const Mat6 J = kin_.jacobian(top_in_base_);
  const Vec6 twist = J.partialPivLu().solve(Vec6(rates_mps));
  const Vec3 r_P_base = top_in_base_.orientation * params_.P_in_top.position_m;
  const Vec3 v_P_base = twist.head<3>() + twist.tail<3>().cross(r_P_base);
  P_twist_in_A_.linear_mps = A_in_base_inv_.orientation * v_P_base;
  P_twist_in_A_.angular_radps = A_in_base_inv_.orientation * twist.tail<3>();
  if (!mount_.enabled()) {
    wrench_on_A_ = geometric_ ? geometric_->evaluate(t_s, passiveInActive(), P_twist_in_A_).on_active_in_A
                              : contact_.onActive(passiveInActive(), P_twist_in_A_);
    if (params_.latch.enabled) {
      // The capture latch acts beside the contact (its own load path: the locks on the mechanism).
      const Wrench& l = latch_.evaluate(t_s, passiveInActive(), P_twist_in_A_).on_active_in_A;
      wrench_on_A_.force_N += l.force_N;
      wrench_on_A_.torque_Nm += l.torque_Nm;
    }
    sensor_.observe(t_s, wrench_on_A_);
    return;
  }
  // The active mechanism on its compliant mount: the contact (and the latch, on the mechanism)
  // between P and the deflected body A' (A'_in_A from the mount's state before each step), with
  // P's twist relative to the body, in A'; the load moves the body over the step and the sensor
  // reads what the mount transmits. With mount.substeps N > 1 the sub-step is split into N steps,
  // P's pose and twist interpolated linearly (slerp) between the sub-step's ends.
  const Pose P_in_A = passiveInActive();
  const int n = std::max(1, params_.geometric.mount.substeps);
  const double h = t_s > t_mount_ ? (t_s - t_mount_) / n : 0.0;
  for (int j = 1; j <= n; ++j) {
    // Step j advances the body from t_{j-1} to t_j under the load at t_{j-1} (explicit): P and
    // its twist at t_{j-1}, s = (j-1)/n (with h = 0, at reset, P at t_s).
    const double s = h > 0.0 ? static_cast<double>(j - 1) / n : 1.0;
    Pose P_j = P_in_A;
    Twist tw_j = P_twist_in_A_;
    if (s < 1.0) {
      P_j.position_m = P_prev_.position_m + s * (P_in_A.position_m - P_prev_.position_m);
      P_j.orientation = P_prev_.orientation.slerp(s, P_in_A.orientation);
      tw_j.linear_mps = P_twist_prev_.linear_mps + s * (P_twist_in_A_.linear_mps - P_twist_prev_.linear_mps);
      tw_j.angular_radps = P_twist_prev_.angular_radps + s * (P_twist_in_A_.angular_radps - P_twist_prev_.angular_radps);
    }
    const double t_j = h > 0.0 ? t_mount_ + (j - 1) * h : t_s;
    const Pose body_in_A = mount_.bodyInA();
    const Pose A_in_body = body_in_A.inverse();
    const Pose P_in_body = A_in_body * P_j;
    const Twist body_at_P = mount_.pointTwist(P_j.position_m);
    Twist P_twist_in_body;
    P_twist_in_body.linear_mps = A_in_body.orientation * (tw_j.linear_mps - body_at_P.linear_mps);
    P_twist_in_body.angular_radps = A_in_body.orientation * (tw_j.angular_radps - body_at_P.angular_radps);
    Wrench on_body = geometric_->evaluate(t_j, P_in_body, P_twist_in_body).on_active_in_A;
    // The stability check's assumption: the contact force within the sensor's range.
    if (const double f = on_body.force_N.norm(); !(f <= mount_overload_.limit_N)) {
      if (mount_overload_.count == 0) {
        mount_overload_.first_time_s = t_j;
        mount_overload_.first_force_N = f;
      }
      ++mount_overload_.count;
    }
    if (params_.latch.enabled) {
      const Wrench& l = latch_.evaluate(t_j, P_in_body, P_twist_in_body).on_active_in_A;
      on_body.force_N += l.force_N;
      on_body.torque_Nm += l.torque_Nm;
    }
    wrench_on_A_ = transformWrench(on_body, body_in_A);
    mount_.step(h, wrench_on_A_);
  }
  t_mount_ = std::max(t_mount_, t_s);
  P_prev_ = P_in_A;
  P_twist_prev_ = P_twist_in_A_;
  sensor_.observe(t_s, mount_.state().transmitted_in_A);
}

Plant::Plant(const PlantParams& params, const StewartKinematics& kinematics)
    : params_(params), kin_(kinematics), legs_(params.actuator, kinematics.geometry()), mech_(params, kinematics) {
  requirePositive(params.substep_s, "plant.substep_s");
}

void Plant::reset(double t_s, const Pose& top_in_base) {
  legs_.reset(t_s, kin_.inverse(top_in_base));
  mech_.reset(t_s, top_in_base);
}

void Plant::commandLegs(double t_s, const LegVector& target_m) { legs_.command(t_s, target_m); }

void Plant::advance(double t_to_s) {
  while (legs_.time() < t_to_s - kTimeEps) {
    const double t_next = std::min(t_to_s, legs_.time() + params_.substep_s);
    legs_.advance(t_next, params_.substep_s);
    mech_.update(t_next, legs_.position(), legs_.velocity());
  }
}

}  // namespace dockhil::model
