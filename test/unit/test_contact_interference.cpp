// Interference check of commanded platform poses (exec/interference.h, SafetyMonitor::
// checkClearance): FCL's leg–leg capsule distances against an independent minimisation of the
// segment–segment distance, the plate clearance against the hand-computed gap, the latched fault
// naming the two parts, the config keys, and the allocation-free check.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>

#include "dockhil/config/rig_config.h"
#include "dockhil/contact/interference_standin.h"
#include "dockhil/exec/safety.h"
#include "dockhil/validation/scenario.h"
#include "support/alloc_counter.h"
#include "support/hand_platform.h"
#include "support/process_temp_dir.h"

namespace dockhil::exec {
namespace {

using model::Pose;
using model::Quat;
using model::Vec3;

// Segment–segment distance by a grid search refined by shrinking the grid (independent of FCL).
double segmentDistance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  double s_lo = 0, s_hi = 1, t_lo = 0, t_hi = 1, best = 1e9, bs = 0, bt = 0;
  for (int round = 0; round < 12; ++round) {
    const int n = 40;
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n; ++j) {
        const double s = s_lo + (s_hi - s_lo) * i / n, t = t_lo + (t_hi - t_lo) * j / n;
        const double d = ((a0 + s * (a1 - a0)) - (b0 + t * (b1 - b0))).norm();
        if (d < best) {
          best = d;
          bs = s;
          bt = t;
        }
      }
    }
    const double ws = (s_hi - s_lo) / 8, wt = (t_hi - t_lo) / 8;
    s_lo = std::max(0.0, bs - ws), s_hi = std::min(1.0, bs + ws);
    t_lo = std::max(0.0, bt - wt), t_hi = std::min(1.0, bt + wt);
  }
  return best;
}

struct Reference {
  double clearance = 1e9;
  int a = -1, b = -1;
};
Reference legReference(const model::StewartGeometry& g, const Pose& top, double r) {
  Reference ref;
  for (int i = 0; i < 6; ++i) {
    for (int j = i + 1; j < 6; ++j) {
      const auto& li = g.legs[static_cast<std::size_t>(i)];
      const auto& lj = g.legs[static_cast<std::size_t>(j)];
      const double d = segmentDistance(li.base_anchor_m, top * li.top_anchor_m, lj.base_anchor_m, top * lj.top_anchor_m) - 2 * r;
      if (d < ref.clearance) ref = {d, i, j};
    }
  }
  return ref;
}

Pose yawed(double yaw_rad, double z = 1.1) {
  Pose p;
  p.position_m = Vec3(0.0, 0.0, z);
  p.orientation = Quat(Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()));
  return p;
}

TEST(Interference, LegClearancesMatchAnIndependentSegmentDistance) {
  const auto g = testsupport::handGeometry();
  InterferenceConfig cfg;
  cfg.enabled = true;
  InterferenceCheck check(cfg, g);
  for (const double yaw_deg : {0.0, 20.0, -35.0, 50.0, 70.0}) {
    Pose top = yawed(yaw_deg * M_PI / 180.0);
    top.position_m += Vec3(0.05, -0.03, 0.0);
    const Reference ref = legReference(g, top, cfg.leg_radius_m);
    const InterferenceCheck::Result r = check.check(top);
    EXPECT_NEAR(r.clearance_m, std::max(0.0, ref.clearance), 1e-6) << "yaw " << yaw_deg;
    if (ref.clearance > 1e-3) {
      EXPECT_EQ(r.part_a, ref.a) << "yaw " << yaw_deg;
      EXPECT_EQ(r.part_b, ref.b) << "yaw " << yaw_deg;
    }
  }
}

TEST(Interference, TopPlateToBasePlateGap) {
  const auto g = testsupport::handGeometry();
  InterferenceConfig cfg;
  cfg.enabled = true;
  cfg.leg_radius_m = 0.001;  // thin legs: the plates are the closest parts
  InterferenceCheck check(cfg, g);
  // A level top 0.06 m above the base: plate bottom at 0.06 - 0.04, base plate top at 0.
  const InterferenceCheck::Result r = check.check(yawed(0.0, 0.06));
  const Reference legs = legReference(g, yawed(0.0, 0.06), cfg.leg_radius_m);
  ASSERT_GT(legs.clearance, 0.02);
  EXPECT_NEAR(r.clearance_m, 0.02, 1e-6);
  EXPECT_STREQ(InterferenceCheck::partName(r.part_a), "top_plate");
  EXPECT_STREQ(InterferenceCheck::partName(r.part_b), "base_plate");
}

config::SafetyConfig safetyWithInterference(double min_clearance) {
  config::SafetyConfig s;
  s.interference = true;
  s.min_clearance_m = min_clearance;
  return s;
}

TEST(Interference, SafetyMonitorLatchesTheFaultNamingBothParts) {
  const auto g = testsupport::handGeometry();
  const Pose top = yawed(70.0 * M_PI / 180.0);
  const Reference ref = legReference(g, top, 0.03);
  ASSERT_GT(ref.clearance, 0.0);
  SafetyMonitor ok(safetyWithInterference(ref.clearance - 1e-3), g, 1e-3);
  EXPECT_TRUE(ok.checkClearance(1.0, top));
  EXPECT_NEAR(ok.lastClearance(), ref.clearance, 1e-6);
  SafetyMonitor m(safetyWithInterference(ref.clearance + 1e-3), g, 1e-3);
  EXPECT_FALSE(m.checkClearance(1.0, top));
  ASSERT_TRUE(m.faulted());
  EXPECT_EQ(m.fault().cause, FaultCause::kInterference);
  EXPECT_STREQ(toString(FaultCause::kInterference), "interference");
  // The named pair is one of the closest (the platform's 3-fold symmetry makes ties).
  bool named = false;
  for (int i = 0; i < 6; ++i) {
    for (int j = i + 1; j < 6; ++j) {
      const auto& li = g.legs[static_cast<std::size_t>(i)];
      const auto& lj = g.legs[static_cast<std::size_t>(j)];
      const double d = segmentDistance(li.base_anchor_m, top * li.top_anchor_m, lj.base_anchor_m, top * lj.top_anchor_m) - 0.06;
      std::ostringstream want;
      want << "interference: leg" << i + 1 << " and leg" << j + 1 << " ";
      if (std::abs(d - ref.clearance) < 1e-6 && std::string(m.fault().text).find(want.str()) != std::string::npos) named = true;
    }
  }
  EXPECT_TRUE(named) << m.fault().text;
  EXPECT_NEAR(m.fault().value, ref.clearance, 1e-6);
  // Off (no executive.safety.interference): nothing is checked.
  SafetyMonitor off(config::SafetyConfig{}, g, 1e-3);
  EXPECT_TRUE(off.checkClearance(1.0, yawed(0.0, 0.0)));
}

TEST(Interference, OverlappingPartsFaultEvenWithAZeroMargin) {
  // Capsules 1 cm fatter (each) than the gap between the closest legs overlap: FCL reports
  // distance 0, and a configured margin of 0 must still latch the fault.
  const auto g = testsupport::handGeometry();
  const Pose top = yawed(70.0 * M_PI / 180.0);
  const Reference ref = legReference(g, top, 0.03);
  ASSERT_GT(ref.clearance, 0.0);
  config::SafetyConfig s = safetyWithInterference(0.0);
  s.leg_radius_m = 0.03 + ref.clearance / 2.0 + 0.01;
  SafetyMonitor m(s, g, 1e-3);
  EXPECT_FALSE(m.checkClearance(1.0, top));
  ASSERT_TRUE(m.faulted());
  EXPECT_EQ(m.fault().cause, FaultCause::kInterference);
  EXPECT_LE(m.fault().value, 0.0);
}

TEST(Interference, CheckIsAllocationFree) {
  const auto g = testsupport::handGeometry();
  InterferenceConfig cfg;
  cfg.enabled = true;
  InterferenceCheck check(cfg, g);
  (void)check.check(yawed(0.0));
  double sum = 0.0;
  testsupport::AllocationCounter allocations;
  for (int k = 0; k < 1000; ++k) sum += check.check(yawed(1e-3 * k)).clearance_m;
  allocations.stop();
  EXPECT_GT(sum, 0.0);
  EXPECT_EQ(allocations.count(), 0);
}

// --- The rig's frame and the mounted mechanisms (InterferenceConfig::parts) ----------------------

// Distance from a point to a solid box (centre c, axes R, half sizes h) and to a solid cylinder
// (axis z of R, radius, half length): by hand, clamping in the shape's frame.
double pointBox(const Vec3& p, const Pose& box, const Vec3& size) {
  const Vec3 q = box.orientation.inverse() * (p - box.position_m);
  Vec3 e;
  for (int k = 0; k < 3; ++k) e[k] = std::max(0.0, std::abs(q[k]) - 0.5 * size[k]);
  return e.norm();
}
double pointCylinder(const Vec3& p, const Pose& cyl, double radius, double length) {
  const Vec3 q = cyl.orientation.inverse() * (p - cyl.position_m);
  const double dr = std::max(0.0, std::hypot(q.x(), q.y()) - radius), dz = std::max(0.0, std::abs(q.z()) - 0.5 * length);
  return std::hypot(dr, dz);
}
// Minimum over a segment of a convex distance function: golden-section search on the parameter.
template <class F>
double segmentMin(const Vec3& a, const Vec3& b, F f) {
  double lo = 0.0, hi = 1.0;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int k = 0; k < 200; ++k) {
    const double s1 = hi - g * (hi - lo), s2 = lo + g * (hi - lo);
    if (f(a + s1 * (b - a)) < f(a + s2 * (b - a))) hi = s2; else lo = s1;
  }
  return f(a + 0.5 * (lo + hi) * (b - a));
}

contact::ShapeSpec boxShape(const std::string& name, const Pose& pose, const Vec3& size) {
  contact::ShapeSpec s;
  s.name = name;
  s.type = contact::ShapeType::kBox;
  s.box_size_m = size;
  s.pose = pose;
  return s;
}
contact::ShapeSpec cylinderShape(const std::string& name, const Pose& pose, double radius, double length) {
  contact::ShapeSpec s;
  s.name = name;
  s.type = contact::ShapeType::kCylinder;
  s.radius_m = radius;
  s.length_m = length;
  s.pose = pose;
  return s;
}

// A column beside leg 1, outside the platform: its centre `gap` beyond the leg's surface at the
// leg's midpoint (home pose), yawed to face the leg.
Pose besideLeg(const model::StewartGeometry& g, int leg, double offset) {
  const auto& l = g.legs[static_cast<std::size_t>(leg)];
  const Vec3 m = 0.5 * (l.base_anchor_m + g.home_top_in_base * l.top_anchor_m);
  const Vec3 u = Vec3(m.x(), m.y(), 0.0).normalized();
  Pose p;
  p.position_m = m + offset * u;
  p.orientation = Quat(Eigen::AngleAxisd(std::atan2(u.y(), u.x()), Vec3::UnitZ()));
  return p;
}

TEST(Interference, FrameColumnsBesideALegAreAsFarAsByHand) {
  const auto g = testsupport::handGeometry();
  const double r = 0.03;
  const Vec3 box_size(0.1, 0.1, 0.2);
  const Pose box = besideLeg(g, 0, r + 0.08 + 0.05);  // the leg leans out by 0.036 m over the column's height
  const Pose cyl = besideLeg(g, 3, r + 0.09 + 0.05);
  InterferenceConfig cfg;
  cfg.enabled = true;
  cfg.parts.push_back({"frame.column_box", boxShape("column_box", box, box_size), false, false});
  cfg.parts.push_back({"frame.column_cyl", cylinderShape("column_cyl", cyl, 0.05, 0.2), false, false});
  InterferenceCheck check(cfg, g);
  EXPECT_EQ(check.pairs(), 15 + 1 + 2 * (6 + 1));  // legs, plates; each column: six legs and the top plate
  int checked = 0;
  for (const Vec3& shift : {Vec3(0, 0, 0), Vec3(0.02, -0.01, 0.03), Vec3(-0.02, 0.02, -0.05), Vec3(0.0, 0.02, 0.05)}) {
    for (const double yaw_deg : {0.0, 6.0, -8.0}) {
      Pose top = yawed(yaw_deg * M_PI / 180.0);
      top.position_m += shift;
      double want = 1e9;
      std::string want_a, want_b;
      for (int i = 0; i < 6; ++i) {
        const auto& l = g.legs[static_cast<std::size_t>(i)];
        const Vec3 a = l.base_anchor_m, b = top * l.top_anchor_m;
        const double db = segmentMin(a, b, [&](const Vec3& p) { return pointBox(p, box, box_size); }) - r;
        const double dc = segmentMin(a, b, [&](const Vec3& p) { return pointCylinder(p, cyl, 0.05, 0.2); }) - r;
        if (db < want) want = db, want_a = InterferenceCheck::partName(i), want_b = "frame.column_box";
        if (dc < want) want = dc, want_a = InterferenceCheck::partName(i), want_b = "frame.column_cyl";
      }
      const Reference legs = legReference(g, top, r);
      ASSERT_LT(want, legs.clearance) << "the columns are the closest parts";
      ASSERT_GT(want, 0.0) << "apart";
      const InterferenceCheck::Result res = check.check(top);
      EXPECT_NEAR(res.clearance_m, want, 1e-6) << "shift " << shift.transpose() << " yaw " << yaw_deg;
      EXPECT_EQ(check.name(res.part_a), want_a);
      EXPECT_EQ(check.name(res.part_b), want_b);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 12);
}

TEST(Interference, TheTopPlateKeepsItsClearanceFromAFrameBeamAbove) {
  // A beam across the rig 0.2 m above the home top: the top plate's upper face (z = 0 of top)
  // rises towards it; its distance by hand is 0.2 - dz for a level top raised by dz.
  const auto g = testsupport::handGeometry();
  InterferenceConfig cfg;
  cfg.enabled = true;
  cfg.leg_radius_m = 0.001;  // thin legs: the leg pairs stay further apart than the beam
  Pose beam;
  beam.position_m = Vec3(0.0, 0.0, 1.1 + 0.2 + 0.05);
  cfg.parts.push_back({"frame.beam", boxShape("beam", beam, Vec3(0.8, 0.2, 0.1)), false, false});  // clear of the legs' top ends
  InterferenceCheck check(cfg, g);
  for (const double dz : {0.0, 0.05, 0.1}) {
    ASSERT_GT(legReference(g, yawed(0.0, 1.1 + dz), cfg.leg_radius_m).clearance, 0.2 - dz);
    const InterferenceCheck::Result r = check.check(yawed(0.0, 1.1 + dz));
    EXPECT_NEAR(r.clearance_m, 0.2 - dz, 1e-6);
    EXPECT_STREQ(check.name(r.part_a), "top_plate");
    EXPECT_STREQ(check.name(r.part_b), "frame.beam");
  }
}

// The annulus of a top plate with a central opening, by hand: the distance of a point at radius
// r from the plate's axis and height z in the top frame (the plate from z = -t to 0, r_o to R).
double annulusDistance(double r, double z, double r_o, double R, double t) {
  const double dr = std::max({r_o - r, r - R, 0.0}), dz = std::max({z, -t - z, 0.0});
  return std::hypot(dr, dz);
}

TEST(Interference, ATopPlateWithAnOpeningIsItsAnnulusWithinTheStatedBounds) {
  // Parts of the frame at points around and inside the opening of the top plate (home pose,
  // level): a ball's clearance is the annulus's by hand (the closed form); a short vertical
  // capsule's (the ring of boxes) is never more than the annulus's by hand (conservative) and less
  // by at most the ring's stated bound: r_o (1 - cos(pi/N)) into the opening, R (1/cos(pi/N) - 1)
  // at the rim, exact above and below the plate's faces. A solid plate overlaps them in the opening.
  const auto g = testsupport::handGeometry();
  constexpr double kR = 0.65, kT = 0.04, kRo = 0.1, kRho = 0.02, kHalf = 0.01;  // the capsule: +-kHalf along z
  const double h = M_PI / InterferenceCheck::kTopPlateRingSegments;
  const double into_opening = kRo * (1.0 - std::cos(h)), beyond_rim = kR * (1.0 / std::cos(h) - 1.0);
  struct Case {
    double r, angle, z, below;  // the point in the top frame (cylindrical), the ring's allowed shortfall
  };
  const Case cases[] = {
      {0.0, 0.0, -0.02, into_opening},      // on the axis, in the opening at the plate's mid-depth
      {0.03, 0.0, -0.02, into_opening},     // off the axis towards a box's centre
      {0.03, h, -0.02, into_opening},       // ... towards the joint of two boxes
      {0.05, 0.3, -0.035, into_opening},
      {0.0, 0.0, 0.06, into_opening},       // above the opening: the rim's edge
      {0.3, 0.1, 0.1, 1e-9},                // above the ring: its face, exact
      {0.5, 2.0, -0.1, 1e-9},               // below the ring
      {kR + 0.05, 0.0, -0.02, beyond_rim},  // beyond the rim
      {kR + 0.05, h, -0.02, beyond_rim},
  };
  // A level top at home, and one shifted and tilted (the part placed in the top's frame, its axis
  // along the top's z): the distance is the same in the top's frame.
  Pose tilted = yawed(0.4, 1.15);
  tilted.position_m += Vec3(0.03, -0.02, 0.0);
  tilted.orientation = tilted.orientation * Quat(Eigen::AngleAxisd(0.25, Vec3(1.0, 2.0, 0.0).normalized()));
  for (const Pose& top : {yawed(0.0), tilted})
  for (const Case& c : cases) {
    for (const bool ball : {true, false}) {
      SCOPED_TRACE(std::string(ball ? "ball" : "capsule") + " at r " + std::to_string(c.r) + " angle " +
                   std::to_string(c.angle) + " z " + std::to_string(c.z) + " top z " + std::to_string(top.position_m.z()));
      contact::ShapeSpec part;
      part.name = "part";
      part.type = ball ? contact::ShapeType::kSphere : contact::ShapeType::kCapsule;
      part.radius_m = kRho;
      part.length_m = 2.0 * kHalf;
      part.pose.position_m = top * Vec3(c.r * std::cos(c.angle), c.r * std::sin(c.angle), c.z);
      part.pose.orientation = top.orientation;
      InterferenceConfig cfg;
      cfg.enabled = true;
      cfg.leg_radius_m = 0.001;  // thin legs: far from the part
      cfg.top_plate_radius_m = kR;
      cfg.top_plate_thickness_m = kT;
      cfg.top_plate_opening_radius_m = kRo;
      cfg.parts.push_back({"frame.part", part, false, false});
      InterferenceCheck check(cfg, g);
      // Neither the annulus nor its ring is paired with the legs (they stand on the plate) or
      // the base plate (the solid disc's pair): 15 leg pairs, the plates, 6 legs with the part,
      // and the annulus (a ball) or its 24 boxes (any other shape) with the part.
      EXPECT_EQ(check.pairs(), 15 + 1 + 6 + (ball ? 1 : InterferenceCheck::kTopPlateRingSegments));
      // By hand: the ball's centre, or the capsule's axis (a vertical segment: its closest height
      // to the plate's slab), in the (radius, height) half-plane, less the radius.
      const double z_near = ball ? c.z : std::clamp(-0.5 * kT, c.z - kHalf, c.z + kHalf);
      const double exact = annulusDistance(c.r, z_near, kRo, kR, kT) - kRho;
      ASSERT_GT(exact, 0.0);
      const InterferenceCheck::Result r = check.check(top);
      EXPECT_STREQ(check.name(r.part_a), "top_plate");
      EXPECT_STREQ(check.name(r.part_b), "frame.part");
      EXPECT_LE(r.clearance_m, exact + 1e-9);
      EXPECT_GE(r.clearance_m, exact - (ball ? 0.0 : c.below) - 1e-9);
      if (c.r < kRo && c.z > -kT && c.z < 0.0) {
        cfg.top_plate_opening_radius_m = 0.0;  // the solid plate: the part is inside it
        InterferenceCheck solid(cfg, g);
        EXPECT_EQ(solid.pairs(), 15 + 1 + 6 + 1);
        EXPECT_EQ(solid.check(top).clearance_m, 0.0);
      }
    }
  }
  // The ring's bound is reached: a capsule on the axis in the opening at mid-depth is r_o cos(pi/N)
  // from the ring's innermost faces (on the boxes' axes).
  const Pose top = yawed(0.0);
  contact::ShapeSpec capsule;
  capsule.type = contact::ShapeType::kCapsule;
  capsule.radius_m = kRho;
  capsule.length_m = 2.0 * kHalf;
  capsule.pose.position_m = top * Vec3(0.0, 0.0, -0.02);
  InterferenceConfig cfg;
  cfg.enabled = true;
  cfg.leg_radius_m = 0.001;
  cfg.top_plate_opening_radius_m = kRo;
  cfg.parts.push_back({"frame.capsule", capsule, false, false});
  InterferenceCheck check(cfg, g);
  EXPECT_NEAR(check.check(top).clearance_m, kRo * std::cos(h) - kRho, 1e-9);
  // An opening as large as the plate, or negative, is refused.
  cfg.top_plate_opening_radius_m = cfg.top_plate_radius_m;
  EXPECT_THROW(InterferenceCheck(cfg, g), InterferenceError);
  cfg.top_plate_opening_radius_m = -0.01;
  EXPECT_THROW(InterferenceCheck(cfg, g), InterferenceError);
}

// The mechanisms: a passive one on the top (a body on the plate and a block hanging below it at
// `block_in_top`), an active one hanging from the frame over it (the two bodies overlap where
// they dock: that is the docking, not a fault). P_in_top identity, A at the home top.
struct Mechanisms {
  contact::MechanismSpec active, passive;
  MountedMechanisms mounted;
};
Mechanisms blockMechanisms(const model::StewartGeometry& g, const Vec3& block_in_top) {
  Mechanisms m;
  m.passive.name = "passive";
  m.passive.shapes.push_back(boxShape("block", Pose{block_in_top, Quat::Identity()}, Vec3(0.05, 0.05, 0.05)));
  m.passive.shapes.push_back(cylinderShape("body", Pose{Vec3(0.0, 0.0, 0.15), Quat::Identity()}, 0.1, 0.3));
  m.active.name = "active";
  m.active.shapes.push_back(cylinderShape("body", Pose{Vec3(0.0, 0.0, 0.35), Quat::Identity()}, 0.1, 0.3));  // 0.2 m above the plate
  m.mounted.active = &m.active;
  m.mounted.A_in_base.position_m = g.home_top_in_base.position_m;
  m.mounted.passive = &m.passive;
  return m;
}

TEST(Interference, AMechanismShapeMovedIntoALegLatchesTheFaultNamingBoth) {
  const auto g = testsupport::handGeometry();
  config::SafetyConfig s = safetyWithInterference(0.02);
  s.interference_mechanisms = true;
  const Pose top = g.home_top_in_base;
  const Reference legs = legReference(g, top, s.leg_radius_m);
  // The block moves from below the plate's centre towards leg 1's axis, 0.2 m below the top.
  const auto& l1 = g.legs[0];
  const Vec3 a = l1.base_anchor_m, b = top * l1.top_anchor_m;
  const Vec3 target_in_top = top.inverse() * (b + (a - b) * (0.2 / (b.z() - a.z())));
  int apart = 0;
  for (int k = 0; k <= 20; ++k) {
    const Vec3 block = Vec3(0.0, 0.0, -0.2) + (k / 20.0) * (target_in_top - Vec3(0.0, 0.0, -0.2));
    const Mechanisms mech = blockMechanisms(g, block);
    SafetyMonitor m(s, g, 1e-3, mech.mounted);
    double want = 1e9;
    int want_leg = -1;
    for (int i = 0; i < 6; ++i) {
      const auto& l = g.legs[static_cast<std::size_t>(i)];
      const Pose block_in_base = top * Pose{block, Quat::Identity()};
      const double d = segmentMin(l.base_anchor_m, top * l.top_anchor_m,
                                  [&](const Vec3& p) { return pointBox(p, block_in_base, Vec3(0.05, 0.05, 0.05)); }) -
                       s.leg_radius_m;
      if (d < want) want = d, want_leg = i;
    }
    const bool ok = m.checkClearance(0.0, top);
    const std::string text = m.fault().text;
    if (want >= legs.clearance) {  // the legs' own pairs are the closest: the mechanisms are clear
      EXPECT_TRUE(ok) << text;
      EXPECT_NEAR(m.lastClearance(), legs.clearance, 1e-6);
      ++apart;
      continue;
    }
    EXPECT_NEAR(m.lastClearance(), std::max(0.0, want), 1e-6) << "step " << k;
    if (want >= 0.02) {
      EXPECT_TRUE(ok) << text;
      ++apart;
      continue;
    }
    ASSERT_FALSE(ok) << "step " << k;
    EXPECT_EQ(m.fault().cause, FaultCause::kInterference);
    EXPECT_NE(text.find("passive.block"), std::string::npos) << text;
    EXPECT_NE(text.find("leg" + std::to_string(want_leg + 1) + " "), std::string::npos) << text;
    EXPECT_NEAR(m.fault().value, std::max(0.0, want), 1e-6) << text;
    EXPECT_GT(apart, 5);  // it was clear at the start
    return;
  }
  FAIL() << "the block never reached a leg";
}

TEST(Interference, PartsWithoutAnAllocationFreeQueryAreRefusedAtStartUp) {
  const auto g = testsupport::handGeometry();
  InterferenceConfig cfg;
  cfg.enabled = true;
  contact::ShapeSpec floor;
  floor.name = "floor";
  floor.type = contact::ShapeType::kHalfspace;
  cfg.parts.push_back({"frame.floor", floor, false, false});
  try {
    InterferenceCheck check(cfg, g);
    FAIL() << "a halfspace was taken";
  } catch (const InterferenceError& e) {
    EXPECT_NE(std::string(e.what()).find("frame.floor"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("halfspace"), std::string::npos) << e.what();
  }
  // The mechanisms asked for without their geometry.
  config::SafetyConfig s = safetyWithInterference(0.02);
  s.interference_mechanisms = true;
  EXPECT_THROW(SafetyMonitor(s, g, 1e-3), InterferenceError);
}

TEST(Interference, CheckWithFrameAndMechanismsIsAllocationFree) {
  const auto g = testsupport::handGeometry();
  const Mechanisms mech = blockMechanisms(g, Vec3(0.0, 0.0, -0.2));
  config::SafetyConfig s = safetyWithInterference(0.02);
  s.interference_mechanisms = true;
  s.frame_shapes.push_back(boxShape("column", besideLeg(g, 0, 0.12), Vec3(0.1, 0.1, 0.6)));
  s.frame_shapes.push_back(cylinderShape("post", besideLeg(g, 3, 0.14), 0.05, 0.6));
  s.top_plate_opening_radius_m = 0.1;  // the top plate as its ring of boxes
  SafetyMonitor m(s, g, 1e-3, mech.mounted);
  double sum = 0.0;
  testsupport::AllocationCounter allocations;
  for (int k = 0; k < 1000; ++k) {
    Pose top = yawed(1e-3 * k);
    top.position_m += 4e-4 * k * (g.legs[0].base_anchor_m - Vec3(0, 0, 0));  // apart, then the block through leg 1 (overlap: GJK without EPA)
    (void)m.checkClearance(1e-3 * k, top);
    sum += m.lastClearance();
  }
  allocations.stop();
  EXPECT_TRUE(m.faulted());
  EXPECT_GT(sum, 0.0);
  EXPECT_EQ(allocations.count(), 0);
}

// ---- stand-ins (contact/interference_standin.h) -------------------------------------------

contact::ShapeSpec coneShell(const std::string& name, const Pose& pose, double R, double r, double L) {
  contact::ShapeSpec s;
  s.name = name;
  s.type = contact::ShapeType::kConeShell;
  s.radius_m = R;
  s.throat_radius_m = r;
  s.length_m = L;
  s.segments = 128;
  s.pose = pose;
  return s;
}

// The seed-001 drogue's shell (R 0.14 m at z = 0, r 0.025 m at z = 0.12 m): one cone on the
// shell's own wall, apex at H = 0.12 · 0.14 / 0.115 m. It contains every vertex of the contact's
// 128-gon shell (so every point of the shell: the cone is convex), hence it never reports more
// clearance than the shell.
TEST(Interference, AConeShellsStandInIsAConeOnItsWallThatContainsTheShell) {
  const Pose at_top{Vec3(0.0, 0.0, 0.01), Quat::Identity()};
  const auto s = contact::interferenceStandIn(coneShell("cone", at_top, 0.14, 0.025, 0.12));
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].suffix, " (hull)");
  const double H = 0.12 * 0.14 / 0.115;
  EXPECT_EQ(s[0].shape.type, contact::ShapeType::kCone);
  EXPECT_DOUBLE_EQ(s[0].shape.radius_m, 0.14);
  EXPECT_NEAR(s[0].shape.length_m, H, 1e-15);
  EXPECT_NEAR((s[0].shape.pose.position_m - Vec3(0.0, 0.0, 0.01 + 0.5 * H)).norm(), 0.0, 1e-15);  // FCL: base at -H/2
  const contact::TriangleMesh mesh = contact::coneShellMesh(0.14, 0.025, 0.12, 128);
  for (const Vec3& v : mesh.vertices) EXPECT_LE(std::hypot(v.x(), v.y()), 0.14 * (1.0 - v.z() / H) + 1e-12) << v.transpose();
  // A throat wider than half the mouth: a stack of cylinders, each with its slice's larger
  // radius (R 0.10, r 0.08 over 0.10 m: 2 slices, radii 0.10 and 0.09).
  const auto k = contact::interferenceStandIn(coneShell("tube", Pose{}, 0.10, 0.08, 0.10));
  ASSERT_EQ(k.size(), 2u);
  EXPECT_EQ(k[1].suffix, " (slice 2 of 2)");
  EXPECT_DOUBLE_EQ(k[0].shape.radius_m, 0.10);
  EXPECT_NEAR(k[1].shape.radius_m, 0.09, 1e-15);
  EXPECT_NEAR(k[1].shape.pose.position_m.z(), 0.075, 1e-15);
  // Flipped (the small end first): the cone's apex towards -z.
  const auto f = contact::interferenceStandIn(coneShell("funnel", Pose{}, 0.025, 0.14, 0.12));
  ASSERT_EQ(f.size(), 1u);
  EXPECT_NEAR((f[0].shape.pose * Vec3(0.0, 0.0, 0.5 * H) - Vec3(0.0, 0.0, 0.12 - H)).norm(), 0.0, 1e-12);  // the apex
  // A halfspace: a disc behind its face when it has an extent, none without.
  contact::ShapeSpec floor;
  floor.type = contact::ShapeType::kHalfspace;
  EXPECT_TRUE(contact::interferenceStandIn(floor).empty());
  floor.extent_radius_m = 0.05;
  floor.extent_thickness_m = 0.02;
  floor.pose = Pose{Vec3(0.0, 0.0, 0.31), Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX()))};
  const auto d = contact::interferenceStandIn(floor);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].shape.type, contact::ShapeType::kCylinder);
  EXPECT_NEAR((d[0].shape.pose.position_m - Vec3(0.0, 0.0, 0.32)).norm(), 0.0, 1e-15);  // the solid side, z > 0.31
}

// The shell on the top plate and a sphere of the frame beside it: the check's clearance against
// distances by hand in the shell's (rho, z) half-plane.
TEST(Interference, AConeShellOnTheTopIsAsFarFromAFramePartAsItsHullByHand) {
  const auto g = testsupport::handGeometry();
  const double H = 0.12 * 0.14 / 0.115;
  for (int c = 0; c < 3; ++c) {
    InterferenceConfig cfg;
    cfg.enabled = true;
    cfg.leg_radius_m = 0.001;
    const Pose shell_in_top{Vec3(0.0, 0.0, 0.01), Quat::Identity()};
    const bool tube = c == 2;
    cfg.parts.push_back({"passive.cone", tube ? coneShell("cone", shell_in_top, 0.10, 0.08, 0.10)
                                              : coneShell("cone", shell_in_top, 0.14, 0.025, 0.12),
                         true, false});
    // c 0: beside the wall at (rho, z) = (0.15, 0.08); c 1: on the axis 0.05 m above the throat;
    // c 2: beside the tube's upper slice.
    const double rho = c == 0 ? 0.15 : (c == 1 ? 0.0 : 0.15), z = c == 0 ? 0.08 : (c == 1 ? 0.17 : 0.075);
    const double rs = c == 0 ? 0.02 : 0.01;
    contact::ShapeSpec ball;
    ball.name = "ball";
    ball.type = contact::ShapeType::kSphere;
    ball.radius_m = rs;
    ball.pose.position_m = g.home_top_in_base * (shell_in_top * Vec3(rho, 0.0, z));
    cfg.parts.push_back({"frame.ball", ball, false, false});
    InterferenceCheck check(cfg, g);
    double hull = 0.0, shell = 0.0;
    if (c == 0) {
      // Distance to the wall's line through (0.14, 0) and (0, H), its foot inside the shell.
      hull = (H * (rho - 0.14) + 0.14 * z) / std::hypot(H, 0.14) - rs;
      shell = hull;
    } else if (c == 1) {
      hull = z - H - rs;                            // the apex
      shell = std::hypot(0.025, z - 0.12) - rs;     // the throat's rim
    } else {
      // Slice 1 (r 0.10, z 0..0.05): its rim at (0.10, 0.05); slice 2 (r 0.09, z 0.05..0.10): its side.
      hull = std::min(std::hypot(rho - 0.10, z - 0.05), rho - 0.09) - rs;
      const Vec3 n = Vec3(0.10, 0.0, 0.02).normalized();  // the wall from (0.10, 0) to (0.08, 0.10)
      shell = n.dot(Vec3(rho - 0.10, 0.0, z)) - rs;
    }
    const InterferenceCheck::Result r = check.check(g.home_top_in_base);
    ASSERT_LT(hull, legReference(g, g.home_top_in_base, cfg.leg_radius_m).clearance);
    EXPECT_NEAR(r.clearance_m, hull, 1e-6) << c;
    EXPECT_LE(r.clearance_m, shell + 1e-9) << c << ": never more than the shell";
    EXPECT_EQ(std::string(check.name(r.part_a)).rfind("passive.cone (", 0), 0u) << check.name(r.part_a);
    EXPECT_STREQ(check.name(r.part_b), "frame.ball");
  }
}

// Seed 001's mechanisms (the drogue: a cone shell and the socket floor with its extent; the
// probe's head) in the check: accepted, and the check allocation-free.
TEST(Interference, TheSeed001DrogueIsCheckedWithItsStandInAllocationFree) {
  auto spec = validation::loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition2.yaml");
  const model::StewartGeometry g = validation::resolveScenario(spec);
  // The shipped file's own check: the top plate with its opening, the head against the annulus's
  // closed form.
  const config::SafetyConfig s = spec.cfg.executive.safety;
  ASSERT_TRUE(s.interference_mechanisms);
  ASSERT_GT(s.top_plate_opening_radius_m, 0.0);
  const auto& p = spec.cfg.plant;
  SafetyMonitor m(s, g, 1e-3, MountedMechanisms{&p.geometric.active, p.A_in_base, &p.geometric.passive, p.P_in_top});
  const model::StewartKinematics kin(g);
  const Pose start = config::scenarioStartPose(spec.cfg, kin);
  EXPECT_TRUE(m.checkClearance(0.0, start)) << m.fault().text;
  double sum = 0.0;
  testsupport::AllocationCounter allocations;
  for (int k = 0; k < 1000; ++k) {
    Pose top = start;
    top.orientation = Quat(Eigen::AngleAxisd(1e-4 * k, Vec3::UnitZ())) * start.orientation;
    (void)m.checkClearance(1e-3 * k, top);
    sum += m.lastClearance();
  }
  allocations.stop();
  EXPECT_EQ(allocations.count(), 0);
  EXPECT_GT(sum, 0.0);
}

TEST(Interference, ConfigKeys) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  std::ifstream in(ref);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const std::string anchor = "    overrun_fault_streak: 10\n";
  ASSERT_NE(text.find(anchor), std::string::npos);
  auto load = [&](const std::string& section) {
    std::string t = text;
    t.replace(t.find(anchor), anchor.size(), anchor + section);
    const auto dir = std::filesystem::path(ref).parent_path();  // the URDF is found beside it
    const auto p = dir / ("interference_test_" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(p) << t;
    try {
      auto cfg = config::loadRigConfig(p.string());
      std::filesystem::remove(p);
      return std::make_pair(cfg.executive.safety, std::string());
    } catch (const config::ConfigError& e) {
      std::filesystem::remove(p);
      return std::make_pair(config::SafetyConfig{}, std::string(e.what()));
    }
  };
  const auto good = load("    interference: {min_clearance_m: 0.015, leg_radius_m: 0.035, top_plate: {radius_m: 0.7, thickness_m: 0.03},\n"
                         "                   base_plate: {radius_m: 1.1, thickness_m: 0.06}}\n");
  ASSERT_TRUE(good.second.empty()) << good.second;
  EXPECT_TRUE(good.first.interference);
  EXPECT_EQ(good.first.min_clearance_m, 0.015);
  EXPECT_EQ(good.first.leg_radius_m, 0.035);
  EXPECT_EQ(good.first.base_plate_thickness_m, 0.06);
  const auto bad = load("    interference: {min_clearance_m: 0.015, leg_radius_m: -0.035, top_plate: {radius_m: 0.7, thickness_m: 0.03},\n"
                        "                   base_plate: {radius_m: 1.1, thickness_m: 0.06}}\n");
  EXPECT_NE(bad.second.find("executive.safety.interference.leg_radius_m"), std::string::npos) << bad.second;
  const auto opening = load("    interference: {min_clearance_m: 0.015, leg_radius_m: 0.035,\n"
                            "                   top_plate: {radius_m: 0.7, thickness_m: 0.03, opening_radius_m: 0.1},\n"
                            "                   base_plate: {radius_m: 1.1, thickness_m: 0.06}}\n");
  ASSERT_TRUE(opening.second.empty()) << opening.second;
  EXPECT_EQ(opening.first.top_plate_opening_radius_m, 0.1);
  EXPECT_EQ(good.first.top_plate_opening_radius_m, 0.0);  // absent: a solid plate
  for (const char* r : {"0.7", "-0.1"}) {
    const auto refused = load(std::string("    interference: {min_clearance_m: 0.015, leg_radius_m: 0.035,\n"
                                          "                   top_plate: {radius_m: 0.7, thickness_m: 0.03, opening_radius_m: ") +
                              r + "},\n                   base_plate: {radius_m: 1.1, thickness_m: 0.06}}\n");
    EXPECT_NE(refused.second.find("executive.safety.interference.top_plate.opening_radius_m"), std::string::npos) << refused.second;
  }
  EXPECT_FALSE(config::loadRigConfig(ref).executive.safety.interference);  // the reference: off
  // The rig's frame, inline and from a URDF link's <collision> elements.
  const auto urdf = std::filesystem::temp_directory_path() / ("interference_frame_" + std::to_string(::getpid()) + ".urdf");
  std::ofstream(urdf) << "<robot name='rig'><link name='frame'>"
                         "<collision name='column1'><origin xyz='1.2 0 0.5'/><geometry><box size='0.1 0.1 1.0'/></geometry></collision>"
                         "<collision name='column2'><origin xyz='-1.2 0 0.5'/><geometry><cylinder radius='0.05' length='1.0'/></geometry></collision>"
                         "</link></robot>";
  const std::string plates = "top_plate: {radius_m: 0.7, thickness_m: 0.03}, base_plate: {radius_m: 1.1, thickness_m: 0.06}";
  const auto framed = load("    interference: {min_clearance_m: 0.015, leg_radius_m: 0.035, " + plates +
                           ",\n                   frame: {urdf: " + urdf.string() +
                           ", link: frame, shapes: [{name: beam, type: box, size_m: [3, 0.2, 0.1], pose: {position_m: [0, 0, 2]}}]}}\n");
  std::filesystem::remove(urdf);
  ASSERT_TRUE(framed.second.empty()) << framed.second;
  ASSERT_EQ(framed.first.frame_shapes.size(), 3u);
  EXPECT_EQ(framed.first.frame_shapes[0].type, contact::ShapeType::kBox);
  EXPECT_NEAR(framed.first.frame_shapes[0].pose.position_m.x(), 1.2, 1e-12);
  EXPECT_EQ(framed.first.frame_shapes[1].type, contact::ShapeType::kCylinder);
  EXPECT_EQ(framed.first.frame_shapes[2].name, "beam");
  EXPECT_FALSE(framed.first.interference_mechanisms);
  const auto halfspace = load("    interference: {min_clearance_m: 0.015, leg_radius_m: 0.035, " + plates +
                              ",\n                   frame: {shapes: [{name: floor, type: halfspace}]}}\n");
  EXPECT_NE(halfspace.second.find("executive.safety.interference.frame"), std::string::npos) << halfspace.second;
  EXPECT_NE(halfspace.second.find("floor"), std::string::npos) << halfspace.second;
  // The reference's contact is the spring device: no mechanism geometry to check.
  const auto no_mech = load("    interference: {min_clearance_m: 0.015, leg_radius_m: 0.035, " + plates + ", mechanisms: true}\n");
  EXPECT_NE(no_mech.second.find("executive.safety.interference.mechanisms"), std::string::npos) << no_mech.second;
}

// The platform URDF (config/stewart.urdf) with some of its collision geometry edited.
struct UrdfVariant {
  std::string urdf, rig;  // files
};
std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void replaceAll(std::string& text, const std::string& from, const std::string& to) {
  std::size_t n = 0;
  for (auto at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()), ++n) text.replace(at, from.size(), to);
  ASSERT_GT(n, 0u) << from;
}
// The reference rig (config/validation.yaml) on a copy of the URDF, with an interference block.
UrdfVariant urdfVariant(const std::string& name, const std::string& urdf_text, const std::string& interference) {
  const std::string src = std::string(DOCKHIL_SOURCE_DIR) + "/config/";
  static const testsupport::ProcessTempDir tmp("dockhil_urdf_collision_");
  const auto dir = tmp.get();
  UrdfVariant v{(dir / (name + ".urdf")).string(), (dir / (name + ".yaml")).string()};
  std::ofstream(v.urdf) << urdf_text;
  std::string rig = readText(src + "validation.yaml");
  const std::string urdf_key = "urdf: stewart.urdf";
  const std::string anchor = "    overrun_fault_streak: 10\n";
  EXPECT_NE(rig.find(urdf_key), std::string::npos);
  EXPECT_NE(rig.find(anchor), std::string::npos);
  rig.replace(rig.find(urdf_key), urdf_key.size(), "urdf: " + v.urdf);
  rig.replace(rig.find(anchor), anchor.size(), anchor + interference);
  std::ofstream(v.rig) << rig;
  return v;
}
std::string configError(const std::string& rig) {
  try {
    const config::RigConfig cfg = config::loadRigConfig(rig);
    (void)config::loadPlatform(cfg);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Interference, SizesLeftOutComeFromTheUrdfsCollisionGeometryAndAKeyOverridesIt) {
  const std::string reference = readText(std::string(DOCKHIL_SOURCE_DIR) + "/config/stewart.urdf");
  // The shipped URDF's collision geometry is the shipped scenarios' interference keys.
  {
    const UrdfVariant v = urdfVariant("shipped", reference, "    interference: {min_clearance_m: 0.02}\n");
    const config::RigConfig cfg = config::loadRigConfig(v.rig);
    const auto& s = cfg.executive.safety;
    EXPECT_EQ(s.leg_radius_m, 0.03);  // the housing (0.03) over the rod (0.02)
    EXPECT_EQ(s.top_plate_radius_m, 0.65);
    EXPECT_EQ(s.top_plate_thickness_m, 0.04);
    EXPECT_EQ(s.base_plate_radius_m, 1.05);
    EXPECT_EQ(s.base_plate_thickness_m, 0.05);
  }
  // Thicker housings (45 mm), a top plate 0.7 m x 60 mm.
  std::string edited = reference;
  replaceAll(edited, "<cylinder radius=\"0.03\" ", "<cylinder radius=\"0.045\" ");
  replaceAll(edited, "<origin xyz=\"0 0 -0.02\" rpy=\"0 0 0\"/>\n      <geometry><cylinder radius=\"0.65\" length=\"0.04\"/>",
             "<origin xyz=\"0 0 -0.03\" rpy=\"0 0 0\"/>\n      <geometry><cylinder radius=\"0.7\" length=\"0.06\"/>");
  const UrdfVariant v = urdfVariant("edited", edited, "    interference: {min_clearance_m: 0.02}\n");
  const config::RigConfig cfg = config::loadRigConfig(v.rig);
  const model::StewartGeometry g = config::loadPlatform(cfg);
  const auto& s = cfg.executive.safety;
  EXPECT_EQ(s.leg_radius_m, 0.045);
  EXPECT_EQ(s.top_plate_radius_m, 0.7);
  EXPECT_EQ(s.top_plate_thickness_m, 0.06);
  EXPECT_EQ(s.base_plate_radius_m, 1.05);
  InterferenceCheck check(exec::interferenceSizes(s), g);  // the sizes as the safety monitor takes them
  // By hand: the legs' axes' segment distance less two 45 mm radii, and the 60 mm top plate's
  // underside above the base plate's top face (z = 0) at the pose's height.
  for (const Pose& top : {g.home_top_in_base, yawed(0.4, 0.9), yawed(-0.3, 0.16)}) {
    const Reference legs = legReference(g, top, 0.045);
    const double plates = top.position_m.z() - 0.06;
    const InterferenceCheck::Result r = check.check(top);
    EXPECT_NEAR(r.clearance_m, std::max(0.0, std::min(legs.clearance, plates)), 1e-6) << top.position_m.transpose();
  }
  // A key overrides the URDF's size of its part, the others still from the URDF.
  const UrdfVariant o = urdfVariant("override", edited,
                                    "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.025, top_plate: {thickness_m: 0.01}}\n");
  const config::RigConfig co = config::loadRigConfig(o.rig);
  EXPECT_EQ(co.executive.safety.leg_radius_m, 0.025);
  EXPECT_EQ(co.executive.safety.top_plate_radius_m, 0.7);
  EXPECT_EQ(co.executive.safety.top_plate_thickness_m, 0.01);
  InterferenceCheck overridden(exec::interferenceSizes(co.executive.safety), g);
  const Pose low = yawed(-0.3, 0.16);
  const Reference legs = legReference(g, low, 0.025);
  EXPECT_NEAR(overridden.check(low).clearance_m, std::max(0.0, std::min(legs.clearance, 0.16 - 0.01)), 1e-6);
}

TEST(Interference, CollisionGeometryTheCheckCannotTakeIsRefusedNamingTheLink) {
  const std::string reference = readText(std::string(DOCKHIL_SOURCE_DIR) + "/config/stewart.urdf");
  const std::string block = "    interference: {min_clearance_m: 0.02}\n";
  const std::string housing3 =
      "<link name=\"leg3_cyl\">\n    <collision>\n      <origin xyz=\"0 0 0.512257227435\" rpy=\"0 0 0\"/>\n"
      "      <geometry><cylinder radius=\"0.03\" length=\"1.02451445487\"/></geometry>";
  ASSERT_NE(reference.find(housing3), std::string::npos);
  const auto with = [&](const std::string& from, const std::string& to) {
    std::string t = reference;
    replaceAll(t, from, to);
    return t;
  };
  // A mesh for a leg.
  std::string msg = configError(urdfVariant("mesh", with(housing3, "<link name=\"leg3_cyl\">\n    <collision>\n      <origin xyz=\"0 0 0.5\" rpy=\"0 0 0\"/>\n"
                                                                  "      <geometry><mesh filename=\"housing.stl\"/></geometry>"),
                                            block).rig);
  EXPECT_NE(msg.find("mesh.urdf: link 'leg3_cyl'"), std::string::npos) << msg;  // the URDF file and the link
  EXPECT_NE(msg.find("is a mesh"), std::string::npos) << msg;
  EXPECT_NE(msg.find("interference.leg_radius_m: not given"), std::string::npos) << msg;  // refused where it is taken
  // The same URDF is the platform's for everything else (review, session 9: it had refused the
  // platform itself): with no interference check, and with the legs' radius given, it loads.
  const std::string mesh_urdf = with(housing3, "<link name=\"leg3_cyl\">\n    <collision>\n      <origin xyz=\"0 0 0.5\" rpy=\"0 0 0\"/>\n"
                                               "      <geometry><mesh filename=\"housing.stl\"/></geometry>");
  EXPECT_EQ(configError(urdfVariant("mesh_nocheck", mesh_urdf, "").rig), "no error");
  EXPECT_EQ(configError(urdfVariant("mesh_keyed", mesh_urdf, "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.03}\n").rig),
            "no error");
  // A cylinder off the leg's axis.
  msg = configError(urdfVariant("offset", with(housing3, "<link name=\"leg3_cyl\">\n    <collision>\n      <origin xyz=\"0.1 0 0.5\" rpy=\"0 0 0\"/>\n"
                                                         "      <geometry><cylinder radius=\"0.03\" length=\"1.02451445487\"/></geometry>"),
                                block).rig);
  EXPECT_NE(msg.find("link 'leg3_cyl'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("on the leg's axis"), std::string::npos) << msg;
  // A cylinder without its radius: urdfdom refuses the link.
  msg = configError(urdfVariant("noradius", with("<cylinder radius=\"0.02\" length=\"0.5\"/>", "<cylinder length=\"0.5\"/>"), block).rig);
  EXPECT_NE(msg.find("leg1_rod"), std::string::npos) << msg;
  // One leg without, the others with.
  std::string t = reference;
  {
    // leg3's rod too, so that leg 3 has none.
    const auto a = t.find("<link name=\"leg3_cyl\">");
    const auto b = t.find("<link name=\"leg3_tip\"/>");
    ASSERT_NE(a, std::string::npos);
    t.replace(a, b - a, "<link name=\"leg3_cyl\"/>\n  <link name=\"leg3_rod\"/>\n  ");
  }
  msg = configError(urdfVariant("noleg3", t, block).rig);
  EXPECT_NE(msg.find("'leg3_tip' has no <collision>"), std::string::npos) << msg;
  // A plate cylinder not under the frame's origin.
  msg = configError(urdfVariant("plate", with("<origin xyz=\"0 0 -0.02\" rpy=\"0 0 0\"/>", "<origin xyz=\"0 0 0.02\" rpy=\"0 0 0\"/>"), block).rig);
  EXPECT_NE(msg.find("link 'top_link'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("origin (0, 0, -length/2)"), std::string::npos) << msg;
  // No collision geometry and no key: the block must give the size.
  std::string bare = reference;
  for (auto a = bare.find("\">\n    <collision>"); a != std::string::npos; a = bare.find("\">\n    <collision>")) {
    const auto end = bare.find("</link>", a);
    bare.replace(a, end + 7 - a, "\"/>");
  }
  ASSERT_EQ(bare.find("<collision>"), std::string::npos);
  msg = configError(urdfVariant("bare", bare, block).rig);
  EXPECT_NE(msg.find("executive.safety.interference.leg_radius_m: not given"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no <collision> for the legs"), std::string::npos) << msg;
  msg = configError(urdfVariant("bare2", bare, "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.03, top_plate: {radius_m: 0.65}}\n").rig);
  EXPECT_NE(msg.find("executive.safety.interference.top_plate.thickness_m: not given"), std::string::npos) << msg;
  // The same URDF with every size given loads (the keys stand alone).
  msg = configError(urdfVariant("bare3", bare,
                                "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.03, top_plate: {radius_m: 0.65, thickness_m: 0.04},\n"
                                "                   base_plate: {radius_m: 1.05, thickness_m: 0.05}}\n")
                        .rig);
  EXPECT_EQ(msg, "no error");
}

// Inside-tests of the primitives by hand (FCL's conventions: centred on the shape's frame, the
// axis z; the cone's apex at +length/2), for the sweep's containment test.
bool insidePrimitive(const contact::ShapeSpec& sh, const Vec3& p_in_parent, double tol) {
  const Vec3 p = sh.pose.inverse() * p_in_parent;
  const double h = 0.5 * sh.length_m, rho = std::hypot(p.x(), p.y());
  switch (sh.type) {
    case contact::ShapeType::kSphere: return p.norm() <= sh.radius_m + tol;
    case contact::ShapeType::kBox: return (p.cwiseAbs() - 0.5 * sh.box_size_m).maxCoeff() <= tol;
    case contact::ShapeType::kCylinder: return std::abs(p.z()) <= h + tol && rho <= sh.radius_m + tol;
    case contact::ShapeType::kCone:
      return std::abs(p.z()) <= h + tol && rho <= sh.radius_m * (h - p.z()) / sh.length_m + tol;
    case contact::ShapeType::kCapsule: return (p - Vec3(0.0, 0.0, std::clamp(p.z(), -h, h))).norm() <= sh.radius_m + tol;
    default: return false;
  }
}

// Points of a primitive's surface (its frame), for the containment test.
std::vector<Vec3> surfacePoints(const contact::ShapeSpec& sh) {
  std::vector<Vec3> pts;
  const double h = 0.5 * sh.length_m;
  for (int i = 0; i < 24; ++i) {
    const double a = 2.0 * M_PI * i / 24;
    for (int j = 0; j <= 8; ++j) {
      const double u = -1.0 + 2.0 * j / 8;  // along the axis, -1..1
      switch (sh.type) {
        case contact::ShapeType::kSphere: {
          const double el = 0.5 * M_PI * u;
          pts.push_back(sh.radius_m * Vec3(std::cos(el) * std::cos(a), std::cos(el) * std::sin(a), std::sin(el)));
          break;
        }
        case contact::ShapeType::kBox:
          pts.push_back(0.5 * Vec3(sh.box_size_m.x() * std::cos(a) / std::max(std::abs(std::cos(a)), std::abs(std::sin(a))),
                                   sh.box_size_m.y() * std::sin(a) / std::max(std::abs(std::cos(a)), std::abs(std::sin(a))),
                                   sh.box_size_m.z() * u));
          break;
        case contact::ShapeType::kCylinder: pts.push_back(Vec3(sh.radius_m * std::cos(a), sh.radius_m * std::sin(a), h * u)); break;
        case contact::ShapeType::kCone: {
          const double r = sh.radius_m * (1.0 - u) / 2.0;  // base (u = -1) to apex (u = 1)
          pts.push_back(Vec3(r * std::cos(a), r * std::sin(a), h * u));
          break;
        }
        case contact::ShapeType::kCapsule: {
          const double el = 0.5 * M_PI * u;  // the hemispheres' points, the cylinder's between
          const Vec3 c(0.0, 0.0, el >= 0 ? h : -h);
          pts.push_back(c + sh.radius_m * Vec3(std::cos(el) * std::cos(a), std::cos(el) * std::sin(a), std::sin(el)));
          pts.push_back(Vec3(sh.radius_m * std::cos(a), sh.radius_m * std::sin(a), h * u));
          break;
        }
        default: break;
      }
    }
  }
  return pts;
}

TEST(Interference, AMovingShapesSweepHoldsItAtEveryPointOfItsTravel) {
  const Quat tilted(Eigen::AngleAxisd(0.7, Vec3(1.0, 2.0, -0.5).normalized()));
  const Vec3 at(0.1, -0.2, 0.3);
  std::vector<contact::ShapeSpec> shapes;
  contact::ShapeSpec sphere;
  sphere.type = contact::ShapeType::kSphere;
  sphere.radius_m = 0.008;
  shapes.push_back(sphere);
  shapes.push_back(boxShape("box", Pose{}, Vec3(0.04, 0.02, 0.06)));
  shapes.push_back(cylinderShape("cyl", Pose{}, 0.03, 0.05));
  contact::ShapeSpec cone = cylinderShape("cone", Pose{}, 0.03, 0.05);
  cone.type = contact::ShapeType::kCone;
  shapes.push_back(cone);
  contact::ShapeSpec capsule = cylinderShape("cap", Pose{}, 0.01, 0.04);
  capsule.type = contact::ShapeType::kCapsule;
  shapes.push_back(capsule);
  for (contact::ShapeSpec sh : shapes) {
    sh.pose = Pose{at, tilted};
    // Travels along the shape's own axes (the exact cases) and an oblique one.
    for (const Vec3& dir_local : {Vec3(0, 0, -1), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.3, -0.5, 0.8).normalized()}) {
      const Vec3 travel = tilted * dir_local * 0.0605;  // seed 000's jaw stroke
      const contact::ShapeSpec swept = contact::interferenceSweep(sh, travel);
      for (int k = 0; k <= 10; ++k) {
        contact::ShapeSpec moved = sh;
        moved.pose.position_m += (k / 10.0) * travel;
        for (const Vec3& q : surfacePoints(moved))
          ASSERT_TRUE(insidePrimitive(swept, moved.pose * q, 1e-12))
              << contact::toString(sh.type) << " travel " << dir_local.transpose() << " step " << k << " point " << q.transpose();
      }
      // Exact where the swept volume is a primitive: nothing beyond the travel's two ends.
      const bool sphere_case = sh.type == contact::ShapeType::kSphere;
      const bool axial = dir_local.cwiseAbs().maxCoeff() == 1.0 &&
                         (sh.type == contact::ShapeType::kBox || (dir_local.z() != 0.0 && sh.type != contact::ShapeType::kCone));
      if (sphere_case || axial) {
        const Vec3 beyond = sh.pose.position_m + travel + travel.normalized() * (sphere_case ? sh.radius_m + 1e-6 : 1e-6 +
            (sh.type == contact::ShapeType::kBox ? 0.5 * std::abs(sh.box_size_m.dot(dir_local.cwiseAbs()))
                                                 : 0.5 * sh.length_m + (sh.type == contact::ShapeType::kCapsule ? sh.radius_m : 0.0)));
        EXPECT_FALSE(insidePrimitive(swept, beyond, 0.0)) << contact::toString(sh.type) << " " << dir_local.transpose();
        EXPECT_TRUE(insidePrimitive(swept, beyond - 2e-6 * travel.normalized(), 0.0)) << contact::toString(sh.type);
      }
    }
  }
  // No travel: the shape itself.
  const contact::ShapeSpec same = contact::interferenceSweep(shapes[1], Vec3::Zero());
  EXPECT_EQ(same.type, contact::ShapeType::kBox);
  EXPECT_EQ(same.box_size_m, shapes[1].box_size_m);
}

TEST(Interference, AJawClosingTowardsALegIsCheckedOverItsWholeTravel) {
  // The active mechanism (fixed to the base, at the home top) carries a jaw tip, a sphere that
  // travels 0.15 m towards leg 1's axis: at its start it is far from every leg, at the end of its
  // travel 0.01 m from leg 1's surface. The check holds the whole travel from the start (the
  // executive does not know where in its motion the jaw is): the clearance is the distance of
  // leg 1's axis segment to the tip's travel segment, less both radii, by hand.
  const auto g = testsupport::handGeometry();
  config::SafetyConfig s = safetyWithInterference(0.02);
  s.interference_mechanisms = true;
  const Pose top = g.home_top_in_base;
  const auto& l1 = g.legs[0];
  const Vec3 a = l1.base_anchor_m, b = top * l1.top_anchor_m;
  const Vec3 mid = 0.5 * (a + b);
  const Vec3 axis = (b - a).normalized();
  const Vec3 out = (mid - Vec3(0.0, 0.0, mid.z())).normalized();       // horizontal, away from the centre
  const Vec3 across = (out - axis * axis.dot(out)).normalized();        // normal to the leg, outwards
  const double r_tip = 0.008;
  const Vec3 end_in_base = mid - across * (s.leg_radius_m + r_tip + 0.01);  // 0.01 m from the leg's surface
  const Vec3 start_in_base = end_in_base - across * 0.15;
  contact::MechanismSpec active, passive;
  active.name = "active";
  passive.name = "passive";
  contact::ShapeSpec tip;
  tip.name = "jaw1";
  tip.type = contact::ShapeType::kSphere;
  tip.radius_m = r_tip;
  MountedMechanisms mounted;
  mounted.A_in_base = Pose{g.home_top_in_base.position_m, Quat(Eigen::AngleAxisd(0.4, Vec3::UnitZ()))};  // A turned: the motion's frame counts
  tip.pose = Pose{mounted.A_in_base.inverse() * start_in_base, Quat::Identity()};
  tip.motion.velocity_mps = mounted.A_in_base.orientation.conjugate() * (across * 0.01);  // in A
  tip.motion.stroke_m = 0.15;
  active.shapes.push_back(tip);
  passive.shapes.push_back(cylinderShape("body", Pose{Vec3(0.0, 0.0, 0.05), Quat::Identity()}, 0.05, 0.1));
  mounted.active = &active;
  mounted.passive = &passive;
  const double want = segmentDistance(a, b, start_in_base, end_in_base) - s.leg_radius_m - r_tip;
  ASSERT_NEAR(want, 0.01, 1e-6);
  ASSERT_GT((start_in_base - mid).norm() - s.leg_radius_m - r_tip, 0.1);  // the start alone is far
  SafetyMonitor m(s, g, 1e-3, mounted);
  EXPECT_FALSE(m.checkClearance(0.0, top));
  EXPECT_NEAR(m.lastClearance(), want, 1e-6);
  const std::string text = m.fault().text;
  EXPECT_NE(text.find("active.jaw1 (over its travel)"), std::string::npos) << text;
  EXPECT_NE(text.find("leg1 "), std::string::npos) << text;
  // Without the motion the same tip at its start is clear.
  active.shapes[0].motion = contact::ShapeMotion{};
  SafetyMonitor still(s, g, 1e-3, mounted);
  EXPECT_TRUE(still.checkClearance(0.0, top)) << still.fault().text;
}

}  // namespace
}  // namespace dockhil::exec
