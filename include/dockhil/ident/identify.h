#pragma once
/// @file identify.h
/// `dockhil identify` (issue 9, item 2): the platform's leg response measured on any rig through
/// the executive. A session as the validation run drives it (exec::Executive on a
/// rig::RigInterface through exec::LoopRunner: connect, home where needed, tare, auto arm and
/// start), whose running state is the bounded multisine of excitation.h instead of the docking
/// scenario (exec::LegTrajectory), refused before it starts when it would leave a limit. The
/// leg targets as sent and the leg lengths the drives report are recorded per tick; per leg the
/// frequency response is estimated and S(s) fitted (fit.h). The identified S(s) the compensator
/// gets is the mean of the legs' fits; what the compensation never sees is the plant's own
/// parameters: only the rig's records. After the multisine, in the same session, the reversal
/// test of reversal.h measures each leg's lost motion (friction and play) and its steady ramp
/// lag: the lost motion becomes compensation.lost_motion, the lag sets S(s)'s delay. The F/T
/// force noise is measured at rest during the session's tare; a noisy sensor gets the
/// predictor's noise shaping (compensation.estimator_bandwidth_hz with a lower T(s)), so that
/// `calibrate` tunes, and the experiment runs, the compensation with the estimator in place.

#include <array>
#include <atomic>
#include <string>

#include <nlohmann/json.hpp>

#include "dockhil/config/rig_config.h"
#include "dockhil/ident/excitation.h"
#include "dockhil/ident/fit.h"
#include "dockhil/ident/reversal.h"
#include "dockhil/model/stewart.h"
#include "dockhil/rig/rig.h"

namespace dockhil::ident {

/// Whether the written compensation gets the predictor's noise shaping (docs/identification.md,
/// "Sensor noise"): kAuto when the force noise measured at rest (at least kEstimatorMinSamples
/// samples) exceeds kEstimatorNoiseThresholdN; kOn always; kOff never. A configuration that has
/// an estimator already keeps it (kAuto and kOn write none); a loop rate of 150 Hz or less gets
/// none (the bandwidth must lie below a fifth of it).
enum class EstimatorChoice { kAuto, kOn, kOff };

/// 1-sigma F/T force noise above which kAuto writes the estimator: the raw third-order predictor
/// passes the noise's backward difference through D(s)'s high-frequency gain to the legs, and
/// beyond about 0.05 N that trips the reference's leg limits (docs/validation.md "Noise"; the
/// realistic preset's 40 m/s^2 trip from 0.1 N).
inline constexpr double kEstimatorNoiseThresholdN = 0.05;
/// Fewest tare samples kAuto decides on (the standard deviation of 50 samples is within ±20 %
/// of σ at 95 %); with fewer the noise counts as not measured and kAuto writes nothing.
inline constexpr int kEstimatorMinSamples = 50;
/// What is written then: the estimator and T(s) pairing measured to keep 1 N inside the
/// reference leg limits (compensation.estimator_bandwidth_hz, compensation.target_frequency_hz).
inline constexpr double kEstimatorBandwidthHz = 30.0;
inline constexpr double kEstimatorTargetFrequencyHz = 40.0;

struct IdentifyOptions {
  ExcitationSpec excitation;
  double margin = 0.8;   ///< fraction of each drive limit the excitation may use
  int max_order = 4;     ///< 2: second order plus delay only
  /// After the multisine, the reversal test of reversal.h on the same legs (same session): the
  /// lost motion d per leg, written as compensation.lost_motion.
  bool lost_motion = true;
  ReversalSpec reversal;
  EstimatorChoice estimator = EstimatorChoice::kAuto;
  /// Not null: the fraction of the excitation done (0..1), written by the loop thread each tick.
  std::atomic<double>* progress = nullptr;
};

struct IdentifyResult {
  bool ok = false;
  bool refused = false;   ///< the excitation was refused before the session (check.why)
  bool rig_fault = false; ///< the session stopped on a fault (error)
  std::string error;
  ExcitationCheck check;
  std::array<bool, 6> excited{};
  std::array<Frf, 6> frf;
  std::array<LegFit, 6> fit;
  /// The compensator's S(s): the mean over the excited legs, with 95 % half-widths (the fits'
  /// own intervals and the spread between legs combined). A leg's structural mode (order 4),
  /// which a second-order S(s) cannot hold, adds its low-frequency lag 2 zeta_r / wr to delay_s.
  double wn_hz = 0.0, zeta = 0.0, delay_s = 0.0;
  double wn_ci = 0.0, zeta_ci = 0.0, delay_ci = 0.0;
  double wn_spread = 0.0, zeta_spread = 0.0, delay_spread = 0.0;  ///< max - min over the legs
  int order = 2;               ///< 4 when most legs show the resonance
  double resonance_hz = 0.0;   ///< mean over those legs
  double period_s = 1e-3;
  std::string final_state;
  /// The reversal test (options.lost_motion): per leg, and the half widths the compensation gets
  /// (a leg's d where its 95 % interval excludes 0, else 0).
  bool lost_motion_measured = false;
  std::array<LostMotionFit, 6> lost_motion;
  std::array<double, 6> lost_motion_half_width_m{};
  /// With the reversal test, delay_s (and its interval and spread) is the lag-matched one: the
  /// delay that gives S(s) (the multisine's wn, zeta, mode) the steady ramp lag L the reversal
  /// test measured, free of the friction the multisine's fit takes for lag. The multisine's own:
  bool delay_lag_matched = false;
  double delay_multisine_s = 0.0;
  /// The F/T force noise at rest: the sample standard deviation of the raw force over the tare's
  /// samples (exec::RunSummary::tare_force_noise_N: the samples the bias is taken from, the
  /// platform holding still), the rms over the three axes, N; and how many samples per axis
  /// (0: the session had no tare, nothing measured).
  double force_noise_N = 0.0;
  int force_noise_samples = 0;
  /// The compensation written gets compensation.estimator_bandwidth_hz = kEstimatorBandwidthHz
  /// and target_frequency_hz = kEstimatorTargetFrequencyHz (options.estimator, the noise above).
  bool estimator = false;
  /// The configuration identified already had an estimator (kept as it is).
  double estimator_configured_hz = 0.0;
  /// The estimator was called for but the loop rate is too low for its bandwidth (none written).
  bool estimator_refused = false;
};

/// The check runIdentification() makes before its session, without a rig (a program refuses an
/// excitation before it connects to anything). std::invalid_argument for an unusable spec.
[[nodiscard]] ExcitationCheck checkIdentification(const config::RigConfig& cfg, const model::StewartKinematics& kinematics,
                                                  const IdentifyOptions& options);

/// Runs the identification on `rig` (configure()d, pacing the loop or not).
[[nodiscard]] IdentifyResult runIdentification(const config::RigConfig& cfg, const model::StewartKinematics& kinematics,
                                               rig::RigInterface& rig, const IdentifyOptions& options);
/// The same in process (sim::PlantRig at the scenario's start pose, simulated time).
[[nodiscard]] IdentifyResult runIdentification(const config::RigConfig& cfg, const model::StewartKinematics& kinematics,
                                               const IdentifyOptions& options);

/// The identified compensation block as a configuration file: `include: base_config` and the
/// compensation.platform keys (usable with --config, or as a base to include).
[[nodiscard]] std::string compensationYaml(const IdentifyResult& result, const std::string& base_config);

/// The measured and fitted responses and every fit (input of tools/plot_bode.py).
[[nodiscard]] nlohmann::json toJson(const IdentifyResult& result);

}  // namespace dockhil::ident
