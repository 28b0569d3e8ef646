// Scenario files and their runner (validation/scenario.h): strict loading with file:line:key
// errors, the figures' verdicts, and an end-to-end check against a second method: the seed-002
// experiment with its spring device replaced by an equivalent geometric contact (a flat face and
// a sphere under the same linear law) must give the validation run's peak force.
#include <gtest/gtest.h>

#include <array>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "dockhil/validation/scenario.h"
#include "dockhil/validation/scenario_multibody.h"
#include "dockhil/sim/plant_rig.h"
#include "dockhil/validation/validation_run.h"
#include "support/process_temp_dir.h"

namespace dockhil::validation {
namespace {

const std::string kRig = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";

const testsupport::ProcessTempDir kTmp("dockhil_test_scenario_");
std::string dir() { return kTmp.get().string(); }
std::string write(const std::string& name, const std::string& text) {
  const std::string p = dir() + "/" + name;
  std::ofstream(p) << text;
  return p;
}

// The seed-002 case (config/validation.yaml) as a scenario: a face on A and a 50 mm sphere on P
// touching at P's z = 0, linear law 1e5 N/m: the device's spring.
std::string seed002Scenario(const std::string& extra_contact = "", const std::string& figures = "") {
  return "name: seed-002 as geometry\n"
         "source: test\n"
         "rig: " + kRig + "\n"
         "spacecraft:\n"
         "  active: {mass_kg: 300.0, inertia_kgm2: [[40, 0, 0], [0, 40, 0], [0, 0, 30]],\n"
         "           port_in_body: {position_m: [0, 0, 0.6]}, thrust_N: [0, 0, 0]}\n"
         "  passive: {mass_kg: 300.0, inertia_kgm2: [[40, 0, 0], [0, 40, 0], [0, 0, 30]],\n"
         "            port_in_body: {position_m: [0, 0, -0.6]}}\n"
         "initial:\n"
         "  P_in_A: {position_m: [0.0, 0.0, 0.005]}\n"
         "  twist_in_A: {linear_mps: [0.0, 0.0, -0.010], angular_radps: [0.0, 0.0, 0.0]}\n"
         "duration_s: 2.0\n"
         "contact:\n"
         "  model: geometric\n"
         "  law: {type: linear, stiffness_N_per_m: 1.0e5}\n"
         "  active: {name: face,\n"
         "           shapes: [{name: plane, type: halfspace}]}\n"
         "  passive: {name: ball,\n"
         "            shapes: [{name: ball, type: sphere, radius_m: 0.05, pose: {position_m: [0, 0, 0.05]}}]}\n" +
         extra_contact + figures;
}

TEST(Scenario, GeometricSeed002EqualsTheValidationRun) {
  const std::string file = write("seed002_geometric.yaml",
                                 seed002Scenario("", "figures:\n"
                                                     "  - {quantity: peak_buffer_force_N, near: 38.663, tolerance: 0.01, source: validate}\n"));
  ScenarioSpec spec = loadScenario(file);
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  std::vector<ScenarioResult> results{runScenario(spec, kin, false)};
  judgeFigures(results);
  const ScenarioResult& r = results[0];
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  // The reference: the same rig with its spring device, through runValidation.
  config::RigConfig ref = config::loadRigConfig(kRig);
  config::resolveMounting(ref, g);
  const RunResult v = runValidation(ref, kin, false);
  ASSERT_TRUE(v.metrics.ok) << v.failure;
  EXPECT_NEAR(r.quantities.at("peak_buffer_force_N"), v.metrics.peak_force_N, 0.01 * v.metrics.peak_force_N);
  EXPECT_NEAR(r.quantities.at("peak_contact_force_N"), v.metrics.peak_force_N, 0.02 * v.metrics.peak_force_N);
  EXPECT_LT(r.quantities.at("peak_lateral_force_N"), 0.5);  // noise only: the load is axial
  ASSERT_EQ(r.figures.size(), 1u);
  EXPECT_TRUE(r.figures[0].passed) << r.figures[0].text;
  EXPECT_FALSE(r.captured);
}

// The seed-002 geometry with the active face on a compliant mount of the same stiffness as the
// contact along z (1e5 N/m; stiff across and in rotation), through the whole loop (platform,
// sensor, compensation, executive), against the chain integrated by hand along z: the relative
// coordinate z of P (mass mu = 150 kg, driven by the mount's force k_m u as the executive is by
// the sensor's), the mounted 1 kg face at u, the contact k_c (u - z)+ between them, RK4 at 1 us.
// The two springs in series alone would give v sqrt(k mu) = 27.39 N (k = 5e4 N/m); the mounted
// body's fast mode (sqrt(2e5 / 1) = 447 rad/s) excited by the first touch adds to it.
TEST(Scenario, ACompliantMountInSeriesWithTheContactThroughTheLoopEqualsTheChainByHand) {
  const std::string file = write(
      "seed002_mounted.yaml",
      seed002Scenario("  mount: {stiffness_N_per_m: [1.0e6, 1.0e6, 1.0e5], stiffness_Nm_per_rad: [1.0e5, 1.0e5, 1.0e5],\n"
                      "          mass_kg: 1.0, inertia_kgm2: [0.01, 0.01, 0.01]}\n"));
  ScenarioSpec spec = loadScenario(file);
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  std::vector<ScenarioResult> results{runScenario(spec, kin, false)};
  const ScenarioResult& r = results[0];
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  // The chain by hand: state (z, z', u, u').
  const double mu = 150.0, mb = 1.0, kc = 1e5, km = 1e5, h = 1e-6;
  std::array<double, 4> x{0.005, -0.010, 0.0, 0.0};
  auto f = [&](const std::array<double, 4>& y) {
    const double fc = kc * std::max(0.0, y[2] - y[0]);  // the contact's push on P (+z) and on the face (-z)
    return std::array<double, 4>{y[1], -km * y[2] / mu, y[3], (-fc - km * y[2]) / mb};
  };
  double peak_mount = 0.0, peak_contact = 0.0;
  for (int n = 0; n < 1500000; ++n) {  // 1.5 s: the approach and the rebound
    const auto k1 = f(x);
    std::array<double, 4> y;
    for (int i = 0; i < 4; ++i) y[i] = x[i] + 0.5 * h * k1[i];
    const auto k2 = f(y);
    for (int i = 0; i < 4; ++i) y[i] = x[i] + 0.5 * h * k2[i];
    const auto k3 = f(y);
    for (int i = 0; i < 4; ++i) y[i] = x[i] + h * k3[i];
    const auto k4 = f(y);
    for (int i = 0; i < 4; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    peak_mount = std::max(peak_mount, std::abs(km * x[2]));
    peak_contact = std::max(peak_contact, kc * std::max(0.0, x[2] - x[0]));
  }
  EXPECT_GT(peak_mount, 0.01 * std::sqrt(5.0e4 * 150.0));  // the series springs' 27.39 N and more
  EXPECT_NEAR(r.quantities.at("peak_buffer_force_N"), peak_mount, 0.01 * peak_mount);
  EXPECT_NEAR(r.quantities.at("peak_true_contact_force_N"), peak_contact, 0.01 * peak_contact);
}

std::string expectConfigError(const std::string& file);

// The seed-002 geometry with a capture latch (contact/capture_latch.h): closing at 10 mm/s, the
// latch closes 2 mm before contact and holds (2e4 N/m, 2.4e3 N s/m: damping ratio 0.7 on the 150 kg
// relative mass; fully held the stretch would stay below v0 / sqrt(k / mu) = 0.87 mm < 2 mm, but the
// locks engage over 30 ms and the mechanisms just touch meanwhile), opens 0.3 s later (the relative
// speed decays by about exp(-0.7 · 11.5 /s · 0.26 s) = 0.12 once held; measured 0.18), and the executive's stop 0.1 s after that
// ends the run in done.
const char* kLatchedCapture =
    "capture:\n"
    "  point_in_A: [0.0, 0.0, 0.05]\n"
    "  point_in_P: [0.0, 0.0, 0.05]\n"
    "  radius_m: 0.002\n"
    "  release_after_s: 0.3\n"
    "  end_after_s: 0.4\n"
    "  latch: {stiffness_N_per_m: 2.0e4, damping_Ns_per_m: 2.4e3, ramp_s: 0.03}\n";

TEST(Scenario, ALatchHoldsFromCaptureAndIsOpenWithZeroForceBeforeTheStop) {
  ScenarioSpec spec = loadScenario(write("latched.yaml", seed002Scenario() + kLatchedCapture));
  ASSERT_TRUE(spec.cfg.plant.latch.enabled);
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  const ScenarioResult r = runScenario(spec, kin, true);
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  EXPECT_EQ(r.final_state, "done");
  ASSERT_TRUE(r.captured);
  EXPECT_NEAR(r.capture_time_s, (0.005 - 0.002) / 0.010, 0.01);  // 5 mm apart at 10 mm/s, within 2 mm
  EXPECT_LT(r.quantities.at("peak_true_contact_force_N"), 2.0);  // held: the impact unlatched is 38.7 N
  EXPECT_GT(r.quantities.at("peak_true_latch_force_N"), 5.0);
  const auto& s = r.series;
  ASSERT_EQ(s.latch_force_N.size(), s.t_s.size());
  int before = 0, held = 0, after = 0;
  for (std::size_t i = 0; i < s.t_s.size(); ++i) {
    const double t = s.t_s[i];
    if (t < r.capture_time_s - 0.005) {
      EXPECT_EQ(s.latch_force_N[i], 0.0) << t;
      ++before;
    } else if (t > r.capture_time_s + 0.005 && t < r.capture_time_s + 0.295) {
      held += s.latch_force_N[i] > 0.0 ? 1 : 0;
    } else if (t > r.capture_time_s + 0.305) {
      EXPECT_EQ(s.latch_force_N[i], 0.0) << t;  // open: exactly no force, to the stop
      ++after;
    }
  }
  EXPECT_GT(before, 290);
  EXPECT_GT(held, 280);
  EXPECT_GT(after, 80);
  // The latch took the closing momentum: the relative speed at the release is far below 10 mm/s.
  for (std::size_t i = 0; i < s.t_s.size(); ++i) {
    if (std::abs(s.t_s[i] - (r.capture_time_s + 0.29)) < 5e-4) {
      EXPECT_LT(std::abs(s.relative_twist[i][2]), 0.0025) << s.t_s[i];  // < 1/4 of the closing speed
    }
  }
}

TEST(Scenario, ALatchThatWouldStillHoldAtTheStopIsRefused) {
  std::string text = seed002Scenario() + kLatchedCapture;
  text.replace(text.find("end_after_s: 0.4"), 16, "end_after_s: 0.3");
  std::string msg = expectConfigError(write("latch1.yaml", text));
  EXPECT_NE(msg.find("latch1.yaml:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("capture.release_after_s"), std::string::npos) << msg;
  EXPECT_NE(msg.find("end_after_s 0.3"), std::string::npos) << msg;
  text = seed002Scenario() + kLatchedCapture;
  text.replace(text.find("  latch: {"), std::string("  latch: {stiffness_N_per_m: 2.0e4, damping_Ns_per_m: 2.4e3, ramp_s: 0.03}\n").size(), "");
  msg = expectConfigError(write("latch2.yaml", text));
  EXPECT_NE(msg.find("capture.release_after_s"), std::string::npos) << msg;
  EXPECT_NE(msg.find("capture.latch"), std::string::npos) << msg;
  text = seed002Scenario() + kLatchedCapture;
  text.replace(text.find("stiffness_N_per_m: 2.0e4"), 24, "stiffness_N_per_m: -1.0");
  msg = expectConfigError(write("latch3.yaml", text));
  EXPECT_NE(msg.find("capture.latch.stiffness_N_per_m"), std::string::npos) << msg;
}

std::string expectConfigError(const std::string& file) {
  try {
    (void)loadScenario(file);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Scenario, AMechanismsMaterialIsRequiredWhereTheLawUsesItAndRefusedElsewhere) {
  // `material` acts only through Hertz's K from eq. 13 (a hertz or hunt_crossley law without a
  // stiffness): required there, refused under a linear law and under a Hertz law with its own K,
  // at the mechanism file's line, naming the key and the law (with where its type key is).
  const std::string mat = "material: {youngs_modulus_Pa: 7.0e10, poisson_ratio: 0.3}\n";
  const std::string plane = "shapes: [{name: plane, type: halfspace}]\n";
  const std::string ball = "shapes: [{name: ball, type: sphere, radius_m: 0.05, pose: {position_m: [0, 0, 0.05]}}]\n";
  write("m_face.yaml", "name: face\n" + mat + plane);
  write("m_face_bare.yaml", "name: face\n" + plane);
  write("m_ball.yaml", "name: ball\n" + mat + ball);
  write("m_ball_bare.yaml", "name: ball\n" + ball);
  const auto scenario = [&](const std::string& name, const std::string& law, const std::string& active, const std::string& passive) {
    std::string text = seed002Scenario();
    const std::string linear = "{type: linear, stiffness_N_per_m: 1.0e5}";
    text.replace(text.find(linear), linear.size(), law);
    text = text.substr(0, text.find("  active: {name: face")) + "  active: {file: " + active + "}\n  passive: {file: " + passive + "}\n";
    return write(name, text);
  };
  // The line of the scenario's contact.law (the law's type key is on it).
  const std::string base = seed002Scenario();
  const auto law_pos = base.find("  law: {type: linear");
  ASSERT_NE(law_pos, std::string::npos);
  const std::string law_at = ":" + std::to_string(1 + std::count(base.begin(), base.begin() + static_cast<long>(law_pos), '\n')) + ":";

  std::string msg = expectConfigError(scenario("mat_linear.yaml", "{type: linear, stiffness_N_per_m: 1.0e5}", "m_face.yaml", "m_ball_bare.yaml"));
  EXPECT_NE(msg.find("m_face.yaml:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("material"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not used by the linear law (" + dir() + "/mat_linear.yaml" + law_at), std::string::npos) << msg;
  EXPECT_NE(msg.find("contact.law.type"), std::string::npos) << msg;

  msg = expectConfigError(scenario("mat_hertz_k.yaml", "{type: hertz, stiffness: 1.0e9}", "m_face_bare.yaml", "m_ball.yaml"));
  EXPECT_NE(msg.find("m_ball.yaml:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not used by the hertz law with a stiffness"), std::string::npos) << msg;

  msg = expectConfigError(scenario("mat_hc.yaml", "{type: hunt_crossley, alpha_s_per_m: 0.1}", "m_face.yaml", "m_ball_bare.yaml"));
  EXPECT_NE(msg.find("m_ball_bare.yaml:1:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("material: missing: the hunt_crossley law"), std::string::npos) << msg;
  EXPECT_NE(msg.find("mat_hc.yaml" + law_at), std::string::npos) << msg;

  // Where they act, both materials are read (and reach eq. 13's K).
  const ScenarioSpec ok = loadScenario(scenario("mat_hertz.yaml", "{type: hertz}", "m_face.yaml", "m_ball.yaml"));
  EXPECT_EQ(ok.cfg.plant.geometric.active.material.youngs_modulus_Pa, 7.0e10);
  EXPECT_EQ(ok.cfg.plant.geometric.passive.material.poisson_ratio, 0.3);
  // And without them a linear or stiff Hertz law loads (the materials' defaults never act).
  (void)loadScenario(scenario("bare_linear.yaml", "{type: linear, stiffness_N_per_m: 1.0e5}", "m_face_bare.yaml", "m_ball_bare.yaml"));
  (void)loadScenario(scenario("bare_hertz_k.yaml", "{type: hertz, stiffness: 1.0e9}", "m_face_bare.yaml", "m_ball_bare.yaml"));
  // A shape's curvature_radius_m likewise acts only through eq. 13's K (review, session 9):
  // refused under a linear law at the shape's line, naming the key; read under a Hertz law
  // without a stiffness, where it replaces the sphere's own radius in K.
  write("m_ball_curved.yaml", "name: ball\n" + mat +
                                  "shapes: [{name: ball, type: sphere, radius_m: 0.05, curvature_radius_m: 0.2, pose: {position_m: [0, 0, 0.05]}}]\n");
  write("m_ball_curved_bare.yaml",
        "name: ball\nshapes: [{name: ball, type: sphere, radius_m: 0.05, curvature_radius_m: 0.2, pose: {position_m: [0, 0, 0.05]}}]\n");
  msg = expectConfigError(scenario("curv_linear.yaml", "{type: linear, stiffness_N_per_m: 1.0e5}", "m_face_bare.yaml", "m_ball_curved_bare.yaml"));
  EXPECT_NE(msg.find("m_ball_curved_bare.yaml:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("curvature_radius_m: not used by the linear law"), std::string::npos) << msg;
  const ScenarioSpec curved = loadScenario(scenario("curv_hertz.yaml", "{type: hertz}", "m_face.yaml", "m_ball_curved.yaml"));
  EXPECT_EQ(curved.cfg.plant.geometric.passive.shapes.at(0).curvature_radius_m, 0.2);
}

TEST(Scenario, BadKeysAreRefusedWithFileLineAndKey) {
  std::string text = seed002Scenario("  bogus_key: 1\n");
  std::string msg = expectConfigError(write("bad1.yaml", text));
  EXPECT_NE(msg.find("bad1.yaml:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("contact.bogus_key"), std::string::npos) << msg;

  text = seed002Scenario();
  text.replace(text.find("type: linear"), 12, "type: plastic");
  msg = expectConfigError(write("bad2.yaml", text));
  EXPECT_NE(msg.find("contact.law.type"), std::string::npos) << msg;

  text = seed002Scenario();
  text.replace(text.find("radius_m: 0.05"), 14, "radius_m: -0.05");
  msg = expectConfigError(write("bad3.yaml", text));
  EXPECT_NE(msg.find("radius_m"), std::string::npos) << msg;

  text = seed002Scenario("", "figures:\n  - {quantity: peak_contact_force_N, max: 1.0, min: 0.0, source: x}\n");
  msg = expectConfigError(write("bad4.yaml", text));
  EXPECT_NE(msg.find("exactly one of"), std::string::npos) << msg;

  text = seed002Scenario("", "figures:\n  - {quantity: capture_time_s, max: 1.0, source: x}\n");
  msg = expectConfigError(write("bad5.yaml", text));
  EXPECT_NE(msg.find("capture"), std::string::npos) << msg;

  // A mechanism file that names a mesh that is not there.
  write("mech.yaml", "name: hull\n"
                     "shapes: [{name: shell, type: mesh, file: missing.stl}]\n");
  text = seed002Scenario();
  const auto a = text.find("  passive: {name: ball");
  text = text.substr(0, a) + "  passive: {file: mech.yaml}\n";
  msg = expectConfigError(write("bad6.yaml", text));
  EXPECT_NE(msg.find("missing.stl"), std::string::npos) << msg;
  EXPECT_NE(msg.find("hull.shell"), std::string::npos) << msg;

  // A rig key override that does not exist.
  text = seed002Scenario();
  text.replace(text.find("source: test\n"), 13, "source: test\nset: [\"compensation.nope=1\"]\n");
  msg = expectConfigError(write("bad7.yaml", text));
  EXPECT_NE(msg.find("compensation.nope"), std::string::npos) << msg;

  // The scenario's interference check: its keys are checked as executive.safety.interference's.
  text = seed002Scenario("", "interference: {min_clearance_m: 0.02, leg_radius_m: 0.03, mechanisms: true,\n"
                             "  top_plate: {radius_m: 0.65, thickness_m: 0.04, opening_radius_m: 0.65},\n"
                             "  base_plate: {radius_m: 1.05, thickness_m: 0.05}}\n");
  msg = expectConfigError(write("bad8.yaml", text));
  EXPECT_NE(msg.find("bad8.yaml:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("interference.top_plate.opening_radius_m"), std::string::npos) << msg;
  EXPECT_NE(msg.find("opening_radius_m < radius_m"), std::string::npos) << msg;

  // With the scenario's own interference block an override of the rig's would not act: refused.
  const std::string with_check = write(
      "ok_check.yaml", seed002Scenario("", "interference: {min_clearance_m: 0.02, leg_radius_m: 0.03,\n"
                                           "  top_plate: {radius_m: 0.65, thickness_m: 0.04}, base_plate: {radius_m: 1.05, thickness_m: 0.05}}\n"));
  try {
    (void)loadScenario(with_check, {"executive.safety.interference.min_clearance_m=0.05"});
    ADD_FAILURE() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("the scenario file gives the interference check itself"), std::string::npos) << e.what();
  }

  // An override of a section the scenario replaces would not act: refused.
  try {
    (void)loadScenario(write("ok.yaml", seed002Scenario()), {"spacecraft.passive.mass_kg=200"});
    ADD_FAILURE() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("the scenario file gives the rig's spacecraft section"), std::string::npos) << e.what();
  }
}

// A scenario's interference block replaces the whole of the rig's: a rig with a frame shape and a
// top plate opening, a scenario block with neither (nor mechanisms) leaves none of them.
TEST(Scenario, TheScenariosInterferenceBlockReplacesTheRigsWhole) {
  const std::string rig = write("rig_with_check.yaml",
                                "include: " + kRig + "\nexecutive:\n  safety:\n    interference:\n"
                                "      min_clearance_m: 0.03\n      leg_radius_m: 0.04\n"
                                "      top_plate: {radius_m: 0.6, thickness_m: 0.03, opening_radius_m: 0.1}\n"
                                "      base_plate: {radius_m: 1.0, thickness_m: 0.04}\n"
                                "      frame: {shapes: [{name: post, type: sphere, radius_m: 0.05, pose: {position_m: [2, 0, 0]}}]}\n");
  std::string text = seed002Scenario();
  text.replace(text.find("rig: " + kRig), 5 + kRig.size(), "rig: " + rig);
  const ScenarioSpec rig_only = loadScenario(write("check_rig_only.yaml", text));
  const auto& a = rig_only.cfg.executive.safety;
  ASSERT_TRUE(a.interference);  // the rig's check, as given
  EXPECT_EQ(a.frame_shapes.size(), 1u);
  EXPECT_EQ(a.top_plate_opening_radius_m, 0.1);
  EXPECT_EQ(a.min_clearance_m, 0.03);
  const ScenarioSpec own = loadScenario(write(
      "check_own.yaml", text + "interference: {min_clearance_m: 0.02, leg_radius_m: 0.03,\n"
                               "  top_plate: {radius_m: 0.65, thickness_m: 0.04}, base_plate: {radius_m: 1.05, thickness_m: 0.05}}\n"));
  const auto& b = own.cfg.executive.safety;
  EXPECT_TRUE(b.interference);
  EXPECT_TRUE(b.frame_shapes.empty());
  EXPECT_FALSE(b.interference_mechanisms);
  EXPECT_EQ(b.top_plate_opening_radius_m, 0.0);
  EXPECT_EQ(b.min_clearance_m, 0.02);
  EXPECT_EQ(b.leg_radius_m, 0.03);
  EXPECT_EQ(b.top_plate_radius_m, 0.65);
}

TEST(Scenario, FiguresAreJudgedAsPublished) {
  auto result = [](const std::string& id, double force) {
    ScenarioResult r;
    r.id = id;
    r.quantities["peak_contact_force_N"] = force;
    r.quantities["captured"] = 1.0;
    return r;
  };
  std::vector<ScenarioResult> rs{result("frontal", 200.0), result("oblique", 290.0)};
  Figure near{"peak_contact_force_N", Figure::Kind::kNear, 280.0, 0.05, "", "seed"};
  Figure gt{"peak_contact_force_N", Figure::Kind::kGreaterThan, 0.0, 0.0, "frontal", "seed"};
  Figure gt_missing{"peak_contact_force_N", Figure::Kind::kGreaterThan, 0.0, 0.0, "nowhere", "seed"};
  Figure captured{"captured", Figure::Kind::kTrue, 0.0, 0.0, "", "seed"};
  Figure max{"peak_contact_force_N", Figure::Kind::kMax, 250.0, 0.0, "", "seed"};
  for (const Figure& f : {near, gt, gt_missing, captured, max}) {
    FigureOutcome o;
    o.figure = f;
    rs[1].figures.push_back(o);
  }
  judgeFigures(rs);
  const auto& f = rs[1].figures;
  EXPECT_TRUE(f[0].passed) << f[0].text;   // 290 within 5 % of 280
  EXPECT_TRUE(f[1].passed) << f[1].text;   // 290 > 200
  EXPECT_FALSE(f[2].passed);
  EXPECT_FALSE(f[2].judged);  // its partner "nowhere" did not run
  EXPECT_NE(f[2].text.find("NOT CHECKED"), std::string::npos);
  EXPECT_TRUE(f[3].passed);
  EXPECT_FALSE(f[4].passed);
  EXPECT_NE(f[4].text.find("FAIL"), std::string::npos);
  EXPECT_FALSE(rs[1].passed);  // f[4] failed
  EXPECT_TRUE(rs[0].passed);  // no figures, no fault
}

TEST(Scenario, AComparisonWhosePartnerDidNotRunIsNotCheckedAndDoesNotDecide) {
  // The oblique scenario alone (as `dockhil scenario run seed000_oblique.yaml` and every campaign
  // run give it): its "greater than frontal" figure cannot be judged, and its other figures,
  // all passing, decide the result. A figure that does fail still fails the result.
  auto oblique = [](double force, double max_N) {
    ScenarioResult r;
    r.id = "oblique";
    r.quantities["peak_contact_force_N"] = force;
    for (const Figure& f : {Figure{"peak_contact_force_N", Figure::Kind::kGreaterThan, 0.0, 0.0, "frontal", "seed"},
                            Figure{"peak_contact_force_N", Figure::Kind::kMax, max_N, 0.0, "", "seed"}}) {
      FigureOutcome o;
      o.figure = f;
      r.figures.push_back(o);
    }
    return r;
  };
  std::vector<ScenarioResult> alone{oblique(290.0, 300.0)};
  judgeFigures(alone);
  EXPECT_FALSE(alone[0].figures[0].judged);
  EXPECT_FALSE(alone[0].figures[0].passed);
  EXPECT_NE(alone[0].figures[0].text.find("NOT CHECKED"), std::string::npos) << alone[0].figures[0].text;
  EXPECT_NE(alone[0].figures[0].text.find("not run in this batch"), std::string::npos) << alone[0].figures[0].text;
  EXPECT_TRUE(alone[0].figures[1].judged);
  EXPECT_TRUE(alone[0].passed);
  EXPECT_EQ(toJsonValue(alone[0], false)["figures"][0]["judged"], false);
  std::vector<ScenarioResult> failing{oblique(290.0, 250.0)};  // 290 N over a 250 N limit
  judgeFigures(failing);
  EXPECT_FALSE(failing[0].passed);
  // The partner ran but has no such value: a measurement is missing, which is a failure.
  ScenarioResult frontal;
  frontal.id = "frontal";
  std::vector<ScenarioResult> both{oblique(290.0, 300.0), frontal};
  judgeFigures(both);
  EXPECT_TRUE(both[0].figures[0].judged);
  EXPECT_FALSE(both[0].passed);
  both[1].quantities["peak_contact_force_N"] = 200.0;
  judgeFigures(both);
  EXPECT_TRUE(both[0].figures[0].passed) << both[0].figures[0].text;  // 290 > 200
  EXPECT_TRUE(both[0].passed);
  // This run has no value (e.g. no capture for a capture time) and the partner did not run: a
  // failure of this run's, not a comparison left open (review of session 9: it read NOT CHECKED
  // and PASS alone, FAIL with the partner in the batch).
  ScenarioResult none = oblique(290.0, 300.0);
  none.quantities.clear();
  none.figures.pop_back();
  std::vector<ScenarioResult> missing{none};
  judgeFigures(missing);
  EXPECT_TRUE(missing[0].figures[0].judged);
  EXPECT_FALSE(missing[0].figures[0].passed);
  EXPECT_FALSE(missing[0].passed);
  EXPECT_NE(missing[0].figures[0].text.find("n/a ("), std::string::npos) << missing[0].figures[0].text;
  EXPECT_NE(missing[0].figures[0].text.find("FAIL"), std::string::npos) << missing[0].figures[0].text;
}

TEST(Scenario, InterferenceCheckStopsTheExecutiveNamingTheParts) {
  // The reference run with executive.safety.interference: a plausible clearance leaves it
  // unchanged, an impossible one (0.5 m) stops it at the first commanded pose.
  std::ifstream in(kRig);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string anchor = "    overrun_fault_streak: 10\n";
  auto run = [&](const char* clearance) {
    std::string t = ss.str();
    t.replace(t.find(anchor), anchor.size(),
              anchor + "    interference: {min_clearance_m: " + clearance +
                  ", leg_radius_m: 0.03, top_plate: {radius_m: 0.65, thickness_m: 0.04}, base_plate: {radius_m: 1.05, thickness_m: 0.05}}\n");
    const auto p = std::filesystem::path(kRig).parent_path() / ("interference_run_" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(p) << t;
    config::RigConfig cfg = config::loadRigConfig(p.string());
    std::filesystem::remove(p);
    const model::StewartGeometry g = config::loadPlatform(cfg);
    config::resolveMounting(cfg, g);
    const model::StewartKinematics kin(g);
    return runValidation(cfg, kin, false);
  };
  const RunResult fine = run("0.02");
  EXPECT_TRUE(fine.passed) << fine.failure;
  EXPECT_NEAR(fine.metrics.rebound, 1.000122, 1e-6);
  const RunResult stopped = run("0.5");
  EXPECT_TRUE(stopped.rig_fault);
  EXPECT_NE(stopped.failure.find("interference: leg"), std::string::npos) << stopped.failure;
  EXPECT_NE(stopped.failure.find("below 0.5000 m"), std::string::npos) << stopped.failure;
}

TEST(Scenario, TheMountedMechanismsInTheInterferenceCheckLeaveTheDockingRunAlone) {
  // seed 000 frontal with the mechanisms in the executive's interference check: the two mated
  // mechanisms are never checked against each other, the legs and plates stay clear of them, so
  // the run ends exactly as without the check; a clearance the mechanism cannot keep from a
  // frame post beside the passive mechanism stops it at the first commanded pose, naming both.
  ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed000_frontal.yaml");
  spec.cfg.scenario.duration_s = 0.3;
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  ASSERT_TRUE(spec.cfg.executive.safety.interference_mechanisms);  // the shipped file's own check
  spec.cfg.executive.safety.interference = false;
  const ScenarioResult plain = runScenario(spec, kin, false);
  EXPECT_EQ(plain.quantities.count("min_clearance_m"), 0u);
  spec.cfg.executive.safety.interference = true;
  spec.cfg.executive.safety.interference_mechanisms = true;
  spec.cfg.executive.safety.min_clearance_m = 0.02;
  const ScenarioResult checked = runScenario(spec, kin, false);
  EXPECT_EQ(checked.failure, plain.failure);
  EXPECT_EQ(checked.final_state, plain.final_state);
  auto without_clearance = checked.quantities;
  ASSERT_EQ(without_clearance.erase("min_clearance_m"), 1u);
  EXPECT_EQ(without_clearance, plain.quantities);
  // Its smallest clearance is the legs' own (leg 4 and 5, as the reference run's), not a mechanism's.
  EXPECT_EQ(checked.min_clearance_parts, "leg4 and leg5");
  EXPECT_GT(checked.quantities.at("min_clearance_m"), 0.1);
  // A post of the frame 0.1 m beside the passive mechanism's matching surface (0.3 m square,
  // 10 mm thick behind P's plane z = 0, so its mid-plane at A's z = 0.055 at the start pose
  // P = A + 0.05 z), a clearance of 0.12 m (the legs' own pairs keep 0.148 m).
  contact::ShapeSpec post;
  post.name = "post";
  post.type = contact::ShapeType::kSphere;
  post.radius_m = 0.01;
  post.pose.position_m = spec.cfg.plant.A_in_base * model::Vec3(0.26, 0.0, 0.055);
  spec.cfg.executive.safety.frame_shapes.push_back(post);
  spec.cfg.executive.safety.min_clearance_m = 0.12;
  const ScenarioResult stopped = runScenario(spec, kin, false);
  EXPECT_NE(stopped.failure.find("interference: frame.post and three-jaw-passive.matching_surface"), std::string::npos)
      << stopped.failure;
  // By hand: the post's centre in P (yawed 5 deg) is at x = 0.26 cos 5 deg, 0.15 from the
  // surface's edge, less the post's radius: 0.0990 m.
  const double by_hand = 0.26 * std::cos(5.0 * M_PI / 180.0) - 0.15 - 0.01;
  std::ostringstream want;
  want << std::fixed << std::setprecision(4) << by_hand << " m apart";
  EXPECT_NE(stopped.failure.find(want.str()), std::string::npos) << stopped.failure;
}

// The tick that latches a fault sends no command, but its F/T sample was read: it belongs to the
// run it ends. Seed 000 frontal stops on a leg limit at the impact; the force measured on
// that tick is the impact's, and the plant's own contact force (the truth series, which the
// executive never reads) is the reference: the sensor's sample on the fault tick is the true
// force one period earlier (the reference sensor's 1 ms latency), within the sensor's noise.
// Before, the tick was dropped and the run reported a peak of 0.1 N.
TEST(Scenario, TheForceMeasuredOnTheFaultTickIsInTheRunsFigures) {
  ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed000_frontal.yaml");
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  const ScenarioResult r = runScenario(spec, kin, true);
  // The leg limit the impact trips (leg acceleration since the 66.7 kg passive; leg velocity before).
  ASSERT_TRUE(r.rig_fault);
  ASSERT_NE(r.failure.find("leg_"), std::string::npos) << r.failure;
  const auto& ser = r.series;
  const std::size_t n = ser.wrench.size();
  ASSERT_GE(n, 3u);
  ASSERT_EQ(ser.true_force_N.size(), n);
  const auto norm3 = [](const auto& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); };
  const double measured_last = norm3(ser.wrench[n - 1]);
  const double true_before = norm3(ser.true_force_N[n - 2]);
  EXPECT_GT(true_before, 10.0);  // the impact had begun a tick before the fault
  EXPECT_NEAR(measured_last, true_before, 0.5);
  double largest = 0.0;
  for (const auto& w : ser.wrench) largest = std::max(largest, norm3(w));
  EXPECT_DOUBLE_EQ(r.quantities.at("peak_contact_force_N"), largest);
  EXPECT_NEAR(r.quantities.at("peak_contact_force_N"), true_before, 0.5);
  EXPECT_GE(r.quantities.at("peak_true_contact_force_N"), norm3(ser.true_force_N[n - 1]));
}

TEST(Scenario, ShippedScenarioFilesLoad) {
  for (const char* name : {"seed001_condition1", "seed001_condition2", "seed001_condition3", "seed001_condition4",
                           "seed000_frontal", "seed000_oblique"}) {
    const std::string file = std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml";
    ScenarioSpec spec = loadScenario(file);
    EXPECT_EQ(spec.id, name);
    EXPECT_EQ(spec.cfg.plant.contact_model, model::ContactModel::kGeometric);
    EXPECT_FALSE(spec.figures.empty());
    EXPECT_TRUE(contact::GeometricContact(spec.cfg.plant.geometric).allocationFree()) << name;
  }
}

}  // namespace
}  // namespace dockhil::validation

namespace dockhil::validation {
namespace {

TEST(Scenario, BadSeriesBuffersAreRefusedWithFileLineAndKey) {
  // The active face on a buffer that names a shape it does not have, then one in the passive.
  std::string text = seed002Scenario();
  text.replace(text.find("shapes: [{name: plane, type: halfspace}]}"), 41,
               "shapes: [{name: plane, type: halfspace}],\n"
               "           buffer: {shapes: [head], stiffness_N_per_m: 5.0e4, mass_kg: 0.5, stroke_m: 0.05}}");
  std::string msg = expectConfigError(write("badbuf1.yaml", text));
  EXPECT_NE(msg.find("badbuf1.yaml:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("contact.active.buffer.shapes"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no shape named 'head'"), std::string::npos) << msg;

  text = seed002Scenario();
  text.replace(text.find("shapes: [{name: plane, type: halfspace}]}"), 41,
               "shapes: [{name: plane, type: halfspace}],\n"
               "           buffer: {shapes: [plane], stiffness_N_per_m: 0.0, mass_kg: 0.5, stroke_m: 0.05}}");
  msg = expectConfigError(write("badbuf2.yaml", text));
  EXPECT_NE(msg.find("contact.active.buffer.stiffness_N_per_m"), std::string::npos) << msg;

  text = seed002Scenario();
  const std::string ball = "pose: {position_m: [0, 0, 0.05]}}]}";
  text.replace(text.find(ball), ball.size(),
               "pose: {position_m: [0, 0, 0.05]}}],\n"
               "            buffer: {shapes: [ball], stiffness_N_per_m: 5.0e4, mass_kg: 0.5, stroke_m: 0.05}}");
  msg = expectConfigError(write("badbuf3.yaml", text));
  EXPECT_NE(msg.find("only modelled in the active mechanism"), std::string::npos) << msg;

  // A moving part so light that the explicit contact push at the plant's 1e-4 s sub-step is
  // unstable: h sqrt(k_contact / m) >= 2 is refused at the buffer's mass_kg with the numbers.
  text = seed002Scenario();
  text.replace(text.find("shapes: [{name: plane, type: halfspace}]}"), 41,
               "shapes: [{name: plane, type: halfspace}],\n"
               "           buffer: {shapes: [plane], stiffness_N_per_m: 5.0e4, mass_kg: 1.0e-9, stroke_m: 0.05}}");
  msg = expectConfigError(write("badbuf4.yaml", text));
  EXPECT_TRUE(std::regex_search(msg, std::regex("badbuf4\\.yaml:[0-9]+:[0-9]+: contact\\.active\\.buffer\\.mass_kg"))) << msg;
  EXPECT_NE(msg.find("unstable at the plant's sub-step h = 0.0001 s"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(must be < 2)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("buffer.mass_kg 1e-09 kg"), std::string::npos) << msg;
}

TEST(Scenario, BadCompliantMountsAreRefusedWithFileLineAndKey) {
  const std::string ok =
      "  mount: {stiffness_N_per_m: [1000, 1000, 1000], stiffness_Nm_per_rad: [100, 100, 100],\n"
      "          mass_kg: 5.0, inertia_kgm2: [0.05, 0.05, 0.05]}\n";
  // A body so light that the explicit contact coupling at the sensor's force range (1e5 N/m here,
  // undamped) is unstable: h sqrt(k / m) = 1e-4 sqrt(1e5 / 1e-4) = 3.16 (the lever's r² / I adds
  // little on 1 / m = 1e4), the mount's own 1e-4 sqrt(1000 / 1e-4) = 0.32, together 3.18 >= 2.
  std::string text = seed002Scenario(
      "  mount: {stiffness_N_per_m: [1000, 1000, 1000], stiffness_Nm_per_rad: [100, 100, 100],\n"
      "          mass_kg: 1.0e-4, inertia_kgm2: [0.05, 0.05, 0.05]}\n");
  std::string msg = expectConfigError(write("badmount1.yaml", text));
  EXPECT_TRUE(std::regex_search(msg, std::regex("badmount1\\.yaml:[0-9]+:[0-9]+: contact\\.mount\\.mass_kg"))) << msg;
  EXPECT_NE(msg.find("unstable at its step h = 0.0001 s"), std::string::npos) << msg;
  EXPECT_NE(msg.find("h omega 3.17"), std::string::npos) << msg;
  EXPECT_NE(msg.find("the mount's own 0.3162"), std::string::npos) << msg;
  EXPECT_NE(msg.find("on the mounted body 3.16"), std::string::npos) << msg;
  // ... and stable with 10 steps of the mount per sub-step (0.32).
  text = seed002Scenario(
      "  mount: {stiffness_N_per_m: [1000, 1000, 1000], stiffness_Nm_per_rad: [100, 100, 100],\n"
      "          mass_kg: 1.0e-4, inertia_kgm2: [0.05, 0.05, 0.05], substeps: 10}\n");
  EXPECT_NO_THROW((void)loadScenario(write("okmount.yaml", text), {}));
  // Not a rigid body's inertia; a stiffness that is not positive; a key it does not have.
  text = seed002Scenario(ok.substr(0, ok.find("inertia_kgm2")) + "inertia_kgm2: [0.01, 0.01, 0.05]}\n");
  msg = expectConfigError(write("badmount2.yaml", text));
  EXPECT_NE(msg.find("contact.mount.inertia_kgm2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("triangle inequality"), std::string::npos) << msg;
  text = seed002Scenario("  mount: {stiffness_N_per_m: [1000, 0, 1000], stiffness_Nm_per_rad: [100, 100, 100],\n"
                         "          mass_kg: 5.0, inertia_kgm2: [0.05, 0.05, 0.05]}\n");
  msg = expectConfigError(write("badmount3.yaml", text));
  EXPECT_NE(msg.find("contact.mount.stiffness_N_per_m"), std::string::npos) << msg;
  text = seed002Scenario(ok.substr(0, ok.size() - 2) + ", damping: 3}\n");
  msg = expectConfigError(write("badmount4.yaml", text));
  EXPECT_NE(msg.find("damping"), std::string::npos) << msg;
  text = seed002Scenario(ok.substr(0, ok.size() - 2) + ", substeps: 0}\n");
  msg = expectConfigError(write("badmount5.yaml", text));
  EXPECT_NE(msg.find("contact.mount.substeps"), std::string::npos) << msg;
}

}  // namespace
}  // namespace dockhil::validation

namespace dockhil::validation {
namespace {

// Seed 001's receiving cone (config/scenarios/mechanisms/seed001_drogue.yaml) against the sliding
// load computed by hand. A head sliding down a straight frictionless wall of half-angle beta (wall
// to axis) under the thrust T on the active body (m1; passive m2, mu = m1 m2 / (m1 + m2),
// a0 = T / m1): the wall's normal force N slows the closing by N sin(beta) / mu and pushes the
// head towards the axis by N cos(beta) / mu; staying on the wall (lateral rate = tan(beta) x the
// closing rate) needs N = mu a0 sin(beta) = T m2 / (m1 + m2) sin(beta): 93.3 N at 30 deg (a head
// held against the wall, carrying the passive along, would need T m2 / (m1 + m2) / sin(beta) =
// 373 N). Here the relative motion is integrated by hand (semi-implicit Euler, 0.1 ms) with the
// shipped cone, the scenario's masses, thrust and law stiffness (friction off; the buffer off, as
// its static share along the axis is the same; damping added so that the start settles), the head
// on the centre line of one of the cone's 128 facets (whose half-angle is beta' with
// tan(beta') = tan(beta) cos(pi / 128)). Translation only: the reduced mass is the same across and
// along the axis.
using model::Pose;
using model::Twist;
using model::Vec3;

TEST(Scenario, Seed001HeadSlidingDownTheDroguePressesWithTheThrustsShareOfItsWall) {
  ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition1.yaml");
  contact::GeometricContactParams p = spec.cfg.plant.geometric;
  const double m1 = spec.cfg.active.mass_kg, m2 = spec.cfg.passive.mass_kg, T = spec.cfg.active.thrust_N.z();
  const double mu = m1 * m2 / (m1 + m2), a0 = T / m1;
  const contact::ShapeSpec* cone = nullptr;
  for (const auto& s : p.passive.shapes) {
    if (s.name == "cone") cone = &s;
  }
  ASSERT_NE(cone, nullptr);
  ASSERT_EQ(p.active.shapes.size(), 1u);
  const double rs = p.active.shapes[0].radius_m;
  const Vec3 head_in_A = p.active.shapes[0].pose.position_m;
  const double beta = std::atan((cone->radius_m - cone->throat_radius_m) / cone->length_m);
  EXPECT_NEAR(beta * 180.0 / M_PI, 30.0, 1e-3);  // docs/scenarios.md: the chosen half-angle
  const double half_sector = M_PI / cone->segments;
  const double beta_f = std::atan(std::tan(beta) * std::cos(half_sector));
  const double N_expected = mu * a0 * std::sin(beta_f);
  EXPECT_NEAR(N_expected, 93.3, 0.1);

  p.active.buffer = contact::SeriesBuffer{};
  p.law.friction_mu = 0.0;
  p.law.damping_Ns_per_m = 2.0 * std::sqrt(p.law.stiffness * mu);
  contact::GeometricContact gc(p);

  // The head touching the facet's centre line (azimuth pi / 128) 60 mm into the cone, sliding
  // towards the throat at 0.05 m/s along the wall; P's pose in A is a translation p.
  const double z_mouth = cone->pose.position_m.z(), z0 = z_mouth + 0.06;
  const double rho_wall = (cone->radius_m - std::tan(beta) * (z0 - z_mouth)) * std::cos(half_sector);
  const double rho_c = rho_wall - rs / std::cos(beta_f);
  const Vec3 radial(std::cos(half_sector), std::sin(half_sector), 0.0);
  const Vec3 head_in_P = rho_c * radial + z0 * Vec3::UnitZ();
  Vec3 pos = head_in_A - head_in_P;
  Vec3 vel = 0.05 * (std::tan(beta_f) * radial - Vec3::UnitZ());  // p' = -(head's rate in P)
  const double h = 1e-4;
  Vec3 F = Vec3::Zero();
  int steps_in_contact = 0;
  const int steps = 2500;  // 0.25 s: 8 time constants of the critically damped approach
  for (int k = 0; k < steps; ++k) {
    Pose P_in_A;
    P_in_A.position_m = pos;
    Twist tw;
    tw.linear_mps = vel;
    const contact::ContactState& st = gc.evaluate(k * h, P_in_A, tw);
    F = st.on_active_in_A.force_N;
    if (st.num_points > 0) ++steps_in_contact;
    const Vec3 acc = -a0 * Vec3::UnitZ() - F / mu;
    vel += h * acc;
    pos += h * vel;
  }
  EXPECT_EQ(steps_in_contact, steps);
  // Still on the straight wall, short of the throat.
  const double head_z_in_P = (head_in_A - pos).z();
  EXPECT_LT(head_z_in_P, z_mouth + cone->length_m - 0.02);
  // The force on the active head: N (-cos(beta') radial - sin(beta') z).
  EXPECT_NEAR(F.norm(), N_expected, 1e-3 * N_expected);
  EXPECT_NEAR(-F.z() / F.norm(), std::sin(beta_f), 1e-3);
  EXPECT_NEAR(-F.dot(radial) / F.norm(), std::cos(beta_f), 1e-3);
  EXPECT_LT(N_expected, 250.0);  // seed 001 §4's collision-force bound is above the sliding share
}

}  // namespace
}  // namespace dockhil::validation

namespace dockhil::validation {
namespace {

// Seed 001's four conditions end in order: captured, then the executive's stop brakes, centres
// the probe on the drogue's axis, backs the drogue out along it (rigs/seed001.yaml:
// executive.motion.separation_m 0.05 m) and returns home, with no fault. Checked against the
// plant's truth, which the executive never reads: the distance between the two mechanisms (the
// FCL gap query) stays > 0 from the centring to the end of the return home, no contact force in
// those phases, the probe's capture point on the drogue's axis when the separation starts, the
// drogue moved by separation_m along its own axis and nothing across it, and the measured force
// of the whole stop far below the sensor's 2000 N range (before: 2000 N, saturated, 0.9 s into
// the return home of conditions 2-4).
using model::Vec3;

TEST(Scenario, Seed001RunsSeparateTheProbeFromTheDrogueBeforeTheReturnHome) {
  for (int c = 1; c <= 4; ++c) {
    SCOPED_TRACE("condition " + std::to_string(c));
    ScenarioSpec spec =
        loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition" + std::to_string(c) + ".yaml");
    const double d = spec.cfg.executive.motion.separation_m;
    ASSERT_GT(d, 0.0);
    const model::StewartGeometry g = resolveScenario(spec);
    const model::StewartKinematics kin(g);
    std::vector<ScenarioResult> rs{runScenario(spec, kin, true)};
    judgeFigures(rs);
    const ScenarioResult& r = rs[0];
    EXPECT_TRUE(r.failure.empty()) << r.failure;
    EXPECT_EQ(r.final_state, "done");
    EXPECT_TRUE(r.captured);
    EXPECT_TRUE(r.passed);  // every published figure, and no fault
    // The shipped file checks the mechanisms' interference, the drogue's socket in the top
    // plate's opening: the probe head comes closest to the plate's rim of the opening and keeps
    // the clearance (a solid plate is the test below).
    EXPECT_TRUE(spec.cfg.executive.safety.interference_mechanisms);
    EXPECT_GT(spec.cfg.executive.safety.top_plate_opening_radius_m, 0.0);
    ASSERT_EQ(r.quantities.count("min_clearance_m"), 1u);
    EXPECT_GE(r.quantities.at("min_clearance_m"), spec.cfg.executive.safety.min_clearance_m);
    EXPECT_EQ(r.min_clearance_parts, "top_plate and probe.head");
    const auto& s = r.series;
    ASSERT_FALSE(s.stop_t_s.empty());
    ASSERT_EQ(s.stop_gap_m.size(), s.stop_t_s.size());
    ASSERT_EQ(s.stop_true_P_in_A.size(), s.stop_t_s.size());
    auto pose = [&](std::size_t i) {
      const auto& a = s.stop_true_P_in_A[i];
      return model::Pose{Vec3(a[0], a[1], a[2]), model::Quat(a[3], a[4], a[5], a[6])};
    };
    // The phases in order: brake (1), centre (3), separate (2), home (0).
    const int order[] = {1, 3, 2, 0};
    std::size_t k = 0, sep_begin = 0, home_begin = 0;
    double peak_measured = 0.0, peak_true = 0.0, min_gap = 1e9;
    for (std::size_t i = 0; i < s.stop_t_s.size(); ++i) {
      if (s.stop_phase[i] != order[k]) {
        ++k;
        ASSERT_LT(k, 4u);
        ASSERT_EQ(s.stop_phase[i], order[k]) << s.stop_t_s[i];
        if (order[k] == 2) sep_begin = i;
        if (order[k] == 0) home_begin = i;
      }
      const auto& w = s.stop_wrench[i];
      peak_measured = std::max(peak_measured, Vec3(w[0], w[1], w[2]).norm());
      if (order[k] != 1) {  // from the centring on
        const auto& f = s.stop_true_force_N[i];
        peak_true = std::max(peak_true, Vec3(f[0], f[1], f[2]).norm());
        min_gap = std::min(min_gap, s.stop_gap_m[i]);
      }
    }
    ASSERT_EQ(k, 3u);
    EXPECT_GT(min_gap, 0.002);   // the throat's clearance is 5 mm, the head centred in it
    // Apart: no contact force; what the active feels is the buffer's moving part settling
    // (0.3 mN in condition 1, 0 in the others).
    EXPECT_LT(peak_true, 0.01);
    EXPECT_LT(peak_measured, 5.0);  // sensor noise and quantum only (range 2000 N)
    EXPECT_GT(s.stop_gap_m[home_begin], 0.01);  // out of the throat when the return home begins
    // The centring put the capture point of A on P's axis (plant truth), within 0.3 mm.
    const Vec3 q_in_P = pose(sep_begin).inverse() * spec.capture.point_in_A;
    EXPECT_LT((q_in_P - spec.capture.point_in_P).head<2>().norm(), 3e-4);
    // The separation: P moved by d along its own +z, nothing across it and no turn.
    const model::Pose step = pose(sep_begin).inverse() * pose(home_begin);
    EXPECT_NEAR(step.position_m.z(), d, 3e-4);
    EXPECT_LT(step.position_m.head<2>().norm(), 3e-4);
    EXPECT_LT(model::rotationVector(step.orientation).norm(), 1e-4);
    // The legs' targets over the stop, by finite differences at the loop period: within the
    // URDF's velocity limit and the configured acceleration limit (each phase is designed for
    // half of it; the brake from condition 1's 0.48 m/s is the hardest).
    const double T = spec.cfg.period_s;
    double v_peak = 0.0, a_peak = 0.0;
    for (std::size_t i = 2; i < s.stop_leg_target_m.size(); ++i) {
      for (std::size_t l = 0; l < 6; ++l) {
        const double x0 = s.stop_leg_target_m[i - 2][l], x1 = s.stop_leg_target_m[i - 1][l], x2 = s.stop_leg_target_m[i][l];
        v_peak = std::max(v_peak, std::abs(x2 - x1) / T);
        a_peak = std::max(a_peak, std::abs(x2 - 2.0 * x1 + x0) / (T * T));
      }
    }
    EXPECT_LE(v_peak, g.legs[0].max_velocity_mps);
    EXPECT_LE(a_peak, 0.6 * spec.cfg.executive.safety.leg_accel_mps2);
    std::printf("condition %d: legs in the stop: peak %.4f m/s, %.2f m/s^2\n", c, v_peak, a_peak);
    std::printf("condition %d: stop %.3f s, min gap %.4f m from the centring, gap at home %.4f m, peak |F| %.3f N\n", c,
                s.stop_t_s.back() - s.stop_t_s.front(), min_gap, s.stop_gap_m[home_begin], peak_measured);
  }
}

// Seed 000 in vertical docking (seed 000 §2, §4.2): the moving body is the equivalent of Table 2's
// rows 2-5 and the active is fixed. The reference is the table itself, typed here by hand.
TEST(Scenario, Seed000FilesAreTheVerticalDockingBodiesOfTable2) {
  struct Part {
    double m, ix, iy, iz;
  };
  const Part table2[] = {{2.0, 0.198, 0.198, 0.285},     // passive docking mechanism
                         {25.0, 2.25, 2.25, 5.635},      // mandrel balancing assembly
                         {21.2, 1.96, 1.96, 4.79},       // end-effector
                         {18.5, 0.0, 0.0, 3.95}};        // rotating hanger
  Part sum{0, 0, 0, 0};
  for (const Part& p : table2) {
    sum.m += p.m;
    sum.ix += p.ix;
    sum.iy += p.iy;
    sum.iz += p.iz;
  }
  for (const char* name : {"seed000_frontal", "seed000_oblique"}) {
    const ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml");
    const auto& P = spec.cfg.passive;
    const auto& A = spec.cfg.active;
    EXPECT_NEAR(P.mass_kg, sum.m, 1e-12) << name;  // 66.7 kg
    EXPECT_NEAR(P.inertia_kgm2(0, 0), sum.ix, 1e-12) << name;
    EXPECT_NEAR(P.inertia_kgm2(1, 1), sum.iy, 1e-12) << name;
    EXPECT_NEAR(P.inertia_kgm2(2, 2), sum.iz, 1e-12) << name;  // 14.66: beyond Ix + Iy, an assembly's
    EXPECT_GT(P.inertia_kgm2(2, 2), P.inertia_kgm2(0, 0) + P.inertia_kgm2(1, 1)) << name;
    // The fixed active: its motion negligible, the relative mass within 0.1 % of the passive's.
    const double mu = A.mass_kg * P.mass_kg / (A.mass_kg + P.mass_kg);
    EXPECT_LT(std::abs(mu / P.mass_kg - 1.0), 1e-3) << name;
    EXPECT_LT(P.inertia_kgm2(2, 2) / A.inertia_kgm2.diagonal().minCoeff(), 1e-3) << name;
  }
}

// spacecraft.*.assembly_inertia: an assembly's positive definite inertia beyond the rigid-body
// triangle inequality is accepted only with the key, and used as given.
TEST(Scenario, AnAssemblysInertiaNeedsItsKey) {
  std::string text = seed002Scenario();
  const std::string rigid = "passive: {mass_kg: 300.0, inertia_kgm2: [[40, 0, 0], [0, 40, 0], [0, 0, 30]],";
  ASSERT_NE(text.find(rigid), std::string::npos);
  text.replace(text.find(rigid), rigid.size(), "passive: {mass_kg: 300.0, inertia_kgm2: [[40, 0, 0], [0, 40, 0], [0, 0, 95]],");
  std::string msg = expectConfigError(write("asm1.yaml", text));
  EXPECT_TRUE(std::regex_search(msg, std::regex("asm1\\.yaml:[0-9]+:[0-9]+: spacecraft\\.passive\\.inertia_kgm2"))) << msg;
  EXPECT_NE(msg.find("triangle inequality"), std::string::npos) << msg;
  EXPECT_NE(msg.find("assembly_inertia: true"), std::string::npos) << msg;
  text.replace(text.find("[0, 0, 95]],"), 12, "[0, 0, 95]], assembly_inertia: true,");
  const ScenarioSpec spec = loadScenario(write("asm2.yaml", text));
  EXPECT_EQ(spec.cfg.passive.inertia_kgm2(2, 2), 95.0);
  // Not positive definite stays refused with the key.
  text.replace(text.find("[0, 0, 95]]"), 11, "[0, 0, -1]]");
  msg = expectConfigError(write("asm3.yaml", text));
  EXPECT_NE(msg.find("positive definite"), std::string::npos) << msg;
}

// peak_contact_force_whole_run_N: the whole run's peak, before and after capture. The reference
// is the run's own series (the rig-less reference records, per period, the sub-steps' largest
// load): its largest |F| over the whole run, and over the ticks up to and after capture.
TEST(Scenario, TheWholeRunsPeakIncludesTheImpactAfterCapture) {
  ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed000_frontal.yaml");
  // The capture on the first sample within the radius (the file's dwell_s off): the pass at
  // 2.999 s, before the matching surface's impact; a 0.2 s run instead of the dwell's 6 s.
  spec.capture.dwell_s = 0.0;
  const ScenarioResult r = runScenarioMultibody(spec, {}, true);
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  ASSERT_TRUE(r.captured);
  const auto& ser = r.series;
  double whole = 0.0, before = 0.0, after = 0.0;
  for (std::size_t i = 0; i < ser.t_s.size(); ++i) {
    const auto& w = ser.wrench[i];
    const double f = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    whole = std::max(whole, f);
    // The periods wholly before and wholly after the capture (the one that holds it is in neither).
    if (ser.t_s[i] < r.capture_time_s) before = std::max(before, f);
    if (ser.t_s[i] - 1e-3 > r.capture_time_s) after = std::max(after, f);
  }
  const auto& q = r.quantities;
  EXPECT_DOUBLE_EQ(q.at("peak_contact_force_whole_run_N"), whole);
  EXPECT_DOUBLE_EQ(q.at("peak_contact_force_whole_run_N"),
                   std::max(q.at("peak_contact_force_N"), q.at("peak_force_after_capture_N")));
  EXPECT_NEAR(q.at("peak_force_after_capture_N"), after, 1e-9 * after);
  EXPECT_LE(before, q.at("peak_contact_force_N") * (1.0 + 1e-12));
  // The matching-surface impact after capture is the docking's largest: the approach's peak misses it.
  EXPECT_GT(after, 1.2 * before);
  EXPECT_DOUBLE_EQ(q.at("peak_contact_force_whole_run_N"), after);
  // The same quantity through the executive (in process, seed 001 condition 2: captured, then
  // the latch's hold): the largest measured |F| of every running tick.
  ScenarioSpec s1 = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition2.yaml");
  const model::StewartGeometry g = resolveScenario(s1);
  const model::StewartKinematics kin(g);
  const ScenarioResult h = runScenario(s1, kin, true);
  ASSERT_TRUE(h.captured) << h.failure;
  double largest = 0.0, to_capture = 0.0;
  for (std::size_t i = 0; i < h.series.t_s.size(); ++i) {
    const auto& w = h.series.wrench[i];
    const double f = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    largest = std::max(largest, f);
    if (h.series.t_s[i] <= h.capture_time_s) to_capture = std::max(to_capture, f);
  }
  EXPECT_DOUBLE_EQ(h.quantities.at("peak_contact_force_whole_run_N"), largest);
  EXPECT_DOUBLE_EQ(h.quantities.at("peak_contact_force_N"), to_capture);
  EXPECT_GT(largest, to_capture);  // the latch's hold after capture
}

// A figure's limit that is dockhil's own prints as such; a value the run did not produce fails
// with its reason; only a partner that did not run is NOT CHECKED.
TEST(Scenario, FigureLinesSayWhoseLimitItIsAndWhyAValueIsMissing) {
  ScenarioResult r;
  r.id = "run";
  r.backend = "can";
  r.quantities["final_angle_deg"] = 0.3;
  r.quantities["peak_contact_force_whole_run_N"] = 290.0;
  r.quantities["captured"] = 0.0;
  Figure angle{"final_angle_deg", Figure::Kind::kMax, 0.5, 0.0, "", "seed"};
  angle.dockhil_criterion = true;
  Figure force{"peak_contact_force_whole_run_N", Figure::Kind::kNear, 280.0, 0.25, "", "seed"};
  force.dockhil_tolerance = true;
  Figure published{"peak_contact_force_whole_run_N", Figure::Kind::kMax, 300.0, 0.0, "", "seed"};
  Figure time{"capture_time_s", Figure::Kind::kMax, 1.0, 0.0, "", "seed"};
  Figure truth{"peak_true_contact_force_N", Figure::Kind::kMax, 1e3, 0.0, "", "seed"};
  for (const Figure& f : {angle, force, published, time, truth}) {
    FigureOutcome o;
    o.figure = f;
    r.figures.push_back(o);
  }
  std::vector<ScenarioResult> rs{r};
  judgeFigures(rs);
  const auto& f = rs[0].figures;
  EXPECT_EQ(f[0].text, "final_angle_deg: dockhil's criterion <= 0.5, dockhil 0.3  [seed]  PASS");
  EXPECT_EQ(f[1].text, "peak_contact_force_whole_run_N: published 280, tolerance +- 25 % (dockhil's), dockhil 290  [seed]  PASS");
  EXPECT_EQ(f[2].text, "peak_contact_force_whole_run_N: published <= 300, dockhil 290  [seed]  PASS");
  EXPECT_EQ(f[3].text, "capture_time_s: published <= 1, dockhil n/a (not captured)  [seed]  FAIL");
  EXPECT_TRUE(f[3].judged);
  EXPECT_EQ(f[3].reason, "not captured");
  EXPECT_NE(f[4].text.find("n/a (no plant truth on the can backend)"), std::string::npos) << f[4].text;
  EXPECT_NE(f[4].text.find("FAIL"), std::string::npos) << f[4].text;
  EXPECT_FALSE(rs[0].passed);
  const auto j = toJsonValue(rs[0], false);
  EXPECT_EQ(j["figures"][0]["limit_source"], "dockhil");
  EXPECT_EQ(j["figures"][2]["limit_source"], "published");
  EXPECT_EQ(j["figures"][3]["reason"], "not captured");
  // From a file: the keys, and their misuse refused with file:line:col and the key.
  const ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed000_oblique.yaml");
  ASSERT_GE(spec.figures.size(), 2u);
  EXPECT_TRUE(spec.figures[1].dockhil_tolerance);
  EXPECT_FALSE(spec.figures[1].dockhil_criterion);
  const ScenarioSpec frontal = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed000_frontal.yaml");
  EXPECT_TRUE(frontal.figures[1].dockhil_criterion);
  std::string msg = expectConfigError(write(
      "crit1.yaml", seed002Scenario("", "figures:\n  - {quantity: peak_contact_force_N, max: 1.0, tolerance_source: dockhil, source: x}\n")));
  EXPECT_TRUE(std::regex_search(msg, std::regex("crit1\\.yaml:[0-9]+:[0-9]+: figures.*tolerance_source: only a near figure"))) << msg;
  msg = expectConfigError(write(
      "crit2.yaml", seed002Scenario("", "figures:\n  - {quantity: peak_contact_force_N, max: 1.0, criterion: mine, source: x}\n")));
  EXPECT_NE(msg.find("criterion"), std::string::npos) << msg;
  EXPECT_NE(msg.find("dockhil"), std::string::npos) << msg;
}

// A comparison partner is another scenario file beside this one: a name that is none is refused
// at load (a mistyped id would otherwise never be checked).
TEST(Scenario, AComparisonPartnerMustNameAScenarioFileBesideIt) {
  const std::string fig = "figures:\n  - {quantity: peak_contact_force_N, greater_than: partner_b, source: x}\n";
  std::string msg = expectConfigError(write("partner_a.yaml", seed002Scenario("", fig)));
  EXPECT_TRUE(std::regex_search(msg, std::regex("partner_a\\.yaml:[0-9]+:[0-9]+: figures.*greater_than: 'partner_b' names no scenario file beside this one"))) << msg;
  write("partner_b.yaml", seed002Scenario());
  const ScenarioSpec ok = loadScenario(write("partner_a.yaml", seed002Scenario("", fig)));
  ASSERT_EQ(ok.figures.size(), 1u);
  EXPECT_EQ(ok.figures[0].other, "partner_b");
  msg = expectConfigError(write("partner_c.yaml", seed002Scenario("", "figures:\n  - {quantity: peak_contact_force_N, greater_than: partner_c, source: x}\n")));
  EXPECT_NE(msg.find("compares the scenario with itself"), std::string::npos) << msg;
}

// A start pose with the mechanisms in contact is refused at load, naming initial.P_in_A and the
// penetration. By hand: the 50 mm ball touches the face at P z = 0, so P at z = -2.5 mm presses
// it 2.5 mm in; at z = +0.1 mm it is 0.1 mm clear and loads.
TEST(Scenario, AStartPoseInContactIsRefused) {
  std::string text = seed002Scenario();
  const std::string at = "P_in_A: {position_m: [0.0, 0.0, 0.005]}";
  ASSERT_NE(text.find(at), std::string::npos);
  text.replace(text.find(at), at.size(), "P_in_A: {position_m: [0.0, 0.0, -0.0025]}");
  const std::string msg = expectConfigError(write("start1.yaml", text));
  EXPECT_TRUE(std::regex_search(msg, std::regex("start1\\.yaml:[0-9]+:[0-9]+: initial\\.P_in_A: the mechanisms are already in contact"))) << msg;
  EXPECT_NE(msg.find("penetration 2.5 mm"), std::string::npos) << msg;
  EXPECT_NE(msg.find("face.plane on ball.ball"), std::string::npos) << msg;
  text.replace(text.find("[0.0, 0.0, -0.0025]"), 19, "[0.0, 0.0, 0.0001]");
  EXPECT_NO_THROW((void)loadScenario(write("start2.yaml", text)));
}

// The rig does not start at initial.P_in_A: it puts the top at the compensator's first command
// for the initial state and holds it there through the tare. With prediction (compensation.mode
// predict, order 2, zero acceleration) that command is P + v H, H the horizon: the transport
// delay (platform.delay_s 3 ms + the F/T sample's 1 ms) plus the platform's group delay
// 2 zeta / omega_n = 1.4 / (2 pi 15 Hz). The seed-002 ball 0.1 mm off the face closing at
// 0.05 m/s is 0.05 H - 0.1 mm = 0.843 mm into it there, by hand: loadScenario's check at
// initial.P_in_A lets it through, and before this check the sensor was tared under k x 0.843 mm.
namespace startload {
constexpr double kV = 0.05, kZ0 = 1e-4;
const double kHorizon = 0.004 + 2.0 * 0.7 / (2.0 * M_PI * 15.0);
const double kDepth = kV * kHorizon - kZ0;  // 0.8427 mm
std::string scenario(double stiffness, double z0, const std::string& figures = "") {
  std::string text = seed002Scenario("", figures);
  const auto swap = [&](const std::string& from, const std::string& to) {
    ASSERT_NE(text.find(from), std::string::npos) << from;
    text.replace(text.find(from), from.size(), to);
  };
  swap("rig: " + kRig + "\n", "rig: " + kRig + "\nset: [compensation.mode=predict, compensation.predictor_order=2]\n");
  char p[96];
  std::snprintf(p, sizeof p, "P_in_A: {position_m: [0.0, 0.0, %.6f]}", z0);
  swap("P_in_A: {position_m: [0.0, 0.0, 0.005]}", p);
  swap("linear_mps: [0.0, 0.0, -0.010]", "linear_mps: [0.0, 0.0, -0.050]");
  char k[64];
  std::snprintf(k, sizeof k, "stiffness_N_per_m: %.6g}", stiffness);
  swap("stiffness_N_per_m: 1.0e5}", k);
  return text;
}
}  // namespace startload

TEST(Scenario, AStartPoseTheCompensatorPutsInContactIsRefusedBeforeTheRun) {
  using namespace startload;
  ASSERT_NEAR(kDepth, 0.8427e-3, 1e-7);
  ScenarioSpec spec = loadScenario(write("startload1.yaml", scenario(1e5, kZ0)));  // initial.P_in_A is clear
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  std::string msg = "no error";
  try {
    refuseStartInContactOnTheRig(spec, kin);
  } catch (const config::ConfigError& e) {
    msg = e.what();
  }
  EXPECT_TRUE(std::regex_search(msg, std::regex("startload1\\.yaml:[0-9]+:[0-9]+: initial\\.P_in_A: the platform's start pose puts the mechanisms in contact"))) << msg;
  char depth[32];
  std::snprintf(depth, sizeof depth, "penetration %.3g mm", 1e3 * kDepth);
  EXPECT_NE(msg.find(depth), std::string::npos) << msg;
  EXPECT_NE(msg.find("face.plane on ball.ball"), std::string::npos) << msg;
  char ahead[48];
  std::snprintf(ahead, sizeof ahead, "P %.3g mm and 0.000 deg from initial.P_in_A", 1e3 * kV * kHorizon);
  EXPECT_NE(msg.find(ahead), std::string::npos) << msg;
  EXPECT_NE(msg.find("compensation.mode predict"), std::string::npos) << msg;
  // What moved the first command, from the mode and the order: predict, order 2, its horizon.
  char why[160];
  std::snprintf(why, sizeof why, "the initial state predicted over the %.3g ms horizon: its twist and acceleration (predictor_order 2)",
                1e3 * kHorizon);
  EXPECT_NE(msg.find(why), std::string::npos) << msg;
  const auto refusal = [&kin](const ScenarioSpec& s) {
    try {
      refuseStartInContactOnTheRig(s, kin);
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // Order 3: the same pose (the jerk term starts at 0), said so.
  ScenarioSpec order3 = spec;
  order3.cfg.compensation.predictor_order = 3;
  const std::string msg3 = refusal(order3);
  EXPECT_NE(msg3.find(ahead), std::string::npos) << msg3;
  EXPECT_NE(msg3.find("its twist and acceleration (predictor_order 3, whose jerk term starts at 0)"), std::string::npos) << msg3;
  // Mode none: no prediction, the first command is initial.P_in_A itself (put 0.5 mm into the
  // face here, past loadScenario's own check): P 0 mm from it, no horizon named.
  ScenarioSpec none = spec;
  none.cfg.compensation.mode = model::CompensationMode::kNone;
  none.cfg.scenario.initial_P_in_A.position_m.z() = -0.5e-3;
  const std::string msg0 = refusal(none);
  EXPECT_NE(msg0.find("penetration 0.5 mm"), std::string::npos) << msg0;
  EXPECT_NE(msg0.find("compensation.mode none: P "), std::string::npos) << msg0;
  EXPECT_NE(msg0.find(", no prediction: the initial pose itself through the mountings)"), std::string::npos) << msg0;
  EXPECT_EQ(msg0.find("predicted"), std::string::npos) << msg0;
  EXPECT_EQ(msg0.find("twist"), std::string::npos) << msg0;
  // The in-process run refuses it the same way, before any tick.
  EXPECT_THROW((void)runScenario(spec, kin, false), config::ConfigError);
  // 1 mm off instead: the command is 0.057 mm clear; it runs, with no load before the run.
  ScenarioSpec clear = loadScenario(write("startload2.yaml", scenario(1e5, 1e-3)));
  const model::StewartGeometry g2 = resolveScenario(clear);
  const model::StewartKinematics kin2(g2);
  EXPECT_NO_THROW(refuseStartInContactOnTheRig(clear, kin2));
  const ScenarioResult r = runScenario(clear, kin2, false);
  EXPECT_TRUE(r.run_started);
  EXPECT_FALSE(r.loaded_before_run) << r.failure;
  EXPECT_EQ(r.quantities.at("peak_true_force_before_run_N"), 0.0);
  EXPECT_EQ(r.quantities.count("first_contact_before_run_time_s"), 0u);
}

// What a load before the run does when a rig is set up without that refusal (a rig backend's own
// start, anything the configuration cannot decide): the same start 0.843 mm into the face, on
// the in-process rig at the scenario's start pose. Never a faked "0 N": (1) at 1e6 N/m the
// contact (843 N by hand) saturates the 650 N sensor during the tare: the fault says so, the
// run never started and reports no run quantity, the load before it is given (the sensor's
// untared reading at its range, the plant's true peak); (2) at 1e5 N/m (84.3 N) the tare takes
// the load for the sensor's bias and the run goes on, offset by it: it fails, saying so, and
// the measured and true peaks differ by about that load.
TEST(Scenario, AContactDuringTheTareIsReportedNotHidden) {
  using namespace startload;
  const auto run = [](const std::string& name, double k) {
    ScenarioSpec spec = loadScenario(write(name, scenario(k, kZ0, "figures:\n  - {quantity: peak_contact_force_N, max: 1000.0, source: test}\n")));
    const model::StewartGeometry g = resolveScenario(spec);
    const model::StewartKinematics kin(g);
    sim::PlantRig rig(plantRigParams(spec.cfg), kin, config::scenarioStartPose(spec.cfg, kin));
    rig.configure();
    std::vector<ScenarioResult> results{runScenario(spec, kin, rig, false, &rig.plant())};
    judgeFigures(results);
    return results[0];
  };
  const ScenarioResult a = run("tareload1.yaml", 1e6);
  ASSERT_TRUE(a.rig_fault);
  EXPECT_FALSE(a.run_started);
  EXPECT_TRUE(a.loaded_before_run);
  EXPECT_NE(a.failure.find("sensor_saturated"), std::string::npos) << a.failure;
  EXPECT_NE(a.failure.find("this fault came during the tare, before the run started"), std::string::npos) << a.failure;
  EXPECT_NE(a.failure.find("plant truth: the mechanisms were in contact from 0.000 s into the tare (during the tare), peak 842.7 N"),
            std::string::npos) << a.failure;
  const auto& qa = a.quantities;
  EXPECT_NEAR(qa.at("peak_true_force_before_run_N"), 1e6 * kDepth, 0.01 * 1e6 * kDepth);
  EXPECT_EQ(qa.at("first_contact_before_run_time_s"), 0.0);
  EXPECT_EQ(qa.at("sensor_saturated_before_run"), 1.0);
  // The untared reading on the saturated axis: the range (650 N), the bias on the others.
  EXPECT_NEAR(qa.at("peak_force_before_run_N"), 650.0, 1.0);
  EXPECT_LT(qa.at("peak_force_before_run_time_s"), 0.01);  // within the tare's first ticks
  for (const char* k : {"peak_contact_force_N", "peak_contact_force_whole_run_N", "peak_buffer_force_N", "final_offset_m",
                        "final_speed_mps", "final_z_m"})
    EXPECT_EQ(qa.count(k), 0u) << k << " = " << qa.at(k) << ": a run quantity from a run that never started";
  EXPECT_EQ(qa.at("captured"), 0.0);
  ASSERT_EQ(a.figures.size(), 1u);
  EXPECT_FALSE(a.figures[0].passed);
  EXPECT_EQ(a.figures[0].reason, "the run never started (a fault before it)") << a.figures[0].text;
  // A capture figure on it too (the same result, judged again): the run never started, not "not
  // captured" (no capture was tried).
  {
    std::vector<ScenarioResult> again{a};
    FigureOutcome capture;
    capture.figure.quantity = "capture_time_s";
    capture.figure.value = 10.0;
    again[0].figures.push_back(capture);
    judgeFigures(again);
    ASSERT_EQ(again[0].figures.size(), 2u);
    EXPECT_FALSE(again[0].figures[1].passed);
    EXPECT_EQ(again[0].figures[1].reason, "the run never started (a fault before it)") << again[0].figures[1].text;
  }

  const ScenarioResult b = run("tareload2.yaml", 1e5);
  EXPECT_TRUE(b.run_started);
  EXPECT_TRUE(b.loaded_before_run);
  ASSERT_TRUE(b.rig_fault);
  EXPECT_FALSE(b.passed);
  EXPECT_NE(b.failure.find("the tare was taken under load"), std::string::npos) << b.failure;
  const auto& qb = b.quantities;
  const double preload = 1e5 * kDepth;  // 84.27 N
  EXPECT_NEAR(qb.at("peak_true_force_before_run_N"), preload, 0.01 * preload);
  EXPECT_EQ(qb.count("sensor_saturated_before_run"), 0u);
  // The untared reading: the preload on the sensor's bias (1.5, -0.8, 3.2 N in S) and noise.
  EXPECT_NEAR(qb.at("peak_force_before_run_N"), preload, 5.0);
  // The run's measured peak lacks the tared preload: true minus measured is about that load.
  EXPECT_NEAR(qb.at("peak_true_contact_force_N") - qb.at("peak_contact_force_N"), preload, 0.1 * preload);
}

// A rig that adds a load on the F/T sensor's reading (in S) from t_on_s until t_off_s: a contact
// the plant does not model (a real rig's, or one that begins after the tare), seen only by the
// sensor.
class LoadedSensorRig final : public rig::RigInterface {
 public:
  LoadedSensorRig(rig::RigInterface& inner, const Vec3& load_in_S_N, double t_on_s, double t_off_s)
      : inner_(inner), load_(load_in_S_N), t_on_(t_on_s), t_off_(t_off_s) {}
  void configure() override { inner_.configure(); }
  void activate(double t_s) override { inner_.activate(t_s); }
  void startSensor(double t_s) override { inner_.startSensor(t_s); }
  void quickStop() override { inner_.quickStop(); }
  void reset(double t_s) override { inner_.reset(t_s); }
  void shutdown() override { inner_.shutdown(); }
  const rig::RigInput& read(double t_s) override {
    in_ = inner_.read(t_s);
    if (t_s >= t_on_ && t_s < t_off_) in_.sensor.wrench_in_S.force_N += load_;
    return in_;
  }
  void write(double t_s, const model::LegVector* targets_m) override { inner_.write(t_s, targets_m); }
  [[nodiscard]] bool pacesLoop() const override { return inner_.pacesLoop(); }
  bool endCycle() override { return inner_.endCycle(); }
  [[nodiscard]] const char* why() const override { return inner_.why(); }

 private:
  rig::RigInterface& inner_;
  rig::RigInput in_;
  Vec3 load_;
  double t_on_, t_off_;
};

// Over CAN there is no plant truth: the executive's own measurement must see a load before the
// run. The CAN backend's path (runScenario on a rig, no truth) on the in-process rig: (1) the
// 84.3 N start of AContactDuringTheTareIsReportedNotHidden (contact from the tare's first tick):
// steady through the tare, it is the bias to the measurement alone (flagged in process by the
// truth; on every backend the refusal at load decides it); (2) a load the plant does not have,
// put on the sensor's reading after the tare (in the arming): the tare does not drift, the tared
// reading after the tare shows it, the text says the load came after the tare; (3) the same load
// on the tare's first quarter: the tare's halves drift by half of it, the text says so.
TEST(Scenario, ALoadBeforeTheRunIsFlaggedWithoutPlantTruth) {
  using namespace startload;
  ScenarioSpec spec = loadScenario(write("tareload3.yaml", scenario(1e5, kZ0)));
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  const auto onRig = [&](const ScenarioSpec& sp, bool truth) {
    sim::PlantRig rig(plantRigParams(sp.cfg), kin, config::scenarioStartPose(sp.cfg, kin));
    rig.configure();
    return runScenario(sp, kin, rig, false, truth ? &rig.plant() : nullptr);
  };
  const ScenarioResult in_process = onRig(spec, true);
  const ScenarioResult can = onRig(spec, false);
  const double preload = 1e5 * kDepth;  // 84.27 N
  // A load through the whole tare (the held start pose in contact) is the bias to any
  // measurement but its drift: here the contact settles by 1.8 N of its 84 N between the tare's
  // halves, within the limit the tare's own scatter sets (the settling's sample-to-sample
  // motion, several N), so without plant truth nothing flags it: the refusal at load decides this case
  // (Scenario.AStartPoseTheCompensatorPutsInContactIsRefusedBeforeTheRun), and the untared
  // reading in the report shows it. In process the plant's truth flags it.
  EXPECT_TRUE(in_process.loaded_before_run) << in_process.failure;
  EXPECT_TRUE(in_process.rig_fault);
  EXPECT_NE(in_process.failure.find("the tare was taken under load"), std::string::npos) << in_process.failure;
  EXPECT_FALSE(can.loaded_before_run) << can.failure;
  EXPECT_LE(can.quantities.at("tare_drift_N"), can.quantities.at("tare_drift_limit_N"));
  for (const ScenarioResult* r : {&can, &in_process}) {
    EXPECT_TRUE(r->run_started);
    ASSERT_EQ(r->quantities.count("tare_drift_N"), 1u);
    EXPECT_LT(r->quantities.at("tare_drift_N"), 0.05 * preload);
    // The untared reading: the preload on top of the sensor's bias (a few N).
    EXPECT_NEAR(r->quantities.at("peak_force_before_run_N"), preload, 10.0);
  }
  EXPECT_EQ(can.quantities.at("tare_drift_N"), in_process.quantities.at("tare_drift_N"));
  EXPECT_EQ(can.quantities.count("peak_true_force_before_run_N"), 0u);

  // A start well clear (1 mm off, 0.057 mm clear at the first command) and a 30 N load on the
  // sensor alone.
  ScenarioSpec clear = loadScenario(write("tareload4.yaml", scenario(1e5, 1e-3)));
  const model::StewartGeometry g2 = resolveScenario(clear);
  const model::StewartKinematics kin2(g2);
  const Vec3 load(0.0, 0.0, 30.0);
  const auto loaded = [&](double t_on_s, double t_off_s) {
    sim::PlantRig plant_rig(plantRigParams(clear.cfg), kin2, config::scenarioStartPose(clear.cfg, kin2));
    plant_rig.configure();
    LoadedSensorRig rig(plant_rig, load, t_on_s, t_off_s);
    ScenarioResult r = runScenario(clear, kin2, rig, false, nullptr);
    return r;
  };
  // Without the load: nothing before the run (the tare's halves within 0.1 N of each other).
  const ScenarioResult none = loaded(1e9, 1e9);
  EXPECT_FALSE(none.loaded_before_run) << none.failure;
  EXPECT_FALSE(none.rig_fault) << none.failure;
  EXPECT_LT(none.quantities.at("tare_drift_N"), 0.1);
  EXPECT_LT(none.quantities.at("peak_force_after_tare_before_run_N"), 0.5);
  // On the tick at t = 0.103 s alone (the loop's ticks at whole ms; the tare's first at 0.002 s,
  // its last 0.100 s later): after the tare's last sample, before the run's first tick (the load
  // gone before the run, which goes on unloaded).
  const ScenarioResult after = loaded(0.1025, 0.1035);
  EXPECT_TRUE(after.run_started);
  EXPECT_TRUE(after.loaded_before_run) << after.failure;
  EXPECT_TRUE(after.rig_fault);
  EXPECT_LT(after.quantities.at("tare_drift_N"), 0.1);
  EXPECT_NEAR(after.quantities.at("peak_force_after_tare_before_run_N"), load.norm(), 0.5);
  EXPECT_EQ(after.failure.find("the tare was taken under load"), std::string::npos) << after.failure;
  EXPECT_NE(after.failure.find("the sensor's tared reading moved after the tare, in the arming before the run: a load came after the tare"),
            std::string::npos) << after.failure;
  EXPECT_NE(after.failure.find(", a load that came after the tare, or one steady through the tare that went"), std::string::npos)
      << after.failure;
  EXPECT_NEAR(after.quantities.at("peak_force_after_tare_limit_N"), after.quantities.at("tare_drift_limit_N"), 1.0);
  // In the tare alone, its first quarter (the tare's ticks at 0.002 .. 0.101 s, its halves split
  // at 0.050 s into it): 25 of its 100 samples carry the load, all in the first half, so the
  // halves' means differ by half the load (15 N; a sample more or less: 0.6 N), the bias takes a
  // quarter of it and the tared reading after the tare is minus that quarter (7.5 N). The noise
  // the limits use comes from the tare's successive differences, where the load's step is one of
  // 99 (the spread about a half's mean would hold the step itself, 15 N, and pass it).
  const ScenarioResult from_start = loaded(0.0, 0.027);
  EXPECT_TRUE(from_start.loaded_before_run) << from_start.failure;
  EXPECT_TRUE(from_start.rig_fault);
  EXPECT_NEAR(from_start.quantities.at("tare_drift_N"), 0.5 * load.norm(), 0.7);
  EXPECT_NEAR(from_start.quantities.at("peak_force_after_tare_before_run_N"), 0.25 * load.norm(), 0.35);
  EXPECT_NE(from_start.failure.find(", a load during the tare"), std::string::npos) << from_start.failure;
  EXPECT_NE(from_start.failure.find("the tare was taken under load"), std::string::npos) << from_start.failure;
  EXPECT_EQ(from_start.failure.find("after the tare, in the arming"), std::string::npos) << from_start.failure;
  // The reading after the tare is the bias's share of a load already gone (7.5 N), above the
  // after-tare limit (the noise from the median of the tare's successive differences, which the
  // load's one step does not move): said to be the bias's, not "a load that came after the tare".
  EXPECT_GT(from_start.quantities.at("peak_force_after_tare_before_run_N"), from_start.quantities.at("peak_force_after_tare_limit_N"));
  EXPECT_NE(from_start.failure.find(", the tare's bias holding a load that had gone"), std::string::npos) << from_start.failure;
  EXPECT_EQ(from_start.failure.find(", a load that came after the tare"), std::string::npos) << from_start.failure;
}

}  // namespace
}  // namespace dockhil::validation
