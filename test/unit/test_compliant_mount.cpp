// The six-axis compliant mount of the active mechanism (contact/compliant_mount.h) against
// analytic references: a static force and a static torque in a rotated, offset mount frame give
// the deflection R K^-1 R^T F and the rotation R K_r^-1 R^T T (the frame built by hand from
// axis-angle products), and the transmitted wrench equals the load; the free vibration of the
// mounted mass at sqrt(k/m) and sqrt(k_r/I) per axis of M, and its damping ratio by the
// logarithmic decrement; the energy of an undamped mount with all six axes excited (gyroscopic
// coupling included) bounded by h ω without drift; refusals; no allocation in the step. And the
// mount in the plant (model::PlatformMechanics): a sphere pressed on the mounted face settles at
// the series spring's force, the sensor reading the transmitted wrench, equal to the contact's,
// without allocating.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "dockhil/contact/compliant_mount.h"
#include "dockhil/contact/geometric_contact.h"
#include "dockhil/model/plant.h"
#include "dockhil/sim/plant_rig.h"
#include "support/alloc_counter.h"
#include "support/hand_platform.h"

namespace dockhil::contact {
namespace {

using model::Mat3;

// M: turned by hand about three axes and offset from A's origin.
Mat3 handRotation() {
  return (Eigen::AngleAxisd(1.1, Vec3::UnitZ()) * Eigen::AngleAxisd(-0.5, Vec3::UnitY()) * Eigen::AngleAxisd(0.3, Vec3::UnitX()))
      .toRotationMatrix();
}

CompliantMountParams params(double zeta) {
  CompliantMountParams p;
  p.enabled = true;
  p.frame_in_A.position_m = Vec3(0.01, -0.02, 0.05);
  p.frame_in_A.orientation = model::Quat(handRotation());
  p.stiffness_N_per_m = Vec3(1000.0, 2000.0, 3000.0);
  p.stiffness_Nm_per_rad = Vec3(50.0, 80.0, 120.0);
  p.mass_kg = 0.5;
  p.inertia_kgm2 = Vec3(0.004, 0.005, 0.006);
  for (int i = 0; i < 3; ++i) {
    p.damping_Ns_per_m[i] = 2.0 * zeta * std::sqrt(p.stiffness_N_per_m[i] * p.mass_kg);
    p.damping_Nms_per_rad[i] = 2.0 * zeta * std::sqrt(p.stiffness_Nm_per_rad[i] * p.inertia_kgm2[i]);
  }
  return p;
}

// The plant's contact for the in-plant tests: a half-space face on the mounted body (A) and a
// 50 mm ball on P, its centre at (ball_x, 0, 0.05) in P, under a linear law of 1e5 N/m; P half a
// turn about x, 0.3 m above the top at home, so that the ball faces the face.
void faceAndBall(model::PlantParams& pp, const model::StewartKinematics& kin, double ball_x = 0.0) {
  pp.P_in_top.position_m = Vec3(0, 0, 0.3);
  pp.P_in_top.orientation = model::Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX()));
  pp.A_in_base = kin.geometry().home_top_in_base * pp.P_in_top;
  pp.contact_model = model::ContactModel::kGeometric;
  ShapeSpec face;
  face.name = "face";
  face.type = ShapeType::kHalfspace;
  ShapeSpec ball;
  ball.name = "ball";
  ball.type = ShapeType::kSphere;
  ball.radius_m = 0.05;
  ball.pose.position_m = Vec3(ball_x, 0.0, 0.05);
  pp.geometric.active = {"active", {face}, {}, {}};
  pp.geometric.passive = {"passive", {ball}, {}, {}};
  pp.geometric.law.law = NormalLaw::kLinear;
  pp.geometric.law.stiffness = 1e5;
}

// A load on the body: force F through the body's centre and a couple T.
Wrench loadAtCentre(const CompliantMount& m, const Vec3& F, const Vec3& T) {
  const Vec3 centre = m.params().frame_in_A.position_m + m.state().displacement_m;
  return {F, T + centre.cross(F)};
}

TEST(CompliantMount, StaticForceAndTorqueDeflectTheRotatedMountByItsStiffnessPerAxis) {
  CompliantMount mount(params(1.0));  // critically damped per axis
  const Mat3 R = handRotation();
  const Vec3 F(30.0, -12.0, 45.0), T(0.8, 1.5, -2.0);
  for (int k = 0; k < 40000; ++k) mount.step(1e-4, loadAtCentre(mount, F, T));  // 4 s: > 60 time constants
  const MountState& s = mount.state();
  const Vec3 u_expected = R * (R.transpose() * F).cwiseQuotient(Vec3(1000.0, 2000.0, 3000.0));
  const Vec3 th_expected = R * (R.transpose() * T).cwiseQuotient(Vec3(50.0, 80.0, 120.0));
  EXPECT_LT((s.displacement_m - u_expected).norm(), 1e-9 * u_expected.norm());
  EXPECT_LT((s.rotation_rad - th_expected).norm(), 1e-9 * th_expected.norm());
  // In the unrotated frame the deflection would differ by far more than the tolerance.
  EXPECT_GT((s.displacement_m - F.cwiseQuotient(Vec3(1000.0, 2000.0, 3000.0))).norm(), 1e-3);
  // At rest the mount transmits the load, about A's origin.
  const Wrench w = loadAtCentre(mount, F, T);
  EXPECT_LT((s.transmitted_in_A.force_N - w.force_N).norm(), 1e-9 * F.norm());
  EXPECT_LT((s.transmitted_in_A.torque_Nm - w.torque_Nm).norm(), 1e-9 * w.torque_Nm.norm());
  // The body pose: its centre displaced by u, turned by θ about it.
  const Pose B = mount.bodyInA();
  const Vec3 c = mount.params().frame_in_A.position_m;
  EXPECT_LT((B * c - (c + s.displacement_m)).norm(), 1e-15);
  EXPECT_LT((model::rotationVector(B.orientation) - s.rotation_rad).norm(), 1e-12);
}

// Period of a free oscillation from its upward zero crossings (linear interpolation).
double periodOf(const std::vector<double>& x, double h) {
  std::vector<double> crossings;
  for (std::size_t i = 1; i < x.size(); ++i)
    if (x[i - 1] < 0.0 && x[i] >= 0.0) crossings.push_back((static_cast<double>(i) - 1.0 + x[i - 1] / (x[i - 1] - x[i])) * h);
  if (crossings.size() < 2) return 0.0;
  return (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
}

TEST(CompliantMount, ARotatingBodysPointMovesWithOmegaCrossR) {
  // The mounted (active) body turning: the velocity of its material point at p is v_c + w x
  // (p - c) (c its centre), what the contact on a rotating active takes as the active point's
  // velocity. From rest, one undamped step h under a pure torque T about z: w = h T / I_z (the
  // spring holds nothing yet, no gyroscopic term at rest), the centre stays at rest.
  CompliantMountParams p;
  p.enabled = true;
  p.frame_in_A.position_m = Vec3(0.05, 0.0, 0.2);  // c, axes those of A
  p.stiffness_N_per_m = Vec3(1000.0, 1000.0, 1000.0);
  p.stiffness_Nm_per_rad = Vec3(50.0, 50.0, 50.0);
  p.mass_kg = 0.5;
  p.inertia_kgm2 = Vec3(0.02, 0.03, 0.04);
  CompliantMount m(p);
  Wrench load;
  load.torque_Nm = Vec3(0.0, 0.0, 0.4);
  m.step(1e-3, load);
  ASSERT_NEAR(m.state().rate_radps.z(), 1e-3 * 0.4 / 0.04, 1e-15);  // 0.01 rad/s
  // A point 0.3 m from c along +y moves along -x at 0.01 x 0.3 = 3 mm/s; one along +x, along +y.
  const Twist ty = m.pointTwist(Vec3(0.05, 0.3, 0.2));
  EXPECT_NEAR(ty.linear_mps.x(), -0.003, 1e-12);
  EXPECT_NEAR(ty.linear_mps.y(), 0.0, 1e-12);
  EXPECT_NEAR(ty.linear_mps.z(), 0.0, 1e-12);
  const Twist tx = m.pointTwist(Vec3(0.25, 0.0, 0.2));
  EXPECT_NEAR(tx.linear_mps.x(), 0.0, 1e-12);
  EXPECT_NEAR(tx.linear_mps.y(), 0.002, 1e-12);
  EXPECT_NEAR(tx.angular_radps.z(), 0.01, 1e-15);
}

TEST(CompliantMount, FreeVibrationAtSqrtKOverMPerAxisAndItsDampingRatio) {
  const double h = 1e-4;
  const Mat3 R = handRotation();
  for (int axis = 0; axis < 6; ++axis) {
    CompliantMount mount(params(0.0));
    const CompliantMountParams& p = mount.params();
    const bool rot = axis >= 3;
    const int i = axis % 3;
    // A step load along / about M's axis i, released after the body has settled statically... here
    // simply an impulse: one step of a large load, then free.
    Vec3 dir = R.col(i);
    const double k = rot ? p.stiffness_Nm_per_rad[i] : p.stiffness_N_per_m[i];
    const double m = rot ? p.inertia_kgm2[i] : p.mass_kg;
    const Wrench kick = rot ? loadAtCentre(mount, Vec3::Zero(), 1e3 * dir) : loadAtCentre(mount, 1e3 * dir, Vec3::Zero());
    mount.step(h, kick);
    std::vector<double> x;
    for (int n = 0; n < 60000; ++n) {
      mount.step(h, loadAtCentre(mount, Vec3::Zero(), Vec3::Zero()));
      x.push_back(dir.dot(rot ? mount.state().rotation_rad : mount.state().displacement_m));
    }
    const double T_expected = 2.0 * M_PI / std::sqrt(k / m);
    EXPECT_NEAR(periodOf(x, h) / T_expected, 1.0, 1e-5) << "axis " << axis;
  }
  // Damped (ζ = 0.05): the decrement of successive maxima ln(x_n / x_n+1) = 2π ζ / sqrt(1 − ζ²)
  // and the period 2π / (ω sqrt(1 − ζ²)), along M's y.
  const double zeta = 0.05;
  CompliantMount mount(params(zeta));
  const Vec3 dir = R.col(1);
  mount.step(h, loadAtCentre(mount, 1e3 * dir, Vec3::Zero()));
  std::vector<double> x;
  for (int n = 0; n < 30000; ++n) {
    mount.step(h, loadAtCentre(mount, Vec3::Zero(), Vec3::Zero()));
    x.push_back(dir.dot(mount.state().displacement_m));
  }
  std::vector<double> peaks;
  for (std::size_t n = 1; n + 1 < x.size(); ++n)
    if (x[n] > x[n - 1] && x[n] >= x[n + 1] && x[n] > 0.0) peaks.push_back(x[n]);
  ASSERT_GE(peaks.size(), 6u);
  const double decrement = std::log(peaks[1] / peaks[5]) / 4.0;
  EXPECT_NEAR(decrement / (2.0 * M_PI * zeta / std::sqrt(1.0 - zeta * zeta)), 1.0, 2e-3);
  // The implicit damper's first-order error in the frequency is below h 2ζω (6e-4 here).
  const double w = std::sqrt(2000.0 / 0.5);
  EXPECT_NEAR(periodOf(x, h) / (2.0 * M_PI / (w * std::sqrt(1.0 - zeta * zeta))), 1.0, h * 2.0 * zeta * w);
}

TEST(CompliantMount, UndampedEnergyIsConservedWithAllSixAxesExcited) {
  const double h = 1e-4;
  CompliantMount mount(params(0.0));
  mount.step(h, loadAtCentre(mount, Vec3(400.0, -300.0, 500.0), Vec3(8.0, -5.0, 6.0)));
  const double E0 = mount.state().energy_J;
  ASSERT_GT(E0, 0.0);
  const MountFrequencies f = mountFrequencies(mount.params());
  const double hw = h * std::max(f.translation_radps.maxCoeff(), f.rotation_radps.maxCoeff());  // 0.014
  double worst = 0.0, last = 0.0;
  for (int n = 0; n < 200000; ++n) {  // 20 s: > 200 periods of the slowest axis
    mount.step(h, loadAtCentre(mount, Vec3::Zero(), Vec3::Zero()));
    last = mount.state().energy_J / E0 - 1.0;
    worst = std::max(worst, std::abs(last));
  }
  // Symplectic Euler: bounded by h ω, no drift (explicit Euler would grow by e^(ω² h t) ≈ e^40 here).
  EXPECT_LT(worst, hw);
  EXPECT_LT(std::abs(last), hw);
}

TEST(CompliantMount, RefusesBadParametersAndDisabledIsRigid) {
  CompliantMountParams bad = params(0.1);
  bad.stiffness_N_per_m.y() = 0.0;
  EXPECT_THROW(CompliantMount{bad}, ContactError);
  bad = params(0.1);
  bad.inertia_kgm2 = Vec3(0.001, 0.001, 0.01);  // triangle inequality
  EXPECT_THROW(CompliantMount{bad}, ContactError);
  bad = params(0.1);
  bad.damping_Nms_per_rad.x() = -1.0;
  EXPECT_THROW(CompliantMount{bad}, ContactError);
  bad = params(0.1);
  bad.mass_kg = 0.0;
  EXPECT_THROW(CompliantMount{bad}, ContactError);
  CompliantMount off(CompliantMountParams{});
  off.step(1e-4, Wrench{Vec3(1.0, 2.0, 3.0), Vec3::Zero()});
  EXPECT_EQ(off.state().displacement_m, Vec3::Zero());
  EXPECT_EQ(off.bodyInA().position_m, Vec3::Zero());
  // Stability: one figure for the mount's own stiffness and the loads, a load at lever r moving
  // its point through the translation and the rotation: w = 1/m + r²/I_min = 2 + 2.5 = 4.5.
  const double w_mount2 = 120.0 / 0.006;  // the stiffest axis, k_r z / I_z
  const MountLoad stiff{1e8, 0.0, 0.1};
  const MountStability s = mountStability(params(0.0), 1e-4, &stiff, 1);
  EXPECT_NEAR(s.h_omega_contact, 1e-4 * std::sqrt(1e8 * 4.5), 1e-12);  // 2.12: unstable (translation 1.41, rotation 1.58 apart)
  EXPECT_NEAR(s.h_omega_mount, 1e-4 * std::sqrt(w_mount2), 1e-12);
  EXPECT_NEAR(s.h_omega, 1e-4 * std::sqrt(w_mount2 + 1e8 * 4.5), 1e-12);
  EXPECT_FALSE(s.stable());
  const MountLoad softer{4e7, 0.0, 0.1};  // 1e-8 (2e4 + 1.8e8) = 1.8002: 1.34
  EXPECT_NEAR(mountStability(params(0.0), 1e-4, &softer, 1).h_omega, std::sqrt(1.8002), 1e-12);
  EXPECT_TRUE(mountStability(params(0.0), 1e-4, &softer, 1).stable());
  // A damper adds 2 h c w: 2500 N s/m at 0.1 m: 1.8002 + 2e-4 2500 4.5 = 4.0502: unstable.
  const MountLoad damped{4e7, 2500.0, 0.1};
  EXPECT_NEAR(mountStability(params(0.0), 1e-4, &damped, 1).h_omega, std::sqrt(4.0502), 1e-12);
  EXPECT_FALSE(mountStability(params(0.0), 1e-4, &damped, 1).stable());
  // Two loads add (a jaw on both faces of a groove): 2 x 1.8 = 3.6 + 2e-4: 1.897, stable; three not.
  const MountLoad two[] = {softer, softer}, three[] = {softer, softer, softer};
  EXPECT_NEAR(mountStability(params(0.0), 1e-4, two, 2).h_omega, std::sqrt(3.6002), 1e-12);
  EXPECT_TRUE(mountStability(params(0.0), 1e-4, two, 2).stable());
  EXPECT_FALSE(mountStability(params(0.0), 1e-4, three, 3).stable());
}

// A second method for the bound: the mount (its own springs soft) with a bilateral spring k from a
// fixed anchor to a point of the body at lever r along M's y (a pull along M's z turns it about
// M's x, the smallest moment), stepped directly at h. The coupled translation–rotation mode's
// eigenvalue is k (1/m + r²/I_x): symplectic Euler stays bounded below h ω = 2 and grows
// geometrically above. The check's verdict agrees with the simulated boundedness on both sides,
// just below and just above the bound (where the old translation-or-rotation figure read 1.53,
// "stable", for a divergent case).
TEST(CompliantMount, StabilityVerdictAgreesWithTheSteppedBodyOnBothSidesOfTheBound) {
  const CompliantMountParams p = params(0.0);
  const Mat3 R = handRotation();
  const double h = 1e-4, r = 0.1;
  const double w = 1.0 / p.mass_kg + r * r / p.inertia_kgm2.x();
  const Vec3 c = p.frame_in_A.position_m;
  const Vec3 point0 = c + r * R.col(1);
  for (const double target : {1.9, 1.98, 2.02, 2.1}) {
    const MountLoad load{(target * target / (h * h) - 120.0 / 0.006) / w, 0.0, r};
    const bool verdict = mountStability(p, h, &load, 1).stable();
    CompliantMount mount(p);
    const Vec3 anchor = point0 + 1e-9 * R.col(2);  // the spring stretched by 1 nm along M's z
    double peak = 0.0;
    for (int k = 0; k < 2000 && std::isfinite(peak); ++k) {  // 0.2 s
      const Vec3 point = mount.bodyInA() * point0;
      const Vec3 F = -load.stiffness_N_per_m * (point - anchor);
      mount.step(h, Wrench{F, point.cross(F)});
      peak = std::max(peak, (point - point0).norm());
    }
    const bool bounded = std::isfinite(peak) && peak < 1e-6;  // 1000 x the initial stretch
    EXPECT_EQ(verdict, bounded) << "h omega " << target << ": peak " << peak << " m";
    EXPECT_EQ(verdict, target < 2.0) << target;
  }
}

TEST(CompliantMount, StepIsAllocationFree) {
  CompliantMount mount(params(0.1));
  testsupport::AllocationCounter allocations;
  for (int n = 0; n < 30000; ++n) mount.step(1e-4, Wrench{Vec3(1.0, 0.0, 2.0), Vec3(0.0, 0.1, 0.0)});
  allocations.stop();
  EXPECT_EQ(allocations.count(), 0);
}

// The plant: the active face (halfspace z <= 0 of A) on the mount, a passive ball pressed 1 mm
// into it through the legs at rest. Series springs along the force: f = k_c δ0 / (1 + k_c c_zz)
// for a force through the mount's centre, c_zz = (R K^-1 R^T)_zz; the sensor's wrench equals the
// contact's at rest, and the contact's depth is δ0 less the body's deflection along z.
TEST(CompliantMount, InThePlantTheSensorReadsTheSeriesSpringsForce) {
  const model::StewartKinematics kin(testsupport::handGeometry());
  model::PlantParams pp;
  pp.sensor.noise_force_N = pp.sensor.noise_torque_Nm = 0.0;
  pp.sensor.quantum_force_N = pp.sensor.quantum_torque_Nm = 0.0;
  faceAndBall(pp, kin);
  pp.geometric.mount = params(1.0);
  pp.geometric.mount.frame_in_A.position_m = Vec3::Zero();  // the force's line through the centre
  pp.geometric.mount.mass_kg = 5.0;                          // stable on the 1e5 N/m contact at 0.1 ms
  pp.geometric.mount.inertia_kgm2 = Vec3(0.05, 0.05, 0.05);
  pp.geometric.mount.substeps = 4;
  for (int i = 0; i < 3; ++i) {
    pp.geometric.mount.damping_Ns_per_m[i] = 300.0;  // the ball on the body ζ 0.2, the mount overdamped (0.15 s)
    pp.geometric.mount.damping_Nms_per_rad[i] = 2.0 * std::sqrt(120.0 * 0.05);
  }
  model::Plant plant(pp, kin);
  Pose start;
  start.position_m = Vec3(0.0, 0.0, -0.001);  // 1 mm into the face at rest
  plant.reset(0.0, plant.topForPassiveInActive(start));
  const model::LegVector legs = kin.inverse(plant.topForPassiveInActive(start));
  for (int k = 1; k <= 5000; ++k) {
    plant.commandLegs((k - 1) * 1e-3, legs);
    plant.advance(k * 1e-3);
  }
  // The plant's sub-steps with the mount (four steps each, P interpolated) allocate nothing.
  testsupport::AllocationCounter allocations;
  for (int k = 5001; k <= 6000; ++k) {
    plant.commandLegs((k - 1) * 1e-3, legs);
    plant.advance(k * 1e-3);
  }
  allocations.stop();
  EXPECT_EQ(allocations.count(), 0);
  const Mat3 R = handRotation();
  const Mat3 C = R * Vec3(1000.0, 2000.0, 3000.0).cwiseInverse().asDiagonal() * R.transpose();
  const double f = 1e5 * 0.001 / (1.0 + 1e5 * C(2, 2));
  const Wrench& truth = plant.trueWrenchOnActive();
  const Wrench& sensed = plant.mechanics().sensedWrench();
  EXPECT_NEAR(-truth.force_N.z(), f, 1e-4 * f);  // the small tilt from the lateral deflection: < 1e-4
  EXPECT_LT((sensed.force_N - truth.force_N).norm(), 1e-6 * f);
  EXPECT_LT((sensed.torque_Nm - truth.torque_Nm).norm(), 1e-6 * f);
  EXPECT_NEAR(plant.mechanics().mount().state().displacement_m.z(), -f * C(2, 2), 1e-4 * f * C(2, 2));
  const model::FtSample s = plant.sensorSample(6.0);
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR(s.wrench_in_S.force_N.norm(), f, 1e-5 * f);  // S = A in the default params
  EXPECT_NEAR(plant.mechanics().geometricContact()->state().max_depth_m, 0.001 - f * C(2, 2), 1e-4 * f * C(2, 2));
}

// The plant's check built by hand: a box on the mount (its lever the frame's distance from the
// mount's centre plus its half-diagonal plus its stroke) touching both faces of a passive groove
// (two boxes: two loads), a linear law with a damper, regularised friction (its slope μ F / v_ε
// at the force share, F the sensor's range over the active shapes), and the latch at its point.
TEST(CompliantMount, PlantCheckSumsEveryLoadPathAtItsBoundingLever) {
  model::PlantParams pp;
  pp.contact_model = model::ContactModel::kGeometric;
  pp.substep_s = 2e-5;
  pp.sensor.range_force_N = 300.0;
  ShapeSpec jaw;
  jaw.name = "jaw";
  jaw.type = ShapeType::kBox;
  jaw.box_size_m = Vec3(0.02, 0.04, 0.08);
  jaw.pose.position_m = Vec3(0.03, 0.0, 0.04);
  jaw.motion.stroke_m = 0.01;
  ShapeSpec ball;
  ball.name = "ball";
  ball.type = ShapeType::kSphere;
  ball.radius_m = 0.01;
  ball.pose.position_m = Vec3(-0.02, 0.0, 0.0);
  ShapeSpec face1, face2;
  face1.name = "left";
  face2.name = "right";
  face1.type = face2.type = ShapeType::kBox;
  face1.box_size_m = face2.box_size_m = Vec3(0.1, 0.1, 0.01);
  pp.geometric.active = {"active", {jaw, ball}, {}, {}};
  pp.geometric.passive = {"passive", {face1, face2}, {}, {}};
  pp.geometric.law.law = NormalLaw::kLinear;
  pp.geometric.law.stiffness = 2e5;
  pp.geometric.law.damping_Ns_per_m = 30.0;
  pp.geometric.law.friction_mu = 0.2;
  pp.geometric.law.friction_v_eps_mps = 1e-3;
  pp.geometric.mount = params(0.0);
  pp.geometric.mount.substeps = 2;
  pp.latch.enabled = true;
  pp.latch.point_in_A = Vec3(0.0, 0.05, 0.0);
  pp.latch.stiffness_N_per_m = 1e5;
  pp.latch.damping_Ns_per_m = 50.0;
  const Vec3 c = pp.geometric.mount.frame_in_A.position_m;
  const double r_jaw = (jaw.pose.position_m - c).norm() + 0.5 * std::sqrt(0.02 * 0.02 + 0.04 * 0.04 + 0.08 * 0.08) + 0.01;
  const double r_ball = (ball.pose.position_m - c).norm() + 0.01;
  const double r_latch = (pp.latch.point_in_A - c).norm();
  const auto w = [](double r) { return 1.0 / 0.5 + r * r / 0.004; };
  const double f_each = 300.0 / 2.0, c_contact = 30.0 + 0.2 * f_each / 1e-3;
  const double h = 1e-5;
  const double kw = 2.0 * 2e5 * (w(r_jaw) + w(r_ball)) + 1e5 * w(r_latch);
  const double cw = 2.0 * c_contact * (w(r_jaw) + w(r_ball)) + 50.0 * w(r_latch);
  const contact::MountStability m = model::mountStabilityAtRange(pp);
  EXPECT_NEAR(m.h_omega, std::sqrt(h * h * (120.0 / 0.006 + kw) + 2.0 * h * cw), 1e-12);
  EXPECT_NEAR(m.h_omega_contact, std::sqrt(h * h * kw + 2.0 * h * cw), 1e-12);
  // The friction's slope dominates here (2 h μ F / v_ε w): the light body needs a heavier mount.
  EXPECT_FALSE(m.stable());
  pp.geometric.mount.mass_kg = 50.0;
  pp.geometric.mount.inertia_kgm2 = Vec3(4.0, 5.0, 6.0);
  EXPECT_TRUE(model::mountStabilityAtRange(pp).stable());
}

// The check assumes the contact force within the sensor's range: beyond it the plant counts the
// overload (the true contact force, not the mount's filtered reading) and the in-process rig
// faults naming it, the drives holding. The ball of the series-spring case pressed 1 mm deep
// settles at f (about 2 N) while the sensor's range is set to 1 N.
TEST(CompliantMount, ContactForceBeyondTheCheckedRangeFaultsTheRig) {
  const model::StewartKinematics kin(testsupport::handGeometry());
  sim::PlantRigParams rp;
  model::PlantParams& pp = rp.plant;
  pp.sensor.noise_force_N = pp.sensor.noise_torque_Nm = 0.0;
  pp.sensor.range_force_N = 1.0;
  pp.sensor.range_torque_Nm = 1e3;
  faceAndBall(pp, kin);
  pp.geometric.mount = params(1.0);
  pp.geometric.mount.frame_in_A.position_m = Vec3::Zero();
  pp.geometric.mount.mass_kg = 5.0;
  pp.geometric.mount.inertia_kgm2 = Vec3(0.05, 0.05, 0.05);
  Pose start;
  model::Plant probe(pp, kin);
  start.position_m = Vec3(0.0, 0.0, -0.001);
  const Pose top = probe.topForPassiveInActive(start);
  sim::PlantRig rig(rp, kin, top);
  // At reset the body is at rest undeflected: the contact's 1e5 N/m x 1 mm = 100 N already.
  const model::PlatformMechanics::MountOverload& o = rig.plant().mechanics().mountOverload();
  EXPECT_GE(o.count, 1);
  EXPECT_NEAR(o.first_force_N, 100.0, 1e-6);
  EXPECT_EQ(o.limit_N, 1.0);
  rig.activate(0.0);
  EXPECT_FALSE(rig.read(0.0).fault.active());
  rig.endCycle();
  const rig::RigInput& in = rig.read(1e-3);
  ASSERT_TRUE(in.fault.active());
  EXPECT_EQ(in.fault.kind, rig::RigFaultKind::kSensorSaturated);
  EXPECT_NE(std::string(in.fault.text).find("contact.mount"), std::string::npos) << in.fault.text;
  EXPECT_NEAR(in.fault.value, 100.0, 1e-6);
  EXPECT_EQ(in.drives, rig::DrivePhase::kFaulted);
  // Within the range (the default 2000 N) the same press never faults.
  rp.plant.sensor.range_force_N = 2000.0;
  sim::PlantRig fine(rp, kin, top);
  fine.activate(0.0);
  for (int k = 0; k < 200; ++k) {
    fine.write(k * 1e-3, nullptr);
    fine.endCycle();
  }
  EXPECT_FALSE(fine.read(0.2).fault.active());
  EXPECT_EQ(fine.plant().mechanics().mountOverload().count, 0);
}

// The relative twist (P's twist minus the body's point velocity, in A'), the interpolation with P
// moving and the time of each mount step, against the chain integrated by hand: P driven at a
// constant 0.05 m/s towards the mounted face (legs' lengths and rates from the inverse
// kinematics, no actuators), the ball's bottom at P's z, the face on the 1 kg body at u along z
// (mount frame = A, the force through its centre: no rotation), a linear damped contact
// F = k_c δ + c_c δ̇, δ = u − z_P, δ̇ = u̇ − ż_P (>= 0) and m ü = −F − k_m u − c_m u̇, RK4 at 1 µs.
// The contact's damper is 30 % of the force here: a sign error in the relative twist (or a
// missing body velocity) moves the peak by tens of percent.
TEST(CompliantMount, DampedContactAgainstAMovingPassiveFollowsTheChainByHand) {
  const model::StewartKinematics kin(testsupport::handGeometry());
  model::PlantParams pp;
  faceAndBall(pp, kin);
  pp.geometric.law.damping_Ns_per_m = 300.0;
  const double m = 1.0, km = 1e4, cm = 20.0, kc = 1e5, cc = 300.0, v = -0.05, z0 = 0.001;
  CompliantMountParams& mp = pp.geometric.mount;
  mp.enabled = true;
  mp.stiffness_N_per_m = Vec3(km, km, km);
  mp.stiffness_Nm_per_rad = Vec3(100.0, 100.0, 100.0);
  mp.damping_Ns_per_m = Vec3(cm, cm, cm);
  mp.damping_Nms_per_rad = Vec3(1.0, 1.0, 1.0);
  mp.mass_kg = m;
  mp.inertia_kgm2 = Vec3(0.01, 0.01, 0.01);
  mp.substeps = 4;
  model::PlatformMechanics mech(pp, kin);
  const auto P_at = [&](double t) {
    Pose P;
    P.position_m = Vec3(0.0, 0.0, z0 + v * t);
    return P;
  };
  const Vec3 v_base = pp.A_in_base.orientation * Vec3(0.0, 0.0, v);
  mech.reset(0.0, mech.topForPassiveInActive(P_at(0.0)));
  // The chain by hand: (u, u'), P's z known.
  std::array<double, 2> x{0.0, 0.0};
  const auto f = [&](double t, const std::array<double, 2>& y) {
    const double zP = z0 + v * t;
    const double delta = y[0] - zP, rate = y[1] - v;
    const double F = delta > 0.0 ? std::max(0.0, kc * delta + cc * rate) : 0.0;
    return std::array<double, 2>{y[1], (-F - km * y[0] - cm * y[1]) / m};
  };
  double t_hand = 0.0, peak_plant = 0.0, peak_hand = 0.0, worst = 0.0;
  const double dt = 1e-6;
  for (int k = 1; k <= 800; ++k) {  // 80 ms: the touch at 20 ms, 3 mm of P's travel into the face
    const double t = k * 1e-4;
    const Pose top = mech.topForPassiveInActive(P_at(t));
    mech.update(t, kin.inverse(top), kin.inverseRates(top, Twist{v_base, Vec3::Zero()}));
    while (t_hand < t - 0.5 * dt) {
      const auto k1 = f(t_hand, x);
      const auto k2 = f(t_hand + dt / 2, {x[0] + dt / 2 * k1[0], x[1] + dt / 2 * k1[1]});
      const auto k3 = f(t_hand + dt / 2, {x[0] + dt / 2 * k2[0], x[1] + dt / 2 * k2[1]});
      const auto k4 = f(t_hand + dt, {x[0] + dt * k3[0], x[1] + dt * k3[1]});
      for (int i = 0; i < 2; ++i) x[static_cast<std::size_t>(i)] += dt / 6 * (k1[static_cast<std::size_t>(i)] + 2 * k2[static_cast<std::size_t>(i)] + 2 * k3[static_cast<std::size_t>(i)] + k4[static_cast<std::size_t>(i)]);
      t_hand += dt;
    }
    const double zP = z0 + v * t;
    const double F_hand = x[0] - zP > 0.0 ? std::max(0.0, kc * (x[0] - zP) + cc * (x[1] - v)) : 0.0;
    const double F_plant = -mech.trueWrenchOnActive().force_N.z();
    peak_plant = std::max(peak_plant, F_plant);
    peak_hand = std::max(peak_hand, F_hand);
    worst = std::max(worst, std::abs(F_plant - F_hand));
    EXPECT_NEAR(mech.mount().state().displacement_m.z(), x[0], 2e-6 + 0.02 * std::abs(x[0])) << t;
  }
  EXPECT_GT(peak_hand, 20.0);
  EXPECT_NEAR(peak_plant, peak_hand, 0.02 * peak_hand);
  EXPECT_LT(worst, 0.03 * peak_hand);
  // Nothing across: the load through the centre turns and shifts nothing.
  EXPECT_LT(mech.mount().state().rotation_rad.norm(), 1e-9);
  EXPECT_LT(mech.mount().state().displacement_m.head<2>().norm(), 1e-9);
}

// The body's rotation through the plant: a ball pressed δ0 = 1 mm into the mounted face at a
// lever a = 30 mm off the mount's centre (mount frame = A) settles where the face point's
// displacement u_z − a θ_y, the contact force k_c δ on the body and its torque a k_c δ about y
// balance the mount: δ = δ0 / (1 + k_c / k_t + a² k_c / k_r), u_z = −k_c δ / k_t, θ_y = a k_c δ / k_r
// (statics by hand; the ball's contact point moves by R θ on the tilted face: 0.4 % of the lever).
TEST(CompliantMount, AnOffAxisBallTurnsTheBodyByTheStaticBalance) {
  const model::StewartKinematics kin(testsupport::handGeometry());
  model::PlantParams pp;
  const double a = 0.03, d0 = 0.001, kc = 1e5, kt = 2e4, kr = 200.0;
  faceAndBall(pp, kin, a);  // the law's stiffness is kc
  CompliantMountParams& mp = pp.geometric.mount;
  mp.enabled = true;
  mp.stiffness_N_per_m = Vec3(kt, kt, kt);
  mp.stiffness_Nm_per_rad = Vec3(kr, kr, kr);
  mp.damping_Ns_per_m = Vec3::Constant(2.0 * std::sqrt(kt * 5.0));
  mp.damping_Nms_per_rad = Vec3::Constant(2.0 * std::sqrt(kr * 0.05));
  mp.mass_kg = 5.0;
  mp.inertia_kgm2 = Vec3(0.05, 0.05, 0.05);
  model::PlatformMechanics mech(pp, kin);
  Pose P;
  P.position_m = Vec3(0.0, 0.0, -d0);
  const Pose top = mech.topForPassiveInActive(P);
  mech.reset(0.0, top);
  const model::LegVector L = kin.inverse(top);
  for (int k = 1; k <= 20000; ++k) mech.update(k * 1e-4, L, model::LegVector::Zero());  // 2 s
  const double delta = d0 / (1.0 + kc / kt + a * a * kc / kr);
  const MountState& st = mech.mount().state();
  EXPECT_NEAR(st.displacement_m.z(), -kc * delta / kt, 5e-3 * kc * delta / kt);
  EXPECT_NEAR(st.rotation_rad.y(), a * kc * delta / kr, 1e-2 * a * kc * delta / kr);
  EXPECT_LT(std::abs(st.rotation_rad.x()) + std::abs(st.rotation_rad.z()), 1e-6 * st.rotation_rad.y());
  EXPECT_NEAR(-mech.trueWrenchOnActive().force_N.z(), kc * delta, 5e-3 * kc * delta);
  // The sensor reads the mount's wrench, at rest the contact's: its torque about A's origin a F.
  EXPECT_NEAR(mech.sensedWrench().torque_Nm.y(), a * kc * delta, 1e-2 * a * kc * delta);
}

}  // namespace
}  // namespace dockhil::contact
