#pragma once
/// @file stewart.h
/// Geometry and kinematics of the 6-UPS Stewart platform.
///
/// Frames: base frame (fixed to the floor, named in the URDF, usually "base_link") and top frame
/// (the moving plate, usually "top_link"). Leg i runs from its base anchor a_i (universal-joint
/// centre, base frame) to its top anchor b_i (spherical-joint centre, top frame); its length is
/// L_i = |p + R b_i - a_i| for the top pose (R, p) = top_in_base.
/// The twist of the top is (v, w): velocity of the top frame's origin and angular velocity, both in
/// the base frame. Leg rates are Ldot = J(pose) [v; w] with row i = [n_i^T, (R b_i x n_i)^T], n_i
/// the unit leg direction.

#include "dockhil/error.h"
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "dockhil/model/types.h"

namespace dockhil::model {

/// One leg: anchors and limits (metres, metres per second).
struct LegGeometry {
  std::string name;  ///< e.g. "leg1"
  Vec3 base_anchor_m = Vec3::Zero();  ///< in the base frame
  Vec3 top_anchor_m = Vec3::Zero();   ///< in the top frame
  double min_length_m = 0.0;
  double max_length_m = 0.0;
  double max_velocity_mps = 0.0;
};

/// The platform's own collision geometry from the URDF's `<collision>` elements, for the
/// interference check (exec/interference.h: each leg a capsule between its joint centres, the
/// plates discs below their frames' z = 0 planes). A part without `<collision>` gives 0 there.
/// What loadStewartUrdf accepts: on the two links of a leg's prismatic joint (its parent, the
/// housing, and its child, the rod) cylinders on the leg's axis, which is the prismatic joint's
/// `<axis>` through the universal joint's centre whatever the links' frames (the largest radius of
/// the six legs' cylinders is the capsules' R), inside the capsule between its joint centres that the check takes: a
/// cylinder of radius r past the universal joint's centre or the spherical joint's by e at some
/// point of the stroke must have its rim inside the capsule's end, hypot(e, r) <= R +
/// kLegSpanToleranceM (a leg partly without cylinders is taken: the capsule covers it whole);
/// on the top and base links one cylinder each, its axis z, its origin
/// (0, 0, −length/2): a plate of that radius and thickness under the frame's origin. Anything
/// else on those links (a mesh, a box, an offset cylinder, a cylinder out of the capsule, a
/// collision on the other leg links, legs with and without) is noted in *_error.
struct PlatformCollision {
  double leg_radius_m = 0.0;  ///< 0: the URDF's legs have no <collision> (or legs_error)
  double top_plate_radius_m = 0.0, top_plate_thickness_m = 0.0;    ///< 0: top link without (or top_plate_error)
  double base_plate_radius_m = 0.0, base_plate_thickness_m = 0.0;  ///< 0: base link without (or base_plate_error)
  /// Why a part's <collision> cannot be taken (a mesh, a cylinder off the axis, ...), naming the
  /// file and the link; "" when it can or there is none. Not an error of the platform: only the
  /// interference check that would take that part's size from the URDF refuses it.
  std::string legs_error, top_plate_error, base_plate_error;
  /// Links with <collision> that no part of the check takes (a bracket, a top anchor, a leg's
  /// universal-joint or tip link), by name: refused by an interference check that takes a size
  /// from the URDF, a start-up note otherwise (uncheckedCollision()).
  std::vector<std::string> unchecked_links;
  std::string checked_links;  ///< the links whose <collision> the check takes, for the messages
  std::string urdf_path;      ///< the file, for the messages
};

/// How far (m) a leg cylinder's rim may lie outside the capsule between the joint centres (past
/// its hemispherical end) before the URDF's leg geometry is refused for that capsule.
inline constexpr double kLegSpanToleranceM = 1e-3;

/// "FILE: link 'bracket' has <collision> that the interference check does not take (it takes
/// ...)" for pc.unchecked_links less `also_checked` (links another part of the check reads, e.g.
/// an interference frame from the platform URDF); "" when none is left.
[[nodiscard]] std::string uncheckedCollision(const PlatformCollision& pc, const std::vector<std::string>& also_checked = {});

/// Whole platform geometry.
struct StewartGeometry {
  std::array<LegGeometry, kNumLegs> legs;
  Pose home_top_in_base;  ///< neutral pose (mid-stroke)
  std::string base_frame = "base_link";
  std::string top_frame = "top_link";
  PlatformCollision collision;  ///< from the URDF (loadStewartUrdf)
};

/// A loop closure named in the config: the link at the end of a leg's prismatic stage whose
/// origin is the spherical-joint centre, and the top-plate link whose origin is the same point.
struct LoopClosure {
  std::string leg_tip_link;
  std::string top_anchor_link;
};

/// Thrown when the URDF or the closures do not describe a valid platform; the message names the
/// file, the link/joint and what was expected.
class GeometryError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

/// Loads the platform from a URDF tree (legs as U–prismatic–S chains: base → two revolute joints
/// → prismatic → tip link; top plate attached to the base by a floating joint with fixed anchor
/// links) and the six loop closures. Rejects links with two parents, missing limits, degenerate
/// anchors. Collision geometry it cannot take is not refused here but noted per part
/// (PlatformCollision's *_error, naming the link) for the interference check that would use it. The home pose is the pose at which every leg sits at mid-stroke with the top level
/// above the base (solved by forward kinematics). Not real-time safe.
[[nodiscard]] StewartGeometry loadStewartUrdf(const std::string& urdf_path,
                                              const std::array<LoopClosure, kNumLegs>& closures);

/// Which limit a leg or pose violates.
enum class LimitKind { kNone, kMinLength, kMaxLength, kVelocity, kSingular, kNonFinite };

/// Result of a limit check: the first violation found (leg index -1 when not leg-specific).
struct LimitViolation {
  LimitKind kind = LimitKind::kNone;
  int leg = -1;
  double value = 0.0;  ///< offending value (m, m/s or condition number)
  double limit = 0.0;
  [[nodiscard]] bool ok() const { return kind == LimitKind::kNone; }
};

/// Human-readable name of a limit kind, e.g. "max_length".
[[nodiscard]] const char* toString(LimitKind kind);

/// Forward-kinematics settings and result.
struct FkOptions {
  int max_iterations = 30;
  double tolerance_m = 1e-12;  ///< on the leg-length residual (max norm)
};
struct FkResult {
  Pose top_in_base;
  int iterations = 0;
  double residual_m = 0.0;
  bool converged = false;
};

/// What checkPose() may reuse along a trajectory: a Jacobian J_r checked earlier and a lower
/// bound s_r <= sigma_min(J_r) (1 / ||J_r^-1||_F). Weyl's inequality for singular values gives
/// sigma_min(J) >= s_r - ||J - J_r||_2 >= s_r - ||J - J_r||_F for any J, so
/// cond_2(J) <= ||J||_F / (s_r - ||J - J_r||_F) proves a nearby pose below the limit without
/// inverting its Jacobian. checkPose() sets and refreshes it itself; a default one is empty.
struct ConditionCache {
  Mat6 jacobian = Mat6::Zero();   ///< J_r
  double sigma_min_lower = 0.0;   ///< s_r: 1 / ||J_r^-1||_F less its rounding budget; 0 = nothing cached
  std::uint64_t reuses = 0;       ///< verdicts proved from the cache (figures and tests)
  std::uint64_t refreshes = 0;    ///< inversions that (re)filled it
};

/// Inverse and forward kinematics. All methods are const, allocation-free and real-time safe.
class StewartKinematics {
 public:
  explicit StewartKinematics(StewartGeometry geometry);

  [[nodiscard]] const StewartGeometry& geometry() const { return geometry_; }

  /// Leg lengths for a top pose.
  [[nodiscard]] LegVector inverse(const Pose& top_in_base) const;

  /// Leg rates for a top pose and twist (v of the top origin, w; both in base).
  [[nodiscard]] LegVector inverseRates(const Pose& top_in_base, const Twist& top_twist_in_base) const;

  /// 6x6 Jacobian: Ldot = J [v; w].
  [[nodiscard]] Mat6 jacobian(const Pose& top_in_base) const;

  /// 2-norm condition number of the Jacobian (large near a singularity).
  [[nodiscard]] double conditionNumber(const Pose& top_in_base) const;

  /// Newton's method on the leg lengths with the analytic Jacobian, from an initial guess
  /// (typically the last solution).
  [[nodiscard]] FkResult forward(const LegVector& lengths_m, const Pose& initial_guess,
                                 const FkOptions& options = {}) const;

  /// First violated stroke limit (and velocity limit when rates are given).
  [[nodiscard]] LimitViolation checkLegs(const LegVector& lengths_m, const LegVector* rates_mps = nullptr) const;

  /// Workspace check of a pose: finite, every leg within stroke, condition number below
  /// max_condition. The exact condition number (an SVD) is only computed when the cheap upper
  /// bound ||J||_F ||J^-1||_F does not already prove it below max_condition: same verdict, same
  /// reported value.
  [[nodiscard]] LimitViolation checkPose(const Pose& top_in_base, double max_condition = 1e3) const;

  /// checkPose() and inverse() of the same pose in one pass (the leg vectors computed once):
  /// returns the verdict and writes the leg lengths (NaN for a non-finite pose).
  [[nodiscard]] LimitViolation checkPose(const Pose& top_in_base, double max_condition, LegVector& lengths_m) const;

  /// The same along a trajectory: the bound from `cache` (see ConditionCache) first, the
  /// inversion only when that does not prove the pose, which refills the cache. Same verdict and
  /// reported value as without the cache; no allocation.
  [[nodiscard]] LimitViolation checkPose(const Pose& top_in_base, double max_condition, LegVector& lengths_m,
                                         ConditionCache& cache) const;

 private:
  LimitViolation checkPose(const Pose& top_in_base, double max_condition, LegVector& lengths_m,
                           ConditionCache* cache) const;

  StewartGeometry geometry_;
};

/// Forward kinematics along a trajectory: each solve() starts from the last solution (moved on by
/// the last solve's increment when the one before was warm too: constant-velocity prediction) and
/// takes chord steps with the Jacobian factorised near it (no factorisation per iteration); when
/// they do not contract (a far jump) it falls back to Newton from the last solution, and the
/// first solve (or one after forget()) is a cold start from the home pose, exactly
/// StewartKinematics::forward from it. The factorised Jacobian is refreshed at the solution when
/// the chord slowed down. Converges to the same tolerance as forward(). Allocation-free and
/// real-time safe.
class FkTracker {
 public:
  explicit FkTracker(const StewartKinematics& kinematics, const FkOptions& options = {});

  /// Warm start (cold if there is no last solution). iterations counts chord and Newton steps.
  [[nodiscard]] FkResult solve(const LegVector& lengths_m);
  /// Cold start from the home pose regardless of the last solution; seeds the warm start when it
  /// converges.
  [[nodiscard]] FkResult solveCold(const LegVector& lengths_m);
  /// Seeds the warm start with a known pose (e.g. the commanded start pose).
  void reset(const Pose& top_in_base);
  /// The next solve() is a cold start.
  void forget() { have_last_ = have_velocity_ = false; }

  [[nodiscard]] bool warm() const { return have_last_; }
  [[nodiscard]] const Pose& last() const { return last_; }
  /// Factorisations of the Jacobian so far (the warm path's cost driver).
  [[nodiscard]] long factorisations() const { return factorisations_; }

 private:
  FkResult accept(const FkResult& r, bool refresh, bool warm);
  bool refresh(const Pose& at);

  const StewartKinematics* kin_;
  FkOptions options_;
  bool have_last_ = false;
  Pose last_;
  bool have_velocity_ = false;
  Vec3 last_dp_ = Vec3::Zero();          ///< the last warm solve's increment: translation,
  Quat last_dq_ = Quat::Identity();      ///< and rotation (base frame, from the left)
  bool have_jinv_ = false;
  Mat6 j_inv_ = Mat6::Identity();  ///< inverse Jacobian near last_
  long factorisations_ = 0;
};

}  // namespace dockhil::model
