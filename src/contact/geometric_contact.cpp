#include "dockhil/contact/geometric_contact.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "contact/fcl_distance.h"

namespace dockhil::contact {
namespace {

using fcl_detail::DistanceFn;
using fcl_detail::Geom;
using fcl_detail::Solver;
using IntersectFn = bool (*)(const Solver&, const Geom*, const fcl::Transform3d&, const Geom*, const fcl::Transform3d&,
                             std::vector<fcl::ContactPointd>*);

template <class S1, class S2>
bool intersectImpl(const Solver& s, const Geom* g1, const fcl::Transform3d& t1, const Geom* g2, const fcl::Transform3d& t2,
                   std::vector<fcl::ContactPointd>* c) {
  return s.shapeIntersect(*static_cast<const S1*>(g1), t1, *static_cast<const S2*>(g2), t2, c);
}

// The pairs with a closed-form intersection test in FCL 0.7's GJKSolver_indep (no GJK/EPA).
IntersectFn closedForm(ShapeType a, ShapeType b) {
  using T = ShapeType;
  using fcl::Boxd, fcl::Capsuled, fcl::Cylinderd, fcl::Coned, fcl::Halfspaced, fcl::Sphered;
#define DOCKHIL_PAIR(TA, SA, TB, SB) \
  if (a == TA && b == TB) return &intersectImpl<SA, SB>;
  DOCKHIL_PAIR(T::kSphere, Sphered, T::kSphere, Sphered)
  DOCKHIL_PAIR(T::kSphere, Sphered, T::kBox, Boxd)
  DOCKHIL_PAIR(T::kBox, Boxd, T::kSphere, Sphered)
  DOCKHIL_PAIR(T::kSphere, Sphered, T::kCapsule, Capsuled)
  DOCKHIL_PAIR(T::kCapsule, Capsuled, T::kSphere, Sphered)
  DOCKHIL_PAIR(T::kSphere, Sphered, T::kCylinder, Cylinderd)
  DOCKHIL_PAIR(T::kCylinder, Cylinderd, T::kSphere, Sphered)
  DOCKHIL_PAIR(T::kSphere, Sphered, T::kHalfspace, Halfspaced)
  DOCKHIL_PAIR(T::kHalfspace, Halfspaced, T::kSphere, Sphered)
  DOCKHIL_PAIR(T::kBox, Boxd, T::kBox, Boxd)
  DOCKHIL_PAIR(T::kBox, Boxd, T::kHalfspace, Halfspaced)
  DOCKHIL_PAIR(T::kHalfspace, Halfspaced, T::kBox, Boxd)
  DOCKHIL_PAIR(T::kCapsule, Capsuled, T::kHalfspace, Halfspaced)
  DOCKHIL_PAIR(T::kHalfspace, Halfspaced, T::kCapsule, Capsuled)
  DOCKHIL_PAIR(T::kCylinder, Cylinderd, T::kHalfspace, Halfspaced)
  DOCKHIL_PAIR(T::kHalfspace, Halfspaced, T::kCylinder, Cylinderd)
  DOCKHIL_PAIR(T::kCone, Coned, T::kHalfspace, Halfspaced)
  DOCKHIL_PAIR(T::kHalfspace, Halfspaced, T::kCone, Coned)
#undef DOCKHIL_PAIR
  return nullptr;
}

bool isMesh(ShapeType t) { return t == ShapeType::kMesh || t == ShapeType::kConeShell; }

std::string shapeName(const MechanismSpec& m, std::size_t i) {
  return m.name + "." + (m.shapes[i].name.empty() ? std::to_string(i) : m.shapes[i].name);
}

void requirePositive(double v, const std::string& what) {
  if (!(v > 0.0) || !std::isfinite(v)) throw ContactError(what + " must be positive and finite, got " + std::to_string(v));
}

std::shared_ptr<Geom> makeGeometry(const MechanismSpec& m, std::size_t i) {
  const ShapeSpec& s = m.shapes[i];
  const std::string who = "contact geometry " + shapeName(m, i);
  switch (s.type) {
    case ShapeType::kSphere:
      requirePositive(s.radius_m, who + ": radius_m");
      return std::make_shared<fcl::Sphered>(s.radius_m);
    case ShapeType::kBox:
      for (int k = 0; k < 3; ++k) requirePositive(s.box_size_m[k], who + ": size_m");
      return std::make_shared<fcl::Boxd>(s.box_size_m.x(), s.box_size_m.y(), s.box_size_m.z());
    case ShapeType::kCylinder:
      requirePositive(s.radius_m, who + ": radius_m");
      requirePositive(s.length_m, who + ": length_m");
      return std::make_shared<fcl::Cylinderd>(s.radius_m, s.length_m);
    case ShapeType::kCone:
      requirePositive(s.radius_m, who + ": radius_m");
      requirePositive(s.length_m, who + ": length_m");
      return std::make_shared<fcl::Coned>(s.radius_m, s.length_m);
    case ShapeType::kCapsule:
      requirePositive(s.radius_m, who + ": radius_m");
      requirePositive(s.length_m, who + ": length_m");
      return std::make_shared<fcl::Capsuled>(s.radius_m, s.length_m);
    case ShapeType::kHalfspace: return std::make_shared<fcl::Halfspaced>(fcl::Vector3d(0.0, 0.0, 1.0), 0.0);
    case ShapeType::kMesh:
    case ShapeType::kConeShell: {
      TriangleMesh mesh;
      if (s.type == ShapeType::kMesh) {
        requirePositive(s.mesh_scale, who + ": scale");
        try {
          mesh = loadMesh(s.mesh_file, s.mesh_scale);
        } catch (const ContactError& e) {
          throw ContactError(who + ": " + e.what());
        }
      } else {
        requirePositive(s.radius_m, who + ": radius_m");
        requirePositive(s.throat_radius_m, who + ": throat_radius_m");
        requirePositive(s.length_m, who + ": length_m");
        if (s.segments < 8 || s.segments > 4096) throw ContactError(who + ": segments must be in [8, 4096]");
        mesh = coneShellMesh(s.radius_m, s.throat_radius_m, s.length_m, s.segments);
      }
      auto bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
      std::vector<fcl::Vector3d> v(mesh.vertices.begin(), mesh.vertices.end());
      std::vector<fcl::Triangle> t;
      t.reserve(mesh.triangles.size());
      for (const auto& tri : mesh.triangles) {
        t.emplace_back(static_cast<std::size_t>(tri[0]), static_cast<std::size_t>(tri[1]), static_cast<std::size_t>(tri[2]));
      }
      bvh->beginModel(static_cast<int>(t.size()), static_cast<int>(v.size()));
      bvh->addSubModel(v, t);
      bvh->endModel();
      bvh->computeLocalAABB();
      return bvh;
    }
  }
  throw ContactError(who + ": unknown shape type");
}

fcl::Transform3d toFcl(const Pose& p) {
  fcl::Transform3d t = fcl::Transform3d::Identity();
  t.linear() = p.orientation.toRotationMatrix();
  t.translation() = p.position_m;
  return t;
}

double contactRadius(const ShapeSpec& s) {
  if (s.curvature_radius_m > 0.0) return s.curvature_radius_m;
  if (s.type == ShapeType::kSphere || s.type == ShapeType::kCapsule) return s.radius_m;
  return 0.0;
}


using Bvh = fcl::BVHModel<fcl::OBBRSSd>;

// Distance from a point to an oriented box (0 inside), all in the mesh frame.
double pointObbDistance(const fcl::Vector3d& p, const fcl::OBBd& b) {
  const fcl::Vector3d local = b.axis.transpose() * (p - b.To);
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double e = std::abs(local[k]) - b.extent[k];
    if (e > 0.0) d2 += e * e;
  }
  return std::sqrt(d2);
}

constexpr int kStack = 128;

// Sphere (centre c in the mesh frame, radius r) against a BVH: FCL's closed-form sphere–triangle
// test on the leaves, the OBBs of FCL's OBBRSS tree for pruning, an explicit fixed stack. FCL's
// own mesh–shape collide() computes the sphere's bounding volume per call (getBoundVertices and
// the RSS fit allocate): this traversal is what makes the mesh–sphere query allocation-free.
// Normals out: from the sphere towards the triangle (mesh frame). Returns false on stack overflow.
// A sphere pressed into a tessellated surface overlaps several triangles; those whose closest
// point lies on an edge or a vertex report normals tilted towards it (by up to 60° for shallow
// ones) and duplicate the contact of the face the sphere is really pressed into. So only face
// contacts (closest point inside the triangle, normal along the face normal) are kept, unless the
// sphere touches edges or vertices only (a convex rim), then those are.
bool sphereMeshContacts(const Solver& solver, const Bvh& bvh, const fcl::Sphered& sphere, const fcl::Vector3d& c,
                        std::vector<fcl::ContactPointd>& out, std::size_t max_out) {
  bool faces = false;
  std::array<int, kStack> stack{};
  int top = 0;
  stack[static_cast<std::size_t>(top++)] = 0;
  const double r = sphere.radius;
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = c;
  while (top > 0) {
    const auto& node = bvh.getBV(stack[static_cast<std::size_t>(--top)]);
    if (pointObbDistance(c, node.bv.obb) > r) continue;
    if (node.isLeaf()) {
      const fcl::Triangle& t = bvh.tri_indices[node.primitiveId()];
      fcl::Vector3d point, normal;
      double depth = 0.0;
      const fcl::Vector3d& p1 = bvh.vertices[t[0]];
      const fcl::Vector3d& p2 = bvh.vertices[t[1]];
      const fcl::Vector3d& p3 = bvh.vertices[t[2]];
      if (!solver.shapeTriangleIntersect(sphere, tf, p1, p2, p3, &point, &depth, &normal)) continue;
      const bool face = std::abs(normal.dot((p2 - p1).cross(p3 - p1).normalized())) > 1.0 - 1e-9;
      if (face && !faces) {  // the first face contact: drop the edge and vertex contacts so far
        out.clear();
        faces = true;
      }
      if ((face || !faces) && out.size() < max_out) out.emplace_back(normal, point, depth);
      continue;
    }
    if (top + 2 > kStack) return false;
    stack[static_cast<std::size_t>(top++)] = node.leftChild();
    stack[static_cast<std::size_t>(top++)] = node.rightChild();
  }
  return true;
}

// Minimum distance between the sphere's surface and the mesh (branch and bound on the OBBs).
double sphereMeshDistance(const Solver& solver, const Bvh& bvh, const fcl::Sphered& sphere, const fcl::Vector3d& c) {
  std::array<int, kStack> stack{};
  int top = 0;
  stack[static_cast<std::size_t>(top++)] = 0;
  double best = std::numeric_limits<double>::infinity();
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = c;
  while (top > 0) {
    const auto& node = bvh.getBV(stack[static_cast<std::size_t>(--top)]);
    if (pointObbDistance(c, node.bv.obb) - sphere.radius >= best) continue;
    if (node.isLeaf()) {
      const fcl::Triangle& t = bvh.tri_indices[node.primitiveId()];
      double d = 0.0;
      if (solver.shapeTriangleDistance(sphere, tf, bvh.vertices[t[0]], bvh.vertices[t[1]], bvh.vertices[t[2]], &d)) {
        best = std::min(best, d);
      } else {
        return 0.0;  // touching
      }
      continue;
    }
    if (top + 2 > kStack) return best;
    stack[static_cast<std::size_t>(top++)] = node.leftChild();
    stack[static_cast<std::size_t>(top++)] = node.rightChild();
  }
  return best;
}

}  // namespace

const char* toString(ShapeType t) {
  switch (t) {
    case ShapeType::kSphere: return "sphere";
    case ShapeType::kBox: return "box";
    case ShapeType::kCylinder: return "cylinder";
    case ShapeType::kCone: return "cone";
    case ShapeType::kCapsule: return "capsule";
    case ShapeType::kHalfspace: return "halfspace";
    case ShapeType::kMesh: return "mesh";
    case ShapeType::kConeShell: return "cone_shell";
  }
  return "?";
}

double hertzStiffness(const Material& m1, double r1, const Material& m2, double r2) {
  const double e1 = m1.youngs_modulus_Pa, e2 = m2.youngs_modulus_Pa;
  const double denom = 3.0 * (e2 * (1.0 - m1.poisson_ratio * m1.poisson_ratio) + e1 * (1.0 - m2.poisson_ratio * m2.poisson_ratio));
  // sqrt(r1 r2) / sqrt(r1 + r2) = sqrt(R*), R* = r1 r2 / (r1 + r2); a flat body (r = 0 here) has r → ∞.
  double r_eff = 0.0;
  if (r1 > 0.0 && r2 > 0.0) {
    r_eff = r1 * r2 / (r1 + r2);
  } else if (r1 > 0.0) {
    r_eff = r1;
  } else if (r2 > 0.0) {
    r_eff = r2;
  } else {
    return std::numeric_limits<double>::infinity();
  }
  return 4.0 * e1 * e2 * std::sqrt(r_eff) / denom;
}

double normalForce(const ContactLaw& law, double k, double d, double rate) {
  if (!(d > 0.0)) return 0.0;
  double f = 0.0;
  switch (law.law) {
    case NormalLaw::kLinear: f = k * d + law.damping_Ns_per_m * rate; break;
    case NormalLaw::kHertz: f = k * std::pow(d, law.exponent) + law.damping_Ns_per_m * rate; break;
    case NormalLaw::kHuntCrossley: f = k * std::pow(d, law.exponent) * (1.0 + law.hc_alpha_s_per_m * rate); break;
  }
  return std::max(0.0, f);
}

// ---------------------------------------------------------------------------------------------
struct GeometricContact::Impl {
  enum class Kind { kClosedForm, kMesh, kGeneric };
  struct Shape {
    std::shared_ptr<Geom> geom;
    std::unique_ptr<fcl::CollisionObjectd> object;
    ShapeSpec spec;
    bool passive = false;
  };
  struct Pair {
    int a = 0, p = 0;
    Kind kind = Kind::kGeneric;
    IntersectFn fn = nullptr;    // closed form: fn(active, passive)
    DistanceFn dist = nullptr;   // primitives apart
    bool mesh_is_passive = false;
    double k = 0.0;              // law stiffness of the pair
  };
  std::vector<Shape> active, passive;
  std::vector<Pair> pairs;
  Solver solver;
  std::vector<fcl::ContactPointd> scratch;
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  std::vector<fcl::Transform3d> tf_active, tf_passive;
  std::vector<Vec3> vel_active, vel_passive;  // prescribed shape velocities, in A
  // Series buffer (SeriesBuffer): which active shapes it carries, its state, the last push.
  std::vector<char> carried;
  double bx = 0.0, bv = 0.0, push_prev = 0.0, bt = 0.0;
  double stop_impulse = 0.0, stop_force = 0.0, stop_loss = 0.0;  // the last stop's m v, m v / h; lost energy
};

namespace {
constexpr int kScratch = 64;

Vec3 motionOffset(const ShapeMotion& m, double t) {
  if (!(m.stroke_m > 0.0) || t <= m.start_s) return Vec3::Zero();
  const double speed = m.velocity_mps.norm();
  if (!(speed > 0.0)) return Vec3::Zero();
  const double travelled = std::min(m.stroke_m, speed * (t - m.start_s));
  return m.velocity_mps * (travelled / speed);
}
Vec3 motionVelocity(const ShapeMotion& m, double t) {
  if (!(m.stroke_m > 0.0) || t <= m.start_s) return Vec3::Zero();
  const double speed = m.velocity_mps.norm();
  if (!(speed > 0.0) || speed * (t - m.start_s) >= m.stroke_m) return Vec3::Zero();
  return m.velocity_mps;
}
}  // namespace

GeometricContact::GeometricContact(const GeometricContactParams& params) : params_(params), impl_(std::make_unique<Impl>()) {
  const ContactLaw& law = params.law;
  if (!(law.exponent >= 1.0 && law.exponent <= 3.0)) throw ContactError("contact law: exponent must be in [1, 3]");
  if (!(law.stiffness >= 0.0) || !std::isfinite(law.stiffness)) throw ContactError("contact law: stiffness must be >= 0 and finite");
  if (law.law == NormalLaw::kLinear && !(law.stiffness > 0.0))
    throw ContactError("contact law: a linear law needs stiffness > 0 (N/m)");
  if (!(law.damping_Ns_per_m >= 0.0) || !(law.hc_alpha_s_per_m >= 0.0) || !(law.friction_mu >= 0.0))
    throw ContactError("contact law: damping, Hunt–Crossley alpha and friction mu must be >= 0");
  requirePositive(law.friction_v_eps_mps, "contact law: friction_v_eps_mps");
  for (const Material* m : {&params.active.material, &params.passive.material}) {
    requirePositive(m->youngs_modulus_Pa, "contact material: youngs_modulus_Pa");
    if (!(m->poisson_ratio > -1.0 && m->poisson_ratio < 0.5)) throw ContactError("contact material: poisson_ratio must be in (-1, 0.5)");
  }
  if (params.active.shapes.empty() || params.passive.shapes.empty())
    throw ContactError("contact geometry: both mechanisms need at least one shape");
  if (params.passive.buffer.enabled)
    throw ContactError("contact geometry: mechanism " + params.passive.name +
                       ": a series buffer is only modelled in the active mechanism (fixed to the rig through the sensor)");
  impl_->carried.assign(params.active.shapes.size(), 0);
  if (const SeriesBuffer& b = params.active.buffer; b.enabled) {
    const std::string who = "contact geometry " + params.active.name + ": buffer.";
    requirePositive(b.stiffness_N_per_m, who + "stiffness_N_per_m");
    requirePositive(b.mass_kg, who + "mass_kg");
    requirePositive(b.stroke_m, who + "stroke_m");
    if (!(b.damping_Ns_per_m >= 0.0) || !std::isfinite(b.damping_Ns_per_m))
      throw ContactError(who + "damping_Ns_per_m must be >= 0 and finite");
    if (!(b.axis.norm() > 0.0) || !b.axis.allFinite()) throw ContactError(who + "axis must be a non-zero finite vector");
    if (!b.anchor_m.allFinite()) throw ContactError(who + "anchor_m must be finite");
    if (b.shapes.empty()) throw ContactError(who + "shapes: the buffer carries no shape");
    for (int i : b.shapes) {
      if (i < 0 || i >= static_cast<int>(params.active.shapes.size()))
        throw ContactError(who + "shapes: index " + std::to_string(i) + " is not a shape of the mechanism");
      impl_->carried[static_cast<std::size_t>(i)] = 1;
    }
    params_.active.buffer.axis = b.axis.normalized();
  }

  auto build = [&](const MechanismSpec& m, bool passive, std::vector<Impl::Shape>& out) {
    for (std::size_t i = 0; i < m.shapes.size(); ++i) {
      Impl::Shape s;
      s.geom = makeGeometry(m, i);
      s.object = std::make_unique<fcl::CollisionObjectd>(s.geom);
      s.spec = m.shapes[i];
      s.passive = passive;
      out.push_back(std::move(s));
    }
  };
  build(params.active, false, impl_->active);
  build(params.passive, true, impl_->passive);

  for (int a = 0; a < static_cast<int>(impl_->active.size()); ++a) {
    for (int p = 0; p < static_cast<int>(impl_->passive.size()); ++p) {
      const ShapeSpec& sa = impl_->active[static_cast<std::size_t>(a)].spec;
      const ShapeSpec& sp = impl_->passive[static_cast<std::size_t>(p)].spec;
      Impl::Pair pr;
      pr.a = a;
      pr.p = p;
      if (sa.type == ShapeType::kHalfspace && sp.type == ShapeType::kHalfspace) continue;  // never meaningful
      if (IntersectFn fn = closedForm(sa.type, sp.type)) {
        pr.kind = Impl::Kind::kClosedForm;
        pr.fn = fn;
      } else if (isMesh(sa.type) != isMesh(sp.type) && (sa.type == ShapeType::kSphere || sp.type == ShapeType::kSphere)) {
        pr.kind = Impl::Kind::kMesh;
        pr.mesh_is_passive = isMesh(sp.type);
      } else {
        pr.kind = Impl::Kind::kGeneric;
        pr.mesh_is_passive = isMesh(sp.type) && !isMesh(sa.type);
      }
      pr.dist = fcl_detail::distanceFn(sa.type, sp.type);
      if (law.stiffness > 0.0) {
        pr.k = law.stiffness;
      } else {
        pr.k = hertzStiffness(params.active.material, contactRadius(sa), params.passive.material, contactRadius(sp));
        if (!std::isfinite(pr.k)) {
          throw ContactError("contact law: Hertz stiffness from the materials needs a curvature radius: shapes " +
                             shapeName(params.active, static_cast<std::size_t>(a)) + " and " +
                             shapeName(params.passive, static_cast<std::size_t>(p)) +
                             " are both flat (set curvature_radius_m or the law's stiffness)");
        }
      }
      impl_->pairs.push_back(pr);
    }
  }
  impl_->scratch.reserve(kScratch);
  impl_->request = fcl::CollisionRequestd(kScratch, true);
  impl_->request.gjk_solver_type = fcl::GST_INDEP;
  // Reserve the result's contact storage: clear() keeps the capacity.
  for (int i = 0; i < kScratch; ++i) impl_->result.addContact(fcl::Contactd());
  impl_->result.clear();
  impl_->tf_active.assign(impl_->active.size(), fcl::Transform3d::Identity());
  impl_->tf_passive.assign(impl_->passive.size(), fcl::Transform3d::Identity());
  impl_->vel_active.assign(impl_->active.size(), Vec3::Zero());
  impl_->vel_passive.assign(impl_->passive.size(), Vec3::Zero());
  // Warm-up: FCL's function tables are function-local statics, built at the first query.
  (void)evaluate(0.0, Pose{Vec3(0.0, 0.0, 1e3), model::Quat::Identity()}, Twist{});
  (void)evaluate(0.0, Pose{}, Twist{});
  state_ = ContactState{};
  resetBuffer(0.0);
}

void GeometricContact::resetBuffer(double t_s) noexcept {
  impl_->bx = impl_->bv = impl_->push_prev = 0.0;
  impl_->stop_impulse = impl_->stop_force = impl_->stop_loss = 0.0;
  state_.buffer_stop_impulse_Ns = state_.buffer_stop_loss_J = 0.0;
  impl_->bt = t_s;
  state_.buffer_compression_m = state_.buffer_rate_mps = state_.buffer_force_N = state_.buffer_push_N = 0.0;
}

GeometricContact::~GeometricContact() = default;

bool GeometricContact::allocationFree() const {
  return std::none_of(impl_->pairs.begin(), impl_->pairs.end(), [](const Impl::Pair& p) { return p.kind == Impl::Kind::kGeneric; });
}

std::vector<std::string> GeometricContact::allocatingPairs() const {
  std::vector<std::string> out;
  for (const auto& p : impl_->pairs) {
    if (p.kind != Impl::Kind::kGeneric) continue;
    out.push_back(shapeName(params_.active, static_cast<std::size_t>(p.a)) + " (" +
                  toString(impl_->active[static_cast<std::size_t>(p.a)].spec.type) + ") / " +
                  shapeName(params_.passive, static_cast<std::size_t>(p.p)) + " (" +
                  toString(impl_->passive[static_cast<std::size_t>(p.p)].spec.type) + ")");
  }
  return out;
}

std::string allocationNote(const GeometricContact& contact) {
  const std::vector<std::string> pairs = contact.allocatingPairs();
  if (pairs.empty()) return {};
  std::string names;
  for (const std::string& n : pairs) names += (names.empty() ? "" : ", ") + n;
  return "the contact geometry is not allocation-free: " + names + (pairs.size() == 1 ? " goes" : " go") +
         " through FCL's GJK/EPA, which allocates in the plant's step (the simulator's, not the executive's tick; "
         "docs/scenarios.md \"Allocation\")";
}

SeriesBufferStability seriesBufferStability(const GeometricContactParams& params, double interval_s) {
  SeriesBufferStability out;
  const SeriesBuffer& b = params.active.buffer;
  if (!b.enabled) return out;
  const ContactLaw& law = params.law;
  const double n = law.law == NormalLaw::kLinear ? 1.0 : law.exponent;
  const double f_ref = b.stiffness_N_per_m * b.stroke_m;  // the buffer's force at full stroke
  for (int a : b.shapes) {
    if (a < 0 || a >= static_cast<int>(params.active.shapes.size())) continue;  // refused by the constructor
    const ShapeSpec& sa = params.active.shapes[static_cast<std::size_t>(a)];
    for (std::size_t p = 0; p < params.passive.shapes.size(); ++p) {
      const ShapeSpec& sp = params.passive.shapes[p];
      if (sa.type == ShapeType::kHalfspace && sp.type == ShapeType::kHalfspace) continue;
      const double K = law.stiffness > 0.0 ? law.stiffness
                                           : hertzStiffness(params.active.material, contactRadius(sa), params.passive.material,
                                                            contactRadius(sp));
      if (!std::isfinite(K) || !(K > 0.0)) continue;  // two flat shapes: refused by the constructor
      const double k = n == 1.0 ? K : n * std::pow(K, 1.0 / n) * std::pow(f_ref, (n - 1.0) / n);
      if (k > out.contact_stiffness_N_per_m) {
        out.contact_stiffness_N_per_m = k;
        out.active_shape = shapeName(params.active, static_cast<std::size_t>(a));
        out.passive_shape = shapeName(params.passive, p);
      }
    }
  }
  out.h_omega = interval_s * std::sqrt(out.contact_stiffness_N_per_m / b.mass_kg);
  return out;
}

double GeometricContact::pairStiffness(int a, int p) const {
  for (const auto& pr : impl_->pairs) {
    if (pr.a == a && pr.p == p) return pr.k;
  }
  return 0.0;
}

const ContactState& GeometricContact::evaluate(double t_s, const Pose& P_in_A, const Twist& P_twist_in_A) noexcept {
  Impl& im = *impl_;
  ContactState& st = state_;
  const long failures = st.query_failures;
  st.on_active_in_A = Wrench{};
  st.num_points = 0;
  st.dropped_points = 0;
  st.max_depth_m = 0.0;
  st.potential_energy_J = 0.0;
  st.gap_m = std::numeric_limits<double>::infinity();
  st.gap_active_shape = st.gap_passive_shape = -1;
  st.query_failures = failures;

  // The series buffer: its state from the last evaluation's time to t_s, with the push found
  // then (semi-implicit Euler: spring and damper implicit, the contact explicit), then the stops.
  const SeriesBuffer& buf = params_.active.buffer;
  if (buf.enabled) {
    const double h = t_s - im.bt;
    if (h > 0.0 && std::isfinite(h)) {
      const double m = buf.mass_kg, k = buf.stiffness_N_per_m, c = buf.damping_Ns_per_m;
      double v = (im.bv + (h / m) * (im.push_prev - k * im.bx)) / (1.0 + h * c / m + h * h * k / m);
      double x = im.bx + h * v;
      // A rigid, inelastic stop: the part stops dead and the momentum it brought to the stop
      // (its velocity at the start of the interval, towards the stop) goes to the body over h.
      // The force-driven rest of the step's velocity is the stop's reaction, already in the push
      // that a carrying stop transmits (below).
      double arrested = 0.0;
      if (x <= 0.0) {
        x = 0.0;
        v = 0.0;
        arrested = std::min(im.bv, 0.0);
      } else if (x >= buf.stroke_m) {
        x = buf.stroke_m;
        v = 0.0;
        arrested = std::max(im.bv, 0.0);
      }
      im.stop_impulse = m * arrested;
      im.stop_force = im.stop_impulse / h;
      im.stop_loss += 0.5 * m * arrested * arrested;
      im.bx = x;
      im.bv = v;
    } else {
      im.stop_impulse = im.stop_force = 0.0;
    }
    im.bt = t_s;
  }
  const Vec3 buffer_offset = buf.enabled ? Vec3(-im.bx * buf.axis) : Vec3::Zero();
  const Vec3 buffer_velocity = buf.enabled ? Vec3(-im.bv * buf.axis) : Vec3::Zero();

  const model::Mat3 R_PA = P_in_A.orientation.toRotationMatrix();
  const double t_motion = t_s - motion_origin_s_;
  for (std::size_t i = 0; i < im.active.size(); ++i) {
    const ShapeSpec& s = im.active[i].spec;
    Pose pose = s.pose;
    pose.position_m += motionOffset(s.motion, t_motion);
    im.vel_active[i] = motionVelocity(s.motion, t_motion);
    if (im.carried[i] != 0) {
      pose.position_m += buffer_offset;
      im.vel_active[i] += buffer_velocity;
    }
    im.tf_active[i] = toFcl(pose);
    im.active[i].object->setTransform(im.tf_active[i]);
  }
  double push = 0.0;  // contact forces on the carried shapes along -axis
  for (std::size_t i = 0; i < im.passive.size(); ++i) {
    const ShapeSpec& s = im.passive[i].spec;
    Pose pose = s.pose;
    pose.position_m += motionOffset(s.motion, t_motion);
    im.tf_passive[i] = toFcl(P_in_A * pose);
    im.vel_passive[i] = R_PA * motionVelocity(s.motion, t_motion);
    im.passive[i].object->setTransform(im.tf_passive[i]);
  }

  const double cos_merge = std::cos(params_.merge_angle_rad);
  const ContactLaw& law = params_.law;
  bool touching = false;
  for (const Impl::Pair& pr : im.pairs) {
    const auto ai = static_cast<std::size_t>(pr.a), pi = static_cast<std::size_t>(pr.p);
    im.scratch.clear();
    bool hit = false;
    try {
      if (pr.kind == Impl::Kind::kClosedForm) {
        hit = pr.fn(im.solver, im.active[ai].geom.get(), im.tf_active[ai], im.passive[pi].geom.get(), im.tf_passive[pi],
                    &im.scratch);
      } else if (pr.kind == Impl::Kind::kMesh) {
        const bool mesh_passive = pr.mesh_is_passive;
        const Impl::Shape& mesh = mesh_passive ? im.passive[pi] : im.active[ai];
        const Impl::Shape& ball = mesh_passive ? im.active[ai] : im.passive[pi];
        const fcl::Transform3d& tm = mesh_passive ? im.tf_passive[pi] : im.tf_active[ai];
        const fcl::Transform3d& tb = mesh_passive ? im.tf_active[ai] : im.tf_passive[pi];
        const fcl::Vector3d c = tm.inverse(Eigen::Isometry) * tb.translation();
        if (!sphereMeshContacts(im.solver, static_cast<const Bvh&>(*mesh.geom), static_cast<const fcl::Sphered&>(*ball.geom), c,
                                im.scratch, kScratch)) {
          ++st.query_failures;
        }
        // To A; normals from the active shape into the passive one.
        for (fcl::ContactPointd& cp : im.scratch) {
          cp.pos = tm * cp.pos;
          cp.normal = tm.linear() * cp.normal;
          if (!mesh_passive) cp.normal = -cp.normal;
        }
        hit = !im.scratch.empty();
        // Deepest first, so that the merge keeps the deepest triangle of each surface patch.
        std::sort(im.scratch.begin(), im.scratch.end(),
                  [](const fcl::ContactPointd& x, const fcl::ContactPointd& y) { return x.penetration_depth > y.penetration_depth; });
      } else {
        im.result.clear();
        const bool swap = pr.mesh_is_passive;
        const fcl::CollisionObjectd* o1 = swap ? im.passive[pi].object.get() : im.active[ai].object.get();
        const fcl::CollisionObjectd* o2 = swap ? im.active[ai].object.get() : im.passive[pi].object.get();
        hit = fcl::collide(o1, o2, im.request, im.result) > 0;
        for (std::size_t k = 0; hit && k < im.result.numContacts() && im.scratch.size() < kScratch; ++k) {
          const fcl::Contactd& c = im.result.getContact(k);
          im.scratch.emplace_back(swap ? Vec3(-c.normal) : Vec3(c.normal), c.pos, c.penetration_depth);
        }
        std::sort(im.scratch.begin(), im.scratch.end(),
                  [](const fcl::ContactPointd& x, const fcl::ContactPointd& y) { return x.penetration_depth > y.penetration_depth; });
      }
    } catch (const std::exception&) {  // EPA can throw std::logic_error (platform-facts.md)
      ++st.query_failures;
      continue;
    }
    if (!hit || im.scratch.empty()) continue;
    touching = true;
    const int first = st.num_points;
    for (const fcl::ContactPointd& c : im.scratch) {
      const double depth = std::abs(c.penetration_depth);
      Vec3 n = c.normal;
      const double nn = n.norm();
      if (!(nn > 0.0) || !std::isfinite(depth)) continue;
      n /= nn;
      if (pr.kind != Impl::Kind::kClosedForm) {  // one contact per triangle: merge those of one surface patch
        bool merged = false;
        for (int k = first; k < st.num_points; ++k) {
          ContactPoint& e = st.points[static_cast<std::size_t>(k)];
          if (e.normal.dot(n) > cos_merge) {
            if (depth > e.depth_m) {
              e.position_m = c.pos;
              e.normal = n;
              e.depth_m = depth;
            }
            merged = true;
            break;
          }
        }
        if (merged) continue;
      }
      if (st.num_points == ContactState::kMaxPoints) {
        ++st.dropped_points;
        continue;
      }
      ContactPoint& cp = st.points[static_cast<std::size_t>(st.num_points++)];
      cp = ContactPoint{};
      cp.position_m = c.pos;
      cp.normal = n;
      cp.depth_m = depth;
      cp.active_shape = pr.a;
      cp.passive_shape = pr.p;
    }
    for (int k = first; k < st.num_points; ++k) {
      ContactPoint& cp = st.points[static_cast<std::size_t>(k)];
      // Velocities of the two material points at the contact, in A (A is the rig's fixed frame).
      const Vec3 v_passive = P_twist_in_A.linear_mps + P_twist_in_A.angular_radps.cross(cp.position_m - P_in_A.position_m) +
                             im.vel_passive[pi];
      const Vec3 v_rel = v_passive - im.vel_active[ai];
      cp.depth_rate_mps = -v_rel.dot(cp.normal);
      cp.normal_force_N = normalForce(law, pr.k, cp.depth_m, cp.depth_rate_mps);
      Vec3 f = -cp.normal_force_N * cp.normal;
      if (law.friction_mu > 0.0 && cp.normal_force_N > 0.0) {
        const Vec3 v_t = v_rel - v_rel.dot(cp.normal) * cp.normal;
        const double eps = law.friction_v_eps_mps;
        f += (law.friction_mu * cp.normal_force_N / std::sqrt(v_t.squaredNorm() + eps * eps)) * v_t;
      }
      cp.force_on_active_N = f;
      if (buf.enabled && im.carried[ai] != 0) push -= f.dot(buf.axis);
      st.on_active_in_A.force_N += f;
      st.on_active_in_A.torque_Nm += cp.position_m.cross(f);
      st.max_depth_m = std::max(st.max_depth_m, cp.depth_m);
      const double n_exp = law.law == NormalLaw::kLinear ? 1.0 : law.exponent;
      st.potential_energy_J += pr.k * std::pow(cp.depth_m, n_exp + 1.0) / (n_exp + 1.0);
    }
  }
  if (buf.enabled) {
    // Along the axis the body feels the buffer, not the contact: k x + c ẋ while it moves, the
    // contact's push itself on a stop that carries it (bottom stop pushed, top stop pulled).
    const double spring = buf.stiffness_N_per_m * im.bx + buf.damping_Ns_per_m * im.bv;
    double transmitted = spring;
    if ((im.bx >= buf.stroke_m && push > spring) || (im.bx <= 0.0 && push < spring)) transmitted = push;
    transmitted += im.stop_force;  // the impulse of a stop hit this interval
    const Vec3 correction = (push - transmitted) * buf.axis;
    st.on_active_in_A.force_N += correction;
    st.on_active_in_A.torque_Nm += (buf.anchor_m + buffer_offset).cross(correction);
    st.potential_energy_J += 0.5 * buf.stiffness_N_per_m * im.bx * im.bx;
    st.buffer_compression_m = im.bx;
    st.buffer_rate_mps = im.bv;
    st.buffer_force_N = transmitted;
    st.buffer_push_N = push;
    st.buffer_stop_impulse_Ns = im.stop_impulse;
    st.buffer_stop_loss_J = im.stop_loss;
    im.push_prev = push;
  }
  if (touching) {
    st.gap_m = 0.0;
    return st;
  }
  if (!params_.distance_query) return st;
  for (const Impl::Pair& pr : im.pairs) {
    const auto ai = static_cast<std::size_t>(pr.a), pi = static_cast<std::size_t>(pr.p);
    double d = std::numeric_limits<double>::infinity();
    try {
      if (pr.dist != nullptr) {
        if (!pr.dist(im.solver, im.active[ai].geom.get(), im.tf_active[ai], im.passive[pi].geom.get(), im.tf_passive[pi], &d)) {
          d = 0.0;
        }
      } else if (pr.kind == Impl::Kind::kMesh) {
        const bool mesh_passive = pr.mesh_is_passive;
        const Impl::Shape& mesh = mesh_passive ? im.passive[pi] : im.active[ai];
        const Impl::Shape& ball = mesh_passive ? im.active[ai] : im.passive[pi];
        const fcl::Transform3d& tm = mesh_passive ? im.tf_passive[pi] : im.tf_active[ai];
        const fcl::Transform3d& tb = mesh_passive ? im.tf_active[ai] : im.tf_passive[pi];
        d = sphereMeshDistance(im.solver, static_cast<const Bvh&>(*mesh.geom), static_cast<const fcl::Sphered&>(*ball.geom),
                               tm.inverse(Eigen::Isometry) * tb.translation());
      } else {
        continue;  // halfspaces: unbounded, no gap
      }
    } catch (const std::exception&) {
      ++st.query_failures;
      continue;
    }
    if (d < st.gap_m) {
      st.gap_m = d;
      st.gap_active_shape = pr.a;
      st.gap_passive_shape = pr.p;
    }
  }
  return st;
}

}  // namespace dockhil::contact
