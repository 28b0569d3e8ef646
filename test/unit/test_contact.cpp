// Geometric contact (dockhil::contact) against analytic references: Hertz impact of a sphere on a
// plane (peak force and duration from Hertz theory), a probe tip in a cone at a known offset
// (normal and force from the cone's generatrix), energy conservation of an elastic frictionless
// impact, symmetry of a frontal three-jaw impact, Coulomb friction, the loaders and their errors,
// and the allocation-free query.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <string>

#include "dockhil/contact/geometric_contact.h"
#include "support/alloc_counter.h"
#include "support/hertz.h"

namespace dockhil::contact {
namespace {

using model::Quat;

ShapeSpec sphere(double r, Vec3 at = Vec3::Zero(), const std::string& name = "sphere") {
  ShapeSpec s;
  s.name = name;
  s.type = ShapeType::kSphere;
  s.radius_m = r;
  s.pose.position_m = at;
  return s;
}
ShapeSpec halfspaceFacing(bool solid_below) {  // solid z <= 0 (normal +z), or z >= 0 when !solid_below
  ShapeSpec s;
  s.name = "plane";
  s.type = ShapeType::kHalfspace;
  if (!solid_below) s.pose.orientation = Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX()));
  return s;
}

/// A cylinder, cone or capsule of radius r and length along its z axis, centred at `at`.
ShapeSpec axial(ShapeType type, double r, double length, Vec3 at, const std::string& name) {
  ShapeSpec s;
  s.name = name;
  s.type = type;
  s.radius_m = r;
  s.length_m = length;
  s.pose.position_m = at;
  return s;
}

Material steel() { return {210e9, 0.3}; }

std::string tempFile(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("dockhil_test_contact_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(p) << text;
  return p.string();
}

struct ImpactResult {
  double peak_force_N = 0.0;
  double duration_s = 0.0;
  double v_out_mps = 0.0;
};

// The passive body (translation only, mass m) falls on the active geometry along -z from just
// above contact at speed v; velocity Verlet with the contact force.
ImpactResult dropOnto(GeometricContact& gc, double m, double v, double z0, double dt) {
  Pose P;
  P.position_m = Vec3(0.0, 0.0, z0);
  Twist tw;
  tw.linear_mps = Vec3(0.0, 0.0, -v);
  ImpactResult r;
  double t = 0.0, t_first = -1.0, t_last = -1.0;
  auto accel = [&](double time) { return -gc.evaluate(time, P, tw).on_active_in_A.force_N / m; };
  Vec3 a = accel(t);
  for (int i = 0; i < 10'000'000; ++i) {
    tw.linear_mps += 0.5 * dt * a;
    P.position_m += dt * tw.linear_mps;
    t += dt;
    a = accel(t);
    tw.linear_mps += 0.5 * dt * a;
    const double f = gc.state().on_active_in_A.force_N.norm();
    if (f > 0.0) {
      if (t_first < 0.0) t_first = t;
      t_last = t;
      r.peak_force_N = std::max(r.peak_force_N, f);
    } else if (t_first >= 0.0) {
      break;
    }
  }
  r.duration_s = t_last - t_first;
  r.v_out_mps = tw.linear_mps.z();
  return r;
}

// ---------------------------------------------------------------------------------------------
TEST(Contact, HertzStiffnessIsSeed000Eq13) {
  // Two different materials and radii, against the textbook form K = 4/3 E* sqrt(R*).
  const Material m1{210e9, 0.3}, m2{70e9, 0.33};
  const double r1 = 0.01, r2 = 0.03;
  const double e_star = 1.0 / ((1 - 0.09) / 210e9 + (1 - 0.33 * 0.33) / 70e9);
  const double r_star = 1.0 / (1.0 / r1 + 1.0 / r2);
  EXPECT_NEAR(hertzStiffness(m1, r1, m2, r2), 4.0 / 3.0 * e_star * std::sqrt(r_star), 1e-6 * hertzStiffness(m1, r1, m2, r2));
  // A flat counterpart: R* = r1.
  EXPECT_NEAR(hertzStiffness(m1, r1, m2, 0.0), 4.0 / 3.0 * e_star * std::sqrt(r1), 1e-3);
}

void checkHertzImpact(GeometricContact& gc, double R) {
  const double m = 1.0, v = 0.1;
  const double e_star = 210e9 / (2.0 * (1.0 - 0.09));
  const double K = 4.0 / 3.0 * e_star * std::sqrt(R);
  ASSERT_NEAR(gc.pairStiffness(0, 0), K, 1e-9 * K);
  const double d_max = std::pow(5.0 * m * v * v / (4.0 * K), 0.4);
  const double f_max = K * std::pow(d_max, 1.5);
  const double t_c = 2.0 * testsupport::hertzDurationIntegral() * d_max / v;
  const ImpactResult r = dropOnto(gc, m, v, R + 1e-6, t_c / 20000.0);
  EXPECT_NEAR(r.peak_force_N / f_max, 1.0, 0.01) << "peak " << r.peak_force_N << " N, theory " << f_max << " N";
  EXPECT_NEAR(r.duration_s / t_c, 1.0, 0.01) << "duration " << r.duration_s << " s, theory " << t_c << " s";
  EXPECT_NEAR(r.v_out_mps / v, 1.0, 1e-3);  // elastic: leaves at the impact speed
}

TEST(Contact, SphereOnPlaneMatchesHertzTheory) {
  const double R = 0.01;
  GeometricContactParams p;
  p.active = {"plate", {halfspaceFacing(true)}, steel(), {}};
  p.passive = {"ball", {sphere(R)}, steel(), {}};
  p.law.law = NormalLaw::kHertz;
  GeometricContact gc(p);
  checkHertzImpact(gc, R);
}

TEST(Contact, SphereOnMeshPlaneMatchesHertzTheory) {
  // The plane as an ASCII STL square (two triangles) loaded into a BVH.
  const std::string stl = tempFile("plane.stl",
                                   "solid plane\n"
                                   " facet normal 0 0 1\n  outer loop\n   vertex -1 -1 0\n   vertex 1 -1 0\n   vertex 1 1 0\n  endloop\n endfacet\n"
                                   " facet normal 0 0 1\n  outer loop\n   vertex -1 -1 0\n   vertex 1 1 0\n   vertex -1 1 0\n  endloop\n endfacet\n"
                                   "endsolid plane\n");
  ShapeSpec plate;
  plate.name = "plate";
  plate.type = ShapeType::kMesh;
  plate.mesh_file = stl;
  const double R = 0.01;
  GeometricContactParams p;
  p.active = {"plate", {plate}, steel(), {}};
  p.passive = {"ball", {sphere(R, Vec3(0.1, 0.2, 0.0))}, steel(), {}};  // off the diagonal edge
  p.law.law = NormalLaw::kHertz;
  GeometricContact gc(p);
  EXPECT_TRUE(gc.allocationFree());
  checkHertzImpact(gc, R);
  std::filesystem::remove(stl);
}

TEST(Contact, ProbeTipInConeAtKnownOffset) {
  // Receiving cone: mouth radius 0.15 m at z = 0, throat 0.05 m at z = 0.2 m (half-angle β,
  // tan β = 0.5); a probe tip of radius 0.02 m pressed 2 mm into the wall at z = 0.1 m.
  const double Rm = 0.15, rt = 0.05, h = 0.2, rs = 0.02, depth = 0.002, zc = 0.1;
  const double beta = std::atan((Rm - rt) / h);
  const double rho_wall = Rm - (Rm - rt) * zc / h;
  const double rho_c = rho_wall - (rs - depth) / std::cos(beta);
  for (const double azimuth : {0.0, 2.0 * M_PI / 3.0, 1.3 * M_PI}) {
    ShapeSpec cone;
    cone.name = "cone";
    cone.type = ShapeType::kConeShell;
    cone.radius_m = Rm;
    cone.throat_radius_m = rt;
    cone.length_m = h;
    cone.segments = 360;
    // The probe in the middle of a sector: the facet there is the cone's tangent plane but for
    // the chord's offset, rho (1 - cos(pi/segments)) = 4 µm, 0.2 % of the depth.
    cone.pose.orientation = Quat(Eigen::AngleAxisd(azimuth - M_PI / cone.segments, Vec3::UnitZ()));
    GeometricContactParams p;
    p.active = {"probe", {sphere(rs, Vec3(rho_c * std::cos(azimuth), rho_c * std::sin(azimuth), zc), "tip")}, steel(), {}};
    p.passive = {"drogue", {cone}, steel(), {}};
    p.law.law = NormalLaw::kLinear;
    p.law.stiffness = 5e4;
    GeometricContact gc(p);
    const ContactState& st = gc.evaluate(0.0, Pose{}, Twist{});
    ASSERT_EQ(st.num_points, 1) << "azimuth " << azimuth;
    const Vec3 n_expected(std::cos(beta) * std::cos(azimuth), std::cos(beta) * std::sin(azimuth), std::sin(beta));
    EXPECT_GT(st.points[0].normal.dot(n_expected), std::cos(1e-3)) << st.points[0].normal.transpose();
    EXPECT_NEAR(st.points[0].depth_m, depth, 0.01 * depth);
    const Vec3 f_expected = -5e4 * depth * n_expected;
    EXPECT_LT((st.on_active_in_A.force_N - f_expected).norm(), 0.01 * f_expected.norm());
    // The torque about A's origin is that of the force at the contact point on the wall.
    const Vec3 contact_on_wall = Vec3(rho_c * std::cos(azimuth), rho_c * std::sin(azimuth), zc) + rs * n_expected;
    EXPECT_LT((st.on_active_in_A.torque_Nm - contact_on_wall.cross(st.on_active_in_A.force_N)).norm(),
              0.01 * contact_on_wall.norm() * f_expected.norm());
  }
}

TEST(Contact, ElasticFrictionlessImpactConservesEnergy) {
  // A ball (the passive body, 2 kg) thrown obliquely into the cone shell's wall, Hertz law,
  // no damping or friction: kinetic + elastic energy stays constant and the ball leaves with
  // the speed it came in.
  ShapeSpec cone;
  cone.type = ShapeType::kConeShell;
  cone.radius_m = 0.15;
  cone.throat_radius_m = 0.05;
  cone.length_m = 0.2;
  cone.segments = 256;
  GeometricContactParams p;
  p.active = {"drogue", {cone}, steel(), {}};
  p.passive = {"ball", {sphere(0.02)}, steel(), {}};
  p.law.law = NormalLaw::kHertz;
  p.law.stiffness = 2e8;  // N/m^1.5
  GeometricContact gc(p);
  const double m = 2.0;
  Pose P;
  P.position_m = Vec3(0.07, 0.01, 0.1);  // 5 mm from the wall
  Twist tw;
  tw.linear_mps = Vec3(0.3, 0.05, 0.1);
  const double e0 = 0.5 * m * tw.linear_mps.squaredNorm();
  const double dt = 2e-6;
  double max_dev = 0.0;
  bool touched = false, left = false;
  auto accel = [&] { return Vec3(-gc.evaluate(0.0, P, tw).on_active_in_A.force_N / m); };
  Vec3 a = accel();
  for (int i = 0; i < 100000 && !left; ++i) {
    tw.linear_mps += 0.5 * dt * a;
    P.position_m += dt * tw.linear_mps;
    a = accel();
    tw.linear_mps += 0.5 * dt * a;
    const ContactState& st = gc.state();
    const double e = 0.5 * m * tw.linear_mps.squaredNorm() + st.potential_energy_J;
    max_dev = std::max(max_dev, std::abs(e - e0));
    if (st.num_points > 0) touched = true;
    if (touched && st.num_points == 0) left = true;
  }
  ASSERT_TRUE(touched);
  ASSERT_TRUE(left);
  EXPECT_LT(max_dev / e0, 1e-3);
  EXPECT_NEAR(tw.linear_mps.norm() / std::sqrt(2.0 * e0 / m), 1.0, 1e-3);
}

TEST(Contact, FrontalThreeJawImpactIsSymmetric) {
  // Three jaw tips at 120° on the active side hit the passive face squarely: equal forces,
  // no lateral force and no torque about the axis or across it.
  std::vector<ShapeSpec> jaws;
  for (int i = 0; i < 3; ++i) {
    const double a = 2.0 * M_PI * i / 3.0 + 0.3;
    jaws.push_back(sphere(0.01, Vec3(0.1 * std::cos(a), 0.1 * std::sin(a), 0.0), "jaw" + std::to_string(i + 1)));
  }
  GeometricContactParams p;
  p.active = {"three-jaw", jaws, {70e9, 0.33}, {}};
  p.passive = {"face", {halfspaceFacing(false)}, {110e9, 0.34}, {}};
  p.law.law = NormalLaw::kHuntCrossley;
  p.law.hc_alpha_s_per_m = 0.5;
  p.law.friction_mu = 0.3;
  GeometricContact gc(p);
  Pose P;
  P.position_m = Vec3(0.0, 0.0, 0.01 - 2e-5);
  P.orientation = Quat(Eigen::AngleAxisd(0.7, Vec3::UnitZ()));  // the face's own yaw does not matter
  Twist tw;
  tw.linear_mps = Vec3(0.0, 0.0, -0.05);
  const ContactState& st = gc.evaluate(0.0, P, tw);
  ASSERT_EQ(st.num_points, 3);
  const double f0 = st.points[0].normal_force_N;
  EXPECT_GT(f0, 0.0);
  for (int i = 1; i < 3; ++i) EXPECT_NEAR(st.points[static_cast<std::size_t>(i)].normal_force_N, f0, 1e-9 * f0);
  const double fz = st.on_active_in_A.force_N.z();
  EXPECT_NEAR(fz, -3.0 * f0, 1e-9 * f0);
  EXPECT_LT(st.on_active_in_A.force_N.head<2>().norm(), 1e-9 * f0);
  EXPECT_LT(st.on_active_in_A.torque_Nm.norm(), 1e-9 * f0);
  // Hunt–Crossley: F = K δ^1.5 (1 + α δ̇), K from the two materials.
  const double K = hertzStiffness(p.active.material, 0.01, p.passive.material, 0.0);
  EXPECT_NEAR(f0, K * std::pow(2e-5, 1.5) * (1.0 + 0.5 * 0.05), 1e-6 * f0);
}

// A steel ball of 10 mm radius (its centre at `centre_in_P`) on a steel plate (solid z <= 0 in A),
// a linear law of 1e5 N/m with regularised friction mu 0.4 at v_eps 1 mm/s.
GeometricContactParams ballOnPlateWithFriction(const Vec3& centre_in_P) {
  GeometricContactParams p;
  p.active = {"plate", {halfspaceFacing(true)}, steel(), {}};
  p.passive = {"ball", {sphere(0.01, centre_in_P)}, steel(), {}};
  p.law.law = NormalLaw::kLinear;
  p.law.stiffness = 1e5;
  p.law.friction_mu = 0.4;
  p.law.friction_v_eps_mps = 1e-3;
  return p;
}

TEST(Contact, RegularisedCoulombFriction) {
  GeometricContact gc(ballOnPlateWithFriction(Vec3::Zero()));
  Pose P;
  P.position_m = Vec3(0.0, 0.0, 0.009);  // 1 mm deep: F_n = 100 N
  Twist tw;
  tw.linear_mps = Vec3(0.3, -0.4, 0.0);  // sliding at 0.5 m/s >> v_eps
  const ContactState& st = gc.evaluate(0.0, P, tw);
  ASSERT_EQ(st.num_points, 1);
  EXPECT_NEAR(st.points[0].normal_force_N, 100.0, 1e-6);
  // The passive surface drags the active one along its sliding direction with μ F_n.
  const Vec3 ft = st.on_active_in_A.force_N - Vec3(0.0, 0.0, -100.0);
  EXPECT_NEAR(ft.norm(), 0.4 * 100.0, 0.4 * 100.0 * 1e-5);
  EXPECT_GT(ft.normalized().dot(Vec3(0.6, -0.8, 0.0)), 1.0 - 1e-9);
  // Slow sliding: the regularised law scales with v / sqrt(v² + eps²).
  tw.linear_mps = Vec3(1e-3, 0.0, 0.0);
  const ContactState& slow = gc.evaluate(0.0, P, tw);
  EXPECT_NEAR(slow.on_active_in_A.force_N.x(), 40.0 / std::sqrt(2.0), 1e-6);
}

TEST(Contact, SpinningPassiveDragsTheActiveAlongItsContactPointVelocity) {
  // A ball carried 0.1 m off P's origin, P turned 90 deg about z and spinning about z: the
  // ball's material point at the contact moves with v_P + w x r (r from P's origin, in A). By
  // hand: the ball's centre in A is (0, 0.1, 0.009), the contact point under it at (0, 0.1, z_c);
  // w = (0, 0, 2) rad/s gives w x r = (-0.2, 0, 0), plus P's own v = (0.05, 0, 0): the surface
  // slides at (-0.15, 0, 0) m/s (>> v_eps) and drags the active plate along -x with mu F_n.
  GeometricContact gc(ballOnPlateWithFriction(Vec3(0.1, 0.0, 0.0)));
  Pose P;
  P.position_m = Vec3(0.0, 0.0, 0.009);  // 1 mm deep: F_n = 100 N
  P.orientation = Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  Twist tw;
  tw.linear_mps = Vec3(0.05, 0.0, 0.0);
  tw.angular_radps = Vec3(0.0, 0.0, 2.0);
  const ContactState& st = gc.evaluate(0.0, P, tw);
  ASSERT_EQ(st.num_points, 1);
  EXPECT_NEAR(st.points[0].position_m.x(), 0.0, 1e-9);
  EXPECT_NEAR(st.points[0].position_m.y(), 0.1, 1e-9);
  EXPECT_NEAR(st.points[0].normal_force_N, 100.0, 1e-6);
  EXPECT_NEAR(st.points[0].depth_rate_mps, 0.0, 1e-12);  // w x r has no normal component here
  const double v = 0.15, ft = 0.4 * 100.0 * v / std::sqrt(v * v + 1e-6);
  EXPECT_NEAR(st.on_active_in_A.force_N.x(), -ft, 1e-9);
  EXPECT_NEAR(st.on_active_in_A.force_N.y(), 0.0, 1e-9);
  EXPECT_NEAR(st.on_active_in_A.force_N.z(), -100.0, 1e-9);
  // About A's origin, by hand: (r_c x f)_z = x_c f_y - y_c f_x = 0.1 ft.
  EXPECT_NEAR(st.on_active_in_A.torque_Nm.z(), 0.1 * ft, 1e-9);
}

TEST(Contact, SpinningPassivesNormalPointVelocityEntersHuntCrossleyDamping) {
  // The same ball, P unrotated (ball centre at (0.1, 0, 0.009) in A), spinning about y at 1 rad/s:
  // w x r = (w r_z, 0, -w r_x), so the contact point sinks into the plate at 0.1 m/s: delta rate
  // +0.1 m/s and F_n = K delta^1.5 (1 + alpha 0.1) by hand. Spinning the other way: (1 - alpha 0.1).
  GeometricContactParams p;
  p.active = {"plate", {halfspaceFacing(true)}, steel(), {}};
  p.passive = {"ball", {sphere(0.01, Vec3(0.1, 0.0, 0.0))}, steel(), {}};
  p.law.law = NormalLaw::kHuntCrossley;
  p.law.stiffness = 1e7;  // K, N/m^1.5
  p.law.exponent = 1.5;
  p.law.hc_alpha_s_per_m = 2.0;
  GeometricContact gc(p);
  Pose P;
  P.position_m = Vec3(0.0, 0.0, 0.009);  // 1 mm deep
  const double elastic = 1e7 * std::pow(1e-3, 1.5);
  for (const double w : {1.0, -1.0}) {
    Twist tw;
    tw.angular_radps = Vec3(0.0, w, 0.0);
    const ContactState& st = gc.evaluate(0.0, P, tw);
    ASSERT_EQ(st.num_points, 1);
    EXPECT_NEAR(st.points[0].depth_rate_mps, 0.1 * w, 1e-9) << "w " << w;
    EXPECT_NEAR(st.points[0].normal_force_N, elastic * (1.0 + 2.0 * 0.1 * w), 1e-6) << "w " << w;
    EXPECT_NEAR(st.on_active_in_A.force_N.z(), -elastic * (1.0 + 2.0 * 0.1 * w), 1e-6) << "w " << w;
  }
}

/// The contact state of one active and one passive shape with P at `P_in_A` (at rest).
ContactState evaluatePair(const ShapeSpec& active, const ShapeSpec& passive, const Vec3& P_in_A) {
  GeometricContactParams p;
  p.active = {"probe", {active}, steel(), {}};
  p.passive = {"drogue", {passive}, steel(), {}};
  GeometricContact gc(p);
  Pose P;
  P.position_m = P_in_A;
  return gc.evaluate(0.0, P, Twist{});
}

TEST(Contact, DistanceQueryGivesTheGapWhileApart) {
  const ContactState st = evaluatePair(sphere(0.02, Vec3(0.0, 0.0, 0.3), "tip"), sphere(0.05, Vec3(0.1, 0.0, 0.0), "ring"),
                                       Vec3(0.0, 0.0, 0.5));
  EXPECT_EQ(st.num_points, 0);
  EXPECT_NEAR(st.gap_m, std::hypot(0.1, 0.2) - 0.07, 1e-9);
}

TEST(Contact, DistanceQueryOfTwoCapsulesIsTheirSegmentsDistanceLessTheRadii) {
  // FCL 0.7's capsule-capsule distance writes witness points (it once had null ones here): the
  // gap against the closed form. Active capsule on A's z axis, its top end at (0, 0, 0.35); the
  // passive one along x at y 0.05, z 0.5 in A, from x 0.05 to 0.25: the closest points are the
  // active top end and the passive near end.
  const ShapeSpec rod = axial(ShapeType::kCapsule, 0.02, 0.1, Vec3(0.0, 0.0, 0.3), "rod");
  ShapeSpec bar = axial(ShapeType::kCapsule, 0.03, 0.2, Vec3(0.15, 0.05, 0.0), "bar");
  bar.pose.orientation = Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
  const ContactState st = evaluatePair(rod, bar, Vec3(0.0, 0.0, 0.5));
  EXPECT_EQ(st.num_points, 0);
  EXPECT_EQ(st.query_failures, 0);
  EXPECT_NEAR(st.gap_m, std::sqrt(0.05 * 0.05 + 0.05 * 0.05 + 0.15 * 0.15) - 0.05, 1e-9);
}

TEST(Contact, PrescribedShapeMotionMovesAndAddsItsVelocity) {
  // A jaw tip closing at 0.01 m/s along -z from t = 1 s, for 5 mm, against a fixed face.
  ShapeSpec jaw = sphere(0.01, Vec3(0.0, 0.0, 0.0), "jaw");
  jaw.motion.velocity_mps = Vec3(0.0, 0.0, 0.01);
  jaw.motion.start_s = 1.0;
  jaw.motion.stroke_m = 0.005;
  GeometricContactParams p;
  p.active = {"jaw", {jaw}, steel(), {}};
  p.passive = {"face", {halfspaceFacing(false)}, steel(), {}};
  p.law.law = NormalLaw::kLinear;
  p.law.stiffness = 1e4;
  p.law.damping_Ns_per_m = 100.0;
  GeometricContact gc(p);
  Pose P;
  P.position_m = Vec3(0.0, 0.0, 0.012);  // 2 mm gap before the motion
  EXPECT_EQ(gc.evaluate(0.5, P, Twist{}).num_points, 0);
  const ContactState& st = gc.evaluate(1.3, P, Twist{});  // moved 3 mm: 1 mm deep, closing at 0.01 m/s
  ASSERT_EQ(st.num_points, 1);
  EXPECT_NEAR(st.points[0].depth_m, 0.001, 1e-9);
  EXPECT_NEAR(st.points[0].depth_rate_mps, 0.01, 1e-12);
  EXPECT_NEAR(st.points[0].normal_force_N, 1e4 * 0.001 + 100.0 * 0.01, 1e-6);
  const ContactState& end = gc.evaluate(9.0, P, Twist{});  // stroke done: 3 mm deep, at rest
  EXPECT_NEAR(end.points[0].depth_m, 0.003, 1e-9);
  EXPECT_EQ(end.points[0].depth_rate_mps, 0.0);
  // With the motions' time origin at 0.25 s (where a rig's F/T stream started), the motion at
  // t is that of t - 0.25: at 1.3 s the jaw has moved 0.05 s x 0.01 m/s = 0.5 mm (1.5 mm gap), at
  // 1.55 s it is 1 mm deep as above.
  GeometricContact shifted(p);
  shifted.setMotionOrigin(0.25);
  EXPECT_EQ(shifted.evaluate(1.3, P, Twist{}).num_points, 0);
  const ContactState& later = shifted.evaluate(1.55, P, Twist{});
  ASSERT_EQ(later.num_points, 1);
  EXPECT_NEAR(later.points[0].depth_m, 0.001, 1e-9);
  EXPECT_NEAR(later.points[0].depth_rate_mps, 0.01, 1e-12);
}

TEST(Contact, QueryIsAllocationFreeForClosedFormAndMeshSpherePairs) {
  ShapeSpec box;
  box.name = "groove";
  box.type = ShapeType::kBox;
  box.box_size_m = Vec3(0.05, 0.02, 0.01);
  box.pose.position_m = Vec3(0.2, 0.0, 0.0);
  ShapeSpec cyl;
  cyl.name = "post";
  cyl.type = ShapeType::kCylinder;
  cyl.radius_m = 0.01;
  cyl.length_m = 0.05;
  cyl.pose.position_m = Vec3(-0.2, 0.0, 0.0);
  ShapeSpec cone;
  cone.name = "cone";
  cone.type = ShapeType::kConeShell;
  cone.radius_m = 0.15;
  cone.throat_radius_m = 0.05;
  cone.length_m = 0.2;
  GeometricContactParams p;
  p.active = {"active", {sphere(0.02, Vec3(0.12, 0.0, 0.05), "tip"), sphere(0.01, Vec3(0.2, 0.0, 0.0), "pin")}, steel(), {}};
  p.passive = {"passive", {cone, box, cyl, halfspaceFacing(false)}, steel(), {}};
  p.law.stiffness = 1e8;
  GeometricContact gc(p);
  ASSERT_TRUE(gc.allocationFree());
  EXPECT_EQ(allocationNote(gc), "");  // nothing to say at start-up
  Pose P;
  Twist tw;
  tw.linear_mps = Vec3(0.01, 0.0, -0.02);
  tw.angular_radps = Vec3(0.0, 0.01, 0.0);
  testsupport::AllocationCounter allocations;
  int touching = 0;
  for (int i = 0; i < 2000; ++i) {
    P.position_m = Vec3(0.0, 0.0, 0.02 - 1e-5 * i);  // apart, then in contact with several shapes
    touching += gc.evaluate(1e-4 * i, P, tw).num_points > 0;
  }
  allocations.stop();
  EXPECT_GT(touching, 100);
  EXPECT_EQ(allocations.count(), 0);
}

TEST(Contact, GjkEpaPairsAllocateAndAreReported) {
  // Cylinder against cone: no closed form in FCL 0.7, GJK then EPA, whose polytope is new[]ed.
  ShapeSpec cyl;
  cyl.name = "post";
  cyl.type = ShapeType::kCylinder;
  cyl.radius_m = 0.02;
  cyl.length_m = 0.1;
  ShapeSpec cone;
  cone.name = "nose";
  cone.type = ShapeType::kCone;
  cone.radius_m = 0.05;
  cone.length_m = 0.1;
  GeometricContactParams p;
  p.active = {"active", {cyl}, steel(), {}};
  p.passive = {"passive", {cone}, steel(), {}};
  p.law.stiffness = 1e8;
  GeometricContact gc(p);
  EXPECT_FALSE(gc.allocationFree());
  ASSERT_EQ(gc.allocatingPairs().size(), 1u);
  EXPECT_EQ(gc.allocatingPairs()[0], "active.post (cylinder) / passive.nose (cone)");
  // The start-up note `dockhil scenario run` and dockhil-vrig print names the pair.
  const std::string note = allocationNote(gc);
  EXPECT_NE(note.find("not allocation-free: active.post (cylinder) / passive.nose (cone) goes through FCL's GJK/EPA"),
            std::string::npos)
      << note;
  Pose P;
  P.position_m = Vec3(0.0, 0.0, 0.09);
  testsupport::AllocationCounter allocations;
  const int n = gc.evaluate(0.0, P, Twist{}).num_points;
  allocations.stop();
  EXPECT_EQ(n, 1);
  EXPECT_GT(allocations.count(), 0);  // what docs/scenarios.md states: EPA allocates
}

TEST(Contact, LoadersReadStlObjAndUrdfCollision) {
  const std::string obj = tempFile("quad.obj", "# a unit square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 4/4\n");
  const TriangleMesh m = loadMesh(obj, 0.5);
  EXPECT_EQ(m.vertices.size(), 4u);
  EXPECT_EQ(m.triangles.size(), 2u);
  EXPECT_NEAR(m.vertices[2].x(), 0.5, 1e-15);
  std::filesystem::remove(obj);

  const std::string urdf = tempFile("mech.urdf", R"(<?xml version="1.0"?>
<robot name="m">
  <link name="probe">
    <collision name="tip"><origin xyz="0 0 0.29" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
    <collision><origin xyz="0 0 0.1" rpy="0 0 1.5707963267948966"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
    <collision><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
</robot>)");
  const auto shapes = loadUrdfCollision(urdf, "probe");
  ASSERT_EQ(shapes.size(), 3u);
  EXPECT_EQ(shapes[0].name, "tip");
  EXPECT_EQ(shapes[0].type, ShapeType::kSphere);
  EXPECT_NEAR(shapes[0].pose.position_m.z(), 0.29, 1e-15);
  EXPECT_EQ(shapes[1].type, ShapeType::kBox);
  EXPECT_NEAR((shapes[1].pose.orientation * Vec3::UnitX() - Vec3::UnitY()).norm(), 0.0, 1e-12);
  EXPECT_EQ(shapes[2].type, ShapeType::kCylinder);
  EXPECT_NEAR(shapes[2].length_m, 0.2, 1e-15);
  EXPECT_THROW((void)loadUrdfCollision(urdf, "nope"), ContactError);
  std::filesystem::remove(urdf);
  // A cylinder without its radius: urdfdom drops that <collision> with an error message only and
  // returns the link with the others; the loader refuses the file instead of losing a part of a
  // frame or mechanism unseen (review, session 9: the frame's post vanished from the check).
  const std::string bad = tempFile("mech_bad.urdf", R"(<?xml version="1.0"?>
<robot name="m">
  <link name="posts">
    <collision name="post_a"><origin xyz="0.5 0 1" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="2"/></geometry></collision>
    <collision name="post_b"><origin xyz="-0.5 0 1" rpy="0 0 0"/><geometry><cylinder length="2"/></geometry></collision>
  </link>
</robot>)");
  try {
    (void)loadUrdfCollision(bad, "posts");
    ADD_FAILURE() << "a <collision> urdfdom dropped was not refused";
  } catch (const ContactError& e) {
    EXPECT_NE(std::string(e.what()).find("urdfdom reported errors"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("mech_bad.urdf"), std::string::npos) << e.what();
  }
  std::filesystem::remove(bad);
}

TEST(Contact, BadGeometryAndLawsAreRefusedWithTheirNames) {
  auto message = [](const GeometricContactParams& p) {
    try {
      GeometricContact gc(p);
    } catch (const ContactError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  GeometricContactParams p;
  ShapeSpec mesh;
  mesh.name = "hull";
  mesh.type = ShapeType::kMesh;
  mesh.mesh_file = "/nonexistent/hull.stl";
  p.active = {"probe", {sphere(0.02)}, steel(), {}};
  p.passive = {"drogue", {mesh}, steel(), {}};
  EXPECT_NE(message(p).find("drogue.hull"), std::string::npos) << message(p);
  EXPECT_NE(message(p).find("/nonexistent/hull.stl"), std::string::npos);
  mesh.mesh_file = "hull.ply";
  p.passive = {"drogue", {mesh}, steel(), {}};
  EXPECT_NE(message(p).find("unsupported format"), std::string::npos) << message(p);
  // Hertz from the materials between two flat shapes has no K.
  p.active = {"face", {halfspaceFacing(true)}, steel(), {}};
  ShapeSpec box;
  box.name = "block";
  box.type = ShapeType::kBox;
  box.box_size_m = Vec3(0.1, 0.1, 0.1);
  p.passive = {"other", {box}, steel(), {}};
  EXPECT_NE(message(p).find("face.plane and other.block are both flat"), std::string::npos) << message(p);
  p.passive = {"other", {sphere(-1.0, Vec3::Zero(), "ball")}, steel(), {}};
  EXPECT_NE(message(p).find("other.ball: radius_m must be positive"), std::string::npos) << message(p);
  p.passive = {"other", {sphere(0.01)}, steel(), {}};
  p.law.law = NormalLaw::kLinear;
  EXPECT_NE(message(p).find("linear law needs stiffness"), std::string::npos) << message(p);
}

}  // namespace
}  // namespace dockhil::contact

namespace dockhil::contact {
namespace {

// A head (sphere) on a series buffer pressed by a fixed plane that overlaps the extended head by
// d: the two springs in series (independent reference: k = k_c k_b / (k_c + k_b)).
struct BufferRig {
  GeometricContactParams p;
  Pose P;
  double d = 0.0;
  BufferRig(double k_contact, double k_buffer, double c_buffer, double mass, double overlap, Vec3 head_at) : d(overlap) {
    ShapeSpec head = sphere(0.02, head_at, "head");
    p.active = {"probe", {head}, steel(), {}};
    p.active.buffer.enabled = true;
    p.active.buffer.axis = Vec3::UnitZ();
    p.active.buffer.anchor_m = head_at;
    p.active.buffer.stiffness_N_per_m = k_buffer;
    p.active.buffer.damping_Ns_per_m = c_buffer;
    p.active.buffer.mass_kg = mass;
    p.active.buffer.stroke_m = 0.05;
    p.active.buffer.shapes = {0};
    p.passive = {"plate", {halfspaceFacing(false)}, steel(), {}};  // solid z >= 0 in P
    p.law.law = NormalLaw::kLinear;
    p.law.stiffness = k_contact;
    P.position_m = Vec3(0.0, 0.0, head_at.z() + 0.02 - overlap);
  }
};

TEST(Contact, SeriesBufferSettlesAtTheSeriesSpringsForceWithoutAllocating) {
  const double kc = 1e6, kb = 5e4, d = 0.004;
  BufferRig rig(kc, kb, 80.0, 0.5, d, Vec3(0.1, 0.0, 0.29));
  GeometricContact gc(rig.p);
  gc.resetBuffer(0.0);
  const Twist still;
  testsupport::AllocationCounter allocations;
  for (int i = 1; i <= 30000; ++i) (void)gc.evaluate(i * 1e-4, rig.P, still);
  allocations.stop();
  EXPECT_EQ(allocations.count(), 0);
  const ContactState& s = gc.state();
  const double f = d * kc * kb / (kc + kb);
  EXPECT_NEAR(s.buffer_compression_m, d * kc / (kc + kb), 1e-9);
  EXPECT_NEAR(s.buffer_force_N, f, 1e-4 * f);
  EXPECT_NEAR(s.on_active_in_A.force_N.z(), -f, 1e-4 * f);  // the passive pushes the probe back
  EXPECT_NEAR(s.on_active_in_A.force_N.head<2>().norm(), 0.0, 1e-9);
  // The buffer's force along its line through (0.1, 0, z): about A's origin, 0.1 m x (-f z).
  EXPECT_NEAR(s.on_active_in_A.torque_Nm.y(), 0.1 * f, 1e-4 * f);
  EXPECT_NEAR(s.potential_energy_J,
              0.5 * kb * s.buffer_compression_m * s.buffer_compression_m +
                  0.5 * kc * (d - s.buffer_compression_m) * (d - s.buffer_compression_m),
              1e-6);
}

TEST(Contact, SeriesBufferHeadOscillatesAtTheSeriesFrequency) {
  // Undamped, released extended against the plane: x(t) = x_eq (1 - cos w t), w = sqrt((k_c + k_b)/m),
  // and the body feels k_b x (between 0 and 2 k_b x_eq), not the contact. k_c < k_b keeps the head
  // on the plane (2 x_eq < d).
  const double kc = 5e4, kb = 2e5, m = 0.5, d = 0.002, h = 1e-6;
  BufferRig rig(kc, kb, 0.0, m, d, Vec3(0.0, 0.0, 0.29));
  GeometricContact gc(rig.p);
  gc.resetBuffer(0.0);
  const double w = std::sqrt((kc + kb) / m), x_eq = d * kc / (kc + kb);
  const Twist still;
  double prev = -x_eq, t_first = -1.0, t_last = -1.0, x_max = 0.0, f_max = 0.0;
  int crossings = 0;
  for (int i = 1; i <= static_cast<int>(12.0 * 2.0 * M_PI / w / h); ++i) {
    const double t = i * h;
    const ContactState& s = gc.evaluate(t, rig.P, still);
    const double e = s.buffer_compression_m - x_eq;
    if (prev < 0.0 && e >= 0.0) {  // upward crossing, interpolated
      const double tc = t - h * e / (e - prev);
      if (t_first < 0.0) t_first = tc;
      t_last = tc;
      ++crossings;
    }
    prev = e;
    x_max = std::max(x_max, s.buffer_compression_m);
    f_max = std::max(f_max, -s.on_active_in_A.force_N.z());
  }
  ASSERT_GE(crossings, 11);
  EXPECT_NEAR((t_last - t_first) / (crossings - 1), 2.0 * M_PI / w, 1e-3 * 2.0 * M_PI / w);
  EXPECT_NEAR(x_max, 2.0 * x_eq, 1e-2 * x_eq);
  EXPECT_NEAR(f_max, 2.0 * kb * x_eq, 1e-2 * kb * x_eq);
}


// The bottom stop, statically: a plane overlapping the extended head by d with k_c d / (k_c + k_b)
// beyond the stroke holds the head on its stop, where it is a rigid rod. Hand-computed rigid
// reference: the head's contact at depth d − stroke, F = k_c (d − stroke) along −z through the
// buffer's line x = 0.1 m, so τ_y = 0.1 F about A's origin; nothing of the series spring.
TEST(Contact, SeriesBufferOnItsBottomStopIsARigidContact) {
  const double kc = 1e6, kb = 5e4, d = 0.004, stroke = 0.002;
  BufferRig rig(kc, kb, 80.0, 0.5, d, Vec3(0.1, 0.0, 0.29));
  rig.p.active.buffer.stroke_m = stroke;
  ASSERT_GT(d * kc / (kc + kb), stroke);  // the free equilibrium lies beyond the stop
  GeometricContact gc(rig.p);
  gc.resetBuffer(0.0);
  const Twist still;
  for (int i = 1; i <= 30000; ++i) (void)gc.evaluate(i * 1e-4, rig.P, still);
  const ContactState& s = gc.state();
  const double f = kc * (d - stroke);
  EXPECT_EQ(s.buffer_compression_m, stroke);
  EXPECT_EQ(s.buffer_rate_mps, 0.0);
  EXPECT_NEAR(s.buffer_force_N, f, 1e-9 * f);
  EXPECT_NEAR(s.on_active_in_A.force_N.z(), -f, 1e-9 * f);
  EXPECT_NEAR(s.on_active_in_A.force_N.head<2>().norm(), 0.0, 1e-9);
  EXPECT_NEAR(s.on_active_in_A.torque_Nm.y(), 0.1 * f, 1e-9 * f);
  EXPECT_NEAR(s.on_active_in_A.torque_Nm.x(), 0.0, 1e-9);
  EXPECT_NEAR(s.on_active_in_A.torque_Nm.z(), 0.0, 1e-9);
}

// The bottom stop, dynamically: a plane driven into the head at 0.5 m/s throws it onto its stop
// at about 1 m/s; the inelastic stop must hand the part's momentum to the body. Conservation of
// momentum of the moving part: Σ h F_body = Σ h F_push(previous) − m (v_end − v_start), and the
// part starts and ends at rest, so the sensor's impulse equals the contact's; a stop that
// dropped the momentum would be short by m v_hit. The part's lost kinetic energy is ½ m v_hit².
// Afterwards the head rests on the stop: the rigid reference F = k_c (d − stroke).
TEST(Contact, SeriesBufferStopHandsTheMomentumToTheBody) {
  const double kc = 1e6, kb = 5e4, m = 0.5, stroke = 0.002, h = 1e-6, u = 0.5, d = 0.004;
  BufferRig rig(kc, kb, 0.0, m, d, Vec3(0.1, 0.0, 0.29));
  rig.p.active.buffer.stroke_m = stroke;
  GeometricContact gc(rig.p);
  gc.resetBuffer(0.0);
  const double z_touch = 0.29 + 0.02, z_end = z_touch - d, z0 = z_touch + 0.001;
  double impulse_body = 0.0, impulse_push = 0.0, push_prev = 0.0, stop_impulse = 0.0, loss = 0.0;
  int hits = 0;
  const int n = 100000;  // 0.1 s: the plane is in place after 0.01 s
  for (int i = 1; i <= n; ++i) {
    const double t = i * h;
    Pose P = rig.P;
    P.position_m.z() = std::max(z_end, z0 - u * t);
    Twist tw;
    if (P.position_m.z() > z_end) tw.linear_mps = Vec3(0.0, 0.0, -u);
    const ContactState& s = gc.evaluate(t, P, tw);
    impulse_body += h * -s.on_active_in_A.force_N.z();
    impulse_push += h * push_prev;
    push_prev = s.buffer_push_N;
    if (s.buffer_stop_impulse_Ns != 0.0) ++hits;
    stop_impulse += s.buffer_stop_impulse_Ns;
    loss += s.buffer_stop_impulse_Ns * s.buffer_stop_impulse_Ns / (2.0 * m);
  }
  const ContactState& s = gc.state();
  ASSERT_EQ(s.buffer_compression_m, stroke);
  ASSERT_EQ(s.buffer_rate_mps, 0.0);
  ASSERT_GE(hits, 1);
  const double v_hit = stop_impulse / m;
  EXPECT_GT(v_hit, 0.5);  // thrown by the plane: a real impact, not a quasi-static arrival
  // Discretisation: on the stop the body feels this evaluation's push, the moving part was
  // driven by the previous one's; the sums differ by the boundary term h (F_end − F_landing),
  // at most h k_c d (4e-3 N s here, against m v_hit ≈ 0.6 N s that a lossy stop would drop).
  EXPECT_NEAR(impulse_body, impulse_push, h * kc * d + 1e-3 * m * v_hit);
  EXPECT_NEAR(s.buffer_stop_loss_J, loss, 1e-12);  // Σ ½ m v² of every arrest
  const double f = kc * (d - stroke);
  EXPECT_NEAR(-s.on_active_in_A.force_N.z(), f, 1e-9 * f);
  EXPECT_NEAR(s.on_active_in_A.torque_Nm.y(), 0.1 * f, 1e-9 * f);
}

// The stability bound of the explicit contact push (independent: the formulas by hand).
TEST(Contact, SeriesBufferStabilityBoundIsComputedFromTheContactLaw) {
  BufferRig rig(1e6, 5e4, 0.0, 0.5, 0.004, Vec3(0.1, 0.0, 0.29));
  SeriesBufferStability b = seriesBufferStability(rig.p, 1e-4);
  EXPECT_DOUBLE_EQ(b.contact_stiffness_N_per_m, 1e6);
  EXPECT_NEAR(b.h_omega, 1e-4 * std::sqrt(1e6 / 0.5), 1e-12);
  EXPECT_TRUE(b.stable());
  EXPECT_EQ(b.active_shape, "probe.head");
  EXPECT_FALSE(seriesBufferStability(rig.p, 1.5e-3).stable());  // 1.5e-3 sqrt(2e6) = 2.12
  // Hertz, K = 2e10 N/m^1.5: the tangent stiffness 1.5 K sqrt(δ) where K δ^1.5 = k_b stroke.
  rig.p.law.law = NormalLaw::kHertz;
  rig.p.law.stiffness = 2e10;
  const double delta = std::pow(5e4 * 0.05 / 2e10, 1.0 / 1.5);
  b = seriesBufferStability(rig.p, 1e-4);
  EXPECT_NEAR(b.contact_stiffness_N_per_m, 1.5 * 2e10 * std::sqrt(delta), 1e-9 * b.contact_stiffness_N_per_m);
  // No buffer: nothing to check.
  rig.p.active.buffer.enabled = false;
  EXPECT_TRUE(seriesBufferStability(rig.p, 1.0).stable());
}

}  // namespace
}  // namespace dockhil::contact
