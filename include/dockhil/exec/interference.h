#pragma once
/// @file interference.h
/// Interference check of a commanded platform pose (FCL, closed-form and GJK distances): the six
/// legs as capsules between their joint centres (base anchor to top anchor), the top plate and
/// the base plate as cylinders (the top plate optionally with a central opening: an annulus, see
/// InterferenceConfig::top_plate_opening_radius_m); the clearance of every leg–leg pair and of the top plate to the
/// base plate against a minimum. Optional further parts (InterferenceConfig::parts): bounded
/// primitives (sphere, box, cylinder, cone, capsule) fixed in the base frame (the rig's frame,
/// the active mechanism hanging from it) or carried by the top (the passive mechanism); every leg
/// keeps its clearance from each of them, and every part carried by the top (top plate included)
/// from every fixed one (base plate included), but for two docking parts (the mechanisms' own
/// contact). Meshes, cone shells and halfspaces have no allocation-free distance query here and
/// are refused at construction (InterferenceError naming the part).
/// Shapes and the pair list are built at construction; check() allocates nothing (FCL's solvers
/// called directly, the capsules' lengths updated in place) and never throws.
/// Frames: base (platform base), top (moving plate; its plate lies below the anchor plane z = 0).

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "dockhil/contact/geometric_contact.h"
#include "dockhil/error.h"
#include "dockhil/model/stewart.h"
#include "dockhil/model/types.h"

namespace dockhil::exec {

/// A part the check cannot take (a shape without an allocation-free distance query).
class InterferenceError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

/// One further part of the interference check.
struct InterferencePart {
  std::string name;          ///< in the fault text, e.g. "frame.column1", "passive.probe"
  contact::ShapeSpec shape;  ///< shape.pose: the shape in the base frame (fixed) or the top frame (on_top)
  bool on_top = false;       ///< carried by the top plate (else fixed to the base)
  bool docking = false;      ///< a docking mechanism's: not checked against the other mechanism's parts
};

/// executive.safety.interference (docs/safety.md); enabled when the key is present.
struct InterferenceConfig {
  bool enabled = false;
  double min_clearance_m = 0.02;
  double leg_radius_m = 0.03;
  double top_plate_radius_m = 0.65, top_plate_thickness_m = 0.04;
  /// Radius of a central opening of the top plate (0: a solid disc). With an opening the plate
  /// is an annulus against the further parts (a mechanism reaching into a socket recessed into
  /// the plate): against a sphere exact (closed form in the plane of radius and height); against
  /// any other shape a ring of kTopPlateRingSegments boxes, each containing its sector of the
  /// annulus (conservative: the ring reaches at most r_o (1 - cos(pi/N)) into the opening and
  /// bulges at most R (1/cos(pi/N) - 1) beyond the rim, 0.9 % of each). Against the base plate
  /// the solid disc stays (conservative). Must be < top_plate_radius_m.
  double top_plate_opening_radius_m = 0.0;
  double base_plate_radius_m = 1.05, base_plate_thickness_m = 0.05;
  std::vector<InterferencePart> parts;  ///< the rig's frame and the mounted mechanisms (optional)
};

/// See the file comment.
class InterferenceCheck {
 public:
  static constexpr int kParts = model::kNumLegs + 2;  ///< leg1..leg6, top_plate, base_plate (then the ring, config().parts)
  static constexpr int kTopPlateRingSegments = 24;    ///< boxes of a top plate with an opening
  struct Result {
    double clearance_m = 0.0;  ///< the smallest distance over the checked pairs
    int part_a = -1, part_b = -1;
  };
  /// Builds the shapes and the pairs; throws InterferenceError for a part it cannot take.
  InterferenceCheck(const InterferenceConfig& cfg, const model::StewartGeometry& geometry);
  ~InterferenceCheck();
  InterferenceCheck(const InterferenceCheck&) = delete;
  InterferenceCheck& operator=(const InterferenceCheck&) = delete;

  /// Clearances for the top at top_in_base. Real-time safe.
  [[nodiscard]] Result check(const model::Pose& top_in_base) noexcept;
  /// Names of the platform's own parts (leg1..leg6, top_plate, base_plate; "?" beyond).
  [[nodiscard]] static const char* partName(int part);
  /// Name of any part, the configured ones included ("?" when out of range). Real-time safe.
  [[nodiscard]] const char* name(int part) const;
  /// Number of checked pairs (distance queries, closed forms included; the bound may skip some).
  [[nodiscard]] int pairs() const;
  [[nodiscard]] const InterferenceConfig& config() const { return cfg_; }

  struct Impl;

 private:
  InterferenceConfig cfg_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dockhil::exec
