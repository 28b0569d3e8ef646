#pragma once
/// @file multibody.h
/// The rig-less multibody reference (docs/scenarios.md, "The rig-less reference"): the two
/// spacecraft of a scenario (SpacecraftPair: the same Newton–Euler equations and CVODE as the
/// executive's model) integrated together with the mechanisms' geometric contact
/// (contact::GeometricContact: the same shapes, law, friction and prescribed shape motions) and
/// the capture latch (contact::CaptureLatch) acting directly on their relative state. No
/// platform, no sensor, no compensation, no executive: what seed 000 did with ADAMS (a
/// co-simulation of the bodies and the contact), not a hardware-in-the-loop run.
///
/// Integration, per sub-step of length h from t: the relative state of P in A (pose, twist and
/// the acceleration of the last sub-step's load) is extrapolated to the midpoint t + h/2, the
/// contact and the latch are evaluated there, and that load (on the active mechanism, in A about
/// A's origin; the passive gets the exact opposite) is held over the sub-step, which the pair
/// integrates exactly for a held load (SpacecraftPair::step). The midpoint load makes the scheme
/// second order in h (a load from the start of the sub-step would be first order). In contact (and
/// while the gap is unknown) h is `contact_step_s`; while apart it grows up to `max_step_s`, bounded
/// by half the gap over a bound of the closing speed of any two points of the mechanisms (the
/// relative twist and acceleration, the shapes' extents and prescribed motions: conservative
/// advancement), so the first contact is entered at `contact_step_s`. With a halfspace among the
/// shapes (the contact's distance query gives it no gap) or without the distance query, every
/// sub-step is `contact_step_s`. The step is the caller's to
/// verify (validation::runScenarioMultibody halves it until the peak force changes by < 1 %).
///
/// Frames: A (active port, fixed in the active body B1), P (passive port, fixed in B2), I
/// (inertial). SI units. Not for the real-time tick (it is an offline reference); step() does not
/// allocate for allocation-free contact geometry.

#include <limits>

#include "dockhil/contact/capture_latch.h"
#include "dockhil/contact/geometric_contact.h"
#include "dockhil/error.h"
#include "dockhil/model/spacecraft_dynamics.h"
#include "dockhil/model/types.h"

namespace dockhil::model {

/// A failed sub-step (the dynamics' solver, a non-finite load) or bad parameters; names the cause.
class MultibodyError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

struct MultibodyParams {
  BodyParams active, passive;
  contact::GeometricContactParams geometry;  ///< active shapes posed in A, passive in P
  contact::LatchParams latch;                ///< optional (enabled = false: none)
  double contact_step_s = 1e-5;              ///< sub-step in contact (> 0)
  double max_step_s = 1e-3;                  ///< longest sub-step while apart (>= contact_step_s)
  DynamicsOptions dynamics;
};

/// See the file comment.
class MultibodyModel {
 public:
  /// Throws MultibodyError (steps), contact::ContactError (geometry, latch) or DynamicsError (bodies).
  explicit MultibodyModel(const MultibodyParams& params);

  /// Sets the time and the bodies' states; the series buffer at rest, the latch open.
  void reset(double t_s, const BodyState& active, const BodyState& passive);
  /// Prescribed shape motions count from t0_s (GeometricContact::setMotionOrigin).
  void setMotionOrigin(double t0_s) { contact_.setMotionOrigin(t0_s); }

  /// Advances one sub-step (see the file comment), never beyond t_limit_s; returns its length.
  /// Throws MultibodyError when the dynamics fail (the state is then left as before the call).
  double step(double t_limit_s);

  [[nodiscard]] double time() const { return pair_.time(); }
  /// P in A, its twist in A and (for the last sub-step's load) its acceleration.
  [[nodiscard]] RelativeState relative() const { return pair_.relative(); }
  /// The load held over the last sub-step on the active mechanism (contact + latch), in A about A's origin.
  [[nodiscard]] const Wrench& load() const { return load_; }
  /// The contact's evaluation at the last sub-step's midpoint (points, gap, buffer).
  [[nodiscard]] const contact::ContactState& contactState() const { return contact_.state(); }
  /// The latch at the last sub-step's midpoint (open and zero without one).
  [[nodiscard]] const contact::LatchState& latchState() const { return latch_.state(); }
  [[nodiscard]] const SpacecraftPair& pair() const { return pair_; }
  [[nodiscard]] const contact::GeometricContact& geometry() const { return contact_; }
  [[nodiscard]] const MultibodyParams& params() const { return params_; }
  /// Sub-steps since reset(), and how many of them were at contact_step_s.
  [[nodiscard]] long steps() const { return steps_; }
  [[nodiscard]] long contactSteps() const { return contact_steps_; }
  /// The largest distance of an active shape's point from A's origin over its motion (infinite
  /// with a halfspace or a mesh), and of a passive shape's point from P's origin.
  [[nodiscard]] double activeExtent() const { return extent_active_; }
  [[nodiscard]] double passiveExtent() const { return extent_passive_; }

 private:
  [[nodiscard]] double nextStep(const RelativeState& rel) const;

  MultibodyParams params_;
  SpacecraftPair pair_;
  contact::GeometricContact contact_;
  contact::CaptureLatch latch_;
  Wrench load_;
  double extent_active_ = std::numeric_limits<double>::infinity();
  double extent_passive_ = std::numeric_limits<double>::infinity();
  double max_shape_speed_ = 0.0;
  bool gap_is_bound_ = true;  ///< the contact's gap bounds every pair's distance (no halfspace, distance query on)
  double last_h_ = 0.0;
  long steps_ = 0, contact_steps_ = 0;
};

}  // namespace dockhil::model
