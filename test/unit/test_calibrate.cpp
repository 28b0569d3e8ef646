// dockhil calibrate (issue 9, item 3): from a compensation told the wrong platform delay
// (0.5 ms short: R 1.02), the search on the runs' own metrics finds the transport delay the
// plant really has (actuator 3 ms + F/T path 1 ms, read here from the plant's parameters by
// the test only) to 0.1 ms, with e_r and e_f within their targets; and the file it writes loads
// as a configuration carrying the calibrated keys.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include <unistd.h>

#include "dockhil/ident/identify.h"
#include "dockhil/validation/calibrate.h"

namespace dockhil::validation {
namespace {

TEST(Calibrate, FindsThePlantsTransportDelayFromAMisModelledStart) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  config::RigConfig cfg = config::loadRigConfig(ref, {"compensation.platform.delay_s=0.0025"});
  const model::StewartGeometry geo = config::loadPlatform(cfg);
  config::resolveMounting(cfg, geo);
  const model::StewartKinematics kin(geo);
  CalibrateOptions o;
  std::vector<CalibrationStep> seen;
  const CalibrationResult r = calibrate(cfg, kin, o, [&](const CalibrationStep& s) { seen.push_back(s); });
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(seen.size(), r.steps.size());
  EXPECT_GT(seen.front().rebound_error, 0.01);  // the start is off by 2 %
  EXPECT_LE(r.best.rebound_error, o.target_rebound_error);
  EXPECT_LE(r.best.frequency_error, o.target_frequency_error);
  const double truth = cfg.plant.actuator.delay_s + cfg.plant.sensor.delay_s;  // the test's own knowledge
  EXPECT_NEAR(r.transport_delay_s, truth, 1e-4);
  EXPECT_LE(r.steps.size(), 6u);

  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_calibrate";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "calibrated.yaml").string();
  const std::string yaml = calibrationYaml(r, cfg, ref);
  std::ofstream(path) << yaml;
  EXPECT_NE(yaml.find("\n# dockhil-calibrate: runs " + std::to_string(seen.size()) + ", targets_met yes\n"), std::string::npos) << yaml;
  const config::RigConfig c = config::loadRigConfig(path);
  EXPECT_FALSE(c.transport_delay_auto);
  EXPECT_NEAR(c.compensation.transport_delay_s, r.transport_delay_s, 1e-7);
  EXPECT_NEAR(c.compensation.kp, r.kp, 1e-6);
}
}  // namespace
}  // namespace dockhil::validation

namespace dockhil::validation {
namespace {

/// A configuration with its platform loaded and the mounting resolved, as the programs load one.
std::pair<config::RigConfig, model::StewartGeometry> loadWithPlatform(const std::string& file,
                                                                      const std::vector<std::string>& overrides) {
  config::RigConfig cfg = config::loadRigConfig(file, overrides);
  const model::StewartGeometry geo = config::loadPlatform(cfg);
  config::resolveMounting(cfg, geo);
  return {cfg, geo};
}

// Joint calibration (item 3 of issue 9): from an S(s) mis-modelled in frequency and damping
// (13.5 Hz, 0.6 against the plant's 15 Hz, 0.7: R 1.018, e_f 1.1 %), one delay and one S(s) fitted
// on two contact stiffnesses meet the targets on both, and on a case it never ran (a 600 kg
// passive spacecraft), with the damping back near the plant's (read by the test only).
TEST(Calibrate, AJointFitOverTwoStiffnessesHoldsOnACaseItDidNotRun) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  const std::vector<std::string> start{"validation.metrics=fit", "compensation.platform.natural_frequency_hz=13.5",
                                       "compensation.platform.damping_ratio=0.6"};
  auto load = [&](std::vector<std::string> extra) {
    std::vector<std::string> ov = start;
    ov.insert(ov.end(), extra.begin(), extra.end());
    return loadWithPlatform(ref, ov);
  };
  const auto [c0, geo] = load({});
  const auto c1 = load({"contact.stiffness_N_per_m=5e4"}).first;
  const model::StewartKinematics kin(geo);
  CalibrateOptions o;
  o.adjust_kp = false;
  const std::vector<CalibrationCase> cases{{"start", &c0, &kin}, {"5e4", &c1, &kin}};
  const JointCalibrationResult r = calibrateJoint(cases, o);
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_TRUE(r.converged);
  EXPECT_GT(r.steps.front().worst, 5.0);  // the start misses a target by > 5 x
  for (const auto& s : r.best.cases) {
    EXPECT_LE(s.rebound_error, o.target_rebound_error);
    EXPECT_LE(s.frequency_error, o.target_frequency_error);
  }
  EXPECT_NEAR(r.best.platform_damping_ratio, c0.plant.actuator.damping_ratio, 0.03);
  EXPECT_EQ(r.best.kp, 1.0);
  for (const auto& step : r.steps)  // no accepted step has a faulted case
    for (const auto& s : step.cases) EXPECT_TRUE(s.ok) << s.failure;
  // The runs made: each accepted step's evaluation of both cases, at least, plus a Jacobian run per
  // parameter (3, kp held) and case for every iteration that led to a step.
  const int n_steps = static_cast<int>(r.steps.size());
  EXPECT_GE(r.runs, 2 * n_steps + 2 * 3 * (n_steps - 1));

  // Why it stopped: the targets, at the last iteration; without repeats each iteration led to one
  // accepted step (a refused iteration would have ended the search on no descent).
  EXPECT_EQ(r.stop, JointStop::kTargetsMet);
  ASSERT_GE(r.iterations, 2);
  EXPECT_EQ(r.iterations, n_steps - 1);
  EXPECT_EQ(jointStopText(r), "every case met both targets at iteration " + std::to_string(r.iterations));
  {  // The same search cut one iteration short: the same path, then the limit, and it says so.
    CalibrateOptions cut = o;
    cut.max_iterations = r.iterations - 1;
    const JointCalibrationResult c = calibrateJoint(cases, cut);
    ASSERT_TRUE(c.error.empty()) << c.error;
    EXPECT_FALSE(c.converged);
    EXPECT_EQ(c.stop, JointStop::kIterationLimit);
    EXPECT_EQ(c.iterations, cut.max_iterations);
    ASSERT_EQ(c.steps.size(), r.steps.size() - 1);
    for (std::size_t i = 0; i < c.steps.size(); ++i) EXPECT_EQ(c.steps[i].cost, r.steps[i].cost) << i;
    EXPECT_NE(jointCalibrationYaml(c, c0, cases, ref)
                  .find("\n# The search stopped: the iteration limit: " + std::to_string(cut.max_iterations) +
                        " iterations made (dockhil calibrate --iterations).\n"),
              std::string::npos);
  }

  // The held-out case, with the calibrated file.
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_calibrate";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "joint.yaml").string();
  const std::string yaml = jointCalibrationYaml(r, c0, cases, ref);
  EXPECT_NE(yaml.find("\n# The search stopped: every case met both targets at iteration "), std::string::npos) << yaml;
  std::ofstream(path) << yaml;
  // The machine-readable line tools read (tools/campaign.py's calibration_runs).
  EXPECT_NE(yaml.find("\n# dockhil-calibrate: runs " + std::to_string(r.runs) + ", targets_met yes\n"), std::string::npos) << yaml;
  // The start's --set overrides are not in the file: the case from the start, then the calibrated keys.
  config::RigConfig h = load({"spacecraft.passive.mass_kg=600"}).first;
  const config::RigConfig cal = config::loadRigConfig(path, {"validation.metrics=fit"});
  EXPECT_NEAR(cal.compensation.platform.natural_frequency_hz, r.best.platform_frequency_hz, 1e-5);
  h.compensation = cal.compensation;
  h.transport_delay_auto = false;
  const RunResult v = runValidation(h, kin, false);
  ASSERT_TRUE(v.metrics.ok) << v.failure;
  EXPECT_LE(v.metrics.rebound_error, o.target_rebound_error);
  EXPECT_LE(v.metrics.frequency_error, o.target_frequency_error);
}

// A joint search that cannot go on says so: the realistic preset as identified (id.yaml's S(s),
// delay and lost motion, written here), jointly over the start, 150 kg and 5e4 N/m with half
// targets. Measured: three accepted steps, then every trial from the third refused (worst case
// 2.3 x its target). The stop must be "no descent": the last iteration made kJointMaxTrials
// trials and accepted none, so the accepted steps are one fewer than the iterations, and no
// step written is worse than the start.
TEST(Calibrate, AJointSearchWithoutDescentSaysSoAndKeepsTheBestStep) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/presets/realistic.yaml";
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_calibrate";
  std::filesystem::create_directories(dir);
  const std::string id = (dir / "id_no_descent.yaml").string();
  std::ofstream(id) << "include: " << ref << "\ncompensation:\n"
                    << "  platform: {natural_frequency_hz: 13.703554, damping_ratio: 0.694491, delay_s: 0.0026854}\n"
                    << "  measured_force_noise_N: 0.0331463\n"
                    << "  lost_motion:\n"
                    << "    half_width_m: [1.2071e-05, 1.0992e-05, 1.1672e-05, 1.1138e-05, 1.1899e-05, 1.1349e-05]\n";
  auto load = [&](std::vector<std::string> extra) { return loadWithPlatform(id, extra); };
  const auto [c0, geo] = load({});
  const auto c1 = load({"spacecraft.passive.mass_kg=150"}).first;
  const auto c2 = load({"contact.stiffness_N_per_m=5e4"}).first;
  const model::StewartKinematics kin(geo);
  CalibrateOptions o;
  o.target_rebound_error = 0.0005;
  o.target_frequency_error = 0.001;
  const std::vector<CalibrationCase> cases{{"start", &c0, &kin}, {"150 kg", &c1, &kin}, {"5e4", &c2, &kin}};
  const JointCalibrationResult r = calibrateJoint(cases, o);
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_FALSE(r.converged);
  ASSERT_EQ(r.stop, JointStop::kNoDescent) << jointStopText(r);
  EXPECT_LT(r.iterations, o.max_iterations);
  EXPECT_EQ(static_cast<int>(r.steps.size()) - 1, r.iterations - 1);  // the last iteration accepted nothing
  EXPECT_GE(r.refused_trials, kJointMaxTrials);
  EXPECT_EQ(jointStopText(r), "no descent: all 6 trial steps from the present step at iteration " +
                                  std::to_string(r.iterations) +
                                  " were refused (none lowered the cost by enough, or a case faulted), the "
                                  "damping raised each time");
  for (const JointStep& s : r.steps) EXPECT_LE(r.best.worst, s.worst);
  EXPECT_LT(r.best.cost, r.steps.front().cost);
}

// The realistic flow on a noisy F/T sensor (issue 9, "metrics that survive noise"): the realistic
// preset with 0.5 N of force noise, identified (the noise measured at rest turns the predictor's
// estimator on), calibrated with it in place, run at 0.5 N. Against two references: the same
// file run without sensor noise, whose R and wnc the noisy run's 95 % intervals must hold (R > 0,
// no fault); and the same identification without the estimator (--estimator off), whose
// calibration cannot start and whose run stops on the leg acceleration limit: the raw
// predictor's jerk, the force noise's backward difference through D(s), is what trips it.
TEST(Calibrate, ANoisySensorIsIdentifiedCalibratedAndRunWithThePredictorsEstimator) {
  const std::string preset = std::string(DOCKHIL_SOURCE_DIR) + "/config/presets/realistic.yaml";
  const std::vector<std::string> noisy{"sensor.noise_force_N=0.5"};
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_calibrate";
  std::filesystem::create_directories(dir);
  const auto load = loadWithPlatform;
  const auto [rig, geo] = load(preset, noisy);
  const model::StewartKinematics kin(geo);
  for (const bool estimator : {true, false}) {
    ident::IdentifyOptions io;
    io.excitation.periods = 2;
    io.estimator = estimator ? ident::EstimatorChoice::kAuto : ident::EstimatorChoice::kOff;
    const ident::IdentifyResult id = ident::runIdentification(rig, kin, io);
    ASSERT_TRUE(id.ok) << id.error;
    EXPECT_EQ(id.estimator, estimator);
    const std::string id_path = (dir / (estimator ? "noisy_id.yaml" : "noisy_id_raw.yaml")).string();
    std::ofstream(id_path) << ident::compensationYaml(id, preset);
    const config::RigConfig c_id = load(id_path, noisy).first;
    EXPECT_EQ(c_id.compensation.estimator_bandwidth_hz, estimator ? ident::kEstimatorBandwidthHz : 0.0);
    // The noise figure identify measured, machine-readable: calibrate's default repeats follow it.
    EXPECT_NEAR(c_id.measured_force_noise_N, id.force_noise_N, 1e-5 * id.force_noise_N);
    EXPECT_EQ(defaultCalibrationRepeats(c_id), kNoisyCalibrationRepeats);
    const CalibrationResult cal = calibrate(c_id, kin, CalibrateOptions{});
    if (!estimator) {
      EXPECT_FALSE(cal.error.empty());  // the first runs stop: nothing to calibrate from
      const RunResult v = runValidation(c_id, kin, false);
      EXPECT_TRUE(v.rig_fault);
      EXPECT_NE(v.failure.find("leg_acceleration"), std::string::npos) << v.failure;
      continue;
    }
    ASSERT_TRUE(cal.error.empty()) << cal.error;
    const std::string cal_path = (dir / "noisy_cal.yaml").string();
    std::ofstream(cal_path) << calibrationYaml(cal, c_id, id_path);
    const config::RigConfig c = load(cal_path, noisy).first;
    const RunResult v = runValidation(c, kin, false);
    ASSERT_TRUE(v.failure.empty()) << v.failure;
    ASSERT_TRUE(v.metrics.ok);
    config::RigConfig quiet = c;
    quiet.plant.sensor.noise_force_N = 0.0;
    quiet.plant.sensor.noise_torque_Nm = 0.0;
    const RunResult q = runValidation(quiet, kin, false);
    ASSERT_TRUE(q.failure.empty()) << q.failure;
    EXPECT_GT(v.metrics.rebound, 0.0);
    EXPECT_LE(std::abs(v.metrics.rebound - q.metrics.rebound), v.metrics.rebound_ci95)
        << v.metrics.rebound << " +- " << v.metrics.rebound_ci95 << " vs " << q.metrics.rebound;
    EXPECT_LE(std::abs(v.metrics.wnc_radps - q.metrics.wnc_radps), v.metrics.wnc_ci95_radps)
        << v.metrics.wnc_radps << " +- " << v.metrics.wnc_ci95_radps << " vs " << q.metrics.wnc_radps;
    // Calibrated with the estimator in place: the noise-free run meets the targets.
    EXPECT_LE(q.metrics.rebound_error, 1e-3);
    EXPECT_LE(q.metrics.frequency_error, 2e-3);
  }
}

// --tune-transition (issue 9, the stiff contacts): on the realistic preset with the compensation
// `identify` writes there (set by hand here: 13.70 Hz, 0.6945, 2.685 ms, d 11.5 um on every leg)
// but a 20 ms lost-motion transition, the joint calibration over the start and 5e5 N/m tunes the
// transition with the other terms. Checked: the stiff case's rebound error falls (a slow
// transition leaves its legs lagging after the reversal, R > 1); no evaluated stage breaks the
// loader's bounds (every accepted transition loads: the file written is loaded and run again, a
// second path that must give the best step's R and wnc on both cases to the file's rounding).
TEST(Calibrate, AJointFitTunesTheLostMotionTransitionWithinTheLoadersBounds) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/presets/realistic.yaml";
  const std::vector<std::string> start{
      "scenario.duration_s=0.9", "compensation.platform.natural_frequency_hz=13.70",
      "compensation.platform.damping_ratio=0.6945", "compensation.platform.delay_s=0.002685",
      "compensation.lost_motion.half_width_m=1.15e-5", "compensation.lost_motion.transition_s=0.02"};
  auto load = [&](const std::string& file, std::vector<std::string> extra) {
    std::vector<std::string> ov = file == ref ? start : std::vector<std::string>{"scenario.duration_s=0.9"};
    ov.insert(ov.end(), extra.begin(), extra.end());
    return loadWithPlatform(file, ov);
  };
  const auto [c0, geo] = load(ref, {});
  const auto c1 = load(ref, {"contact.stiffness_N_per_m=5e5"}).first;
  const model::StewartKinematics kin(geo);
  CalibrateOptions o;
  o.adjust_kp = false;
  o.tune_transition = true;
  o.max_iterations = 2;
  const std::vector<CalibrationCase> cases{{"start", &c0, &kin}, {"5e5", &c1, &kin}};
  const JointCalibrationResult r = calibrateJoint(cases, o);
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_TRUE(r.tuned_transition);
  ASSERT_GE(r.steps.size(), 2u);  // at least one accepted step
  EXPECT_EQ(r.steps.front().lost_motion_transition, 0.02);
  EXPECT_LT(r.best.cost, r.steps.front().cost);
  EXPECT_LT(r.best.cases[1].rebound_error, r.steps.front().cases[1].rebound_error);
  EXPECT_GT(r.steps.front().cases[1].rebound, 1.0);
  EXPECT_LT(r.best.lost_motion_transition, 0.02);
  EXPECT_GE(r.best.lost_motion_transition, 2.0 * c0.period_s);

  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_calibrate";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "joint_transition.yaml").string();
  // The written file includes the start (here with the start's overrides in a file of its own).
  const std::string base = (dir / "joint_transition_start.yaml").string();
  {
    std::ofstream b(base);
    b << "include: " << ref << "\ncompensation:\n  platform: {natural_frequency_hz: 13.70, damping_ratio: 0.6945, "
      << "delay_s: 0.002685}\n  lost_motion: {half_width_m: 1.15e-5, transition_s: 0.02}\n";
  }
  std::ofstream(path) << jointCalibrationYaml(r, c0, cases, base);
  const auto cal = load(path, {});
  EXPECT_NEAR(cal.first.lost_motion.transition_s, r.best.lost_motion_transition, 1e-9);
  for (std::size_t i = 0; i < 2; ++i) {
    config::RigConfig c = i == 0 ? cal.first : load(path, {"contact.stiffness_N_per_m=5e5"}).first;
    const RunResult v = runValidation(c, kin, false);
    ASSERT_TRUE(v.metrics.ok) << v.failure;
    // The file holds 6-7 significant digits of each term (1e-6 Hz, 1e-7 s): the rerun agrees to
    // what that rounding moves (a few 1e-6 in wnc / wn), far below the targets (1e-3, 2e-3).
    EXPECT_NEAR(v.metrics.rebound, r.best.cases[i].rebound, 2e-5) << i;
    EXPECT_NEAR(v.metrics.wnc_radps / v.metrics.wn_radps, r.best.cases[i].wnc_over_wn, 2e-5) << i;
  }
}

// The tuned transition is written so that it reads back as the same double: two loop periods at
// 1.5 kHz (2/1500 s, the loader's lower bound there) printed with 7 significant digits would read
// back as 0.001333333, below the bound, and the file would be refused.
TEST(Calibrate, AWrittenTransitionReadsBackExactly) {
  const config::RigConfig c0 = config::loadRigConfig(std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml");
  JointCalibrationResult r;
  r.tuned_transition = true;
  r.best.lost_motion_transition = 2.0 / 1500.0;
  const std::string yaml = jointCalibrationYaml(r, c0, {}, "base.yaml");
  const std::string key = "    transition_s: ";
  const auto at = yaml.find(key);
  ASSERT_NE(at, std::string::npos) << yaml;
  EXPECT_EQ(std::stod(yaml.substr(at + key.size())), 2.0 / 1500.0) << yaml.substr(at);
}

// calibrate --repeats (issue 9, calibrating under noise): each iteration runs the experiment N
// times, run k of the search on sensor.seed + k. Checked on real runs of the reference rig (from a
// delay 0.5 ms short, so that the search takes a second iteration) against what the runs
// themselves returned, captured by the test: the seeds are consecutive and distinct, the runs
// differ (new noise each), and the step's mean R, wnc/wn, their standard errors (s_p / sqrt(N),
// the spread pooled over the iterations; by hand here) and the errors of the means |mean - 1|
// are the runs' own.
TEST(Calibrate, RepeatsRunOnConsecutiveSeedsAndReportTheMeanAndItsStandardError) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  config::RigConfig cfg = config::loadRigConfig(ref, {"compensation.platform.delay_s=0.0025"});  // its 0.02 N noise
  const model::StewartGeometry geo = config::loadPlatform(cfg);
  config::resolveMounting(cfg, geo);
  const model::StewartKinematics kin(geo);
  CalibrateOptions o;
  o.repeats = 3;
  o.max_iterations = 2;
  std::vector<std::uint64_t> seeds;
  std::vector<double> rs, ws;
  o.run = [&](const config::RigConfig& c, const model::StewartKinematics& k) {
    const RunResult r = runValidation(c, k, false);
    seeds.push_back(c.plant.sensor.seed);
    rs.push_back(r.metrics.rebound);
    ws.push_back(r.metrics.wnc_radps / r.metrics.wn_radps);
    return r;
  };
  const CalibrationResult res = calibrate(cfg, kin, o);
  ASSERT_TRUE(res.error.empty()) << res.error;
  ASSERT_EQ(res.steps.size(), 2u);  // the first iteration is 2 % off: a second one follows
  ASSERT_EQ(seeds.size(), 6u);
  for (std::size_t k = 0; k < seeds.size(); ++k) EXPECT_EQ(seeds[k], cfg.plant.sensor.seed + k) << k;
  for (std::size_t k = 1; k < 3; ++k) EXPECT_NE(rs[k], rs[0]) << "the repeats ran on the same noise";
  for (std::size_t i = 0; i < 2; ++i) {
    const CalibrationStep& s = res.steps[i];
    ASSERT_TRUE(s.ok) << s.failure;
    EXPECT_EQ(s.repeats, 3);
    // The mean of this iteration's runs; the standard error from the spread pooled over the
    // iterations so far (2 degrees of freedom each): s_p^2 = sum of squares / (2 (i + 1)).
    const auto by_hand = [i](const std::vector<double>& v, double& mean, double& se) {
      double ss = 0.0;
      for (std::size_t j = 0; j <= i; ++j) {
        const double a = v[3 * j], b = v[3 * j + 1], c = v[3 * j + 2], m = (a + b + c) / 3.0;
        ss += (a - m) * (a - m) + (b - m) * (b - m) + (c - m) * (c - m);
        mean = m;
      }
      se = std::sqrt(ss / (2.0 * static_cast<double>(i + 1)) / 3.0);
    };
    double mr, ser, mw, sew;
    by_hand(rs, mr, ser);
    by_hand(ws, mw, sew);
    EXPECT_NEAR(s.rebound, mr, 1e-12);
    EXPECT_NEAR(s.rebound_se, ser, 1e-12);
    EXPECT_GT(s.rebound_se, 0.0);
    EXPECT_NEAR(s.wnc_over_wn, mw, 1e-12);
    EXPECT_NEAR(s.wnc_over_wn_se, sew, 1e-12);
    EXPECT_NEAR(s.rebound_error, std::abs(mr - 1.0), 1e-12);
    EXPECT_NEAR(s.frequency_error, std::abs(mw - 1.0), 1e-12);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(s.run_seed[k], seeds[3 * i + k]);
  }
  // The machine-readable line counts the runs, not the iterations.
  EXPECT_NE(calibrationYaml(res, cfg, ref).find("# dockhil-calibrate: runs 6, "), std::string::npos);
}

// The stopping rules' prescribed runs: R cycles through four values whose mean is 1.002 (0.2 %
// off, twice the 0.1 % target), wide (standard error of a 4-run mean by hand sqrt(68e-6 / 12))
// or narrow (sqrt(1e-6 / 12)); wnc = wn; `k` counts the runs made.
/// Runs whose R cycles through `rs` (wnc = wn); `k` counts the runs made.
std::function<RunResult(const config::RigConfig&, const model::StewartKinematics&)> cycledRebounds(std::vector<double> rs,
                                                                                                    std::size_t& k) {
  return [rs = std::move(rs), &k](const config::RigConfig&, const model::StewartKinematics&) {
    RunResult r;
    r.metrics.ok = true;
    r.metrics.rebound = rs[k++ % rs.size()];
    r.metrics.rebound_error = std::abs(r.metrics.rebound - 1.0);
    r.metrics.wn_radps = r.metrics.wnc_radps = 25.0;
    return r;
  };
}

std::function<RunResult(const config::RigConfig&, const model::StewartKinematics&)> prescribedRebounds(bool wide,
                                                                                                        std::size_t& k) {
  return cycledRebounds(wide ? std::vector<double>{0.999, 1.005, 0.997, 1.007} : std::vector<double>{1.0015, 1.0025, 1.0015, 1.0025},
                        k);
}

// The stopping rule on runs whose R the test prescribes (o.run returns them; wnc = wn): a mean
// 0.2 % off the target's 0.1 % with a standard error (by hand 0.00238) larger than that is noise
// the search must not chase — it holds the delay, and stops, targets not met, noise-limited, once
// the pooled spread has kMinNoiseStopDof (8) degrees of freedom: 3 a 4-run iteration, so at the
// third iteration (9), the three at the same delay; the same mean with a small spread (standard
// error 0.00029) is a bias it corrects: a second iteration, at a longer delay (R falls as the
// predicted delay grows).
TEST(Calibrate, RepeatsStopWhenWhatRemainsIsBelowTheStandardError) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  const config::RigConfig cfg = config::loadRigConfig(ref);
  const model::StewartGeometry geo = config::loadPlatform(cfg);
  const model::StewartKinematics kin(geo);
  for (const bool wide : {true, false}) {
    std::size_t k = 0;
    CalibrateOptions o;
    o.repeats = 4;
    o.max_iterations = wide ? 4 : 2;
    o.run = prescribedRebounds(wide, k);
    const CalibrationResult res = calibrate(cfg, kin, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    EXPECT_FALSE(res.converged);
    const CalibrationStep& s = res.steps.front();
    EXPECT_NEAR(s.rebound, 1.002, 1e-12);
    EXPECT_NEAR(s.rebound_se, wide ? std::sqrt(68e-6 / 12.0) : std::sqrt(1e-6 / 12.0), 1e-12);
    EXPECT_EQ(res.noise_limited, wide) << s.rebound_se;
    static_assert(kMinNoiseStopDof == 8);
    EXPECT_EQ(res.steps.size(), wide ? 3u : 2u);
    EXPECT_EQ(k, wide ? 12u : 8u);
    if (wide) {
      for (const CalibrationStep& x : res.steps) EXPECT_EQ(x.transport_delay_s, s.transport_delay_s);  // held
    } else {
      EXPECT_GT(res.steps[1].transport_delay_s, s.transport_delay_s);  // R > 1: a longer delay
    }
  }
}

// calibrate's default repeats follow the F/T noise identify recorded
// (compensation.measured_force_noise_N): above identify's own estimator threshold 4, at or below
// it (and with no figure recorded) 1, the search of before. The key as identify writes it is
// checked where identify runs (the noisy flow above).
TEST(Calibrate, TheDefaultRepeatsFollowTheRecordedNoise) {
  EXPECT_EQ(kCalibrationNoiseThresholdN, ident::kEstimatorNoiseThresholdN);
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  EXPECT_EQ(defaultCalibrationRepeats(config::loadRigConfig(ref)), 1);
  EXPECT_EQ(config::loadRigConfig(ref).measured_force_noise_N, -1.0);
  // An optional key: a file over the reference that records it (as identify's file does).
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_calibrate";
  std::filesystem::create_directories(dir);
  const std::string noisy = (dir / "measured_noise.yaml").string();
  std::ofstream(noisy) << "include: " << ref << "\ncompensation:\n  measured_force_noise_N: 0.5\n";
  const auto with = [&](const std::string& v) {
    return defaultCalibrationRepeats(config::loadRigConfig(noisy, {"compensation.measured_force_noise_N=" + v}));
  };
  EXPECT_EQ(with("0.5"), kNoisyCalibrationRepeats);
  EXPECT_EQ(with("0.0501"), kNoisyCalibrationRepeats);
  EXPECT_EQ(with("0.05"), 1);
  EXPECT_EQ(with("0.0331"), 1);  // the realistic preset's 0.03 N as identify measures it
  EXPECT_EQ(with("0"), 1);
  EXPECT_THROW((void)config::loadRigConfig(noisy, {"compensation.measured_force_noise_N=-0.1"}), config::ConfigError);
}

// Calibrating on a 0.5 N sensor (the realistic preset, identified with its noise: the
// estimator on): one run per iteration tunes on one noise realisation (one run's R scatters by
// 0.37 % sd against the 0.1 % target), four runs per iteration on their mean. The reference is
// each calibrated file's run without sensor noise, which neither search saw. Over three starting
// seeds (the first three of the measurement in docs/identification.md, not chosen) the noise-free
// worst of e_r / target and e_f / target is smaller on average with repeats; and the repeats'
// reported uncertainty is honest: the noise-free R lies within the final mean's error plus three
// standard errors of 1, and wnc / wn likewise.
TEST(Calibrate, RepeatsOnANoisySensorCalibrateCloserToTheNoiseFreeRig) {
  const std::string preset = std::string(DOCKHIL_SOURCE_DIR) + "/config/presets/realistic.yaml";
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_calibrate";
  std::filesystem::create_directories(dir);
  const auto load = loadWithPlatform;
  const auto [rig, geo] = load(preset, {"sensor.noise_force_N=0.5"});
  const model::StewartKinematics kin(geo);
  const ident::IdentifyResult id = ident::runIdentification(rig, kin, ident::IdentifyOptions{});
  ASSERT_TRUE(id.ok) << id.error;
  const std::string id_path = (dir / "noisy_id_repeats.yaml").string();
  std::ofstream(id_path) << ident::compensationYaml(id, preset);
  double score[2] = {0.0, 0.0};  // repeats 1, repeats 4
  for (const int seed : {100, 110, 120}) {
    const config::RigConfig c_id = load(id_path, {"sensor.noise_force_N=0.5", "sensor.seed=" + std::to_string(seed)}).first;
    ASSERT_EQ(defaultCalibrationRepeats(c_id), 4);
    for (const int repeats : {1, 4}) {
      CalibrateOptions o;
      o.repeats = repeats;
      const CalibrationResult cal = calibrate(c_id, kin, o);
      ASSERT_TRUE(cal.error.empty()) << cal.error;
      config::RigConfig quiet = c_id;
      quiet.compensation.transport_delay_s = cal.transport_delay_s;
      quiet.transport_delay_auto = false;
      quiet.compensation.kp = cal.kp;
      quiet.plant.sensor.noise_force_N = 0.0;
      quiet.plant.sensor.noise_torque_Nm = 0.0;
      const RunResult q = runValidation(quiet, kin, false);
      ASSERT_TRUE(q.metrics.ok && q.failure.empty()) << q.failure;
      score[repeats == 4] += std::max(q.metrics.rebound_error / o.target_rebound_error,
                                      q.metrics.frequency_error / o.target_frequency_error) / 3.0;
      if (repeats == 4) {
        const CalibrationStep& b = cal.best;
        EXPECT_LE(q.metrics.rebound_error, b.rebound_error + 3.0 * b.rebound_se) << seed;
        EXPECT_LE(q.metrics.frequency_error, b.frequency_error + 3.0 * b.wnc_over_wn_se) << seed;
      }
    }
  }
  EXPECT_LT(score[1], score[0]) << "repeats 4: " << score[1] << " x the targets on average, repeats 1: " << score[0];
}


/// The joint search's runs as the test sees them (through CalibrateOptions::run).
struct SeenRun {
  std::size_t rig = 0;  ///< which case (CalibrateOptions::run_case's index)
  std::uint64_t seed = 0;
  double delay = 0.0, fp = 0.0, zeta = 0.0, rebound = 0.0, wnc_over_wn = 0.0;
};

/// Two cases of the reference rig for a short joint search: the start 0.5 ms long (not met)
/// and a 5e4 N/m spring, 0.9 s each (the contacts and rebound windows), as vcan_calibrate_joint.sh.
struct TwoCases {
  config::RigConfig c0, c1;
  model::StewartGeometry geo;
  TwoCases() {
    const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
    const std::vector<std::string> start{"compensation.transport_delay_s=0.0035", "scenario.duration_s=0.9"};
    std::tie(c0, geo) = loadWithPlatform(ref, start);
    std::vector<std::string> ov = start;
    ov.push_back("contact.stiffness_N_per_m=5e4");
    c1 = loadWithPlatform(ref, ov).first;
  }
};

/// One independent run of case `cfg` with a step's parameters on `seed`, as a user would set
/// them with --set.
RunResult runAt(config::RigConfig c, const model::StewartKinematics& kin, const JointStep& j, std::uint64_t seed) {
  c.compensation.transport_delay_s = j.transport_delay_s;
  c.transport_delay_auto = false;
  c.compensation.kp = j.kp;
  c.compensation.platform.natural_frequency_hz = j.platform_frequency_hz;
  c.compensation.platform.damping_ratio = j.platform_damping_ratio;
  c.plant.sensor.seed = seed;
  return runValidation(c, kin, false);
}

// calibrate --case --repeats (issue 9, calibrating under noise): every case's evaluation is the
// mean of N runs, the search's k-th run (over cases and evaluations, the Jacobian's too) on the
// case's sensor.seed + k. Checked against a second method: the first evaluation's means and
// pooled standard errors recomputed by hand from N separate validation runs of each case at the
// step's parameters on the seeds the rule gives (42 + 3 i + k); every run the search made had
// the next seed; every accepted step's mean is that of the runs it made; the runs counted.
TEST(Calibrate, JointRepeatsAreTheMeansOfSeparateRunsOnTheSearchsConsecutiveSeeds) {
  const TwoCases t;
  const model::StewartKinematics kin(t.geo);
  CalibrateOptions o;
  o.adjust_kp = false;
  o.max_iterations = 1;
  o.repeats = 3;
  std::vector<SeenRun> seen;
  o.run_case = [&](const config::RigConfig& c, const model::StewartKinematics& k, std::size_t i) {
    const RunResult r = runValidation(c, k, false);
    seen.push_back({i, c.plant.sensor.seed, c.compensation.transport_delay_s,
                    c.compensation.platform.natural_frequency_hz, c.compensation.platform.damping_ratio, r.metrics.rebound,
                    r.metrics.wnc_radps / r.metrics.wn_radps});
    return r;
  };
  const std::vector<CalibrationCase> cases{{"start", &t.c0, &kin}, {"5e4", &t.c1, &kin}};
  const JointCalibrationResult res = calibrateJoint(cases, o);
  ASSERT_TRUE(res.error.empty()) << res.error;
  ASSERT_EQ(static_cast<std::size_t>(res.runs), seen.size());
  ASSERT_GE(seen.size(), 2u * 3u * (1u + 3u + 1u));  // the start, 3 Jacobian columns, one trial at least
  const std::uint64_t seed0 = t.c0.plant.sensor.seed;
  ASSERT_EQ(t.c1.plant.sensor.seed, seed0);
  for (std::size_t k = 0; k < seen.size(); ++k) EXPECT_EQ(seen[k].seed, seed0 + k) << k;
  for (std::size_t k = 0; k < seen.size(); ++k) EXPECT_EQ(seen[k].rig, (k / 3) % 2) << k;  // case 0's 3, case 1's 3, ...
  EXPECT_NE(seen[0].rebound, seen[1].rebound) << "the repeats ran on the same noise";

  // The first evaluation by hand: separate runs, means, the standard error of one evaluation's
  // spread (2 degrees of freedom): s^2 = sum of squares / 2, se = s / sqrt(3).
  const JointStep& first = res.steps.front();
  ASSERT_EQ(first.cases.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const config::RigConfig& c = i == 0 ? t.c0 : t.c1;
    double r[3], w[3];
    for (std::size_t k = 0; k < 3; ++k) {
      const RunResult v = runAt(c, kin, first, seed0 + 3 * i + k);
      ASSERT_TRUE(v.metrics.ok) << v.failure;
      r[k] = v.metrics.rebound;
      w[k] = v.metrics.wnc_radps / v.metrics.wn_radps;
    }
    const double mr = (r[0] + r[1] + r[2]) / 3.0, mw = (w[0] + w[1] + w[2]) / 3.0;
    const double ssr = (r[0] - mr) * (r[0] - mr) + (r[1] - mr) * (r[1] - mr) + (r[2] - mr) * (r[2] - mr);
    const double ssw = (w[0] - mw) * (w[0] - mw) + (w[1] - mw) * (w[1] - mw) + (w[2] - mw) * (w[2] - mw);
    const CalibrationStep& s = first.cases[i];
    ASSERT_TRUE(s.ok) << s.failure;
    EXPECT_EQ(s.repeats, 3);
    EXPECT_NEAR(s.rebound, mr, 1e-12) << i;
    EXPECT_NEAR(s.wnc_over_wn, mw, 1e-12) << i;
    EXPECT_NEAR(s.rebound_se, std::sqrt(ssr / 2.0 / 3.0), 1e-12) << i;
    EXPECT_NEAR(s.wnc_over_wn_se, std::sqrt(ssw / 2.0 / 3.0), 1e-12) << i;
    EXPECT_NEAR(s.rebound_error, std::abs(mr - 1.0), 1e-12) << i;
    EXPECT_GT(s.rebound_se, 0.0);
  }
  // Every accepted step: its means are those of the runs it made (the three runs of its case at
  // its parameters, on the seeds the step records).
  for (const JointStep& j : res.steps)
    for (std::size_t i = 0; i < 2; ++i) {
      const std::size_t rig = i;
      double sum = 0.0;
      std::vector<std::uint64_t> seeds;
      for (const SeenRun& x : seen)
        if (x.rig == rig && x.delay == j.transport_delay_s && x.fp == j.platform_frequency_hz &&
            x.zeta == j.platform_damping_ratio) {
          sum += x.rebound;
          seeds.push_back(x.seed);
        }
      ASSERT_EQ(seeds.size(), 3u) << "step " << j.iteration << " case " << i;
      EXPECT_EQ(seeds, j.cases[i].run_seed);
      EXPECT_NEAR(j.cases[i].rebound, sum / 3.0, 1e-12);
    }
  const std::string yaml = jointCalibrationYaml(res, t.c0, cases, "base.yaml");
  EXPECT_NE(yaml.find("# dockhil-calibrate: runs " + std::to_string(seen.size()) + ", "), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("the mean of 3 runs"), std::string::npos) << yaml;
}

// Without repeats the joint search is the one of before: every run on its case's own
// sensor.seed, and each evaluation's figures exactly those of a separate validation run of the
// case at the step's parameters (the noise-free path compared bit for bit).
TEST(Calibrate, JointWithOneRepeatRunsEveryCaseOnItsOwnSeed) {
  const TwoCases t;
  const model::StewartKinematics kin(t.geo);
  CalibrateOptions o;
  o.adjust_kp = false;
  o.max_iterations = 1;
  std::vector<std::uint64_t> seeds;
  o.run = [&](const config::RigConfig& c, const model::StewartKinematics& k) {
    seeds.push_back(c.plant.sensor.seed);
    return runValidation(c, k, false);
  };
  const std::vector<CalibrationCase> cases{{"start", &t.c0, &kin}, {"5e4", &t.c1, &kin}};
  const JointCalibrationResult res = calibrateJoint(cases, o);
  ASSERT_TRUE(res.error.empty()) << res.error;
  EXPECT_FALSE(res.noise_limited);
  EXPECT_EQ(static_cast<std::size_t>(res.runs), seeds.size());
  for (const std::uint64_t s : seeds) EXPECT_EQ(s, t.c0.plant.sensor.seed);
  for (const JointStep& j : res.steps)
    for (std::size_t i = 0; i < 2; ++i) {
      const RunResult v = runAt(i == 0 ? t.c0 : t.c1, kin, j, t.c0.plant.sensor.seed);
      const CalibrationStep& s = j.cases[i];
      EXPECT_EQ(s.repeats, 1);
      EXPECT_EQ(s.rebound, v.metrics.rebound) << j.iteration << " " << i;
      EXPECT_EQ(s.wnc_over_wn, v.metrics.wnc_radps / v.metrics.wn_radps) << j.iteration << " " << i;
      EXPECT_EQ(s.rebound_se, 0.0);
    }
}

// The joint stopping rule on runs whose R the test prescribes (o.run returns them; wnc = wn), as
// for the single-case search: both cases' means 0.2 % off the 0.1 % target, with a standard
// error (by hand 0.00238) larger than that: noise; but the first evaluation's pool (3 degrees of
// freedom) is below kMinNoiseStopDof, so the first iteration's Jacobian (3 columns) and trial run
// (the pool then 15 per case) and the search stops at the second iteration's start,
// noise-limited, targets not met; the same means with a small spread (0.00029): a bias, the
// search goes on (a second iteration's Jacobian runs follow).
TEST(Calibrate, JointRepeatsStopWhenEveryCaseIsWithinItsStandardError) {
  const TwoCases t;
  const model::StewartKinematics kin(t.geo);
  for (const bool wide : {true, false}) {
    std::size_t k = 0;
    CalibrateOptions o;
    o.repeats = 4;
    o.max_iterations = 2;
    o.adjust_kp = false;
    o.run = prescribedRebounds(wide, k);
    const std::vector<CalibrationCase> cases{{"start", &t.c0, &kin}, {"5e4", &t.c1, &kin}};
    const JointCalibrationResult res = calibrateJoint(cases, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    EXPECT_FALSE(res.converged);
    for (const CalibrationStep& s : res.steps.front().cases) {
      EXPECT_NEAR(s.rebound, 1.002, 1e-12);
      EXPECT_NEAR(s.rebound_se, wide ? std::sqrt(68e-6 / 12.0) : std::sqrt(1e-6 / 12.0), 1e-12);
    }
    EXPECT_EQ(res.noise_limited, wide);
    if (wide) {
      // One iteration of two cases, four runs each: the start, the Jacobian's three columns, one
      // trial (the same parameters: every mean is 1.002, the Jacobian 0, and it is accepted).
      EXPECT_EQ(k, 8u * (1u + 3u + 1u));
      EXPECT_NE(jointCalibrationYaml(res, t.c0, cases, "base.yaml").find("below its standard error"), std::string::npos);
    } else {
      EXPECT_GT(k, 8u * (1u + 3u + 1u));  // a second iteration's Jacobian
    }
  }
}


// ---- The noise mechanisms of calibrate --repeats, on scripted runs (issue 9) ----
// The runs below are scripted: R - 1 and wnc/wn - 1 a known function of the run's parameters plus
// seeded Gaussian noise of known sigma, so the statistics the search computes are known in closed
// form. One case (the reference rig's configuration, which records 0.02 N of F/T noise).

/// The scripted truth: R - 1 = -40 /s (delay - delay0) (the reference rig's slope) and wnc/wn - 1 =
/// 0.01 + 0.04 /Hz (fp - fp0) + 0.2 (zeta - zeta0); on top Gaussian noise of sd `sigma_r` on R
/// (none on wnc). The run's index k is its seed offset (sensor.seed - seed0). Evaluations of 4
/// runs: e = k / 4 (0 the start, 1-3 the Jacobian's columns, 4 the first trial). `at_trial`
/// (optional) replaces the truth at evaluation 4: wnc/wn the start's, R - 1 at_trial(the start's).
struct Scripted {
  double sigma_r = 0.0;
  std::uint64_t seed0 = 0;
  double d0 = 0.0, fp0 = 0.0, z0 = 0.0;
  std::function<double(double)> at_trial;  ///< R - 1 at the first trial, from the start's R - 1
  std::mt19937_64 rng;
  struct Run {
    std::uint64_t k;
    double delay, fp, zeta, rebound, wnc_over_wn;
  };
  std::vector<Run> runs;
  Scripted(const config::RigConfig& c, double sigma, std::uint64_t seed)
      : sigma_r(sigma), seed0(c.plant.sensor.seed), d0(c.compensation.transport_delay_s),
        fp0(c.compensation.platform.natural_frequency_hz), z0(c.compensation.platform.damping_ratio), rng(seed) {}
  std::function<RunResult(const config::RigConfig&, const model::StewartKinematics&)> run() {
    return [this](const config::RigConfig& c, const model::StewartKinematics&) {
      const std::uint64_t k = c.plant.sensor.seed - seed0;
      const double d = c.compensation.transport_delay_s, fp = c.compensation.platform.natural_frequency_hz,
                   z = c.compensation.platform.damping_ratio;
      double er = -40.0 * (d - d0);
      double ew = 0.01 + 0.04 * (fp - fp0) + 0.2 * (z - z0);
      if (at_trial && k / 4 == 4) {  // the first trial: wnc the start's, R - 1 from the start's (0)
        er = at_trial(0.0);
        ew = 0.01;
      }
      std::normal_distribution<double> n(0.0, sigma_r);
      RunResult r;
      r.metrics.ok = true;
      r.metrics.rebound = 1.0 + er + n(rng);
      r.metrics.rebound_error = std::abs(r.metrics.rebound - 1.0);
      r.metrics.wn_radps = 25.0;
      r.metrics.wnc_radps = 25.0 * (1.0 + ew);
      runs.push_back({k, d, fp, z, r.metrics.rebound, r.metrics.wnc_radps / r.metrics.wn_radps});
      return r;
    };
  }
};

/// P(T > t) for Student's t on nu degrees of freedom, by Simpson's rule on its density (the
/// reference for a refusal rate decided on a pooled standard error).
double studentTail(double t, int nu) {
  const double v = nu, c = std::exp(std::lgamma((v + 1) / 2) - std::lgamma(v / 2)) / std::sqrt(v * M_PI);
  const auto f = [&](double x) { return c * std::pow(1.0 + x * x / v, -(v + 1) / 2); };
  const int n = 200000;  // [t, t + 400], even
  const double h = 400.0 / n;
  double sum = f(t) + f(t + 400.0);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * f(t + i * h);
  return sum * h / 3.0;
}

// The trial allowance (item 1 of the review): on residuals drawn with known standard errors, a
// trial truly no better than the present step (the same true residuals: at the optimum, 0, and
// off it) is refused at the one-sided level Phi(-2) = 2.275 % within a binomial bound over 20000
// draws (4 sd: +-0.42 %); a trial worse by a clear margin (every true residual 6 se further out) is
// refused in all of 2000 draws. Reference: Phi(-2) from erfc, the binomial sd sqrt(p (1-p) / n).
TEST(Calibrate, JointTrialAllowanceRefusesATrialNoBetterAtItsOneSidedLevel) {
  const std::vector<double> mu{0.0, 0.0, 3.0, -5.0}, se{1.0, 0.5, 2.0, 1.0};
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  const auto draw = [&](const std::vector<double>& m) {
    std::vector<double> r(m.size());
    for (std::size_t j = 0; j < m.size(); ++j) r[j] = m[j] + se[j] * n01(rng);
    return r;
  };
  const auto cost = [](const std::vector<double>& r) {
    double c = 0.0;
    for (double x : r) c += x * x;
    return c;
  };
  const int draws = 20000;
  int refused = 0;
  for (int i = 0; i < draws; ++i) {
    const std::vector<double> c = draw(mu), t = draw(mu);
    if (!(cost(t) - cost(c) < jointTrialAllowance(c, t, se))) ++refused;
  }
  const double p = 0.5 * std::erfc(kJointTrialRefuseZ / std::sqrt(2.0));
  EXPECT_NEAR(p, 0.02275, 1e-5);
  const double rate = static_cast<double>(refused) / draws;
  EXPECT_NEAR(rate, p, 4.0 * std::sqrt(p * (1.0 - p) / draws)) << refused << " of " << draws;
  std::vector<double> worse = mu;
  for (std::size_t j = 0; j < worse.size(); ++j) worse[j] += std::copysign(6.0 * se[j], mu[j] < 0.0 ? -1.0 : 1.0);
  for (int i = 0; i < 2000; ++i) {
    const std::vector<double> c = draw(mu), t = draw(worse);
    EXPECT_FALSE(cost(t) - cost(c) < jointTrialAllowance(c, t, se)) << i;
  }
  // The shrink: towards 0 by se, 0 within it, the sign kept.
  EXPECT_EQ(shrinkResidual(3.0, 1.0), 2.0);
  EXPECT_EQ(shrinkResidual(-3.0, 1.0), -2.0);
  EXPECT_EQ(shrinkResidual(0.5, 1.0), 0.0);
  EXPECT_EQ(shrinkResidual(-0.5, 1.0), 0.0);
  EXPECT_EQ(shrinkResidual(0.5, 0.0), 0.5);
}

// The same rule inside the search (items 1 and 5): one scripted case at the optimum of R (R - 1 = 0
// at the start, sd 0.4 % a run: se 2 target units for 4 runs) with wnc 5 targets off (no noise),
// so the first iteration always makes a trial; the first trial's truth is the start's (truly no
// better). The search compares the two with the standard error pooled over 5 evaluations of 4
// runs (15 degrees of freedom), and the statistic is then Student t on 15: over 4000 seeded
// searches the first trial is refused at P(T15 > 2) (by Simpson's rule, 3.19 %) within 4 binomial
// sd (the allowance of before, unshrunk 2 sd against shrunk costs, refused 1 of the 4000: the test
// fails on it), and the pooled variance's mean over the searches
// is sigma^2 within 4 of its sd (sigma^2 sqrt(2 / 15 / 4000)). A first trial truly worse by 0.02
// (10 se) is refused in every one of 200 searches.
TEST(Calibrate, JointSearchRefusesATrialNoBetterAtItsLevelOnPooledStandardErrors) {
  const TwoCases t;
  const model::StewartKinematics kin(t.geo);
  const double sigma = 0.004;
  for (const bool worse : {false, true}) {
    const int searches = worse ? 200 : 4000;
    int refused = 0;
    double var_sum = 0.0;
    for (int m = 0; m < searches; ++m) {
      Scripted sc(t.c0, sigma, 1000 + static_cast<std::uint64_t>(m));
      sc.at_trial = [worse](double start) { return worse ? start + 0.02 : start; };
      CalibrateOptions o;
      o.repeats = 4;
      o.max_iterations = 1;
      o.adjust_kp = false;
      o.run = sc.run();
      const JointCalibrationResult res = calibrateJoint({{"start", &t.c0, &kin}}, o);
      ASSERT_TRUE(res.error.empty()) << res.error;
      ASSERT_GE(sc.runs.size(), 20u);  // the start, three Jacobian columns, a trial
      if (res.refused_trials > 0) ++refused;
      // The pooled variance at the first trial by the textbook formula: the sums of squares about
      // each evaluation's mean over the 5 evaluations, / (5 x 3).
      double ss = 0.0;
      for (int e = 0; e < 5; ++e) {
        double mean = 0.0;
        for (int k = 0; k < 4; ++k) mean += sc.runs[static_cast<std::size_t>(4 * e + k)].rebound / 4.0;
        for (int k = 0; k < 4; ++k) ss += std::pow(sc.runs[static_cast<std::size_t>(4 * e + k)].rebound - mean, 2);
      }
      var_sum += ss / 15.0;
      if (!worse && res.steps.size() > 1 && res.refused_trials == 0) {  // the trial as accepted: its se the pool's
        EXPECT_NEAR(res.steps[1].cases[0].rebound_se, std::sqrt(ss / 15.0 / 4.0), 1e-12);
      }
    }
    if (worse) {
      EXPECT_EQ(refused, searches);
      continue;
    }
    const double p = studentTail(kJointTrialRefuseZ, 15);
    EXPECT_NEAR(p, 0.0319, 5e-4);
    EXPECT_NEAR(static_cast<double>(refused) / searches, p, 4.0 * std::sqrt(p * (1.0 - p) / searches)) << refused;
    EXPECT_NEAR(var_sum / searches, sigma * sigma, 4.0 * sigma * sigma * std::sqrt(2.0 / 15.0 / searches));
  }
}

// The widened finite-difference step and its cap (items 3 and 5): one scripted case; the first
// Jacobian's steps against the textbook: the start's 4 runs' se = s / 2 (s^2 their sum of squares
// / 3), h = max(1, 3 se / target_er), each parameter's step h x its noise-free step (0.05 ms,
// 0.05 Hz, 0.005) but at most a tenth of the parameter's value. At sd 0.4 % a run (se ~ 2 target
// units) h ~ 6, within the cap; at sd 50 % (h ~ 750: the delay's step would be 37 ms) every step is
// the cap, and every run's parameters are valid (> 0, the runs all made: no case out of range).
TEST(Calibrate, JointNoisyDifferenceStepsAreWidenedByTheStandardErrorAndCapped) {
  const TwoCases t;
  const model::StewartKinematics kin(t.geo);
  for (const double sigma : {0.004, 0.5}) {
    Scripted sc(t.c0, sigma, 5);
    CalibrateOptions o;
    o.repeats = 4;
    o.max_iterations = 1;
    o.adjust_kp = false;
    o.run = sc.run();
    const JointCalibrationResult res = calibrateJoint({{"start", &t.c0, &kin}}, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    ASSERT_GE(sc.runs.size(), 16u);
    double mean = 0.0, ss = 0.0;
    for (int k = 0; k < 4; ++k) mean += sc.runs[static_cast<std::size_t>(k)].rebound / 4.0;
    for (int k = 0; k < 4; ++k) ss += std::pow(sc.runs[static_cast<std::size_t>(k)].rebound - mean, 2);
    const double se = std::sqrt(ss / 3.0 / 4.0);
    EXPECT_NEAR(res.steps.front().cases[0].rebound_se, se, 1e-12 * se);
    const double h = std::max(1.0, 3.0 * se / o.target_rebound_error);
    const double value[3] = {sc.d0, sc.fp0, sc.z0}, unit[3] = {5e-5, 0.05, 0.005};
    for (int p = 0; p < 3; ++p) {
      const double expect = std::min(h * unit[p], 0.1 * value[p]);
      if (sigma > 0.1) {
        EXPECT_EQ(expect, 0.1 * value[p]) << p;  // capped
      } else {
        EXPECT_LT(h * unit[p], 0.1 * value[p]) << p;  // widened, within the cap
      }
      for (int k = 0; k < 4; ++k) {  // evaluation p + 1: parameter p moved forward by the step
        const Scripted::Run& r = sc.runs[static_cast<std::size_t>(4 * (p + 1) + k)];
        const double got[3] = {r.delay - sc.d0, r.fp - sc.fp0, r.zeta - sc.z0};
        for (int q = 0; q < 3; ++q) EXPECT_NEAR(got[q], q == p ? expect : 0.0, 1e-12 * (1.0 + value[q])) << p << " " << q;
        EXPECT_GT(r.delay, 0.0);
        EXPECT_GT(r.fp, 0.0);
        EXPECT_GT(r.zeta, 0.0);
      }
    }
    EXPECT_GT(h, sigma > 0.1 ? 100.0 : 3.0);
  }
}

// The shrink inside the search (item 5): one case whose R is prescribed, 1 + b - 40 /s (delay -
// delay0) with run deviations -a, +a, -a, +a (every evaluation's mean exact, the pooled standard
// error a / sqrt(3) = 0.002 by hand: 2 target units), wnc = wn. The Jacobian is then exact:
// dR per noise-free delay step -2 target units, 0 for S(s); the step widened to h = 3 se /
// target = 6. The first LM step by hand (lambda 1: M = 2 A, A = 4 on the delay): with b = 0.0015
// (1.5 units, within the se) the residual shrinks to 0 and the trial is the start itself (without
// the shrink it would move the delay by 0.019 ms); with b = 0.004 it shrinks to 2 units and the
// trial's delay is the start's + 0.5 noise-free steps (0.025 ms: R > 1, a longer delay).
TEST(Calibrate, JointNoisyResidualsWithinTheirStandardErrorPullNothing) {
  const TwoCases t;
  const model::StewartKinematics kin(t.geo);
  const double a = 0.002 * std::sqrt(3.0);
  for (const double b : {0.0015, 0.004}) {
    std::vector<std::pair<double, double>> seen;  // each run's delay and S(s) frequency
    CalibrateOptions o;
    o.repeats = 4;
    o.max_iterations = 1;
    o.adjust_kp = false;
    const double d0 = t.c0.compensation.transport_delay_s;
    o.run = [&, d0, b](const config::RigConfig& c, const model::StewartKinematics&) {
      const std::uint64_t k = c.plant.sensor.seed - t.c0.plant.sensor.seed;
      RunResult r;
      r.metrics.ok = true;
      r.metrics.rebound = 1.0 + b - 40.0 * (c.compensation.transport_delay_s - d0) + (k % 2 ? a : -a);
      r.metrics.rebound_error = std::abs(r.metrics.rebound - 1.0);
      r.metrics.wn_radps = r.metrics.wnc_radps = 25.0;
      seen.emplace_back(c.compensation.transport_delay_s, c.compensation.platform.natural_frequency_hz);
      return r;
    };
    const JointCalibrationResult res = calibrateJoint({{"start", &t.c0, &kin}}, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    ASSERT_GE(seen.size(), 20u);
    EXPECT_NEAR(res.steps.front().cases[0].rebound_se, 0.002, 1e-12);
    EXPECT_NEAR(seen[4].first - d0, 6.0 * 5e-5, 1e-12);  // the widened delay step (h = 6)
    const double trial_delay = seen[16].first;           // the first trial's runs
    EXPECT_NEAR(trial_delay - d0, b < 0.002 ? 0.0 : 0.5 * 5e-5, 1e-12) << b;
    EXPECT_NEAR(seen[16].second, t.c0.compensation.platform.natural_frequency_hz, 1e-9);
  }
}

// Identical repeats (item 4): a run function that ignores the seed (a dockhil-vrig without
// --session-seeds) returns N bit-identical runs. On a configuration that records F/T noise (the
// reference's 0.02 N) both searches stop on the first evaluation with an error naming the cause
// and the fix; with the noise off (force and torque 0, no measured figure) identical repeats are
// what the rig gives, and the searches run (no error, more than one evaluation).
TEST(Calibrate, IdenticalRepeatsOnANoisyConfigurationAreAnError) {
  const TwoCases t;
  const model::StewartKinematics kin(t.geo);
  config::RigConfig quiet0 = t.c0, quiet1 = t.c1;
  for (config::RigConfig* c : {&quiet0, &quiet1}) {
    c->plant.sensor.noise_force_N = 0.0;
    c->plant.sensor.noise_torque_Nm = 0.0;
  }
  ASSERT_GT(t.c0.plant.sensor.noise_force_N, 0.0);
  ASSERT_LE(t.c0.measured_force_noise_N, 0.0);
  for (const bool noisy : {true, false}) {
    std::size_t runs = 0;
    CalibrateOptions o;
    o.repeats = 3;
    o.max_iterations = 2;
    o.adjust_kp = false;
    o.run = [&runs](const config::RigConfig& c, const model::StewartKinematics&) {
      ++runs;
      RunResult r;
      r.metrics.ok = true;
      r.metrics.rebound = 1.0 + 5.0 * (c.compensation.transport_delay_s - 0.004) + 0.01;  // whatever the seed
      r.metrics.rebound_error = std::abs(r.metrics.rebound - 1.0);
      r.metrics.wn_radps = 25.0;
      r.metrics.wnc_radps = 25.1;
      return r;
    };
    const config::RigConfig& a = noisy ? t.c0 : quiet0;
    const config::RigConfig& b = noisy ? t.c1 : quiet1;
    const CalibrationResult one = calibrate(a, kin, o);
    if (noisy) {
      EXPECT_NE(one.error.find("bit-identical"), std::string::npos) << one.error;
      EXPECT_NE(one.error.find("--session-seeds"), std::string::npos) << one.error;
      EXPECT_EQ(runs, 3u);
    } else {
      EXPECT_TRUE(one.error.empty()) << one.error;
      EXPECT_GT(runs, 3u);
    }
    runs = 0;
    const JointCalibrationResult joint = calibrateJoint({{"start", &a, &kin}, {"5e4", &b, &kin}}, o);
    if (noisy) {
      EXPECT_NE(joint.error.find("bit-identical"), std::string::npos) << joint.error;
      EXPECT_NE(joint.error.find("--session-seeds"), std::string::npos) << joint.error;
      EXPECT_EQ(joint.stop, JointStop::kError);
      EXPECT_EQ(jointStopText(joint), "an error: " + joint.error);
      EXPECT_EQ(runs, 6u);  // the first evaluation, both cases
    } else {
      EXPECT_TRUE(joint.error.empty()) << joint.error;
      EXPECT_GT(runs, 6u);
    }
  }
  // On a rig (over CAN, the real one) a noise identify measured there counts too; in process it
  // does not (the plant model's noise is sensor.noise_* only); a single run never does.
  config::RigConfig measured = quiet0;
  measured.measured_force_noise_N = 0.5;
  EXPECT_FALSE(identicalRepeatsError({1.0, 1.0}, {1.0, 1.0}, measured, false).empty());
  EXPECT_TRUE(identicalRepeatsError({1.0, 1.0}, {1.0, 1.0}, measured, true).empty());
  EXPECT_FALSE(identicalRepeatsError({1.0, 1.0}, {1.0, 1.0}, t.c0, true).empty());
  EXPECT_TRUE(identicalRepeatsError({1.0, 1.0}, {1.0, 1.0}, quiet0, false).empty());
  EXPECT_TRUE(identicalRepeatsError({1.0}, {1.0}, measured, false).empty());
  EXPECT_TRUE(identicalRepeatsError({1.0, 1.0}, {1.0, 1.0 + 1e-15}, measured, false).empty());
  EXPECT_TRUE(identicalRepeatsError({1.0, 1.0}, {1.0}, measured, false).empty());  // lists of unequal length
}

// The noise-free calibration of a noisy identification in process (the file records
// measured_force_noise_N, the plant's sensor.noise_* set to 0, repeats as the file's default):
// the plant model's runs are rightly identical, and the search runs (review of session 9: it had
// stopped on "the runs ignore their seed").
TEST(Calibrate, InProcessANoiseFreePlantWithAMeasuredNoiseRecordedRunsOn) {
  const TwoCases t;
  const model::StewartKinematics kin(t.geo);
  config::RigConfig c = t.c0;
  c.plant.sensor.noise_force_N = 0.0;
  c.plant.sensor.noise_torque_Nm = 0.0;
  c.measured_force_noise_N = 0.5;
  ASSERT_EQ(defaultCalibrationRepeats(c), 4);
  CalibrateOptions o;
  o.repeats = 2;
  o.max_iterations = 1;
  const CalibrationResult r = calibrate(c, kin, o);  // in process: o.run empty
  EXPECT_TRUE(r.error.empty()) << r.error;
  ASSERT_FALSE(r.steps.empty());
  ASSERT_EQ(r.steps.front().run_rebound.size(), 2u);
  EXPECT_EQ(r.steps.front().run_rebound[0], r.steps.front().run_rebound[1]);  // identical, and rightly so
}

// The noise-limited stop's threshold exactly: the pooled spread must have kMinNoiseStopDof (8)
// degrees of freedom, no fewer, and 8 is enough. Prescribed runs (wnc = wn): the n-th run of an
// evaluation of N gives R = 1.002 + d_n, the d_n alternating +-0.007 (a 0 last when N is odd), so
// that every evaluation's mean is 1.002, 0.2 % off the 0.1 % target, and its standard error (at
// least sqrt((N - 1) 0.007^2 / (N - 1) / N) = 0.007 / sqrt(N) >= 0.0023 for N <= 9) is larger:
// every term is within its standard error from the first evaluation on, and only the pool's
// degrees of freedom decide when the search stops.
//  - calibrate, 2 runs an iteration (1 degree of freedom each): the pool has 7 after the 7th
//    iteration, which must not stop (with max_iterations 7 the search ends not noise-limited),
//    and 8 after the 8th, which must (of 12 allowed: 8 iterations, 16 runs).
//  - calibrateJoint checks at each iteration's start: 9 runs per case (8 degrees of freedom from
//    the start's evaluation alone) stop there, after the 2 x 9 start runs; 8 runs (7) do not: the
//    first iteration's Jacobian runs follow.
TEST(Calibrate, TheNoiseLimitedStopNeedsExactlyTheMinimumDegreesOfFreedom) {
  static_assert(kMinNoiseStopDof == 8);
  const auto alternating = [](int n_rep, std::size_t& k) {
    return [n_rep, &k](const config::RigConfig&, const model::StewartKinematics&) {
      const int n = static_cast<int>(k++ % static_cast<std::size_t>(n_rep));
      const double d = (n_rep % 2 == 1 && n == n_rep - 1) ? 0.0 : (n % 2 == 0 ? 0.007 : -0.007);
      RunResult r;
      r.metrics.ok = true;
      r.metrics.rebound = 1.002 + d;
      r.metrics.rebound_error = std::abs(r.metrics.rebound - 1.0);
      r.metrics.wn_radps = r.metrics.wnc_radps = 25.0;
      return r;
    };
  };
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  const config::RigConfig cfg = config::loadRigConfig(ref);
  const model::StewartGeometry geo = config::loadPlatform(cfg);
  const model::StewartKinematics kin(geo);
  for (const int iterations : {7, 12}) {
    std::size_t k = 0;
    CalibrateOptions o;
    o.repeats = 2;
    o.max_iterations = iterations;
    o.run = alternating(2, k);
    const CalibrationResult res = calibrate(cfg, kin, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    EXPECT_FALSE(res.converged);
    const CalibrationStep& first = res.steps.front();
    EXPECT_NEAR(first.rebound, 1.002, 1e-12);
    EXPECT_NEAR(first.rebound_se, 0.007, 1e-12);  // sqrt(2 0.007^2 / 1 / 2)
    for (const CalibrationStep& x : res.steps) EXPECT_EQ(x.transport_delay_s, first.transport_delay_s);  // held
    if (iterations == 7) {
      EXPECT_FALSE(res.noise_limited) << "stopped on a pool of " << res.steps.size() << " degrees of freedom";
      EXPECT_EQ(res.steps.size(), 7u);
    } else {
      EXPECT_TRUE(res.noise_limited);
      EXPECT_EQ(res.steps.size(), 8u) << "the stop did not come at the 8th degree of freedom";
      EXPECT_EQ(k, 16u);
    }
  }
  const TwoCases t;
  const model::StewartKinematics kin2(t.geo);
  for (const int n_rep : {8, 9}) {
    std::size_t k = 0;
    CalibrateOptions o;
    o.repeats = n_rep;
    o.max_iterations = 1;
    o.adjust_kp = false;
    o.run = alternating(n_rep, k);
    const std::vector<CalibrationCase> cases{{"start", &t.c0, &kin2}, {"5e4", &t.c1, &kin2}};
    const JointCalibrationResult res = calibrateJoint(cases, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    for (const CalibrationStep& s : res.steps.front().cases) EXPECT_NEAR(s.rebound, 1.002, 1e-12);
    const std::size_t start_runs = 2u * static_cast<std::size_t>(n_rep);
    if (n_rep == 9) {
      EXPECT_TRUE(res.noise_limited);
      EXPECT_EQ(res.stop, JointStop::kNoiseHeld);
      EXPECT_EQ(res.iterations, 1);
      EXPECT_EQ(k, start_runs) << "8 degrees of freedom at the first iteration's start did not stop the search";
    } else {
      EXPECT_EQ(res.stop, JointStop::kIterationLimit);  // one iteration, not held at its start
      EXPECT_GT(k, start_runs) << "7 degrees of freedom stopped the search";
    }
  }
}

}  // namespace
}  // namespace dockhil::validation

// ==== Adaptive repeats: a held point's runs pooled into one mean (session 10, helper s9x) ====
// CalibrateOptions::pool_held_points (calibrate --pool-held, experimental, off by default).
namespace dockhil::validation {
namespace {

/// R cycling through four values of mean 1.002 (0.2 % off, twice the 0.1 % target): the wide set
/// (deviations -3, +3, -5, +5 e-3: sum of squares 68e-6) or the same deviations doubled (272e-6);
/// wnc = wn. `k` counts the runs made.
std::function<RunResult(const config::RigConfig&, const model::StewartKinematics&)> heldRebounds(bool doubled,
                                                                                                  std::size_t& k) {
  return cycledRebounds(doubled ? std::vector<double>{0.996, 1.008, 0.992, 1.012} : std::vector<double>{0.999, 1.005, 0.997, 1.007},
                        k);
}

// On prescribed runs (standard errors by hand): the 4-run mean 0.2 % off is within its standard
// error, so the delay is held and the next iteration runs the same point. Pooled, that iteration's
// mean is the 8 runs' and its standard error s_p / sqrt(8) with s_p^2 on 7 degrees of freedom (the
// point's runs about their one mean): wide sqrt(136e-6 / 7 / 8) = 0.00156, below the 0.2 %, so the
// third iteration moves the delay (longer: R > 1) and, its own 4 runs the same cycle, stops there
// on the noise (pooled over 10 degrees of freedom); doubled sqrt(544e-6 / 56) = 0.00312, held
// again, and at 12 runs (11 degrees of freedom, >= kMinNoiseStopDof) sqrt(816e-6 / 11 / 12) =
// 0.00249 still holds: the noise-limited stop, the best step the 12-run one. Without the option the
// second iteration decides on its own 4 runs (the search of before): pooled_runs 4, the spread
// pooled over two separate means (6 degrees of freedom).
TEST(CalibrateAdaptiveRepeats, AHeldPointsRunsArePooledIntoOneMeanWithItsStandardError) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  const config::RigConfig cfg = config::loadRigConfig(ref);
  const model::StewartGeometry geo = config::loadPlatform(cfg);
  const model::StewartKinematics kin(geo);
  for (const bool doubled : {false, true}) {
    const double ss4 = doubled ? 272e-6 : 68e-6;
    std::size_t k = 0;
    CalibrateOptions o;
    o.repeats = 4;
    o.max_iterations = 3;
    o.pool_held_points = true;
    o.run = heldRebounds(doubled, k);
    const CalibrationResult res = calibrate(cfg, kin, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    ASSERT_EQ(res.steps.size(), 3u);
    EXPECT_EQ(k, 12u);
    const CalibrationStep &s1 = res.steps[0], &s2 = res.steps[1], &s3 = res.steps[2];
    EXPECT_EQ(s1.pooled_runs, 4);
    EXPECT_NEAR(s1.rebound_se, std::sqrt(ss4 / 12.0), 1e-12);
    EXPECT_EQ(s2.transport_delay_s, s1.transport_delay_s);
    EXPECT_EQ(s2.kp, s1.kp);
    EXPECT_EQ(s2.repeats, 4);
    EXPECT_EQ(s2.run_rebound.size(), 4u);  // the runs made at this iteration
    EXPECT_EQ(s2.pooled_runs, 8);
    EXPECT_NEAR(s2.rebound, 1.002, 1e-12);
    EXPECT_NEAR(s2.rebound_se, std::sqrt(2.0 * ss4 / 7.0 / 8.0), 1e-12);
    EXPECT_NEAR(s2.rebound_error, 0.002, 1e-12);
    if (doubled) {
      EXPECT_EQ(s3.transport_delay_s, s1.transport_delay_s);
      EXPECT_EQ(s3.pooled_runs, 12);
      EXPECT_NEAR(s3.rebound_se, std::sqrt(3.0 * ss4 / 11.0 / 12.0), 1e-12);
      EXPECT_TRUE(res.noise_limited);
      EXPECT_EQ(res.best.pooled_runs, 12);  // the point's earlier, less precise means are not the best
      EXPECT_NE(calibrationYaml(res, cfg, ref).find("the step written held: 12 runs at its parameters"), std::string::npos);
      EXPECT_NE(calibrationYaml(res, cfg, ref).find("# dockhil-calibrate: runs 12, "), std::string::npos);
    } else {
      EXPECT_GT(s3.transport_delay_s, s1.transport_delay_s);  // resolved by the 8 runs: a longer delay
      EXPECT_EQ(s3.pooled_runs, 4);                           // a new point: its own runs only
      // The pool: the held point's 8 runs about their mean (7) and the new point's 4 about theirs (3).
      const double m3 = (s3.run_rebound[0] + s3.run_rebound[1] + s3.run_rebound[2] + s3.run_rebound[3]) / 4.0;
      double ss3 = 0.0;
      for (const double x : s3.run_rebound) ss3 += (x - m3) * (x - m3);
      EXPECT_NEAR(s3.rebound_se, std::sqrt((2.0 * ss4 + ss3) / 10.0 / 4.0), 1e-12);
      // The new point's 4 runs are the same cycle (mean 1.002): se sqrt(204e-6 / 10 / 4) =
      // 0.00226 > 0.002 on 10 degrees of freedom, the noise-limited stop there.
      EXPECT_NEAR(s3.rebound, 1.002, 1e-12);
      EXPECT_TRUE(res.noise_limited);
    }
  }
  // Off (the default): the same runs, the second iteration on its own 4 runs.
  std::size_t k = 0;
  CalibrateOptions o;
  o.repeats = 4;
  o.max_iterations = 2;
  o.run = heldRebounds(false, k);
  const CalibrationResult res = calibrate(cfg, kin, o);
  ASSERT_EQ(res.steps.size(), 2u);
  EXPECT_EQ(res.steps[1].pooled_runs, 4);
  EXPECT_NEAR(res.steps[1].rebound_se, std::sqrt(2.0 * 68e-6 / 6.0 / 4.0), 1e-12);
}

// The pooled standard error is the true one: runs whose R - 1 = 0.01 (never within the target or
// its standard error) and wnc/wn - 1 = 0.005 carry seeded Gaussian noise of sd 0.004 and 0.003,
// and with the delay window 0 and kp fixed every iteration runs the one point, so iteration i's
// means pool 4 i runs. Over 2000 searches, at each iteration: the mean of the reported se^2 is
// sigma^2 / (4 i) (s_p^2 is unbiased) within 4 of its sd (sigma^2 / (4 i) sqrt(2 / (4 i - 1) / M));
// the mean squared error of the pooled means about the truth is sigma^2 / (4 i) too, within 4 of
// its sd (sigma^2 / (4 i) sqrt(2 / M)): the analytic sigma / sqrt(n), not the 4 runs' sigma / 2.
TEST(CalibrateAdaptiveRepeats, APooledHeldPointsStandardErrorIsSigmaOverTheRootOfItsRuns) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  const config::RigConfig cfg = config::loadRigConfig(ref);
  const model::StewartGeometry geo = config::loadPlatform(cfg);
  const model::StewartKinematics kin(geo);
  const double sr = 0.004, sw = 0.003, er = 0.01, ew = 0.005;
  constexpr int kSearches = 2000, kIt = 3;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  double se2_r[kIt] = {}, se2_w[kIt] = {}, mse_r[kIt] = {}, mse_w[kIt] = {};
  for (int m = 0; m < kSearches; ++m) {
    CalibrateOptions o;
    o.repeats = 4;
    o.max_iterations = kIt;
    o.max_delay_change_s = 0.0;  // the delay stays at the start
    o.adjust_kp = false;
    o.pool_held_points = true;
    std::vector<double> all_r;
    o.run = [&](const config::RigConfig&, const model::StewartKinematics&) {
      RunResult r;
      r.metrics.ok = true;
      r.metrics.rebound = 1.0 + er + sr * n01(rng);
      r.metrics.rebound_error = std::abs(r.metrics.rebound - 1.0);
      r.metrics.wn_radps = 25.0;
      r.metrics.wnc_radps = 25.0 * (1.0 + ew + sw * n01(rng));
      all_r.push_back(r.metrics.rebound);
      return r;
    };
    const CalibrationResult res = calibrate(cfg, kin, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    ASSERT_EQ(res.steps.size(), static_cast<std::size_t>(kIt));
    for (int i = 0; i < kIt; ++i) {
      const CalibrationStep& s = res.steps[static_cast<std::size_t>(i)];
      ASSERT_EQ(s.pooled_runs, 4 * (i + 1));
      ASSERT_EQ(s.transport_delay_s, res.steps[0].transport_delay_s);
      if (m == 0) {  // by hand: the mean and the standard error of every run so far
        double mean = 0.0, ss = 0.0;
        for (int j = 0; j < 4 * (i + 1); ++j) mean += all_r[static_cast<std::size_t>(j)];
        mean /= 4 * (i + 1);
        for (int j = 0; j < 4 * (i + 1); ++j) ss += std::pow(all_r[static_cast<std::size_t>(j)] - mean, 2);
        EXPECT_NEAR(s.rebound, mean, 1e-12);
        EXPECT_NEAR(s.rebound_se, std::sqrt(ss / (4 * (i + 1) - 1) / (4 * (i + 1))), 1e-12);
      }
      se2_r[i] += s.rebound_se * s.rebound_se / kSearches;
      se2_w[i] += s.wnc_over_wn_se * s.wnc_over_wn_se / kSearches;
      mse_r[i] += std::pow(s.rebound - 1.0 - er, 2) / kSearches;
      mse_w[i] += std::pow(s.wnc_over_wn - 1.0 - ew, 2) / kSearches;
    }
  }
  for (int i = 0; i < kIt; ++i) {
    const double n = 4.0 * (i + 1);
    for (const auto& [sigma, se2, mse] : {std::tuple{sr, se2_r[i], mse_r[i]}, std::tuple{sw, se2_w[i], mse_w[i]}}) {
      const double v = sigma * sigma / n;
      EXPECT_NEAR(se2, v, 4.0 * v * std::sqrt(2.0 / (n - 1.0) / kSearches)) << "iteration " << i + 1;
      EXPECT_NEAR(mse, v, 4.0 * v * std::sqrt(2.0 / kSearches)) << "iteration " << i + 1;
    }
  }
}


// The allowance for unequal standard errors (extend_close_trials): equal ones give the exact form
// of jointTrialAllowance; unequal ones, measured on draws with known standard errors (a trial
// truly no better, the present step's se half the trial's: it pooled 4 times the runs), refuse
// near the one-sided level Phi(-2) = 2.275 %: within 1 % of it (the approximation leaves out the
// correlation of t - c and t + c; the rate it gives is printed).
TEST(CalibrateAdaptiveRepeats, TheAllowanceForUnequalStandardErrors) {
  const std::vector<double> mu{0.0, 0.0, 3.0, -5.0}, se{1.0, 0.5, 2.0, 1.0};
  std::vector<double> c{0.3, -1.0, 2.0, -4.0}, t{1.0, 0.2, 3.5, -6.0};
  EXPECT_NEAR(jointTrialAllowance(c, t, se, se), jointTrialAllowance(c, t, se), 1e-12 * jointTrialAllowance(c, t, se));
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  const int draws = 20000;
  int refused = 0;
  std::vector<double> se_c(se.size());
  for (std::size_t j = 0; j < se.size(); ++j) se_c[j] = 0.5 * se[j];
  for (int d = 0; d < draws; ++d) {
    double cc = 0.0, tc = 0.0;
    for (std::size_t j = 0; j < mu.size(); ++j) {
      c[j] = mu[j] + se_c[j] * n01(rng);
      t[j] = mu[j] + se[j] * n01(rng);
      cc += c[j] * c[j];
      tc += t[j] * t[j];
    }
    if (tc - cc >= jointTrialAllowance(c, t, se_c, se)) ++refused;
  }
  const double rate = static_cast<double>(refused) / draws;
  std::printf("  unequal se (1 : 2): refused %.4f of trials truly no better (Phi(-2) = 0.02275)\n", rate);
  EXPECT_NEAR(rate, 0.02275, 0.01);
}

// extend_close_trials on scripted runs (sd 1 % on R, 10 target units a 4-run mean: close decisions
// are common): in every search that extended a decision, each accepted step's means are those of
// every run made at its parameters (by hand from the runs' log, exactly the same delay, S(s) and
// damping), their count its pooled_runs (more than 4 where the present step was extended), and
// its standard error s_p / sqrt(pooled_runs) with s_p^2 the spread of a prefix of the search's
// evaluations (each 4-run evaluation's sum of squares about its own mean, 3 degrees of freedom).
// The runs counted are the runs made.
TEST(CalibrateAdaptiveRepeats, AnExtendedDecisionPoolsEveryRunAtThePresentStep) {
  const TwoCases tc;
  const model::StewartKinematics kin(tc.geo);
  int extended = 0, pooled_steps = 0;
  for (int m = 0; m < 200 && extended < 20; ++m) {
    Scripted sc(tc.c0, 0.01, 500 + static_cast<std::uint64_t>(m));
    CalibrateOptions o;
    o.repeats = 4;
    o.max_iterations = 2;
    o.adjust_kp = false;
    o.extend_close_trials = true;
    o.run = sc.run();
    const JointCalibrationResult res = calibrateJoint({{"start", &tc.c0, &kin}}, o);
    ASSERT_TRUE(res.error.empty()) << res.error;
    ASSERT_EQ(static_cast<std::size_t>(res.runs), sc.runs.size());
    if (res.extended_decisions == 0) continue;
    ++extended;
    // Every evaluation is 4 consecutive runs (one case): the pooled spread of its first G.
    std::vector<double> sp;  // sp[G - 1]
    double ss = 0.0;
    for (std::size_t e = 0; 4 * e + 3 < sc.runs.size(); ++e) {
      double mean = 0.0;
      for (std::size_t k = 0; k < 4; ++k) mean += sc.runs[4 * e + k].rebound / 4.0;
      for (std::size_t k = 0; k < 4; ++k) ss += std::pow(sc.runs[4 * e + k].rebound - mean, 2);
      sp.push_back(std::sqrt(ss / (3.0 * static_cast<double>(e + 1))));
    }
    for (const JointStep& j : res.steps) {
      const CalibrationStep& s = j.cases[0];
      double sum = 0.0;
      int n = 0;
      for (const auto& r : sc.runs)
        if (r.delay == j.transport_delay_s && r.fp == j.platform_frequency_hz && r.zeta == j.platform_damping_ratio) {
          sum += r.rebound;
          ++n;
        }
      ASSERT_EQ(s.pooled_runs, n);
      EXPECT_NEAR(s.rebound, sum / n, 1e-12);
      if (n > 4) ++pooled_steps;
      bool found = false;
      for (const double x : sp) found = found || std::abs(s.rebound_se * std::sqrt(static_cast<double>(n)) - x) < 1e-12;
      EXPECT_TRUE(found) << "se " << s.rebound_se << " over " << n << " runs is no prefix's s_p / sqrt(n)";
    }
  }
  EXPECT_GE(extended, 20);
  EXPECT_GT(pooled_steps, 0);
}

// extend_close_trials where no decision is close is the search without it, run for run: on
// scripted runs (sd 0.4 %) every search with no extended decision has the same steps, bit for
// bit, as the same search with the option off.
TEST(CalibrateAdaptiveRepeats, WithoutACloseDecisionTheExtendedSearchIsTheSearchOfBefore) {
  const TwoCases tc;
  const model::StewartKinematics kin(tc.geo);
  int compared = 0;
  for (int m = 0; m < 40; ++m) {
    JointCalibrationResult r[2];
    for (const bool ext : {false, true}) {
      Scripted sc(tc.c0, 0.004, 900 + static_cast<std::uint64_t>(m));
      CalibrateOptions o;
      o.repeats = 4;
      o.max_iterations = 3;
      o.adjust_kp = false;
      o.extend_close_trials = ext;
      o.run = sc.run();
      r[ext ? 1 : 0] = calibrateJoint({{"start", &tc.c0, &kin}}, o);
    }
    if (r[1].extended_decisions > 0) continue;
    ++compared;
    ASSERT_EQ(r[0].steps.size(), r[1].steps.size());
    EXPECT_EQ(r[0].runs, r[1].runs);
    EXPECT_EQ(r[0].refused_trials, r[1].refused_trials);
    for (std::size_t i = 0; i < r[0].steps.size(); ++i) {
      EXPECT_EQ(r[0].steps[i].transport_delay_s, r[1].steps[i].transport_delay_s);
      EXPECT_EQ(r[0].steps[i].platform_frequency_hz, r[1].steps[i].platform_frequency_hz);
      EXPECT_EQ(r[0].steps[i].cases[0].rebound, r[1].steps[i].cases[0].rebound);
    }
    EXPECT_EQ(r[0].best.transport_delay_s, r[1].best.transport_delay_s);
  }
  EXPECT_GE(compared, 10);
}
}  // namespace
}  // namespace dockhil::validation

// The written files are whole whatever the length of their user-given fields: a base file deep in
// a directory tree (a path of more than 700 characters) and a case name of 600 characters. The
// writers formatted into fixed buffers (512 bytes for the joint calibration's lines) and cut such
// a text short without a word: the include line, and the compensation block behind it, lost.
// Against the values put in: every writer's file read back by the configuration loader.
namespace dockhil::validation {
namespace {

TEST(CalibrationFiles, AreWrittenWholeBehindALongIncludePathAndCaseName) {
  const std::string ref = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";
  std::filesystem::path dir = std::filesystem::temp_directory_path() / ("dockhil_test_long_paths_" + std::to_string(::getpid()));
  for (const char c : {'a', 'b', 'c'}) dir /= std::string(240, c);
  std::filesystem::create_directories(dir);
  const std::string base = (dir / "base.yaml").string();
  ASSERT_GT(base.size(), 700u);
  std::ofstream(base) << "include: " << ref << "\n";
  const config::RigConfig c0 = config::loadRigConfig(ref);
  const std::string case_name = "contact.stiffness_N_per_m=" + std::string(560, '5') + "e-556";
  ASSERT_GE(case_name.size(), 580u);
  const auto written = [&](const std::string& name, const std::string& text) {
    const std::string path = (dir / name).string();
    std::ofstream(path) << text;
    EXPECT_NE(text.find("include: " + base + "\n"), std::string::npos) << name;
    return config::loadRigConfig(path);
  };

  JointCalibrationResult j;
  j.best.transport_delay_s = 3.1235e-3;
  j.best.kp = 0.987654;
  j.best.platform_frequency_hz = 14.123456;
  j.best.platform_damping_ratio = 0.654321;
  j.best.cases.resize(2);
  for (auto& s : j.best.cases) s.repeats = 4;
  const std::vector<CalibrationCase> cases = {{"start", {}}, {case_name, {}}};
  const std::string jt = jointCalibrationYaml(j, c0, cases, base);
  EXPECT_NE(jt.find("#   " + case_name + ": R "), std::string::npos);
  const config::RigConfig jc = written("joint.yaml", jt);
  EXPECT_DOUBLE_EQ(jc.compensation.transport_delay_s, 3.1235e-3);
  EXPECT_DOUBLE_EQ(jc.compensation.kp, 0.987654);
  EXPECT_DOUBLE_EQ(jc.compensation.platform.natural_frequency_hz, 14.123456);
  EXPECT_DOUBLE_EQ(jc.compensation.platform.damping_ratio, 0.654321);

  CalibrationResult s;
  s.transport_delay_s = 3.7654e-3;
  s.kp = 1.012345;
  const config::RigConfig sc = written("single.yaml", calibrationYaml(s, c0, base));
  EXPECT_DOUBLE_EQ(sc.compensation.transport_delay_s, 3.7654e-3);
  EXPECT_DOUBLE_EQ(sc.compensation.kp, 1.012345);

  ident::IdentifyResult id;
  id.wn_hz = 13.654321;
  id.zeta = 0.712345;
  id.delay_s = 2.6543e-3;
  const config::RigConfig ic = written("identified.yaml", ident::compensationYaml(id, base));
  EXPECT_DOUBLE_EQ(ic.compensation.platform.natural_frequency_hz, 13.654321);
  EXPECT_DOUBLE_EQ(ic.compensation.platform.damping_ratio, 0.712345);
  EXPECT_DOUBLE_EQ(ic.compensation.platform.delay_s, 2.6543e-3);
  std::filesystem::remove_all(std::filesystem::temp_directory_path() / ("dockhil_test_long_paths_" + std::to_string(::getpid())));
}

}  // namespace
}  // namespace dockhil::validation
