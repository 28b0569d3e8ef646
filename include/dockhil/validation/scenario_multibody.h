#pragma once
/// @file scenario_multibody.h
/// `dockhil scenario run --backend multibody`: a scenario run without the rig, the rig-less
/// reference (docs/scenarios.md, "The rig-less reference (the seed's own method)"). The
/// scenario's two spacecraft (masses, inertias, ports, thrust, initial relative state) and its
/// mechanisms' geometric contact (shapes, law, friction, prescribed motions) and latch, integrated
/// together (model::MultibodyModel): no platform, no sensor, no compensation, no executive — as
/// seed 000's ADAMS co-simulation. The same quantities and figures as the rig backends, from the
/// load acting on the bodies (the truth; there is no measurement).
///
/// The contact sub-step is verified, not assumed: the run is repeated with the sub-step halved
/// until the peak contact force (to capture, and over the whole run) changes by less than the
/// tolerance (1 %); the result is the finer
/// run's, with both sub-steps and the change among its quantities (multibody_step_s,
/// multibody_coarse_step_s, multibody_peak_change).

#include "dockhil/validation/scenario.h"

namespace dockhil::validation {

struct MultibodyOptions {
  double contact_step_s = 1e-5;  ///< the first (coarsest) contact sub-step tried
  double max_step_s = 0.0;       ///< longest sub-step while apart; 0: the rig's loop period (also the series' period)
  double tolerance = 0.01;       ///< halving the sub-step must change the peak contact force by less (relative)
  int max_halvings = 6;          ///< then the run fails as not converged
};

/// Runs the scenario on the multibody model, halving the contact sub-step until the peak force
/// converges (see the file comment). A failed convergence or a solver failure is the result's
/// failure (rig_fault true: no figure is trusted). backend "multibody"; series (when asked) per
/// loop period: the load with the largest |F| of the period's sub-steps, the relative state at the
/// period's end, the gap and the latch force; no leg series (there is no platform). Sub-steps end on
/// the loop period's boundaries whether or not the series are recorded (the same figures either way).
[[nodiscard]] ScenarioResult runScenarioMultibody(const ScenarioSpec& spec, const MultibodyOptions& options = {},
                                                  bool record_series = true);

}  // namespace dockhil::validation
