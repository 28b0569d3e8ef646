// dockhil identify (issue 9, item 2) against the plant's true values, which only this test reads:
// the identification itself sees the executive's records of targets and encoder lengths. A known
// plant in process (per-leg spread, F/T noise on, encoders in whole 0.1 um counts) is recovered to <= 1 % in
// frequency, <= 0.02 in damping and <= 0.1 ms in delay, leg by leg; a structural resonance is
// found at its frequency; an excitation beyond a drive limit or the contact gap is refused
// before the session; the written YAML loads as a configuration that carries the identified S(s).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "dockhil/config/rig_config.h"
#include "dockhil/ident/identify.h"

namespace dockhil::ident {
namespace {

const std::string kRef = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";

struct Rig {
  config::RigConfig cfg;
  model::StewartGeometry geo;
  std::unique_ptr<model::StewartKinematics> kin;
};

Rig load(const std::vector<std::string>& overrides) {
  Rig r;
  r.cfg = config::loadRigConfig(kRef, overrides);
  r.geo = config::loadPlatform(r.cfg);
  config::resolveMounting(r.cfg, r.geo);
  r.kin = std::make_unique<model::StewartKinematics>(r.geo);
  return r;
}

const std::vector<std::string> kSpread = {
    "actuator.per_leg.natural_frequency_scale=[0.97, 1.03, 0.99, 1.02, 0.98, 1.01]",
    "actuator.per_leg.damping_scale=[1.05, 0.95, 1.0, 0.93, 1.04, 1.0]",
    "actuator.per_leg.delay_offset_s=[0.0, 0.0002, -0.0001, 0.0001, 0.0, -0.0002]",
    "sensor.noise_force_N=0.5",
    // The compensator's prior is off on purpose: the fit must not lean on it.
    "compensation.platform.natural_frequency_hz=12.0",
    "compensation.platform.damping_ratio=0.5",
    "compensation.platform.delay_s=0.002"};

TEST(Identify, RecoversAKnownPlantLegByLeg) {
  const Rig r = load(kSpread);
  IdentifyOptions o;
  const IdentifyResult res = runIdentification(r.cfg, *r.kin, o);
  ASSERT_TRUE(res.ok) << res.error;
  EXPECT_EQ(res.final_state, "done");
  for (int leg = 0; leg < 6; ++leg) {
    const model::ActuatorParams truth = model::legActuatorParams(r.cfg.plant.actuator, leg);  // the test's own knowledge
    const LegFit& f = res.fit[static_cast<std::size_t>(leg)];
    EXPECT_EQ(f.order, 2) << "leg " << leg + 1;
    EXPECT_NEAR(f.wn_hz / truth.natural_frequency_hz, 1.0, 0.01) << "leg " << leg + 1;
    EXPECT_NEAR(f.zeta, truth.damping_ratio, 0.02) << "leg " << leg + 1;
    EXPECT_NEAR(f.delay_s, truth.delay_s, 1e-4) << "leg " << leg + 1;
    // An interval is stated. (It does not always cover the truth here: the encoder quantum's
    // error repeats from period to period, so the spread between periods does not see it.)
    EXPECT_GT(f.wn_ci, 0.0);
    EXPECT_LT(f.wn_ci, 0.01 * f.wn_hz);
  }
  // No friction and no play: the reversal test gives no lost motion (every interval includes 0).
  ASSERT_TRUE(res.lost_motion_measured);
  for (int leg = 0; leg < 6; ++leg) {
    EXPECT_EQ(res.lost_motion_half_width_m[static_cast<std::size_t>(leg)], 0.0) << "leg " << leg + 1;
    EXPECT_LT(std::abs(res.lost_motion[static_cast<std::size_t>(leg)].half_width_m), 0.1e-6) << "leg " << leg + 1;
    // A second measure of the delay: the ramps' steady lag minus the fitted S(s)'s 2 zeta / wn.
    EXPECT_NEAR(res.lost_motion[static_cast<std::size_t>(leg)].lag_matched_delay_s,
                model::legActuatorParams(r.cfg.plant.actuator, leg).delay_s, 1e-4)
        << "leg " << leg + 1;
  }
  // What the compensation gets: the mean of the legs.
  double wn = 0.0;
  for (int leg = 0; leg < 6; ++leg) wn += model::legActuatorParams(r.cfg.plant.actuator, leg).natural_frequency_hz / 6.0;
  EXPECT_NEAR(res.wn_hz, wn, 0.01 * wn);
  // The YAML it writes is a configuration carrying that S(s), everything else the base's.
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_ident";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "identified.yaml").string();
  std::ofstream(path) << compensationYaml(res, kRef);
  const config::RigConfig c = config::loadRigConfig(path);
  EXPECT_NEAR(c.compensation.platform.natural_frequency_hz, res.wn_hz, 1e-5);
  EXPECT_NEAR(c.compensation.platform.damping_ratio, res.zeta, 1e-5);
  EXPECT_NEAR(c.compensation.platform.delay_s, res.delay_s, 1e-7);
  EXPECT_EQ(c.plant.contact.stiffness_N_per_m, r.cfg.plant.contact.stiffness_N_per_m);
  // The F/T noise at rest (the tare): the plant's sigma and its quantum's q^2/12 (the test's own
  // knowledge), within 15 % (about 3.5 standard errors of a standard deviation from ~300 samples).
  // 0.5 N is beyond the threshold: the file carries the predictor's estimator and the lower T(s).
  const auto& sensor = r.cfg.plant.sensor;
  const double sigma = std::hypot(sensor.noise_force_N, sensor.quantum_force_N / std::sqrt(12.0));
  EXPECT_GE(res.force_noise_samples, 50);
  EXPECT_NEAR(res.force_noise_N / sigma, 1.0, 0.15) << res.force_noise_N;
  EXPECT_TRUE(res.estimator);
  EXPECT_EQ(r.cfg.compensation.estimator_bandwidth_hz, 0.0);
  EXPECT_EQ(c.compensation.estimator_bandwidth_hz, kEstimatorBandwidthHz);
  EXPECT_EQ(c.compensation.target_frequency_hz, kEstimatorTargetFrequencyHz);
  // The response data for the Bode plot.
  const auto j = toJson(res);
  EXPECT_EQ(j["legs"].size(), 6u);
}

// The F/T noise measured at rest decides the estimator (EstimatorChoice): a quiet sensor (the
// reference's 0.02 N, and 0.04 N) keeps the compensation's raw predictor, 0.07 N gets it,
// --estimator on and off override the measurement, and a configuration that has an estimator
// keeps its own (under auto and on). The measured sigma
// against the plant's (read by the test only) and its quantum's q^2/12. Short sessions: one leg,
// two periods, no reversal test (the noise is measured during the tare, before any motion).
TEST(Identify, TheForceNoiseAtRestDecidesThePredictorsEstimator) {
  struct Case {
    std::vector<std::string> overrides;
    EstimatorChoice choice;
    bool written;
    double configured_hz;
  };
  const std::vector<Case> cases{{{}, EstimatorChoice::kAuto, false, 0.0},
                                {{}, EstimatorChoice::kOn, true, 0.0},
                                {{"sensor.noise_force_N=0.5"}, EstimatorChoice::kOff, false, 0.0},
                                {{"sensor.noise_force_N=0.5", "compensation.estimator_bandwidth_hz=20"},
                                 EstimatorChoice::kAuto, false, 20.0},
                                {{"sensor.noise_force_N=0.5", "compensation.estimator_bandwidth_hz=20"},
                                 EstimatorChoice::kOn, false, 20.0},
                                // Either side of the 0.05 N threshold.
                                {{"sensor.noise_force_N=0.04"}, EstimatorChoice::kAuto, false, 0.0},
                                {{"sensor.noise_force_N=0.07"}, EstimatorChoice::kAuto, true, 0.0}};
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_ident";
  std::filesystem::create_directories(dir);
  int k = 0;
  for (const Case& cs : cases) {
    const Rig r = load(cs.overrides);
    IdentifyOptions o;
    o.excitation.legs = {false, true, false, false, false, false};
    o.excitation.periods = 2;
    o.lost_motion = false;
    o.estimator = cs.choice;
    const IdentifyResult res = runIdentification(r.cfg, *r.kin, o);
    ASSERT_TRUE(res.ok) << res.error;
    const auto& sensor = r.cfg.plant.sensor;
    const double sigma = std::hypot(sensor.noise_force_N, sensor.quantum_force_N / std::sqrt(12.0));
    EXPECT_NEAR(res.force_noise_N / sigma, 1.0, 0.15) << k << ": " << res.force_noise_N;
    EXPECT_GE(res.force_noise_samples, kEstimatorMinSamples) << k;
    EXPECT_EQ(res.estimator, cs.written) << k;
    const std::string path = (dir / ("identified_noise_" + std::to_string(k) + ".yaml")).string();
    const std::string yaml = compensationYaml(res, kRef);
    std::ofstream(path) << yaml;
    EXPECT_NE(yaml.find("F/T force noise at rest"), std::string::npos) << yaml;
    // The overrides as identify's command line writes them into its file: the base's own keys.
    const config::RigConfig c = config::loadRigConfig(path, cs.overrides);
    EXPECT_EQ(c.compensation.estimator_bandwidth_hz, cs.written ? kEstimatorBandwidthHz : cs.configured_hz) << k;
    EXPECT_EQ(c.compensation.target_frequency_hz, cs.written ? kEstimatorTargetFrequencyHz : 60.0) << k;
    ++k;
  }
}

TEST(Identify, FindsAStructuralResonanceWhereTheDataAsksForIt) {
  std::vector<std::string> ov = kSpread;
  ov.push_back("actuator.resonance.frequency_hz=45.0");
  ov.push_back("actuator.resonance.damping_ratio=0.05");
  IdentifyOptions o;
  o.excitation.legs = {true, false, false, true, false, false};
  o.lost_motion = false;  // the multisine only: the reversal test is checked elsewhere
  const Rig r = load(ov);
  const IdentifyResult res = runIdentification(r.cfg, *r.kin, o);
  ASSERT_TRUE(res.ok) << res.error;
  for (const int leg : {0, 3}) {
    const model::ActuatorParams truth = model::legActuatorParams(r.cfg.plant.actuator, leg);
    const LegFit& f = res.fit[static_cast<std::size_t>(leg)];
    ASSERT_EQ(f.order, 4) << "leg " << leg + 1;
    EXPECT_NEAR(f.wr_hz / 45.0, 1.0, 0.01);
    EXPECT_NEAR(f.zeta_r, 0.05, 0.01);
    EXPECT_NEAR(f.wn_hz / truth.natural_frequency_hz, 1.0, 0.01);
    EXPECT_NEAR(f.zeta, truth.damping_ratio, 0.02);
    EXPECT_NEAR(f.delay_s, truth.delay_s, 1e-4);
    EXPECT_GT(f.chi2_reduced_order2, 10.0 * f.chi2_reduced);  // the second order alone does not fit
  }
  EXPECT_FALSE(res.excited[1]);
  EXPECT_EQ(res.order, 4);
}

// The lost motion of Coulomb friction and play: a leg in steady motion lags its target by
// d = F_c / k + b / 2 beyond its linear lag (k = m0 wn^2, the servo's stiffness with the leg's own
// wn), computed here from the plant's true values. The reversal test finds it within 3 % per leg.
TEST(Identify, MeasuresTheLostMotionOfFrictionAndPlay) {
  std::vector<std::string> ov = kSpread;
  for (const char* s : {"actuator.friction.coulomb_N=2.0", "actuator.friction.viscous_Ns_per_m=150.0",
                        "actuator.backlash_m=5.0e-6", "actuator.moving_mass_kg=25.0", "actuator.payload_kg=24.0"})
    ov.emplace_back(s);
  const Rig r = load(ov);
  IdentifyOptions o;
  o.excitation.periods = 2;  // the multisine is not what this test checks
  const IdentifyResult res = runIdentification(r.cfg, *r.kin, o);
  ASSERT_TRUE(res.ok) << res.error;
  ASSERT_TRUE(res.lost_motion_measured);
  const auto& e = r.cfg.plant.actuator.effects;
  for (int leg = 0; leg < 6; ++leg) {
    const double wn = 2.0 * M_PI * model::legActuatorParams(r.cfg.plant.actuator, leg).natural_frequency_hz;
    const double truth = e.coulomb_N / (e.moving_mass_kg * wn * wn) + 0.5 * e.backlash_m;
    const LostMotionFit& f = res.lost_motion[static_cast<std::size_t>(leg)];
    EXPECT_NEAR(f.half_width_m, truth, 0.03 * truth) << "leg " << leg + 1;
    EXPECT_GT(f.half_width_ci_m, 0.0);
    EXPECT_LT(f.half_width_ci_m, 0.1 * truth);
    EXPECT_EQ(res.lost_motion_half_width_m[static_cast<std::size_t>(leg)], f.half_width_m);
  }
  // The YAML carries it as compensation.lost_motion.half_width_m, six numbers.
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_ident";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "identified_lost_motion.yaml").string();
  std::ofstream(path) << compensationYaml(res, kRef);
  const config::RigConfig c = config::loadRigConfig(path);
  for (std::size_t leg = 0; leg < 6; ++leg)
    EXPECT_NEAR(c.lost_motion.half_width_m[leg], res.lost_motion_half_width_m[leg], 1e-4 * res.lost_motion_half_width_m[leg]);
}

// A lost motion beyond what compensation.lost_motion takes (1 mm): F_c = 600 N on the servo's
// stiffness gives d = F_c / k + b / 2 > 1 mm (computed here from the plant's true values);
// identify refuses naming the bound instead of writing a file the loader refuses.
TEST(Identify, ALostMotionBeyondTheStagesBoundIsRefused) {
  std::vector<std::string> ov = kSpread;
  for (const char* s : {"actuator.friction.coulomb_N=600.0", "actuator.friction.viscous_Ns_per_m=150.0",
                        "actuator.backlash_m=5.0e-6", "actuator.moving_mass_kg=25.0", "actuator.payload_kg=24.0"})
    ov.emplace_back(s);
  const Rig r = load(ov);
  const auto& e = r.cfg.plant.actuator.effects;
  const double wn = 2.0 * M_PI * model::legActuatorParams(r.cfg.plant.actuator, 0).natural_frequency_hz;
  ASSERT_GT(e.coulomb_N / (e.moving_mass_kg * wn * wn) + 0.5 * e.backlash_m, 1e-3) << "the case is inside the bound";
  IdentifyOptions o;
  o.excitation.periods = 2;
  o.reversal.amplitude_m = 8e-3;  // beyond 2 d (~2.7 mm): the legs do move
  o.reversal.speeds_mps = {3e-3, 6e-3};
  const IdentifyResult res = runIdentification(r.cfg, *r.kin, o);
  EXPECT_FALSE(res.ok);
  EXPECT_NE(res.error.find("compensation.lost_motion.half_width_m's bound 0.001 m"), std::string::npos) << res.error;
  EXPECT_NE(res.error.find("reversal test"), std::string::npos) << res.error;
}

TEST(Identify, AnExcitationBeyondALimitIsRefusedBeforeTheSession) {
  const Rig r = load({});
  {
    IdentifyOptions o;
    o.excitation.amplitude_m = 3e-3;  // peak acceleration ~ 3 x the 1 mm one (13.8 m/s^2)
    const IdentifyResult res = runIdentification(r.cfg, *r.kin, o);
    EXPECT_TRUE(res.refused);
    EXPECT_NE(res.error.find("acceleration"), std::string::npos) << res.error;
    EXPECT_TRUE(res.final_state.empty()) << "a session ran";
  }
  {
    // The default excitation moves P by 0.4 mm along the docking axis: a start 0.2 mm short of
    // the contact device is refused.
    const Rig g = load({"scenario.initial_P_in_A.position_m=[0.0, 0.0, 0.0002]", "scenario.approach_ramp_s=0"});
    const IdentifyResult res = runIdentification(g.cfg, *g.kin, IdentifyOptions{});
    EXPECT_TRUE(res.refused);
    EXPECT_NE(res.error.find("contact device"), std::string::npos) << res.error;
  }
  {
    IdentifyOptions o;  // a band too narrow for a fit
    o.excitation.f_max_hz = 2.0;
    EXPECT_THROW((void)runIdentification(r.cfg, *r.kin, o), std::invalid_argument);
  }
  {
    // The limit from the configuration: a tighter jerk limit refuses the default excitation.
    const Rig t = load({"executive.safety.leg_jerk_mps3=2000"});
    const IdentifyResult res = runIdentification(t.cfg, *t.kin, IdentifyOptions{});
    EXPECT_TRUE(res.refused);
    EXPECT_NE(res.error.find("jerk"), std::string::npos) << res.error;
  }
}

TEST(Excitation, IsPeriodicAtFullAmplitudeOverTheMeasuredPeriodsAndEndsAtRest) {
  ExcitationSpec s;
  const model::LegVector start = model::LegVector::Constant(1.0);
  const Multisine x(s, start);
  for (int leg = 0; leg < 6; ++leg) {
    double peak = 0.0;
    for (double t = s.period_s; t < 2 * s.period_s; t += 1e-3) {
      EXPECT_NEAR(x.offset(t, leg), x.offset(t + s.period_s, leg), 1e-12);
      peak = std::max(peak, std::abs(x.offset(t, leg)));
    }
    EXPECT_LE(peak, s.amplitude_m * (1 + 1e-9));
    EXPECT_EQ(x.offset(0.0, leg), 0.0);
    EXPECT_EQ(x.offset(x.duration(), leg), 0.0);
  }
  EXPECT_THROW(Multisine(ExcitationSpec{.amplitude_m = -1.0}, start), std::invalid_argument);
}

}  // namespace
}  // namespace dockhil::ident
