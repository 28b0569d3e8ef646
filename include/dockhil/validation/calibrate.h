#pragma once
/// @file calibrate.h
/// `dockhil calibrate` (issue 9, item 3): the seed experiment closes the loop on the
/// compensation. Starting from the configuration's compensation (e.g. what `dockhil identify`
/// wrote) it repeats the collision–rebound run and adjusts
///   - the transport delay the predictor compensates (compensation.transport_delay_s) until the
///     rebound R is 1: a secant search on R - 1 (R falls as the predicted delay grows: more phase
///     lead, less energy injected), bracketed and bounded;
///   - the replicated stiffness gain kp until wnc = wn: kp <- kp (wn / wnc)^2 (wnc scales as
///     sqrt(kp), seed 002),
/// until e_r and e_f are within their targets or the iterations run out. Every iteration is
/// reported. On a noisy sensor an iteration is the mean of CalibrateOptions::repeats runs, and a
/// term within its mean's standard error is not adjusted; the search stops on that only once the
/// runs' spread is pooled over kMinNoiseStopDof degrees of freedom, and stops with an error when
/// an iteration's repeats are bit-identical on a configuration that records F/T noise
/// (identicalRepeatsError). It reads only the runs' metrics, never the plant's parameters. In process (the
/// plant model) or, through CalibrateOptions::run, each run over CAN against dockhil-vrig or the
/// real rig and its spring device.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dockhil/config/rig_config.h"
#include "dockhil/model/stewart.h"
#include "dockhil/validation/validation_run.h"

namespace dockhil::validation {

struct CalibrateOptions {
  double target_rebound_error = 0.001;    ///< e_r
  double target_frequency_error = 0.002;  ///< e_f
  int max_iterations = 12;
  double max_delay_change_s = 0.005;      ///< the search stays within +- this of the start
  bool adjust_kp = true;
  /// Joint calibration only: tune the lost-motion stage's transition_s too, one value for every
  /// case (the written file sets compensation.lost_motion.transition_s); a trial
  /// whose stage would break the loader's bounds (2 loop periods, half the leg limits) counts as
  /// a failed run. Ignored when the configuration has no lost-motion stage.
  bool tune_transition = false;
  /// Runs of the experiment per iteration (issue 9, "calibrate under noise"): the iteration's
  /// objective is their mean, with its standard error. 1: one run on the configuration's
  /// sensor.seed every iteration (the behaviour without repeats). N > 1: run k of the search
  /// (k = 0, 1, ... over all iterations, iteration i's repeats k = (i-1) N .. i N - 1) on
  /// sensor.seed + k, new noise every run as on a real rig (where the seed means nothing and the
  /// physical run is repeated); the search then stops when what remains to adjust is below the
  /// standard error of the mean (CalibrationResult::noise_limited), once the pooled spread has
  /// kMinNoiseStopDof degrees of freedom. The joint search
  /// (calibrateJoint) likewise: every case's evaluation the mean of N runs, the search's k-th run
  /// (over all cases and evaluations, the Jacobian's too) on that case's sensor.seed + k.
  int repeats = 1;
  /// Single-case search with repeats only, EXPERIMENTAL, off by default (`calibrate --pool-held`):
  /// an iteration at exactly the parameters of the last one evaluated (both terms held) pools its
  /// runs with that point's earlier ones into one mean (CalibrationStep::pooled_runs), instead of
  /// deciding on its own N. Measured at 1 N and 0.5 N with N = 4 (docs/identification.md,
  /// "Calibrating on a noisy sensor: repeats") it did not help: the sharper held mean starts the
  /// search walking again on 4-run means. Off: the search of before, run for run.
  bool pool_held_points = false;
  /// Joint search with repeats only, EXPERIMENTAL, off by default (`calibrate --case ...
  /// --extend-close-trials`): when a trial's decision is close (its cost difference within one
  /// standard deviation of the allowance), N more runs at the present step and at the trial, each
  /// pooled into its point's means (the same parameters and case; at most
  /// kJointCloseTrialMaxRepeats N runs a case and point), and the decision taken again on the
  /// pooled means and their own standard errors s_p / sqrt(runs). The present step keeps its runs
  /// while it stays the present step. Off: the search of before, run for run.
  bool extend_close_trials = false;
  /// One collision–rebound run with the iteration's configuration (its compensation set);
  /// empty: in process, runValidation(cfg, kinematics, false). `dockhil calibrate --backend can`
  /// runs each over CAN, a new master session on the rig. May throw (e.g. rig::RigError when the
  /// rig does not answer): the search stops and the exception propagates.
  std::function<RunResult(const config::RigConfig&, const model::StewartKinematics&)> run;
  /// Joint search only, instead of `run` when set: the same, also given the run's case (its index
  /// in calibrateJoint's cases). With repeats the run's sensor.seed is the case's plus the run's
  /// offset, so the run's own configuration no longer names its case (over CAN the rig-case
  /// fingerprint is the case's, calibrate --case --backend can).
  std::function<RunResult(const config::RigConfig&, const model::StewartKinematics&, std::size_t)> run_case;
};

/// calibrate's default repeats for a configuration that records a noisy F/T sensor.
inline constexpr int kNoisyCalibrationRepeats = 4;
/// Above this recorded force noise (config::RigConfig::measured_force_noise_N, 1 sigma) the
/// default is kNoisyCalibrationRepeats: identify's own threshold for the predictor's estimator
/// (ident::kEstimatorNoiseThresholdN), where one run's R scatters by ~1 % (docs/identification.md).
inline constexpr double kCalibrationNoiseThresholdN = 0.05;

/// The default CalibrateOptions::repeats for `cfg`: kNoisyCalibrationRepeats when it records a
/// measured force noise above kCalibrationNoiseThresholdN, else 1 (no figure recorded: 1).
[[nodiscard]] int defaultCalibrationRepeats(const config::RigConfig& cfg);

/// With repeats: the noise-limited stop ("what remains is below the standard error") fires only
/// once the runs' spread is pooled over at least this many degrees of freedom (per case in the
/// joint search). A standard deviation estimated on nu degrees of freedom scatters by about
/// 1/sqrt(2 nu) of itself: 8 puts the standard error within +-25 % at 1 sigma (on the first
/// evaluation's N - 1 = 3 it is +-41 %, and a stop decided on it is weak). Before that a term
/// within its standard error is still held (not adjusted), and the search runs on, the pool
/// growing; the targets-met stop does not wait.
inline constexpr int kMinNoiseStopDof = 8;

/// With repeats: the message of the error calibrate and calibrateJoint stop on when the N repeats
/// of an evaluation came out bit-identical (every R and wnc/wn equal) although the runs should
/// differ: the plant model's F/T noise is on (sensor.noise_force_N or noise_torque_Nm > 0) or, on a
/// rig (`in_process` false: over CAN, the real rig), identify measured noise there
/// (measured_force_noise_N > 0). Then the runs ignored their seed (over CAN: a dockhil-vrig without
/// --session-seeds), so the pooled spread would be 0 and the standard error a precision the search
/// does not have. Empty when that is not so (also when the two lists differ in length). A plant
/// noise far below the sensor's quantum (1e-4 N against 0.02 N) can give identical metrics too: the
/// message says so.
[[nodiscard]] std::string identicalRepeatsError(const std::vector<double>& run_rebound,
                                                const std::vector<double>& run_wnc_over_wn, const config::RigConfig& cfg,
                                                bool in_process);

/// One run of the search.
struct CalibrationStep {
  int iteration = 0;
  double transport_delay_s = 0.0, kp = 1.0;
  double rebound = 0.0, rebound_error = 0.0, frequency_error = 0.0;
  double wnc_over_wn = 0.0;  ///< replicated over analytic contact frequency
  bool ok = false;      ///< the run produced metrics (every repeat did)
  std::string failure;  ///< why not
  /// With repeats: rebound and wnc_over_wn are the means over the repeats, rebound_error and
  /// frequency_error the errors of the means (|mean R - 1|, |mean wnc/wn - 1|), and these the
  /// standard errors of the means, s_p / sqrt(N), with the runs' spread pooled over this and the
  /// earlier iterations: s_p^2 = sum_i sum_k (x_ik - mean_i)^2 / sum_i (N - 1) (0 for one run).
  int repeats = 1;
  /// With repeats (single-case search): the runs the means and standard errors are over. With
  /// CalibrateOptions::pool_held_points an iteration at exactly the parameters of the iteration before (delay and kp bit-equal: both
  /// terms held, or the delay at its bound with kp held) pools its runs with that point's earlier
  /// ones (adaptive repeats: the held point's mean sharpens as 1/sqrt(pooled_runs) instead of
  /// being re-estimated from N runs), so rebound and wnc_over_wn are the means of all
  /// pooled_runs runs at the point, the standard errors s_p / sqrt(pooled_runs), and s_p^2 the
  /// pooled spread with the point's runs about their common mean (pooled_runs - 1 degrees of
  /// freedom). In the joint search with CalibrateOptions::extend_close_trials the runs pooled at
  /// the step's parameters for its case (its own evaluation's and the extra runs of close
  /// decisions), the standard errors s_p / sqrt(pooled_runs) with s_p pooled as for the search.
  /// Otherwise, and without repeats, equal to repeats. run_rebound, run_wnc_over_wn and run_seed
  /// stay the runs of the step's own evaluation.
  int pooled_runs = 1;
  double rebound_se = 0.0, wnc_over_wn_se = 0.0;
  std::vector<double> run_rebound, run_wnc_over_wn;  ///< each repeat's R and wnc/wn
  std::vector<std::uint64_t> run_seed;               ///< each repeat's sensor.seed
};

struct CalibrationResult {
  bool converged = false;
  /// With repeats: the search stopped because each target not met by the mean is within one
  /// standard error of it (R - 1 and wnc/wn - 1 no larger than their standard errors), the spread
  /// pooled over at least kMinNoiseStopDof degrees of freedom: what remains to adjust is below
  /// what the repeats resolve.
  bool noise_limited = false;
  std::vector<CalibrationStep> steps;
  double transport_delay_s = 0.0, kp = 1.0;  ///< the best run's
  CalibrationStep best;
  std::string error;
};

/// Runs the search in process; `report` (optional) is called after each run.
[[nodiscard]] CalibrationResult calibrate(const config::RigConfig& cfg, const model::StewartKinematics& kinematics,
                                          const CalibrateOptions& options,
                                          const std::function<void(const CalibrationStep&)>& report = {});

/// A rig case of a joint calibration: its configuration (the start's, with the case's overrides)
/// and the kinematics it runs on.
struct CalibrationCase {
  std::string name;  ///< e.g. the case's --set overrides, for the report
  const config::RigConfig* cfg = nullptr;
  const model::StewartKinematics* kin = nullptr;
};

/// One evaluation of a joint calibration: the parameters and every case's run.
struct JointStep {
  int iteration = 0;
  double transport_delay_s = 0.0, platform_frequency_hz = 0.0, platform_damping_ratio = 0.0;
  double kp = 1.0;
  double lost_motion_transition = 0.0;  ///< the lost-motion stage's transition_s, s
  std::vector<CalibrationStep> cases;
  double worst = 0.0;  ///< max over the cases of max(e_r / target, e_f / target); 1e300 if a run failed
  double cost = 0.0;   ///< sum over the cases of ((R - 1)/target_er)^2 + ((wnc/wn - 1)/target_ef)^2 (of the means as measured)
};

/// Why calibrateJoint's search ended (JointCalibrationResult::stop).
enum class JointStop {
  kTargetsMet,      ///< the step written (best) meets every case's targets: converged
  kNoiseHeld,       ///< with repeats: what remains is below the standard errors (noise_limited)
  kNoDescent,       ///< every trial step from the present one refused (kJointMaxTrials, damping raised each time)
  kIterationLimit,  ///< options.max_iterations iterations made
  kError,           ///< error is set
};
/// The trial steps calibrateJoint makes from one point before it stops on no descent.
inline constexpr int kJointMaxTrials = 6;

struct JointCalibrationResult {
  bool converged = false;  ///< every case within both targets
  JointStop stop = JointStop::kError;  ///< why the search ended
  int iterations = 0;                  ///< iterations begun (each: a Jacobian, then trial steps)
  /// With repeats: the step written (best) misses each target, in every case, by no more than
  /// that case's standard error, every case's spread pooled over at least kMinNoiseStopDof
  /// degrees of freedom: what remains is below what the repeats resolve. (The search stops once
  /// the present step is so; it may also have ended on its iteration limit.)
  bool noise_limited = false;
  std::vector<JointStep> steps;
  JointStep best;
  bool tuned_transition = false;   ///< the lost-motion transition was a parameter (options.tune_transition)
  /// Trial steps refused (a case faulted there, or its cost exceeded the present step's plus the
  /// allowance); with accepted steps (steps.size() - 1) the trials the search made.
  int refused_trials = 0;
  /// extend_close_trials: how often a close decision had N more runs made at both points.
  int extended_decisions = 0;
  int runs = 0;  ///< collision-rebound runs made (every evaluation, Jacobian ones too; none for a case out of range, a failed case's up to its failure)
  std::string error;
};

/// calibrateJoint with repeats: the finite-difference step per parameter, in units of the
/// noise-free step, per standard error of the noisiest residual (in target units). The
/// residuals move ~2 target units per noise-free step (0.05 ms of delay: R by 0.002); 3 per se
/// puts a column ~4 times above the noise of the difference of two means (sqrt(2) se).
inline constexpr double kJointNoisyStepPerSe = 3.0;
/// calibrateJoint with repeats: the widened finite-difference step of a parameter is capped at
/// this fraction of the parameter's present value (never below its noise-free step). Over +-10 %
/// the metrics are close to linear in each term (issue 9's table: S(s)'s frequency -10 % / +10 %
/// moves R by -6.9 % / +5.9 %, the delay -0.5 / +0.5 ms (13 %) by +2.1 / -2.0 %), and a step of
/// at most a tenth of a positive parameter keeps the backward difference positive (the delay, the
/// frequency, the damping and kp must be > 0) while the cap binds. It does not guarantee every
/// other bound (the transition's two periods and leg limits, S(s) below 0.2 / period, a delay
/// under 0.5 ms whose noise-free floor is above a tenth of it): a step that leaves one is a
/// faulted run, and the search falls back to the backward difference, then half steps, then holds
/// the parameter for that iteration.
inline constexpr double kJointMaxStepFraction = 0.1;

/// calibrateJoint's finite-difference step of one parameter, in units of its noise-free step
/// `scale`: `widened` (kJointNoisyStepPerSe x the largest residual standard error in target units,
/// at least 1), capped at kJointMaxStepFraction |value| / scale, never below 1 (the noise-free
/// step). Without repeats `widened` is 1 and so is the result.
[[nodiscard]] double jointDifferenceStep(double widened, double value, double scale);

/// calibrateJoint with repeats: a residual (in target units) moved towards 0 by its standard error,
/// 0 within it: copysign(max(0, |e| - se), e).
[[nodiscard]] double shrinkResidual(double e, double se);

/// calibrateJoint with repeats: the one-sided level at which a trial truly no better than the
/// present step is refused, z = 2 (2.3 % with known standard errors).
inline constexpr double kJointTrialRefuseZ = 2.0;

/// calibrateJoint with repeats: how much the trial's cost (the sum of its squared residuals as
/// measured, not shrunk) may exceed the present step's before the trial is refused. Residuals
/// `cur`, `trial` and their standard errors `se`, all in target units, one entry per residual
/// (the standard errors the same for both: the noise does not depend on the parameters). With
/// c = mu + e_c, t = mu + e_t (a trial truly no better: the same mu) and e ~ N(0, se^2)
/// independent, t^2 - c^2 = (t - c)(t + c), where t - c ~ N(0, 2 se^2) is independent of t + c;
/// given the sums, the cost difference is N(0, 2 sum (t + c)^2 se^2) exactly, whatever mu (0 at
/// the optimum too). The allowance is kJointTrialRefuseZ times that standard deviation, so such a
/// trial is refused with probability Phi(-z) (with the pooled standard errors about a Student t
/// tail on the pool's degrees of freedom, exactly so when one residual is noisy); a trial worse
/// by a margin well above the allowance is refused.
[[nodiscard]] double jointTrialAllowance(const std::vector<double>& cur, const std::vector<double>& trial,
                                         const std::vector<double>& se);

/// calibrateJoint with extend_close_trials: the allowance when the two steps' standard errors
/// differ (their points pooled different numbers of runs): kJointTrialRefuseZ
/// sqrt(sum (t + c)^2 (se_cur^2 + se_trial^2)), the variance of (t - c)(t + c) with the sums held.
/// Equal standard errors give jointTrialAllowance's exact form; unequal ones an approximation
/// (t - c and t + c then correlate by se_trial^2 - se_cur^2, which it leaves out).
[[nodiscard]] double jointTrialAllowance(const std::vector<double>& cur, const std::vector<double>& trial,
                                         const std::vector<double>& se_cur, const std::vector<double>& se_trial);

/// calibrateJoint with extend_close_trials: a point's runs a case stop growing at this many times
/// CalibrateOptions::repeats.
inline constexpr int kJointCloseTrialMaxRepeats = 4;

/// calibrateJoint with repeats: the Levenberg-Marquardt damping's start and floor (without
/// repeats 1e-2 and 1e-6). Measured at 0.5 N, 4 repeats, three cases, seeds 100/110/120: floor 1
/// left the noise-free e_r at 0.133 % on average over the three cases, floor 0.3 at 0.141 %; the
/// noise-free floor let the search walk to 6 ms / 16.5 Hz on one seed.
inline constexpr double kJointNoisyLambdaMin = 1.0;

/// Joint calibration over several cases (other masses, stiffnesses, approach speeds): the
/// physically meaningful terms shared by every case — the predicted transport delay and S(s)'s
/// natural frequency and damping (compensation.platform) — by Levenberg–Marquardt on the signed
/// residuals (R - 1)/target_er and (wnc/wn - 1)/target_ef of all cases, Jacobian by forward
/// differences (a run per parameter and case; backward or half steps where a case faults;
/// a trial where any case faults is never accepted). With options.adjust_kp one kp shared by all cases
/// too (the rig's static gain, which identify reports but the compensation does not use). With
/// options.tune_transition the lost-motion stage's transition_s too (docs/identification.md,
/// "Stiff contacts"). Each
/// case's compensation starts from its own configuration's; the parameters are set the same in
/// all. Stops when every case meets both targets, after `options.max_iterations` LM steps, when
/// kJointMaxTrials trial steps from the present one are all refused (no descent), or with repeats
/// when what remains is below the standard errors; JointCalibrationResult::stop says which.
/// With options.repeats N > 1 (a noisy sensor) each case's R and wnc/wn are the means of N runs
/// with their standard errors (the runs' spread pooled per case over the search's evaluations,
/// as the single-case search pools it), and
///   - a residual is shrunk towards 0 by its standard error (shrinkResidual), so a term the
///     repeats cannot tell from the noise is held in the LM steps;
///   - the finite-difference steps are widened to kJointNoisyStepPerSe times the largest
///     residual standard error (in target units; at least the noise-free steps), so that a
///     column is a slope rather than the difference of two noises, each capped at
///     kJointMaxStepFraction of its parameter's value (jointDifferenceStep); the Jacobian used is
///     the mean of the iterations' estimates;
///   - a trial is refused only when its cost of residuals as measured (JointStep::cost, not
///     shrunk) exceeds the present step's by more than jointTrialAllowance: a trial truly no
///     better is refused at the one-sided level kJointTrialRefuseZ, one clearly worse is refused.
///     The damping stays at or above kJointNoisyLambdaMin;
///   - the search stops when every residual is within its target or its standard error, once
///     every case's pool has kMinNoiseStopDof degrees of freedom (the first evaluation's N - 1
///     alone do not stop it);
///   - N bit-identical repeats of a case on a configuration that records F/T noise stop the
///     search with identicalRepeatsError (JointCalibrationResult::error).
/// With repeats 1 the search is the one without repeats, run for run.

[[nodiscard]] JointCalibrationResult calibrateJoint(const std::vector<CalibrationCase>& cases,
                                                    const CalibrateOptions& options,
                                                    const std::function<void(const JointStep&)>& report = {});

/// Why the search of `result` ended, in a sentence (the CLI's "stopped:" line and the file's
/// header): targets met, noise held, no descent, the iteration limit or the error.
[[nodiscard]] std::string jointStopText(const JointCalibrationResult& result);

/// The jointly calibrated compensation as a configuration file including `base_config`; its
/// header says why the search stopped (jointStopText).
[[nodiscard]] std::string jointCalibrationYaml(const JointCalibrationResult& result, const config::RigConfig& cfg,
                                               const std::vector<CalibrationCase>& cases,
                                               const std::string& base_config);

/// The calibrated compensation as a configuration file including `base_config`.
[[nodiscard]] std::string calibrationYaml(const CalibrationResult& result, const config::RigConfig& cfg,
                                          const std::string& base_config);

}  // namespace dockhil::validation
