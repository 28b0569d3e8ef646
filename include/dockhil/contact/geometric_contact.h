#pragma once
/// @file geometric_contact.h
/// Geometric contact between the two docking mechanisms (FCL 0.7): the active mechanism's shapes
/// posed in the active port frame A, the passive mechanism's in the passive port frame P; for a
/// pose and twist of P in A, FCL finds the contact points, normals and penetration depths of
/// every shape pair, a compliant law per contact point gives the normal force (linear
/// spring–damper, Hertz F = K·δ^n with K from the two materials (seed 000 eq. 13), Hunt–Crossley
/// damping), regularised Coulomb friction the tangential one, and the sum is the load exerted by
/// the passive mechanism on the active one, in A about A's origin (the F/T sensor model moves it to
/// the sensor frame). When nothing touches, a distance query gives the gap (the approach).
///
/// Shapes, meshes (STL/OBJ, loaded into OBBRSS BVH models) and FCL objects are built in the
/// constructor. evaluate() is the per-sub-step query; whether it allocates depends on the shape
/// pairs (allocationFree(), docs/scenarios.md "Allocation"). FCL's collide() allocates for a
/// primitive pair (a local contact vector in its traversal node), for a mesh–shape pair (the
/// shape's bounding volume per call: getBoundVertices and the RSS fit) and in its EPA (the
/// polytope) for pairs without a closed-form test. So evaluate() calls FCL's closed-form solvers
/// directly (sphere–{sphere, box, capsule, cylinder, halfspace}, box–box, {box, capsule,
/// cylinder, cone}–halfspace) with a contact vector reserved here, and walks FCL's OBBRSS tree
/// itself for mesh–sphere pairs (fixed stack, FCL's closed-form sphere–triangle test on the
/// leaves). Other pairs go through fcl::collide() (GJK/EPA), which allocates: allocationFree()
/// is false for such a geometry.
///
/// Frames: A (active port), P (passive port); contact normals point from the active shape into
/// the passive one. SI units. Never throws after construction (FCL exceptions are caught and
/// counted as query failures).

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "dockhil/contact/compliant_mount.h"
#include "dockhil/error.h"
#include "dockhil/model/types.h"

namespace dockhil::contact {

using model::Pose;
using model::Twist;
using model::Vec3;
using model::Wrench;

/// Invalid contact geometry or law (names the mechanism, shape and value).
class ContactError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

enum class ShapeType { kSphere, kBox, kCylinder, kCone, kCapsule, kHalfspace, kMesh, kConeShell };

/// Prescribed motion of a shape in its mechanism frame (e.g. a jaw closing): from start_s on, the
/// shape moves at velocity_mps until it has travelled stroke_m, then stays.
struct ShapeMotion {
  Vec3 velocity_mps = Vec3::Zero();
  double start_s = 0.0;
  double stroke_m = 0.0;  ///< 0: the shape does not move
};

/// One collision shape of a mechanism. Sizes: sphere radius; box size (x, y, z); cylinder, cone,
/// capsule radius and length along the shape's z (centred on its origin, FCL convention; the
/// cone's apex at +length/2); halfspace: the solid z <= 0 of the shape frame (normal +z);
/// mesh: a triangle file (STL binary/ASCII or OBJ) scaled by mesh_scale; cone shell: the inner
/// surface of a truncated cone, mouth radius `radius_m` at z = 0 narrowing to `throat_radius_m`
/// at z = length_m (a receiving cone opening towards -z), triangulated into `segments` sectors
/// and loaded as a BVH mesh.
struct ShapeSpec {
  std::string name;
  ShapeType type = ShapeType::kSphere;
  double radius_m = 0.0;
  double length_m = 0.0;
  Vec3 box_size_m = Vec3::Zero();
  double throat_radius_m = 0.0;
  int segments = 64;
  std::string mesh_file;
  double mesh_scale = 1.0;
  Pose pose;  ///< shape frame in the mechanism's port frame (A or P)
  /// Radius of curvature at the contact for Hertz's K (eq. 13); 0: the shape's own (sphere and
  /// capsule radius), flat (infinite) for the others.
  double curvature_radius_m = 0.0;
  ShapeMotion motion;
  /// Halfspace only, optional: the face's bounded extent for the interference check (a disc of
  /// this radius, extent_thickness_m behind the face, contact/interference_standin.h); 0: none. The
  /// contact keeps the unbounded halfspace.
  double extent_radius_m = 0.0;
  double extent_thickness_m = 0.0;
};

/// Elastic properties of a mechanism's contact surfaces (seed 000 eq. 13).
struct Material {
  double youngs_modulus_Pa = 70e9;
  double poisson_ratio = 0.33;
};

/// A compliant element in series between some of the active mechanism's shapes and the active
/// body (seed 001's probe: the buffer spring behind the probe head). The carried shapes move
/// along `axis` (unit, in A, pointing from the active body towards the passive mechanism) by the
/// buffer's compression x >= 0 (towards the body, −axis), a moving part of mass_kg with its own
/// state (x, ẋ), integrated at every GeometricContact::evaluate() over the time since the last
/// one (semi-implicit Euler, the spring and damper implicit):
///   m ẍ = F_push − k x − c ẋ,   0 <= x <= stroke_m (the stops: x and ẋ held there, rigid),
/// F_push the contact forces on the carried shapes along −axis (explicit, from the previous
/// evaluation). Across the axis the rod is rigid. The load reaching the active body (what the
/// F/T sensor reads) is the contact load with, along the axis at the buffer's anchor point, the
/// buffer's force k x + c ẋ in place of the contact's (their difference is the moving part's
/// inertia). Stability of the explicit contact coupling: the evaluation interval h must satisfy
/// h sqrt(k_contact / m) < 2 (k_contact the carried shapes' contact stiffness, all points);
/// seriesBufferStability() checks it (the plant and the configuration refuse a violation).
/// The stops are rigid and perfectly inelastic: the moving part stops dead (x held, ẋ = 0) and
/// the momentum m ẋ it brought to the stop goes to the body as an impulse, m ẋ / h added to the
/// transmitted force over that evaluation interval (ContactState::buffer_stop_impulse_Ns); its
/// kinetic energy ½ m ẋ² is lost (ContactState::buffer_stop_loss_J, not in potential_energy_J).
struct SeriesBuffer {
  bool enabled = false;
  Vec3 axis = Vec3::UnitZ();
  Vec3 anchor_m = Vec3::Zero();    ///< a point of the buffer's line in A (the carried head's centre)
  double stiffness_N_per_m = 0.0;  ///< k > 0
  double damping_Ns_per_m = 0.0;   ///< c >= 0
  double mass_kg = 0.0;            ///< m > 0: the moving part (head and inner rod)
  double stroke_m = 0.0;           ///< > 0: compression at the bottom stop
  std::vector<int> shapes;         ///< indices of the carried shapes in MechanismSpec::shapes
};

struct MechanismSpec {
  std::string name;
  std::vector<ShapeSpec> shapes;
  Material material;
  SeriesBuffer buffer;  ///< active mechanism only (a passive one's is refused)
};

enum class NormalLaw {
  kLinear,       ///< F = k δ + c δ̇ (the probe–cone buffer)
  kHertz,        ///< F = K δ^n (+ c δ̇, seed 000 eq. 12)
  kHuntCrossley  ///< F = K δ^n (1 + α δ̇), α = 3(1 − e)/(2 v_in) for restitution e
};

/// The compliant law applied at every contact point. Normal forces never pull (F >= 0).
struct ContactLaw {
  NormalLaw law = NormalLaw::kHertz;
  double stiffness = 0.0;         ///< k (N/m) for linear; K (N/m^n) for Hertz/Hunt–Crossley, 0: from the materials (eq. 13)
  double exponent = 1.5;          ///< n (Hertz, Hunt–Crossley)
  double damping_Ns_per_m = 0.0;  ///< c (linear, Hertz)
  double hc_alpha_s_per_m = 0.0;  ///< α (Hunt–Crossley)
  double friction_mu = 0.0;       ///< Coulomb coefficient
  double friction_v_eps_mps = 1e-3;  ///< regularisation: F_t = μ F_n v_t / sqrt(|v_t|² + v_ε²)
};

struct GeometricContactParams {
  MechanismSpec active;   ///< shapes posed in A
  MechanismSpec passive;  ///< shapes posed in P
  ContactLaw law;
  /// Mesh pairs: face contacts of one pair whose normals differ by less than this angle are one
  /// contact (the deepest): a sphere pressed into a tessellated smooth surface touches several
  /// neighbouring faces (edge and vertex contacts are dropped when a face contact exists).
  double merge_angle_rad = 0.26;
  bool distance_query = true;  ///< gap between the mechanisms while apart
  /// The active mechanism's six-axis compliant mount on the F/T sensor (compliant_mount.h; off by
  /// default). Not used by GeometricContact itself: model::PlatformMechanics poses the contact on
  /// the mounted body and the sensor reads the mount's wrench. A rig's, not the bodies': the
  /// rig-less multibody reference leaves it out.
  CompliantMountParams mount;
};

/// One contact point of the last evaluation, in A.
struct ContactPoint {
  Vec3 position_m = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();     ///< unit, from the active shape into the passive one
  double depth_m = 0.0;            ///< penetration δ (> 0)
  double depth_rate_mps = 0.0;     ///< δ̇ (> 0 approaching)
  double normal_force_N = 0.0;     ///< >= 0
  Vec3 force_on_active_N = Vec3::Zero();  ///< normal + friction
  int active_shape = -1, passive_shape = -1;
};

/// Result of one evaluation (allocation-free fixed storage).
struct ContactState {
  static constexpr int kMaxPoints = 32;
  Wrench on_active_in_A;        ///< load of the passive mechanism on the active one, A, about A's origin
  int num_points = 0;           ///< contact points (at most kMaxPoints; further ones are dropped and counted)
  int dropped_points = 0;
  std::array<ContactPoint, kMaxPoints> points{};
  double gap_m = 0.0;           ///< min distance between the mechanisms (distance_query; 0 in contact)
  int gap_active_shape = -1, gap_passive_shape = -1;
  double max_depth_m = 0.0;
  double potential_energy_J = 0.0;  ///< elastic energy of the normal laws (∫F dδ without damping) and the buffer's spring
  long query_failures = 0;          ///< FCL exceptions caught since construction
  // The series buffer (SeriesBuffer; zeros without one).
  double buffer_compression_m = 0.0;  ///< x
  double buffer_rate_mps = 0.0;       ///< ẋ
  double buffer_force_N = 0.0;        ///< transmitted along −axis to the body: k x + c ẋ, or F_push on a stop
  double buffer_push_N = 0.0;         ///< F_push: the contact forces on the carried shapes along −axis
  double buffer_stop_impulse_Ns = 0.0;  ///< momentum m ẋ a stop took from the moving part this evaluation (in buffer_force_N as m ẋ / h)
  double buffer_stop_loss_J = 0.0;      ///< kinetic energy ½ m ẋ² the inelastic stops have taken since resetBuffer()
};

/// See the file comment.
class GeometricContact {
 public:
  explicit GeometricContact(const GeometricContactParams& params);
  ~GeometricContact();
  GeometricContact(const GeometricContact&) = delete;
  GeometricContact& operator=(const GeometricContact&) = delete;

  /// Contacts, forces and the wrench on the active mechanism for P in A (and P's twist in A) at
  /// time t_s (prescribed shape motions). The active port is the rig's fixed frame: its velocity
  /// is zero but for prescribed shape motion.
  /// With a series buffer, each call also advances the buffer's state from the previous call's
  /// time to t_s (no advance for t_s at or before it).
  const ContactState& evaluate(double t_s, const Pose& P_in_A, const Twist& P_twist_in_A) noexcept;
  /// Puts the series buffer at rest, extended (x = 0), at t_s. Real-time safe.
  void resetBuffer(double t_s) noexcept;
  /// Prescribed shape motions (ShapeSpec::motion) count from t0_s: evaluate(t_s) poses a moving
  /// shape as its motion at t_s − t0_s (0 until set). The plant sets it where the F/T stream
  /// starts, so that both rigs time a scenario's motions from the same event. Real-time safe.
  void setMotionOrigin(double t0_s) noexcept { motion_origin_s_ = t0_s; }
  [[nodiscard]] const ContactState& state() const { return state_; }
  /// True when every shape pair has an allocation-free query (see the file comment).
  [[nodiscard]] bool allocationFree() const;
  /// The pairs that are not (names "active/passive"), for start-up warnings.
  [[nodiscard]] std::vector<std::string> allocatingPairs() const;
  /// Hertz K (N/m^n) used for a shape pair (eq. 13 or the law's stiffness).
  [[nodiscard]] double pairStiffness(int active_shape, int passive_shape) const;
  [[nodiscard]] const GeometricContactParams& params() const { return params_; }

  struct Impl;

 private:
  GeometricContactParams params_;
  std::unique_ptr<Impl> impl_;
  ContactState state_;
  double motion_origin_s_ = 0.0;
};

/// The start-up note of a contact geometry whose query allocates (GeometricContact::
/// allocatingPairs(): pairs through FCL's GJK/EPA): one line naming the pairs, for `dockhil
/// scenario run` and dockhil-vrig to print; empty when every pair is allocation-free. The
/// allocation is in the plant's step (the simulator's), not in the executive's tick.
[[nodiscard]] std::string allocationNote(const GeometricContact& contact);

/// The stability bound of a series buffer's explicit contact coupling (SeriesBuffer) for an
/// evaluation interval h (the plant's sub-step). k_contact is the largest contact stiffness on the
/// carried shapes (over every passive shape): a linear law's k; for Hertz and Hunt–Crossley the
/// tangent stiffness dF/dδ = n K δ_ref^(n−1) at the reference depth δ_ref where K δ_ref^n equals
/// the buffer's force at full stroke, k_b × stroke (beyond it the part rests on its bottom stop
/// and no longer oscillates on the contact), i.e. n K^(1/n) (k_b stroke)^((n−1)/n).
struct SeriesBufferStability {
  double contact_stiffness_N_per_m = 0.0;  ///< k_contact (0: no buffer)
  double h_omega = 0.0;                    ///< h sqrt(k_contact / m); stable below 2
  std::string active_shape, passive_shape;  ///< the pair giving k_contact
  [[nodiscard]] bool stable() const { return h_omega < 2.0; }
};
[[nodiscard]] SeriesBufferStability seriesBufferStability(const GeometricContactParams& params, double interval_s);

/// Hertz contact stiffness of seed 000 eq. 13: K = 4 E1 E2 sqrt(r1 r2) /
/// (3 [E2 (1 − ν1²) + E1 (1 − ν2²)] sqrt(r1 + r2)); a radius 0 means flat (r → ∞).
[[nodiscard]] double hertzStiffness(const Material& m1, double r1_m, const Material& m2, double r2_m);

/// Normal force of a law for penetration δ and its rate (>= 0), N.
[[nodiscard]] double normalForce(const ContactLaw& law, double stiffness, double depth_m, double depth_rate_mps);

/// Triangles of a mesh file (STL binary or ASCII, OBJ), scaled; throws ContactError.
struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};
[[nodiscard]] TriangleMesh loadMesh(const std::string& path, double scale = 1.0);
/// The inner surface of a truncated cone (see ShapeType::kConeShell).
[[nodiscard]] TriangleMesh coneShellMesh(double mouth_radius_m, double throat_radius_m, double depth_m, int segments);

/// The `<collision>` elements of one URDF link as shapes (sphere, box, cylinder, mesh; posed in
/// the link frame, mesh files resolved against the URDF's directory); throws ContactError.
[[nodiscard]] std::vector<ShapeSpec> loadUrdfCollision(const std::string& urdf_path, const std::string& link);
/// The same posed in the frame of link `root` above it ("" for the URDF's root link), composing
/// the origins of the fixed joints between them: a fixed part of the rig (interference.frame).
/// A link below `root` by a joint that is not fixed (it moves), or not below `root`, is refused
/// (ContactError naming the link and that joint); throws ContactError as loadUrdfCollision.
[[nodiscard]] std::vector<ShapeSpec> loadUrdfFixedCollision(const std::string& urdf_path, const std::string& link,
                                                            const std::string& root = {});

const char* toString(ShapeType t);

}  // namespace dockhil::contact
