#include "dockhil/config/rig_config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "dockhil/config/contact_config.h"
#include "dockhil/config/online_trim_config.h"
#include "dockhil/model/lost_motion.h"

namespace dockhil::config {
namespace {

using model::Mat3;
using model::Vec3;

model::SecondOrderResponse readResponse(Reader r) {
  model::SecondOrderResponse s;
  s.natural_frequency_hz = r.number("natural_frequency_hz", Range::positive());
  s.damping_ratio = r.number("damping_ratio", Range::positive());
  s.delay_s = r.number("delay_s", Range::nonNegative());
  r.finish();
  return s;
}

/// scenario.approach_ramp_s (at: its location): the ramp shifts the platform's start towards the
/// contact by v·t_r/2 and commands less than the relative motion until it ends, so it is allowed
/// only where the contact provably begins after it: the device contact, closing along z from a
/// gap, the ramp at most half the time to contact (the other half holds the prediction horizon
/// and the platform's settling).
void checkApproachRamp(const RigConfig& cfg, const std::string& at) {
  if (cfg.plant.contact_model != model::ContactModel::kDevice)
    throw ConfigError(at + ": an approach ramp needs contact.model: device (the time to contact of a geometric "
                           "contact is not known before the run)");
  if (cfg.plant.contact.mode == model::ContactMode::kBilateral)
    throw ConfigError(at + ": an approach ramp needs contact.mode: unilateral (a bilateral spring pushes at every z, "
                           "so the ramp's offset of the platform would be a force from the start)");
  const double gap_m = cfg.scenario.initial_P_in_A.position_m.z() - cfg.plant.contact.free_z_m;
  const double vz = cfg.scenario.initial_twist_in_A.linear_mps.z();
  if (gap_m <= 0.0) {
    char msg[160];
    std::snprintf(msg, sizeof msg, ": an approach ramp needs a gap at the start (z %.6g m is not above contact.free_z_m %.6g m)",
                  cfg.scenario.initial_P_in_A.position_m.z(), cfg.plant.contact.free_z_m);
    throw ConfigError(at + msg);
  }
  // The bodies' thrusts shorten the time to contact: bound the relative acceleration along the
  // docking axis by |T_a|/m_a + |T_p|/m_p (either direction; conservative).
  const double a_max = cfg.active.thrust_N.norm() / cfg.active.mass_kg + cfg.passive.thrust_N.norm() / cfg.passive.mass_kg;
  const double closing = std::max(-vz, 0.0);
  if (closing == 0.0 && a_max == 0.0) return;  // opening or at rest along z, no thrust: never reached
  const double t_contact_s =
      a_max > 0.0 ? (-closing + std::sqrt(closing * closing + 2.0 * a_max * gap_m)) / a_max : gap_m / closing;
  if (cfg.scenario.approach_ramp_s > 0.5 * t_contact_s * (1.0 + 1e-9)) {
    char msg[240];
    std::snprintf(msg, sizeof msg,
                  ": %.6g s is more than half the time to contact (%.6g m gap at %.6g m/s, thrust up to %.6g m/s^2: %.6g s)",
                  cfg.scenario.approach_ramp_s, gap_m, closing, a_max, t_contact_s);
    throw ConfigError(at + msg);
  }
}

/// The optional keys of the honest plant (issue 9): per-leg spread and the detailed leg's effects.
/// Absent or neutral: the plain second-order legs of the reference run.
void readLegEffects(Reader& a, model::ActuatorParams& p) {
  if (a.has("per_leg")) {
    Reader pl = a.child("per_leg");
    auto six = [&](const char* key, const Range& range, std::array<double, 6>& out) {
      const auto v = pl.numbers(key, range);
      if (v.size() != 6) pl.fail(key, "expected 6 numbers (legs 1..6), got " + std::to_string(v.size()));
      std::copy(v.begin(), v.end(), out.begin());
    };
    six("natural_frequency_scale", Range::closed(0.2, 5.0), p.spread.frequency_scale);
    six("damping_scale", Range::closed(0.1, 10.0), p.spread.damping_scale);
    six("delay_offset_s", Range::closed(-0.1, 0.1), p.spread.delay_offset_s);
    for (std::size_t i = 0; i < 6; ++i) {
      if (p.delay_s + p.spread.delay_offset_s[i] < 0.0)
        pl.fail("delay_offset_s", "leg " + std::to_string(i + 1) + ": delay_s + delay_offset_s is negative");
    }
    pl.finish();
  }
  auto& e = p.effects;
  if (a.has("resonance")) {
    Reader r = a.child("resonance");
    e.resonance_hz = r.number("frequency_hz", Range::closed(0.0, 1e4));
    e.resonance_damping = r.number("damping_ratio", Range{0.0, 10.0, true, false});
    r.finish();
  }
  if (a.has("friction")) {
    Reader f = a.child("friction");
    e.coulomb_N = f.number("coulomb_N", Range::closed(0.0, 1e5));
    e.viscous_Ns_per_m = f.number("viscous_Ns_per_m", Range::closed(0.0, 1e7));
    f.finish();
  }
  e.backlash_m = a.numberOr("backlash_m", 0.0, Range::closed(0.0, 1e-3));
  e.moving_mass_kg = a.numberOr("moving_mass_kg", 0.0, Range::closed(0.0, 1e4));
  e.payload_kg = a.numberOr("payload_kg", 0.0, Range::closed(0.0, 1e5));
  if ((e.coulomb_N > 0.0 || e.viscous_Ns_per_m > 0.0 || e.payload_kg > 0.0) && !(e.moving_mass_kg > 0.0)) {
    a.fail(a.has("moving_mass_kg") ? "moving_mass_kg" : "",
           "friction and payload_kg need moving_mass_kg > 0 (the moving mass the servo was tuned for)");
  }
}

model::CompensationMode parseMode(Reader& r, const std::string& key, const std::string& text) {
  model::CompensationMode m{};
  if (!model::parseCompensationMode(text, m)) {
    r.fail(key, "expected one of {none, lead, predict, lead+predict}, got '" + text + "'");
  }
  return m;
}

// The dockhil F/T profile's wire (io/ft_sensor.h) carries each axis as an int16 count, and the
// driver reads |counts| >= saturation_counts (the int16 limit) as saturation. The count scale must
// carry the sensor's whole range: range x counts below that limit. Otherwise a reading the sensor
// itself still gives as good is clipped on the wire (fake data) or, at the limit, a saturation
// fault the in-process sensor would never raise.
void checkSensorCountScale(Reader s, const RigConfig& cfg, const std::string& range_force_at,
                           const std::string& range_torque_at) {
  if (cfg.can.sensor.profile != io::FtProfile::kDockhil) return;
  const double limit = static_cast<double>(cfg.can.sensor.saturation_counts);
  const auto check = [&](const char* key, double counts, double range, const std::string& range_at, const char* unit) {
    // A reading at the range rounds to this many counts; it must stay below the saturation count.
    if (std::round(range * counts) < limit) return;
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%g counts per %s in int16 carry only +-%.4g %s (%.0f counts read as saturation), below the sensor's "
                  "range %g %s (%s): a reading beyond would be clipped on the wire; expected %s < %.6g",
                  counts, unit, (limit - 1.0) / counts, unit, limit, range, unit, range_at.c_str(), key,
                  (limit - 0.5) / range);
    s.fail(key, buf);
  };
  check("counts_per_N", cfg.can.sensor.counts_per_N, cfg.plant.sensor.range_force_N, range_force_at, "N");
  check("counts_per_Nm", cfg.can.sensor.counts_per_Nm, cfg.plant.sensor.range_torque_Nm, range_torque_at, "N m");
}

}  // namespace

model::BodyParams readBody(Reader r) {
  model::BodyParams b;
  b.mass_kg = r.number("mass_kg", Range::positive());
  b.inertia_kgm2 = r.mat3("inertia_kgm2");
  const Mat3& J = b.inertia_kgm2;
  if (!J.isApprox(J.transpose(), 1e-12)) r.fail("inertia_kgm2", "expected a symmetric matrix");
  Eigen::SelfAdjointEigenSolver<Mat3> es(J);
  const Vec3 ev = es.eigenvalues();
  if (!(ev.minCoeff() > 0.0)) r.fail("inertia_kgm2", "expected a positive definite matrix (principal moments > 0)");
  // A physical rigid body satisfies the triangle inequality on its principal moments. An
  // assembly's equivalent inertia (parts turning on joints, e.g. a gimbal whose hanger turns only
  // about one axis) need not: `assembly_inertia: true` accepts any positive definite one.
  const bool assembly = r.has("assembly_inertia") && r.boolean("assembly_inertia");
  if (!assembly && ev[0] + ev[1] < ev[2] * (1.0 - 1e-12)) {
    r.fail("inertia_kgm2",
           "principal moments violate the triangle inequality (I1 + I2 >= I3): not a rigid body "
           "(an assembly's equivalent inertia: assembly_inertia: true)");
  }
  b.port_in_body = r.pose("port_in_body");
  b.thrust_N = r.has("thrust_N") ? r.vec3("thrust_N") : Vec3::Zero();
  r.finish();
  return b;
}

RigConfig loadRigConfig(const std::string& path, const std::vector<std::string>& overrides) {
  auto doc = std::make_shared<const Document>(loadDocument(path, overrides));
  Reader root = Reader::root(doc);
  RigConfig cfg;
  cfg.file = path;
  std::string approach_ramp_at;  // where scenario.approach_ramp_s was given (checked with the contact)

  {
    Reader loop = root.child("loop");
    cfg.rate_hz = loop.number("rate_hz", Range::closed(100.0, 4000.0));
    cfg.period_s = 1.0 / cfg.rate_hz;
    cfg.plant.substep_s = std::min(1e-4, cfg.period_s / 10.0);  // the geometric contact's checks need it
    loop.finish();
  }
  {
    Reader sc = root.child("spacecraft");
    cfg.active = readBody(sc.child("active"));
    cfg.passive = readBody(sc.child("passive"));
    if (sc.has("solver")) {
      Reader s = sc.child("solver");
      cfg.dynamics.rel_tol = s.number("rel_tol", Range{1e-15, 1e-3, false, false});
      cfg.dynamics.abs_tol = s.number("abs_tol", Range{1e-18, 1e-3, false, false});
      cfg.dynamics.max_steps_per_tick = s.integer("max_steps_per_tick", Range::closed(10, 1e6));
      s.finish();
    }
    sc.finish();
  }
  {
    Reader s = root.child("scenario");
    cfg.scenario.name = s.string("name");
    cfg.scenario.initial_P_in_A = s.pose("initial_P_in_A");
    Reader tw = s.child("initial_twist_in_A");
    cfg.scenario.initial_twist_in_A.linear_mps = tw.vec3("linear_mps");
    cfg.scenario.initial_twist_in_A.angular_radps = tw.vec3("angular_radps");
    tw.finish();
    cfg.scenario.duration_s = s.number("duration_s", Range{0.0, 3600.0, true, false});
    if (s.has("approach_ramp_s")) {  // optional: 0 (off), the run starts with the velocity step
      cfg.scenario.approach_ramp_s = s.number("approach_ramp_s", Range::closed(0.0, 1.0));
      approach_ramp_at = s.locate("approach_ramp_s");
    }
    s.finish();
  }
  {
    Reader p = root.child("platform");
    const std::string urdf = p.string("urdf");
    // Relative to the file that names it (an included file's key: that file's directory).
    const std::filesystem::path base = std::filesystem::path(doc->fileOf("platform.urdf")).parent_path();
    cfg.platform.urdf_path = std::filesystem::path(urdf).is_absolute() ? urdf : (base / urdf).string();
    auto closures = p.sequenceOfMaps("loop_closures");
    if (closures.size() != model::kNumLegs) {
      p.fail("loop_closures", "expected 6 loop closures (one per leg), got " + std::to_string(closures.size()));
    }
    for (std::size_t i = 0; i < closures.size(); ++i) {
      cfg.platform.closures[i].leg_tip_link = closures[i].string("leg_tip_link");
      cfg.platform.closures[i].top_anchor_link = closures[i].string("top_anchor_link");
      closures[i].finish();
    }
    cfg.platform.max_condition = p.number("max_condition", Range{1.0, 1e9, true, false});
    const std::string mount = p.choice("active_port_mounting", {"mated_at_home", "explicit"});
    cfg.platform.mated_at_home = mount == "mated_at_home";
    if (!cfg.platform.mated_at_home) {
      cfg.plant.A_in_base = p.pose("active_port_in_base");
    }
    cfg.plant.P_in_top = p.pose("passive_port_in_top");
    p.finish();
  }
  {
    Reader a = root.child("actuator");
    cfg.plant.actuator.natural_frequency_hz = a.number("natural_frequency_hz", Range::positive());
    cfg.plant.actuator.damping_ratio = a.number("damping_ratio", Range::positive());
    cfg.plant.actuator.delay_s = a.number("delay_s", Range::closed(0.0, 0.1));
    cfg.plant.actuator.resolution_m = a.number("resolution_m", Range::closed(0.0, 1e-3));
    readLegEffects(a, cfg.plant.actuator);
    if (a.has("following_error")) {
      // The drives' 0x6065/0x6066: the in-process drives and the emulated CANopen ones check it alike.
      // 0x6066 is a whole number of ms: the time out must be one, so both rigs check the same time.
      Reader fe = a.child("following_error");
      const double window = fe.number("window_m", Range{0.0, 1.0, true, false});
      const double timeout = fe.number("timeout_s", Range{1e-3, 65.535, false, false});
      const double ms = timeout * 1e3;
      if (std::abs(ms - std::round(ms)) > 1e-9 * std::max(1.0, ms))
        fe.fail("timeout_s", "expected a whole number of milliseconds (CiA 402 0x6066 is in ms), got " +
                                 std::to_string(ms) + " ms");
      // The window must be below the legs' stroke, or a following error could never be seen.
      // (An unreadable URDF is reported by loadPlatform; the check is then left to it.)
      try {
        const model::StewartGeometry g = model::loadStewartUrdf(cfg.platform.urdf_path, cfg.platform.closures);
        double stroke = std::numeric_limits<double>::infinity();
        for (const model::LegGeometry& leg : g.legs) stroke = std::min(stroke, leg.max_length_m - leg.min_length_m);
        if (!(window < stroke))
          fe.fail("window_m", "expected a window below the legs' stroke " + std::to_string(stroke) + " m (" +
                                  cfg.platform.urdf_path + "), got " + std::to_string(window) + " m");
      } catch (const model::GeometryError&) {
      }
      cfg.plant.actuator.following_error_window_m = window;
      cfg.plant.actuator.following_error_timeout_s = std::round(ms) * 1e-3;
      fe.finish();
    }
    a.finish();
  }
  std::string mount_at;  // contact.mount.mass_kg, for the mount's stability check once the sensor is read
  {
    Reader c = root.child("contact");
    // Optional: the spring–rebound device (the reference) or the mechanisms' geometry (FCL).
    const std::string model = c.has("model") ? c.choice("model", {"device", "geometric"}) : "device";
    if (model == "geometric") {
      cfg.plant.contact_model = model::ContactModel::kGeometric;
      // Mechanism files relative to the file that gave the mechanisms (an included file's: its directory).
      cfg.plant.geometric =
          readGeometricContact(c, std::filesystem::path(doc->fileOf("contact.active")).parent_path().string(),
                               cfg.plant.substep_s);
      if (cfg.plant.geometric.mount.enabled) mount_at = c.child("mount").locate("mass_kg");
    } else {
      const std::string mode = c.choice("mode", {"unilateral", "bilateral"});
      cfg.plant.contact.mode = mode == "unilateral" ? model::ContactMode::kUnilateral : model::ContactMode::kBilateral;
      cfg.plant.contact.stiffness_N_per_m = c.number("stiffness_N_per_m", Range::positive());
      cfg.plant.contact.damping_Ns_per_m = c.number("damping_Ns_per_m", Range::nonNegative());
      cfg.plant.contact.free_z_m = c.number("free_z_m");
    }
    c.finish();
    if (cfg.scenario.approach_ramp_s > 0.0) checkApproachRamp(cfg, approach_ramp_at);
  }
  std::string range_force_at, range_torque_at;  // for the CAN count scale's check
  {
    Reader s = root.child("sensor");
    auto& p = cfg.plant.sensor;
    p.sample_rate_hz = s.number("sample_rate_hz", Range{1.0, 1e5, false, false});
    p.delay_s = s.number("delay_s", Range::closed(0.0, 0.1));
    p.noise_force_N = s.number("noise_force_N", Range::nonNegative());
    p.noise_torque_Nm = s.number("noise_torque_Nm", Range::nonNegative());
    p.quantum_force_N = s.number("quantum_force_N", Range::nonNegative());
    p.quantum_torque_Nm = s.number("quantum_torque_Nm", Range::nonNegative());
    p.range_force_N = s.number("range_force_N", Range::positive());
    p.range_torque_Nm = s.number("range_torque_Nm", Range::positive());
    range_force_at = s.locate("range_force_N");
    range_torque_at = s.locate("range_torque_Nm");
    Reader b = s.child("bias");
    p.bias.force_N = b.vec3("force_N");
    p.bias.torque_Nm = b.vec3("torque_Nm");
    b.finish();
    p.seed = static_cast<std::uint64_t>(s.integer("seed", Range::closed(0, 9.0e15)));
    p.S_in_A = s.pose("sensor_in_active_port");
    if (s.has("mount")) {  // optional: a compliant sensor mount (off: rigid)
      Reader m = s.child("mount");
      p.mount_frequency_hz = m.number("frequency_hz", Range::closed(0.0, 1e5));
      p.mount_damping_ratio = m.number("damping_ratio", Range{0.0, 10.0, true, false});
      m.finish();
    }
    s.finish();
  }
  // The compliant mount's explicit coupling at the sensor's range (PlatformMechanics refuses it too).
  if (const contact::MountStability ms = model::mountStabilityAtRange(cfg.plant); !mount_at.empty() && !ms.stable())
    throw ConfigError(mount_at + ": " + model::mountStabilityMessage(cfg.plant, ms));
  std::string lost_motion_at;  // where compensation.lost_motion.half_width_m is, for the leg-limit check
  {
    Reader c = root.child("compensation");
    auto& p = cfg.compensation;
    p.mode = parseMode(c, "mode", c.string("mode"));
    p.kp = c.number("kp", Range{0.0, 10.0, true, false});
    p.platform = readResponse(c.child("platform"));
    p.target_frequency_hz = c.number("target_frequency_hz", Range::positive());
    p.target_damping_ratio = c.number("target_damping_ratio", Range::positive());
    const std::string pm = c.choice("prewarp_mode", {"fixed", "max-band"});
    if (!model::parsePrewarpMode(pm, p.prewarp_mode)) c.fail("prewarp_mode", "unknown pre-warp mode '" + pm + "'");
    p.prewarp_hz = c.number("prewarp_hz", Range::nonNegative());
    p.predictor_order = static_cast<int>(c.integer("predictor_order", Range::closed(2, 3)));
    // Optional (absent or 0: the raw acceleration and the backward-difference jerk).
    if (c.has("estimator_bandwidth_hz")) {
      p.estimator_bandwidth_hz = c.number("estimator_bandwidth_hz", Range{0.0, 0.2 / cfg.period_s, false, true});
    }
    cfg.compensation_sensor_delay_s = c.number("sensor_delay_s", Range::closed(0.0, 0.1));
    // Optional: what identify measured (calibrate's default --repeats follows it).
    if (c.has("measured_force_noise_N")) cfg.measured_force_noise_N = c.number("measured_force_noise_N", Range::nonNegative());
    const YAML::Node td = doc->root["compensation"]["transport_delay_s"];
    if (td && td.IsScalar() && td.Scalar() == "auto") {
      (void)c.string("transport_delay_s");
      cfg.transport_delay_auto = true;
    } else {
      p.transport_delay_s = c.number("transport_delay_s", Range::closed(0.0, 0.1));
      cfg.transport_delay_auto = false;
    }
    if (c.has("online_trim")) readOnlineTrim(c.child("online_trim"), cfg.period_s, cfg.online_trim);  // optional: off
    cfg.lost_motion.period_s = cfg.period_s;
    if (c.has("lost_motion")) {  // optional: off (docs/identification.md, "lost motion")
      Reader lm = c.child("lost_motion");
      lost_motion_at = lm.locate("half_width_m");
      auto& p_lm = cfg.lost_motion;
      const YAML::Node hw = doc->root["compensation"]["lost_motion"]["half_width_m"];
      if (hw && hw.IsSequence()) {
        const auto v = lm.numbers("half_width_m", Range::closed(0.0, model::kMaxLostMotionHalfWidth_m));
        if (v.size() != 6) lm.fail("half_width_m", "expected one number or 6 (legs 1..6), got " + std::to_string(v.size()));
        std::copy(v.begin(), v.end(), p_lm.half_width_m.begin());
      } else {
        p_lm.half_width_m.fill(lm.number("half_width_m", Range::closed(0.0, model::kMaxLostMotionHalfWidth_m)));
      }
      // The period-tied bound binds only a stage that acts: the reference's block (half width 0)
      // must load at any loop rate.
      const double T_lm = p_lm.any() ? cfg.period_s : 0.0;
      p_lm.transition_s = lm.numberOr("transition_s", p_lm.transition_s, Range{2.0 * T_lm, 1.0, !p_lm.any(), false});
      p_lm.velocity_threshold_mps =
          lm.numberOr("velocity_threshold_mps", p_lm.velocity_threshold_mps, Range{0.0, 1.0, true, false});
      lm.finish();
    }
    c.finish();
  }
  cfg.compensation.period_s = cfg.period_s;
  if (cfg.transport_delay_auto) {
    // What the compensator knows (identified or from data sheets), never the plant's own
    // parameters: the platform's delay in S(s) plus the F/T path's delay as the loop sees it (the
    // newest sample at a tick's read, whole periods old: exactly sensor_delay_s at 1 kHz).
    cfg.compensation.transport_delay_s =
        cfg.compensation.platform.delay_s + model::sampledSensorDelay(cfg.compensation_sensor_delay_s, cfg.period_s);
  }
  {
    Reader v = root.child("validation");
    auto& p = cfg.validation;
    p.max_frequency_error = v.number("max_frequency_error", Range::positive());
    p.max_rebound_error = v.number("max_rebound_error", Range::positive());
    p.contact_threshold_N = v.number("contact_threshold_N", Range::positive());
    p.tare_s = v.number("tare_s", Range::closed(0.0, kMaxTareS));
    p.metrics_fit = v.choice("metrics", {"edges", "fit"}) == "fit";
    Reader sw = v.child("sweep");
    for (const auto& m : sw.strings("modes")) p.sweep_modes.push_back(parseMode(sw, "modes", m));
    p.sweep_kp = sw.numbers("kp", Range{0.0, 10.0, true, false});
    sw.finish();
    v.finish();
  }
  if (root.has("can")) {
    cfg.can = readCanConfig(root.child("can"), cfg.period_s);
    checkSensorCountScale(root.child("can").child("sensor"), cfg, range_force_at, range_torque_at);
    for (const auto& in : busLoadInputs(cfg.can, cfg.rate_hz, cfg.plant.sensor.sample_rate_hz)) {
      const std::string refusal = io::checkBusLoad(io::computeBusLoad(in), cfg.can.bus_load_limit);
      if (!refusal.empty()) throw ConfigError(path + ": can: " + refusal);
    }
  }
  if (root.has("executive")) {
    cfg.executive = readExecConfig(root.child("executive"), std::filesystem::path(doc->fileOf("executive")).parent_path().string(),
                                   cfg.plant.contact_model == model::ContactModel::kGeometric ? &cfg.plant.geometric : nullptr,
                                   platformCollision(cfg));
    if (cfg.executive.realtime.wake_ahead_us * 1e-6 >= 0.5 * cfg.period_s)
      root.child("executive").child("realtime").fail(
          "wake_ahead_us", "expected less than half the loop period (" + std::to_string(0.5e6 * cfg.period_s) +
                               " us at loop.rate_hz " + std::to_string(cfg.rate_hz) + ")");
  }
  if (cfg.lost_motion.any()) {
    // The stage's own motion at a full reversal of the largest leg must leave the legs' limits
    // (executive.safety, defaults when absent) half of their room for the motion it compensates.
    const model::LostMotionInverse lm(cfg.lost_motion);
    const auto& sf = cfg.executive.safety;
    auto refuse = [&](const char* what, double peak, const char* key, double limit) {
      char msg[400];
      std::snprintf(msg, sizeof msg,
                    "compensation.lost_motion.half_width_m (largest %.6g m) with compensation.lost_motion.transition_s "
                    "%.6g s: the offset's peak %s at a reversal, %.6g, exceeds half of executive.safety.%s (%.6g of %.6g)",
                    *std::max_element(cfg.lost_motion.half_width_m.begin(), cfg.lost_motion.half_width_m.end()),
                    cfg.lost_motion.transition_s, what, peak, key, 0.5 * limit, limit);
      throw ConfigError(lost_motion_at + ": " + msg);
    };
    if (lm.peakJerk() > 0.5 * sf.leg_jerk_mps3) refuse("jerk (m/s^3)", lm.peakJerk(), "leg_jerk_mps3", sf.leg_jerk_mps3);
    if (lm.peakAcceleration() > 0.5 * sf.leg_accel_mps2)
      refuse("acceleration (m/s^2)", lm.peakAcceleration(), "leg_accel_mps2", sf.leg_accel_mps2);
  }
  root.finish();
  return cfg;
}

PlatformCollisionSource platformCollision(const RigConfig& cfg) {
  PlatformCollisionSource src;
  src.urdf_path = cfg.platform.urdf_path;
  src.load = [file = cfg.file, urdf = cfg.platform.urdf_path, closures = cfg.platform.closures]() {
    try {
      return model::loadStewartUrdf(urdf, closures).collision;
    } catch (const model::GeometryError& e) {
      throw ConfigError(file + ": platform.urdf: " + e.what());
    }
  };
  return src;
}

std::string uncheckedCollisionNote(const RigConfig& cfg, const model::StewartGeometry& geometry) {
  const SafetyConfig& s = cfg.executive.safety;
  const model::PlatformCollision& pc = geometry.collision;
  std::string note = model::uncheckedCollision(pc, s.frame_platform_links);
  if (!note.empty() && !s.interference) note += "; no interference check is configured (executive.safety.interference)";
  if (!s.interference) return note;
  // A part the check sizes from a key (a size from the URDF that it cannot take, or smaller than
  // the URDF's, would have been refused or is the URDF's): the URDF's <collision> of that part
  // that the check does not take is not checked.
  const std::string key = "executive.safety.interference.";
  const auto add = [&](const std::string& text) { note += (note.empty() ? "" : "; ") + text; };
  const auto part = [&](const std::string& error, const std::string& what, const std::string& keys) {
    if (!error.empty()) {
      add("the interference check sizes " + what + " by " + keys + " and does not check the platform URDF's <collision> there, which it cannot take (" +
          error + ")");
    }
  };
  const auto smaller = [&](double given, double urdf, const std::string& what, const std::string& k) {
    if (urdf > 0.0 && given < urdf) {
      std::ostringstream t;
      t << pc.urdf_path << ": the interference check takes " << what << " as " << key << k << " = " << given
        << " m, less than the URDF's <collision> (" << urdf << " m): the URDF's geometry beyond it is not checked";
      add(t.str());
    }
  };
  part(pc.legs_error, "the legs", key + "leg_radius_m");
  part(pc.top_plate_error, "the top plate", key + "top_plate");
  part(pc.base_plate_error, "the base plate", key + "base_plate");
  if (pc.legs_error.empty()) smaller(s.leg_radius_m, pc.leg_radius_m, "the legs' radius", "leg_radius_m");
  if (pc.top_plate_error.empty()) {
    smaller(s.top_plate_radius_m, pc.top_plate_radius_m, "the top plate's radius", "top_plate.radius_m");
    smaller(s.top_plate_thickness_m, pc.top_plate_thickness_m, "the top plate's thickness", "top_plate.thickness_m");
    if (pc.top_plate_radius_m > 0.0 && s.top_plate_opening_radius_m > 0.0) {
      // The annulus is less than the URDF's solid disc: what the opening cuts out is not checked.
      std::ostringstream t;
      t << pc.urdf_path << ": the interference check cuts a central opening of " << key
        << "top_plate.opening_radius_m = " << s.top_plate_opening_radius_m
        << " m into the top plate, which the URDF's <collision> (a solid cylinder of radius " << pc.top_plate_radius_m
        << " m) does not have: the URDF's geometry inside the opening is not checked";
      add(t.str());
    }
  }
  if (pc.base_plate_error.empty()) {
    smaller(s.base_plate_radius_m, pc.base_plate_radius_m, "the base plate's radius", "base_plate.radius_m");
    smaller(s.base_plate_thickness_m, pc.base_plate_thickness_m, "the base plate's thickness", "base_plate.thickness_m");
  }
  return note;
}

model::StewartGeometry loadPlatform(const RigConfig& cfg) {
  model::StewartGeometry g;
  try {
    g = model::loadStewartUrdf(cfg.platform.urdf_path, cfg.platform.closures);
  } catch (const model::GeometryError& e) {
    throw ConfigError(cfg.file + ": platform.urdf: " + e.what());
  }
  // The separating stop's speed against the leg velocity limit the safety monitor applies
  // (executive.safety.leg_velocity_mps, 0: the URDF's): known only with the URDF. The centring and
  // the separation are translations, so no leg moves faster than the top.
  const auto& mo = cfg.executive.motion;
  if (mo.separation_m > 0.0) {
    double v_leg = cfg.executive.safety.leg_velocity_mps;
    const char* from = "executive.safety.leg_velocity_mps";
    if (!(v_leg > 0.0)) {
      v_leg = g.legs[0].max_velocity_mps;
      for (const auto& leg : g.legs) v_leg = std::min(v_leg, leg.max_velocity_mps);
      from = "the URDF's leg velocity limit (executive.safety.leg_velocity_mps 0)";
    }
    const bool given = mo.separation_speed_mps > 0.0;
    const double v = given ? mo.separation_speed_mps : mo.max_speed_mps;
    if (v > v_leg) {
      char why[320];
      std::snprintf(why, sizeof why, "%s %g m/s (the separating stop's peak speed) is above %s, %g m/s",
                    given ? "executive.motion.separation_speed_mps" : "executive.motion.max_speed_mps (separation_speed_mps absent)",
                    v, from, v_leg);
      throw ConfigError(cfg.file + ": " + why);
    }
  }
  return g;
}

void resolveMounting(RigConfig& cfg, const model::StewartGeometry& geometry) {
  if (cfg.platform.mated_at_home) cfg.plant.A_in_base = geometry.home_top_in_base * cfg.plant.P_in_top;
}

void initialStates(const RigConfig& cfg, model::BodyState& active, model::BodyState& passive) {
  active = model::BodyState{};
  const model::Pose A_in_I = model::Pose{active.position_m, active.attitude} * cfg.active.port_in_body;
  const model::Pose P_in_I = A_in_I * cfg.scenario.initial_P_in_A;
  const model::Pose B2_in_I = P_in_I * cfg.passive.port_in_body.inverse();
  passive.position_m = B2_in_I.position_m;
  passive.attitude = B2_in_I.orientation;
  // The active body is at rest, so A's frame is not rotating: P's inertial velocity is R_IA v_rel.
  const Vec3 w2_I = A_in_I.orientation * cfg.scenario.initial_twist_in_A.angular_radps;
  const Vec3 vP_I = A_in_I.orientation * cfg.scenario.initial_twist_in_A.linear_mps;
  passive.rate_radps = passive.attitude.conjugate() * w2_I;
  passive.velocity_mps = vP_I - w2_I.cross(P_in_I.position_m - passive.position_m);
}

core::DockingModelParams dockingModelParams(const RigConfig& cfg) {
  core::DockingModelParams mp;
  mp.active = cfg.active;
  mp.passive = cfg.passive;
  mp.dynamics = cfg.dynamics;
  mp.compensation = cfg.compensation;
  mp.online_trim = cfg.online_trim;
  mp.lost_motion = cfg.lost_motion;
  mp.A_in_base = cfg.plant.A_in_base;
  mp.P_in_top = cfg.plant.P_in_top;
  mp.S_in_A = cfg.plant.sensor.S_in_A;
  mp.period_s = cfg.period_s;
  mp.max_condition = cfg.platform.max_condition;
  mp.approach_ramp_s = cfg.scenario.approach_ramp_s;
  return mp;
}

model::Pose scenarioStartPose(const RigConfig& cfg, const model::StewartKinematics& kinematics) {
  core::DockingModel dm(dockingModelParams(cfg), kinematics);
  model::BodyState active, passive;
  initialStates(cfg, active, passive);
  return dm.reset(0.0, active, passive);
}

namespace {
/// Serialises the rig-side parameters into one byte string (the case's key).
struct CaseKey {
  std::string key;
  void bytes(const void* p, std::size_t n) { key.append(static_cast<const char*>(p), n); }
  void num(double x) {
    if (x == 0.0) x = 0.0;  // -0 and +0 are one value
    bytes(&x, sizeof x);
  }
  void vec(const Vec3& v) {
    for (int i = 0; i < 3; ++i) num(v[i]);
  }
  void pose(const model::Pose& x) {
    vec(x.position_m);
    model::Quat q = x.orientation.normalized();
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // q and -q are one rotation
    for (double c : {q.w(), q.x(), q.y(), q.z()}) num(c);
  }
  void str(const std::string& s) {
    num(static_cast<double>(s.size()));  // length first: "ab"+"c" differs from "a"+"bc"
    bytes(s.data(), s.size());
  }
  /// A file's content when it can be read (the same file under another path is the same
  /// hardware), its path otherwise.
  void file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      str("path:" + path);
      return;
    }
    std::ostringstream ss;
    ss << in.rdbuf();
    str("content:" + ss.str());
  }
  void shape(const contact::ShapeSpec& sh) {
    num(static_cast<double>(static_cast<int>(sh.type)));
    for (double x : {sh.radius_m, sh.length_m, sh.throat_radius_m, static_cast<double>(sh.segments), sh.mesh_scale,
                     sh.curvature_radius_m, sh.motion.start_s, sh.motion.stroke_m, sh.extent_radius_m, sh.extent_thickness_m})
      num(x);
    vec(sh.box_size_m);
    vec(sh.motion.velocity_mps);
    pose(sh.pose);
    if (sh.type == contact::ShapeType::kMesh) file(sh.mesh_file);
  }
  void mechanism(const contact::MechanismSpec& m) {
    num(static_cast<double>(m.shapes.size()));
    for (const auto& sh : m.shapes) shape(sh);
    num(m.material.youngs_modulus_Pa);
    num(m.material.poisson_ratio);
    const auto& b = m.buffer;
    num(b.enabled ? 1.0 : 0.0);
    if (b.enabled) {
      vec(b.axis);
      vec(b.anchor_m);
      for (double x : {b.stiffness_N_per_m, b.damping_Ns_per_m, b.mass_kg, b.stroke_m}) num(x);
      num(static_cast<double>(b.shapes.size()));
      for (int i : b.shapes) num(static_cast<double>(i));
    }
  }
};
}  // namespace

std::string rigCaseKey(const RigConfig& cfg) {
  CaseKey f;
  const auto& p = cfg.plant;
  f.num(p.contact_model == model::ContactModel::kDevice ? 0.0 : 1.0);
  if (p.contact_model == model::ContactModel::kDevice) {
    f.num(p.contact.mode == model::ContactMode::kUnilateral ? 0.0 : 1.0);
    f.num(p.contact.stiffness_N_per_m);
    f.num(p.contact.damping_Ns_per_m);
    f.num(p.contact.free_z_m);
  } else {
    const auto& g = p.geometric;
    f.mechanism(g.active);
    f.mechanism(g.passive);
    f.num(static_cast<double>(static_cast<int>(g.law.law)));
    for (double x : {g.law.stiffness, g.law.exponent, g.law.damping_Ns_per_m, g.law.hc_alpha_s_per_m, g.law.friction_mu,
                     g.law.friction_v_eps_mps, g.merge_angle_rad})
      f.num(x);
    const auto& m = g.mount;  // the compliant mount changes what the sensor reads and the contact's pose
    f.num(m.enabled ? 1.0 : 0.0);
    if (m.enabled) {
      f.pose(m.frame_in_A);
      f.vec(m.stiffness_N_per_m);
      f.vec(m.stiffness_Nm_per_rad);
      f.vec(m.damping_Ns_per_m);
      f.vec(m.damping_Nms_per_rad);
      f.num(m.mass_kg);
      f.vec(m.inertia_kgm2);
      f.num(static_cast<double>(m.substeps));
    }
  }
  const auto& l = p.latch;
  f.num(l.enabled ? 1.0 : 0.0);
  if (l.enabled) {
    f.vec(l.point_in_A);
    f.vec(l.point_in_P);
    for (double x : {l.radius_m, l.stiffness_N_per_m, l.damping_Ns_per_m, l.release_after_s, l.ramp_s}) f.num(x);
  }
  const auto& a = p.actuator;
  for (double x : {a.natural_frequency_hz, a.damping_ratio, a.delay_s, a.resolution_m, a.following_error_window_m,
                   a.following_error_timeout_s, a.effects.resonance_hz, a.effects.resonance_damping, a.effects.coulomb_N,
                   a.effects.viscous_Ns_per_m, a.effects.backlash_m, a.effects.moving_mass_kg, a.effects.payload_kg})
    f.num(x);
  for (int i = 0; i < 6; ++i) {
    const auto k = static_cast<std::size_t>(i);
    f.num(a.spread.frequency_scale[k]);
    f.num(a.spread.damping_scale[k]);
    f.num(a.spread.delay_offset_s[k]);
  }
  const auto& s = p.sensor;
  for (double x : {s.sample_rate_hz, s.delay_s, s.noise_force_N, s.noise_torque_Nm, s.quantum_force_N,
                   s.quantum_torque_Nm, s.range_force_N, s.range_torque_Nm, s.mount_frequency_hz, s.mount_damping_ratio})
    f.num(x);
  f.vec(s.bias.force_N);
  f.vec(s.bias.torque_Nm);
  f.bytes(&s.seed, sizeof s.seed);
  f.pose(s.S_in_A);
  // The mounting and the platform itself (its URDF's content and the loop closures).
  f.pose(p.A_in_base);
  f.pose(p.P_in_top);
  f.num(p.substep_s);
  f.file(cfg.platform.urdf_path);
  for (const auto& c : cfg.platform.closures) {
    f.str(c.leg_tip_link);
    f.str(c.top_anchor_link);
  }
  f.num(cfg.platform.mated_at_home ? 1.0 : 0.0);
  return std::move(f.key);
}

std::uint32_t rigCaseFingerprintOf(const std::string& key) {
  std::uint32_t h = 2166136261u;  // FNV-1a, 32 bit
  for (const char c : key) h = (h ^ static_cast<unsigned char>(c)) * 16777619u;
  return h;
}

std::uint32_t rigCaseFingerprint(const RigConfig& cfg) { return rigCaseFingerprintOf(rigCaseKey(cfg)); }

std::optional<std::pair<std::size_t, std::size_t>> rigCaseCollision(const std::vector<std::string>& keys) {
  for (std::size_t i = 0; i < keys.size(); ++i)
    for (std::size_t j = i + 1; j < keys.size(); ++j)
      if (keys[i] != keys[j] && rigCaseFingerprintOf(keys[i]) == rigCaseFingerprintOf(keys[j])) return std::pair{i, j};
  return std::nullopt;
}

RigConfig unattendedSession(const RigConfig& cfg, double run_s) {
  RigConfig c = cfg;
  auto& e = c.executive;
  e.commands.auto_arm = true;
  e.commands.auto_start = true;
  e.tare_s = cfg.validation.tare_s;
  // Half the samples of the tare (<= 60 s at <= 1e5 Hz: well inside an int).
  const auto expected = static_cast<int>(std::floor(cfg.validation.tare_s * cfg.plant.sensor.sample_rate_hz * 0.5));
  e.tare_min_samples = cfg.validation.tare_s > 0.0 ? std::max(1, std::min(e.tare_min_samples, expected)) : 0;
  e.run_s = run_s;
  e.exit_when_done = true;
  e.telemetry.url.clear();
  return c;
}

}  // namespace dockhil::config
