// The rig-less multibody reference (model/multibody.h, validation/scenario_multibody.h) against
// independent references: the Hertz impact of a sphere on a plane between two free bodies (peak
// force K δmax^1.5 with δmax = (5 μ v² / (4 K))^(2/5), μ the reduced mass, and the contact
// duration 2 δmax/v ∫0^1 (1 − x^(5/2))^(-1/2) dx ≈ 2.94 δmax/v, computed here by quadrature), the
// conservation of the total linear momentum through a frictionless off-centre impact without
// thrust, and the same Hertz case as a scenario file through the runner (its sub-step halving).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "dockhil/model/multibody.h"
#include "dockhil/validation/scenario_multibody.h"
#include "support/hertz.h"

namespace dockhil::model {
namespace {

using contact::ShapeSpec;
using contact::ShapeType;

constexpr double kE = 210e9, kNu = 0.3, kR = 0.01;

BodyParams body(double m, double port_z) {
  BodyParams b;
  b.mass_kg = m;
  b.inertia_kgm2 = Mat3::Identity() * 0.05 * m;
  b.inertia_kgm2(2, 2) = 0.03 * m;
  b.port_in_body.position_m = Vec3(0.0, 0.0, port_z);
  return b;
}

// A steel sphere of radius kR on the active side at `at` (in A), a steel plane on the passive
// side, its face P's z = 0 facing A (a 1 m box behind it).
MultibodyParams sphereOnPlane(double m1, double m2, const Vec3& at, double mu) {
  MultibodyParams p;
  p.active = body(m1, 0.1);
  p.passive = body(m2, -0.1);
  ShapeSpec s;
  s.name = "ball";
  s.type = ShapeType::kSphere;
  s.radius_m = kR;
  s.pose.position_m = at;
  p.geometry.active.name = "ball";
  p.geometry.active.material = {kE, kNu};
  p.geometry.active.shapes = {s};
  ShapeSpec h;  // a flat box face (the distance query gives its gap; a halfspace has none)
  h.name = "plane";
  h.type = ShapeType::kBox;
  h.box_size_m = Vec3(1.0, 1.0, 0.1);
  h.pose.position_m = Vec3(0.0, 0.0, 0.05);
  p.geometry.passive.name = "plane";
  p.geometry.passive.material = {kE, kNu};
  p.geometry.passive.shapes = {h};
  p.geometry.law.law = contact::NormalLaw::kHertz;
  p.geometry.law.friction_mu = mu;
  return p;
}

// The active body at rest at the origin, the passive with P at `P_in_A` moving at v_P (in A = I) and turning at w.
void start(MultibodyModel& m, const Pose& P_in_A, const Vec3& v_P, const Vec3& w = Vec3::Zero()) {
  BodyState a, p;
  const Pose A_in_I = Pose{a.position_m, a.attitude} * m.params().active.port_in_body;
  const Pose B2 = A_in_I * P_in_A * m.params().passive.port_in_body.inverse();
  p.position_m = B2.position_m;
  p.attitude = B2.orientation;
  p.rate_radps = p.attitude.conjugate() * w;
  p.velocity_mps = v_P - w.cross((A_in_I * P_in_A).position_m - p.position_m);
  m.reset(0.0, a, p);
}

struct Impact {
  double peak_N = 0.0, duration_s = 0.0, v_out_mps = 0.0;
  Vec3 momentum0 = Vec3::Zero(), momentum1 = Vec3::Zero();
  double energy0 = 0.0, energy1 = 0.0;
  double max_momentum_error = 0.0;
};

Impact collide(MultibodyModel& m, double t_max) {
  Impact r;
  r.momentum0 = m.pair().linearMomentum();
  r.energy0 = m.pair().kineticEnergy();
  double t_first = -1.0, t_last = -1.0;
  while (m.time() < t_max) {
    m.step(t_max);
    const double f = m.load().force_N.norm();
    if (f > 0.0) {
      if (t_first < 0.0) t_first = m.time();
      t_last = m.time();
      r.peak_N = std::max(r.peak_N, f);
    } else if (t_first >= 0.0 && m.contactState().gap_m > 1e-6) {
      break;
    }
    r.max_momentum_error = std::max(r.max_momentum_error, (m.pair().linearMomentum() - r.momentum0).norm());
  }
  r.duration_s = t_last - t_first;
  r.v_out_mps = m.relative().twist_in_A.linear_mps.z();
  r.momentum1 = m.pair().linearMomentum();
  r.energy1 = m.pair().kineticEnergy();
  return r;
}

TEST(Multibody, HertzImpactOfTwoFreeBodiesMatchesTheory) {
  const double m1 = 3.0, m2 = 2.0, v = 0.1;
  const double mu = m1 * m2 / (m1 + m2);
  const double e_star = kE / (2.0 * (1.0 - kNu * kNu));
  const double K = 4.0 / 3.0 * e_star * std::sqrt(kR);
  const double d_max = std::pow(5.0 * mu * v * v / (4.0 * K), 0.4);
  const double f_max = K * std::pow(d_max, 1.5);
  const double t_c = 2.0 * testsupport::hertzDurationIntegral() * d_max / v;
  EXPECT_NEAR(t_c / (d_max / v), 2.94, 0.005);
  // The ball's centre on both bodies' axis: a central impact, no rotation.
  MultibodyParams p = sphereOnPlane(m1, m2, Vec3::Zero(), 0.0);
  p.contact_step_s = t_c / 500.0;
  MultibodyModel m(p);
  ASSERT_NEAR(m.geometry().pairStiffness(0, 0), K, 1e-9 * K);
  Pose P;
  P.position_m = Vec3(0.0, 0.0, kR + 2e-4);  // 0.2 mm apart: a free flight first (conservative advancement)
  start(m, P, Vec3(0.0, 0.0, -v));
  const Impact r = collide(m, 0.05);
  EXPECT_NEAR(r.peak_N / f_max, 1.0, 0.01) << "peak " << r.peak_N << " N, theory " << f_max << " N";
  EXPECT_NEAR(r.duration_s / t_c, 1.0, 0.01) << "duration " << r.duration_s << " s, theory " << t_c << " s";
  EXPECT_NEAR(r.v_out_mps / v, 1.0, 1e-3);  // elastic: they separate at the closing speed
  EXPECT_NEAR(r.energy1 / r.energy0, 1.0, 1e-3);
  EXPECT_LT(r.max_momentum_error, 1e-9 * r.momentum0.norm());
  // The free flight before the contact took long sub-steps, the contact the fixed one.
  EXPECT_LT(m.steps(), m.contactSteps() + 200);
  EXPECT_GT(m.steps() - m.contactSteps(), 0);
}

TEST(Multibody, TheMidpointLoadIsSecondOrderInTheSubStep) {
  // The rebound speed of a damped (Hunt–Crossley) impact has no closed form; its error against a
  // fine run falls by ~4 per halving of the sub-step (second order; a load held from the start
  // of the sub-step would halve it).
  auto rebound = [](double h) {
    MultibodyParams p = sphereOnPlane(3.0, 2.0, Vec3::Zero(), 0.0);
    p.geometry.law.law = contact::NormalLaw::kHuntCrossley;
    p.geometry.law.hc_alpha_s_per_m = 1.5;  // e ≈ 0.9 at 0.1 m/s
    p.contact_step_s = h;
    MultibodyModel m(p);
    Pose P;
    P.position_m = Vec3(0.0, 0.0, kR + 1e-6);
    start(m, P, Vec3(0.0, 0.0, -0.1));
    return collide(m, 0.01).v_out_mps;
  };
  const double t_c = 4.6e-4;  // the Hertz duration of the first test, near enough
  const double ref = rebound(t_c / 4000.0);
  const double e1 = std::abs(rebound(t_c / 50.0) - ref), e2 = std::abs(rebound(t_c / 100.0) - ref),
               e3 = std::abs(rebound(t_c / 200.0) - ref);
  EXPECT_LT(ref, 0.0995);  // damped: slower than the impact
  EXPECT_GT(e1 / e2, 3.0) << e1 << " " << e2 << " " << e3;
  EXPECT_GT(e2 / e3, 3.0) << e1 << " " << e2 << " " << e3;
}

TEST(Multibody, FrictionlessOffCentreImpactConservesTheTotalLinearMomentum) {
  // Off the axis, with a lateral and an angular relative velocity: the bodies turn and slide, the
  // normal is tilted; no friction, no thrust: the total linear momentum of the pair is constant.
  MultibodyParams p = sphereOnPlane(12.9, 2.0, Vec3(0.04, -0.03, 0.0), 0.0);
  p.contact_step_s = 2e-7;
  MultibodyModel m(p);
  Pose P;
  P.orientation = Quat(Eigen::AngleAxisd(0.05, Vec3(1.0, 1.0, 0.0).normalized()));
  // The tilted plane (through P's origin, normal P's z) 10 µm from the ball: n·(p − c) = R + gap.
  const Vec3 c(0.04, -0.03, 0.0), n = P.orientation * Vec3::UnitZ();
  const double px = 0.01, py = 0.005;
  P.position_m = Vec3(px, py, c.z() + (kR + 1e-5 - n.x() * (px - c.x()) - n.y() * (py - c.y())) / n.z());
  start(m, P, Vec3(0.02, -0.01, -0.1), Vec3(0.1, -0.2, 0.3));
  const Vec3 v2_before = m.pair().passive().velocity_mps;
  const Impact r = collide(m, 0.02);
  ASSERT_GT(r.peak_N, 10.0);  // it did collide
  EXPECT_LT(r.max_momentum_error, 1e-9 * r.momentum0.norm())
      << "momentum " << r.momentum0.transpose() << " -> " << r.momentum1.transpose();
  // The impact changed each body's momentum by far more than that.
  EXPECT_GT((m.pair().passive().velocity_mps - v2_before).norm(), 0.05);
  EXPECT_GT(m.pair().passive().rate_radps.norm(), 0.0);
  EXPECT_NEAR(r.energy1 / r.energy0, 1.0, 1e-3);  // elastic and frictionless
}

TEST(Multibody, BadStepsAreRefused) {
  MultibodyParams p = sphereOnPlane(1.0, 1.0, Vec3::Zero(), 0.0);
  p.contact_step_s = 0.0;
  EXPECT_THROW(MultibodyModel{p}, MultibodyError);
  p.contact_step_s = 1e-4;
  p.max_step_s = 1e-5;
  EXPECT_THROW(MultibodyModel{p}, MultibodyError);
}

}  // namespace
}  // namespace dockhil::model

namespace dockhil::validation {
namespace {

/// The Hertz impact of a steel ball (10 mm, on the active port's axis) on a steel plane (the
/// passive's), 0.2 mm apart and closing at 0.1 m/s, as a scenario file's body after its name.
const char* const kHertzImpactScenario =
    "rig: " DOCKHIL_SOURCE_DIR "/config/validation.yaml\n"
    "spacecraft:\n"
    "  active: {mass_kg: 3.0, inertia_kgm2: [[0.15, 0, 0], [0, 0.15, 0], [0, 0, 0.09]],\n"
    "           port_in_body: {position_m: [0, 0, 0.1]}}\n"
    "  passive: {mass_kg: 2.0, inertia_kgm2: [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.06]],\n"
    "            port_in_body: {position_m: [0, 0, -0.1]}}\n"
    "initial:\n"
    "  P_in_A: {position_m: [0.0, 0.0, 0.0102]}\n"
    "  twist_in_A: {linear_mps: [0.0, 0.0, -0.1], angular_radps: [0.0, 0.0, 0.0]}\n"
    "duration_s: 0.006\n"
    "contact:\n"
    "  model: geometric\n"
    "  law: {type: hertz}\n"
    "  active: {name: ball, material: {youngs_modulus_Pa: 210e9, poisson_ratio: 0.3},\n"
    "           shapes: [{name: ball, type: sphere, radius_m: 0.01}]}\n"
    "  passive: {name: plane, material: {youngs_modulus_Pa: 210e9, poisson_ratio: 0.3},\n"
    "            shapes: [{name: plane, type: halfspace, pose: {rpy_rad: [3.141592653589793, 0, 0]}}]}\n";

TEST(ScenarioMultibody, HertzScenarioFileGivesTheTheorysPeakWithAVerifiedStep) {
  // The same two bodies as a scenario file (a steel ball on the active port's axis, a steel
  // plane on the passive's, 0.1 m/s closing), through the runner and its sub-step halving.
  const auto dir = std::filesystem::temp_directory_path() / ("dockhil_test_multibody_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "hertz.yaml").string();
  std::ofstream(file) << "name: hertz\nsource: test\n" << kHertzImpactScenario;
  const ScenarioSpec spec = loadScenario(file);
  MultibodyOptions o;
  o.contact_step_s = 4e-6;
  const ScenarioResult r = runScenarioMultibody(spec, o, true);
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  EXPECT_EQ(r.backend, "multibody");
  const double mu = 1.2, v = 0.1, K = 4.0 / 3.0 * 210e9 / (2.0 * 0.91) * std::sqrt(0.01);
  const double f_max = K * std::pow(std::pow(5.0 * mu * v * v / (4.0 * K), 0.4), 1.5);
  EXPECT_NEAR(r.quantities.at("peak_contact_force_N") / f_max, 1.0, 0.01);
  EXPECT_LT(r.quantities.at("multibody_peak_change"), 0.01);
  EXPECT_DOUBLE_EQ(r.quantities.at("multibody_step_s") * 2.0, r.quantities.at("multibody_coarse_step_s"));
  // After the elastic impact they separate at the closing speed.
  EXPECT_NEAR(r.quantities.at("final_speed_mps") / v, 1.0, 1e-3);
  // Series per loop period (1 ms), no platform.
  EXPECT_EQ(r.series.t_s.size(), 7u);
  EXPECT_TRUE(r.series.leg_m.empty());
  std::filesystem::remove_all(dir);
}

TEST(ScenarioMultibody, TheRigReproducesTheReferenceOfSeed001Condition2) {
  // A second method for the whole rig: the in-process HIL run of a shipped scenario (platform,
  // legs, sensor, compensation, executive) against the rig-less reference of the same file (the
  // bodies and the contact alone). The rig reproduces the capture and its loads within 2 %.
  ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition2.yaml");
  const ScenarioResult ref = runScenarioMultibody(spec, {}, false);
  ASSERT_TRUE(ref.failure.empty()) << ref.failure;
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  const ScenarioResult hil = runScenario(spec, kin, false);
  ASSERT_TRUE(hil.captured && ref.captured);
  EXPECT_NEAR(hil.capture_time_s, ref.capture_time_s, 0.003);
  for (const char* q : {"peak_contact_force_N", "peak_buffer_force_N", "peak_contact_torque_Nm", "peak_true_latch_force_N"})
    EXPECT_NEAR(hil.quantities.at(q) / ref.quantities.at(q), 1.0, 0.02) << q << ": rig " << hil.quantities.at(q) << ", reference "
                                                                         << ref.quantities.at(q);
}

// The sub-step halving checks the whole run's peak, not only the approach's: the Hertz impact of
// the test above made wholly an after-capture load (a 1 m capture radius: captured at the first
// sub-step, long before the contact, end_after_s past the impact), so that peak_contact_force_N
// (up to capture) is 0 at every sub-step and only peak_contact_force_whole_run_N carries the
// impact. Started at a sub-step too coarse for the 0.46 ms contact (1.6e-4 s, 3 sub-steps in
// it), the halving must go on until the whole run's peak is converged: within 1 % of the
// theory's K dmax^1.5 = 956.1 N (mu 1.2 kg, 0.1 m/s, steel ball of 10 mm on a steel plane;
// measured: 2e-5 s after 3 halvings, 0.11 % below). A check that left the whole run's peak out
// would accept the first halving (the approach's change is 0), 8e-5 s, whose peak is 4.7 %
// below the theory (checked here on that run alone).
TEST(ScenarioMultibody, TheHalvingConvergesTheWholeRunsPeakWhereOnlyItCarriesTheImpact) {
  const auto dir = std::filesystem::temp_directory_path() / ("dockhil_test_multibody_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "hertz_after_capture.yaml").string();
  std::ofstream(file) << "name: hertz after capture\nsource: test\n" << kHertzImpactScenario
                      << "capture: {point_in_A: [0, 0, 0], point_in_P: [0, 0, 0], radius_m: 1.0, end_after_s: 0.006}\n";
  const ScenarioSpec spec = loadScenario(file);
  const double mu = 1.2, v = 0.1, K = 4.0 / 3.0 * 210e9 / (2.0 * 0.91) * std::sqrt(0.01);
  const double f_max = K * std::pow(std::pow(5.0 * mu * v * v / (4.0 * K), 0.4), 1.5);
  MultibodyOptions o;
  o.contact_step_s = 1.6e-4;  // 3 sub-steps in the contact
  const ScenarioResult r = runScenarioMultibody(spec, o, false);
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  const auto& q = r.quantities;
  ASSERT_TRUE(r.captured);
  EXPECT_LT(q.at("capture_time_s"), 1e-3);  // long before the contact (0.2 mm apart at 0.1 m/s: 2 ms)
  EXPECT_EQ(q.at("peak_contact_force_N"), 0.0);  // the approach carries no load at any sub-step
  EXPECT_NEAR(q.at("peak_force_after_capture_N"), q.at("peak_contact_force_whole_run_N"), 1e-12 * f_max);
  EXPECT_NEAR(q.at("peak_contact_force_whole_run_N") / f_max, 1.0, 0.01)
      << "whole-run peak " << q.at("peak_contact_force_whole_run_N") << " N at sub-step " << q.at("multibody_step_s")
      << " s, theory " << f_max << " N";
  EXPECT_LT(q.at("multibody_peak_change"), o.tolerance);
  EXPECT_GT(q.at("multibody_peak_change"), 0.0);  // the change is the whole run's (the approach's is 0)
  const double whole = q.at("peak_contact_force_whole_run_N"), coarse = q.at("multibody_coarse_peak_contact_force_whole_run_N");
  EXPECT_NEAR(q.at("multibody_peak_change"), std::abs(whole - coarse) / whole, 1e-12);
  EXPECT_LT(q.at("multibody_step_s"), 0.5 * o.contact_step_s);  // more than one halving
  // The reference for "the first halving's peak is off": that run alone, as a one-halving search
  // would have returned it (its own check against a finer run is not what is asked here).
  MultibodyOptions one = o;
  one.max_halvings = 1;
  one.tolerance = 1.0;  // accept the first halving whatever it changed
  const ScenarioResult first = runScenarioMultibody(spec, one, false);
  ASSERT_TRUE(first.failure.empty()) << first.failure;
  EXPECT_GT(std::abs(first.quantities.at("peak_contact_force_whole_run_N") / f_max - 1.0), 0.01)
      << "the construction needs a first halving whose whole-run peak is off: " << first.quantities.at("peak_contact_force_whole_run_N");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dockhil::validation
