#include "dockhil/exec/interference.h"

#include "dockhil/contact/interference_standin.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "contact/fcl_distance.h"

namespace dockhil::exec {
namespace {

using contact::fcl_detail::DistanceFn;
using contact::fcl_detail::distanceFn;  // bounded primitives only (no EPA: overlapping is reported, not measured)
using contact::fcl_detail::Geom;
using contact::fcl_detail::Solver;
using contact::ShapeType;

void requirePositive(double v, const std::string& who, const char* what) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    throw InterferenceError("interference part " + who + ": " + what + " must be positive and finite, got " + std::to_string(v));
  }
}

std::shared_ptr<Geom> makeGeometry(const InterferencePart& p) {
  const contact::ShapeSpec& s = p.shape;
  switch (s.type) {
    case ShapeType::kSphere: requirePositive(s.radius_m, p.name, "radius_m"); return std::make_shared<fcl::Sphered>(s.radius_m);
    case ShapeType::kBox:
      for (int k = 0; k < 3; ++k) requirePositive(s.box_size_m[k], p.name, "size_m");
      return std::make_shared<fcl::Boxd>(s.box_size_m.x(), s.box_size_m.y(), s.box_size_m.z());
    case ShapeType::kCylinder:
    case ShapeType::kCone:
    case ShapeType::kCapsule:
      requirePositive(s.radius_m, p.name, "radius_m");
      requirePositive(s.length_m, p.name, "length_m");
      if (s.type == ShapeType::kCylinder) return std::make_shared<fcl::Cylinderd>(s.radius_m, s.length_m);
      if (s.type == ShapeType::kCone) return std::make_shared<fcl::Coned>(s.radius_m, s.length_m);
      return std::make_shared<fcl::Capsuled>(s.radius_m, s.length_m);
    default: break;
  }
  throw InterferenceError("interference part " + p.name + ": a " + contact::toString(s.type) +
                          " has no allocation-free distance query in the interference check (use sphere, box, "
                          "cylinder, cone or capsule shapes)");
}

// A capsule enclosing the shape, in the shape frame: its axis from -h to +h along `axis`, its
// radius (FCL's shapes are centred on their frame's origin).
struct Core {
  fcl::Vector3d axis = fcl::Vector3d::UnitZ();
  double half = 0.0, radius = 0.0;
};
Core enclosingCapsule(const contact::ShapeSpec& s) {
  Core c;
  switch (s.type) {
    case ShapeType::kSphere: c.radius = s.radius_m; break;
    case ShapeType::kBox: {
      int k = 0;
      s.box_size_m.maxCoeff(&k);
      c.axis = fcl::Vector3d::Unit(k);
      c.half = 0.5 * s.box_size_m[k];
      c.radius = 0.5 * std::hypot(s.box_size_m[(k + 1) % 3], s.box_size_m[(k + 2) % 3]);
      break;
    }
    case ShapeType::kCylinder:
    case ShapeType::kCone:
    case ShapeType::kCapsule:
      c.half = 0.5 * s.length_m;
      c.radius = s.radius_m;
      break;
    default: c.radius = std::numeric_limits<double>::infinity();
  }
  return c;
}

// Distance between the segments p1–q1 and p2–q2 (closest points of two segments, the standard
// clamped solution).
double segmentSegment(const fcl::Vector3d& p1, const fcl::Vector3d& q1, const fcl::Vector3d& p2, const fcl::Vector3d& q2) {
  const fcl::Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  constexpr double kEps = 1e-18;
  if (a <= kEps && e <= kEps) return r.norm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p1 + s * d1 - (p2 + t * d2)).norm();
}

// The parts with a cone shell (or a halfspace with an extent) replaced by its conservative
// primitive stand-in (contact/interference_standin.h); a shape without one stays, for
// makeGeometry to refuse.
std::vector<InterferencePart> withStandIns(const std::vector<InterferencePart>& parts) {
  std::vector<InterferencePart> out;
  for (const InterferencePart& p : parts) {
    const std::vector<contact::StandIn> stand_in = contact::interferenceStandIn(p.shape);
    if (stand_in.empty()) {
      out.push_back(p);
      continue;
    }
    // A prescribed motion (a jaw closing): every primitive over its whole travel, so that the
    // check holds whenever in the run the shape is where it moves.
    const contact::ShapeMotion& m = p.shape.motion;
    const double speed = m.velocity_mps.norm();
    const bool moves = m.stroke_m > 0.0 && speed > 0.0;
    const model::Vec3 travel = moves ? model::Vec3(m.velocity_mps * (m.stroke_m / speed)) : model::Vec3::Zero();
    for (const contact::StandIn& s : stand_in)
      out.push_back({p.name + s.suffix + (moves ? " (over its travel)" : ""), moves ? contact::interferenceSweep(s.shape, travel) : s.shape,
                     p.on_top, p.docking});
  }
  return out;
}

fcl::Transform3d toFcl(const model::Pose& p) {
  fcl::Transform3d t = fcl::Transform3d::Identity();
  t.linear() = p.orientation.toRotationMatrix();
  t.translation() = p.position_m;
  return t;
}

}  // namespace

// The platform's own pairs (leg–leg, top plate–base plate) come first in the pair list.
constexpr std::size_t kPlatformPairs = model::kNumLegs * (model::kNumLegs - 1) / 2 + 1;

struct InterferenceCheck::Impl {
  struct Pair {
    int a = 0, b = 0;
    DistanceFn fn = nullptr;
    bool annulus_sphere = false;  // a: the top plate's annulus, b: a sphere (closed form)
  };
  Solver solver;
  std::array<fcl::Capsuled, model::kNumLegs> legs{fcl::Capsuled(1, 1), fcl::Capsuled(1, 1), fcl::Capsuled(1, 1),
                                                  fcl::Capsuled(1, 1), fcl::Capsuled(1, 1), fcl::Capsuled(1, 1)};
  fcl::Cylinderd top_plate{1, 1}, base_plate{1, 1};
  std::vector<std::shared_ptr<Geom>> owned;  // the configured parts' shapes
  // Per part (legs, plates, configured parts): shape, type, pose in its frame, pose in base.
  std::vector<const Geom*> geom;
  std::vector<ShapeType> type;
  // ring: 1 a box of the top plate's ring, 2 the annulus itself (the pairs with spheres)
  std::vector<char> on_top, docking, ring;
  double opening_m = 0.0;
  std::vector<fcl::Transform3d> local, tf;
  // Enclosing capsules for the branch and bound (legs: their own; plates: unused), and their
  // axes' end points in base, updated with the parts.
  std::vector<Core> core;
  std::vector<fcl::Vector3d> core_a, core_b;
  std::vector<std::string> names;
  std::vector<Pair> pairs;
  model::StewartGeometry geometry;
};

InterferenceCheck::InterferenceCheck(const InterferenceConfig& cfg, const model::StewartGeometry& geometry)
    : cfg_(cfg), impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.geometry = geometry;
  for (auto& c : im.legs) c.radius = cfg.leg_radius_m;
  im.top_plate = fcl::Cylinderd(cfg.top_plate_radius_m, cfg.top_plate_thickness_m);
  im.base_plate = fcl::Cylinderd(cfg.base_plate_radius_m, cfg.base_plate_thickness_m);
  auto add = [&](const Geom* g, ShapeType t, bool top, bool dock, const fcl::Transform3d& local, const std::string& name,
                 const Core& core, char ring = 0) {
    im.ring.push_back(ring);
    im.core.push_back(core);
    im.core_a.push_back(local * (-core.half * core.axis));
    im.core_b.push_back(local * (core.half * core.axis));
    im.geom.push_back(g);
    im.type.push_back(t);
    im.on_top.push_back(top ? 1 : 0);
    im.docking.push_back(dock ? 1 : 0);
    im.local.push_back(local);
    im.tf.push_back(local);
    im.names.push_back(name);
  };
  for (int i = 0; i < model::kNumLegs; ++i) {
    add(&im.legs[static_cast<std::size_t>(i)], ShapeType::kCapsule, false, false, fcl::Transform3d::Identity(), partName(i),
        Core{fcl::Vector3d::UnitZ(), 0.0, cfg.leg_radius_m});
  }
  fcl::Transform3d top_local = fcl::Transform3d::Identity();  // the top plate lies below the anchor plane
  top_local.translation() = fcl::Vector3d(0.0, 0.0, -0.5 * cfg.top_plate_thickness_m);
  add(&im.top_plate, ShapeType::kCylinder, true, false, top_local, partName(model::kNumLegs),
      Core{fcl::Vector3d::UnitZ(), 0.5 * cfg.top_plate_thickness_m, cfg.top_plate_radius_m});
  fcl::Transform3d base_local = fcl::Transform3d::Identity();
  base_local.translation() = fcl::Vector3d(0.0, 0.0, -0.5 * cfg.base_plate_thickness_m);
  add(&im.base_plate, ShapeType::kCylinder, false, false, base_local, partName(model::kNumLegs + 1),
      Core{fcl::Vector3d::UnitZ(), 0.5 * cfg.base_plate_thickness_m, cfg.base_plate_radius_m});
  const double opening = cfg.top_plate_opening_radius_m;
  if (!(opening >= 0.0 && opening < cfg.top_plate_radius_m)) {
    throw InterferenceError("interference: top_plate opening_radius_m must be in [0, radius_m), got " + std::to_string(opening));
  }
  im.opening_m = opening;
  const std::vector<InterferencePart> parts = withStandIns(cfg.parts);
  // The ring pairs with the fixed parts that are not spheres only: without one it is not built
  // (the check would move its boxes every call for nothing).
  const bool ring_pairs = std::any_of(parts.begin(), parts.end(), [](const InterferencePart& p) {
    return !p.on_top && p.shape.type != ShapeType::kSphere;
  });
  if (opening > 0.0) {
    // The annulus itself, for the spheres (their distance to it in closed form, exact).
    add(&im.top_plate, ShapeType::kCylinder, true, false, top_local, partName(model::kNumLegs),
        Core{fcl::Vector3d::UnitZ(), 0.5 * cfg.top_plate_thickness_m, cfg.top_plate_radius_m}, 2);
    // For any other shape the annulus as a ring of boxes, box k containing the sector of half-angle pi/N about the
    // angle 2 pi k / N: radially from the inner arc's chord (r_o cos(pi/N)) to the rim (R),
    // across 2 R sin(pi/N) (the sector's widest), the plate's thickness below the anchor plane.
    constexpr int kN = kTopPlateRingSegments;
    const double half = 3.14159265358979323846 / kN, R = cfg.top_plate_radius_m, t = cfg.top_plate_thickness_m;
    const double r_in = opening * std::cos(half);
    const fcl::Vector3d size(R - r_in, 2.0 * R * std::sin(half), t);
    for (int k = 0; ring_pairs && k < kN; ++k) {
      contact::ShapeSpec box;
      box.type = ShapeType::kBox;
      box.box_size_m = size;
      im.owned.push_back(std::make_shared<fcl::Boxd>(size.x(), size.y(), size.z()));
      const double angle = 2.0 * half * k;
      fcl::Transform3d local = fcl::Transform3d::Identity();
      local.linear() = fcl::AngleAxisd(angle, fcl::Vector3d::UnitZ()).toRotationMatrix();
      local.translation() = fcl::Vector3d(0.5 * (r_in + R) * std::cos(angle), 0.5 * (r_in + R) * std::sin(angle), -0.5 * t);
      add(im.owned.back().get(), ShapeType::kBox, true, false, local, partName(model::kNumLegs), enclosingCapsule(box), 1);
    }
  }
  for (const InterferencePart& p : parts) {
    im.owned.push_back(makeGeometry(p));
    add(im.owned.back().get(), p.shape.type, p.on_top, p.docking, toFcl(p.shape.pose), p.name, enclosingCapsule(p.shape));
  }

  for (int i = 0; i < model::kNumLegs; ++i) {
    for (int j = i + 1; j < model::kNumLegs; ++j) im.pairs.push_back({i, j, distanceFn(ShapeType::kCapsule, ShapeType::kCapsule)});
  }
  im.pairs.push_back({model::kNumLegs, model::kNumLegs + 1, distanceFn(ShapeType::kCylinder, ShapeType::kCylinder)});
  const int n = static_cast<int>(im.geom.size());
  for (int k = kParts; k < n; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    if (im.ring[ku] != 0) continue;  // the top plate's ring: its pairs are those of the later parts
    for (int i = 0; i < model::kNumLegs; ++i) im.pairs.push_back({i, k, distanceFn(ShapeType::kCapsule, im.type[ku])});
    for (int m = model::kNumLegs; m < k; ++m) {
      const auto mu = static_cast<std::size_t>(m);
      if (im.on_top[mu] == im.on_top[ku]) continue;         // one rigid body
      if (m == model::kNumLegs && opening > 0.0) continue;  // the plate with an opening: its annulus or ring
      if (im.docking[mu] != 0 && im.docking[ku] != 0) continue;  // the mechanisms' contact is the docking
      const bool sphere = im.type[ku] == ShapeType::kSphere;
      if (im.ring[mu] == 2) {
        if (sphere) im.pairs.push_back({m, k, nullptr, true});
        continue;
      }
      if (im.ring[mu] == 1 && sphere) continue;  // the annulus's closed form instead
      im.pairs.push_back({m, k, distanceFn(im.type[mu], im.type[ku])});
    }
  }
  for (const auto& p : im.pairs) {
    if (p.fn == nullptr && !p.annulus_sphere) throw InterferenceError("interference: no distance query for " + im.names[static_cast<std::size_t>(p.a)] +
                                                 " and " + im.names[static_cast<std::size_t>(p.b)]);
  }
  // Warm-up (FCL's function-local statics) at the home pose.
  (void)check(geometry.home_top_in_base);
}

InterferenceCheck::~InterferenceCheck() = default;

const char* InterferenceCheck::partName(int part) {
  static constexpr const char* kNames[kParts] = {"leg1", "leg2", "leg3", "leg4", "leg5", "leg6", "top_plate", "base_plate"};
  return part >= 0 && part < kParts ? kNames[part] : "?";
}

const char* InterferenceCheck::name(int part) const {
  return part >= 0 && part < static_cast<int>(impl_->names.size()) ? impl_->names[static_cast<std::size_t>(part)].c_str() : "?";
}

int InterferenceCheck::pairs() const { return static_cast<int>(impl_->pairs.size()); }

InterferenceCheck::Result InterferenceCheck::check(const model::Pose& top_in_base) noexcept {
  Impl& im = *impl_;
  Result r;
  r.clearance_m = std::numeric_limits<double>::infinity();
  for (int i = 0; i < model::kNumLegs; ++i) {
    const auto iu = static_cast<std::size_t>(i);
    const auto& leg = im.geometry.legs[iu];
    const model::Vec3 a = leg.base_anchor_m, b = top_in_base * leg.top_anchor_m;
    const model::Vec3 d = b - a;
    const double len = d.norm();
    im.legs[iu].lz = len;  // FCL's capsule: cylinder part of length lz along z, centred
    fcl::Transform3d& tf = im.tf[iu];
    tf.setIdentity();
    tf.linear() = model::Quat::FromTwoVectors(model::Vec3::UnitZ(), d / len).toRotationMatrix();
    tf.translation() = 0.5 * (a + b);
    im.core_a[iu] = a;
    im.core_b[iu] = b;
  }
  const fcl::Transform3d top = toFcl(top_in_base);
  for (std::size_t k = model::kNumLegs; k < im.tf.size(); ++k) {
    if (im.on_top[k] == 0) continue;
    im.tf[k] = top * im.local[k];
    im.core_a[k] = im.tf[k] * (-im.core[k].half * im.core[k].axis);
    im.core_b[k] = im.tf[k] * (im.core[k].half * im.core[k].axis);
  }
  for (std::size_t n = 0; n < im.pairs.size(); ++n) {
    const Impl::Pair& p = im.pairs[n];
    const auto a = static_cast<std::size_t>(p.a), b = static_cast<std::size_t>(p.b);
    if (p.annulus_sphere) {
      // The sphere's centre in the plate's frame (its mid-depth): the distance to the annulus in
      // the (radius, height) half-plane, from the rectangle [opening, R] x [-t/2, t/2].
      const fcl::Vector3d q = im.tf[a].linear().transpose() * (im.tf[b].translation() - im.tf[a].translation());
      const double rho = std::hypot(q.x(), q.y());
      const double dr = std::max({im.opening_m - rho, rho - im.top_plate.radius, 0.0});
      const double dz = std::max(std::abs(q.z()) - 0.5 * im.top_plate.lz, 0.0);
      const double dist = std::max(0.0, std::hypot(dr, dz) - static_cast<const fcl::Sphered*>(im.geom[b])->radius);
      if (dist < r.clearance_m) {
        r.clearance_m = dist;
        r.part_a = p.a;
        r.part_b = p.b;
      }
      continue;
    }
    if (n >= kPlatformPairs) {
      // Branch and bound on the configured parts: a pair whose enclosing capsules are no closer
      // than the smallest distance so far cannot change the result. A plate (a disc) is bounded
      // by its slab and by its infinite cylinder; b is never a plate.
      double lower = 0.0;
      if (p.a == model::kNumLegs || p.a == model::kNumLegs + 1) {
        const fcl::Vector3d c = im.tf[a].translation(), z = im.tf[a].linear().col(2);
        const double za = z.dot(im.core_a[b] - c), zb = z.dot(im.core_b[b] - c);
        const double slab = (za > 0.0 && zb > 0.0) || (za < 0.0 && zb < 0.0) ? std::min(std::abs(za), std::abs(zb)) - im.core[a].half : 0.0;
        const double radial = segmentSegment(c - 1e3 * z, c + 1e3 * z, im.core_a[b], im.core_b[b]) - im.core[a].radius;
        lower = std::max(slab, radial) - im.core[b].radius;
      } else {
        lower = segmentSegment(im.core_a[a], im.core_b[a], im.core_a[b], im.core_b[b]) - im.core[a].radius - im.core[b].radius;
      }
      if (lower >= r.clearance_m) continue;
    }
    double dist = 0.0;
    if (!p.fn(im.solver, im.geom[a], im.tf[a], im.geom[b], im.tf[b], &dist)) dist = 0.0;  // overlapping
    dist = std::max(0.0, dist);
    if (dist < r.clearance_m) {
      r.clearance_m = dist;
      r.part_a = p.a;
      r.part_b = p.b;
    }
  }
  return r;
}

}  // namespace dockhil::exec
