// A capture that must be held (capture.dwell_s, validation::CaptureDwell, docs/scenarios.md "The
// capture dwell"): decided on time, not on sample counts; a pass through the radius is no capture,
// a stay of dwell_s is one, timed at its start; the executive's runs and the rig-less reference
// agree; dwell_s 0 is the run without the key; bad values refused at file:line:col and key.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "dockhil/validation/scenario.h"
#include "dockhil/validation/scenario_multibody.h"
#include "support/alloc_counter.h"
#include "support/process_temp_dir.h"

namespace dockhil::validation {
namespace {

const std::string kRig = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";

const testsupport::ProcessTempDir kTmp("dockhil_test_dwell_");
std::string dir(const std::string& sub = "") { return kTmp.get(sub).string(); }
std::string write(const std::string& name, const std::string& text, const std::string& sub = "") {
  const std::string p = dir(sub) + "/" + name;
  std::ofstream(p) << text;
  return p;
}

// The seed-002 case as a scenario (test_contact_scenario's): a face on A, a 50 mm sphere on P
// touching at P's z = 0, linear law k = 1e5 N/m, two free 300 kg bodies (relative mass 150 kg),
// P starting 5 mm away at 10 mm/s. By hand: the capture points (P's origin, A's origin, radius
// 2 mm) come within the radius at t_in = 3 mm / 10 mm/s = 0.3 s, the contact starts at 0.5 s and
// lasts half a period pi sqrt(150 / 1e5) = 0.12167 s (undamped: the rebound at 10 mm/s), and P
// leaves the radius 0.2 s later: a stay of 0.5217 s, through which P passes without being held.
constexpr double kStay = 0.2 + M_PI * 0.0387298334620742 + 0.2;  // t_out - t_in, s: 0.5217
constexpr double kTin = 0.3;

std::string scenario(const std::string& capture_extra) {
  return "name: seed-002 as geometry, a dwell\n"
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
         "duration_s: 1.0\n"
         "contact:\n"
         "  model: geometric\n"
         "  law: {type: linear, stiffness_N_per_m: 1.0e5}\n"
         "  active: {name: face,\n"
         "           shapes: [{name: plane, type: halfspace}]}\n"
         "  passive: {name: ball,\n"
         "            shapes: [{name: ball, type: sphere, radius_m: 0.05, pose: {position_m: [0, 0, 0.05]}}]}\n"
         "capture:\n"
         "  point_in_A: [0.0, 0.0, 0.0]\n"
         "  point_in_P: [0.0, 0.0, 0.0]\n"
         "  radius_m: 0.002\n" +
         capture_extra +
         "figures:\n"
         "  - {quantity: captured, equals: true, source: test}\n";
}

std::string expectConfigError(const std::string& file) {
  try {
    (void)loadScenario(file);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "no error";
}

ScenarioResult runInProcess(const std::string& file, bool series = true) {
  ScenarioSpec spec = loadScenario(file);
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  return runScenario(spec, kin, series);
}

double norm3(const std::array<double, 6>& w) { return std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]); }
double dist(const std::array<double, 6>& pose) {
  return std::sqrt(pose[0] * pose[0] + pose[1] * pose[1] + pose[2] * pose[2]);
}

// The detector alone, on sample times chosen by hand (irregular, as the reference's sub-steps).
TEST(CaptureDwell, IsDecidedOnTimeByHand) {
  using S = CaptureDwell::Step;
  {  // A pass of 0.09 s through the radius against a 0.1 s dwell: no capture.
    CaptureDwell d(0.1);
    EXPECT_EQ(d.update(0.0, false), S::kOutside);
    EXPECT_EQ(d.update(0.5, true), S::kStaying);
    EXPECT_EQ(d.stayStart(), 0.5);
    EXPECT_EQ(d.update(0.5004, true), S::kStaying);
    EXPECT_EQ(d.update(0.59, true), S::kStaying);
    EXPECT_EQ(d.update(0.5901, false), S::kBroken);
    EXPECT_FALSE(d.captured());
    EXPECT_FALSE(d.staying());
    // A second stay, which captures at its start whatever the points do after.
    EXPECT_EQ(d.update(1.0, true), S::kStaying);
    EXPECT_EQ(d.update(1.2, true), S::kCaptured);
    EXPECT_TRUE(d.captured());
    EXPECT_EQ(d.captureTime(), 1.0);  // the stay's start, not the sample that completed it
    EXPECT_EQ(d.update(1.3, false), S::kHeld);
    EXPECT_EQ(d.update(1.4, true), S::kHeld);
    EXPECT_EQ(d.captureTime(), 1.0);
  }
  {  // A stay of exactly 0.1 s, sampled at 0.2 and 0.3, whose difference rounds below 0.1.
    CaptureDwell d(0.1);
    ASSERT_LT(0.3 - 0.2, 0.1);
    EXPECT_EQ(d.update(0.2, true), S::kStaying);
    EXPECT_EQ(d.update(0.25, true), S::kStaying);
    EXPECT_EQ(d.update(0.3, true), S::kCaptured);
    EXPECT_EQ(d.captureTime(), 0.2);
  }
  {  // One sample 1 us short of the dwell, the next just over it: captured there, at the start.
    CaptureDwell d(0.15);
    EXPECT_EQ(d.update(2.0, true), S::kStaying);
    EXPECT_EQ(d.update(2.149999, true), S::kStaying);
    EXPECT_EQ(d.update(2.150002, true), S::kCaptured);
    EXPECT_EQ(d.captureTime(), 2.0);
  }
  {  // Dwell 0: the first sample within the radius, at once.
    CaptureDwell d(0.0);
    EXPECT_EQ(d.update(0.25, false), S::kOutside);
    EXPECT_EQ(d.update(0.251, true), S::kCaptured);
    EXPECT_EQ(d.captureTime(), 0.251);
  }
  {  // Real-time safe.
    CaptureDwell d(0.2);
    testsupport::AllocationCounter counter;
    for (int i = 0; i < 1000; ++i) (void)d.update(1e-3 * i, (i / 100) % 2 == 1);
    counter.stop();
    EXPECT_EQ(counter.count(), 0);
  }
}

// A rebound through the radius (the seed-002 case above, a stay of 0.5217 s by hand) is no
// capture with a dwell 25 ms longer than the stay and a capture at its start (0.3 s by hand)
// with one 20 ms shorter, on the executive's run in process and on the rig-less reference,
// which agree; the approach's peaks are the samples up to the capture's start, the
// after-capture ones those after it, whenever the dwell decided.
TEST(CaptureDwell, AReboundThroughTheRadiusIsNoCaptureAndAStayOfDwellIsOneFromItsStart) {
  const double held = kStay - 0.020, passed = kStay + 0.025;
  char buf[160];
  std::snprintf(buf, sizeof buf, "  dwell_s: %.6f\n  end_after_s: %.6f\n", held, held);
  const std::string f_held = write("held.yaml", scenario(buf));
  std::snprintf(buf, sizeof buf, "  dwell_s: %.6f\n  end_after_s: %.6f\n", passed, passed);
  const std::string f_passed = write("passed.yaml", scenario(buf));

  // In process: the capture at the stay's start, by hand and as the series has it.
  const ScenarioResult h = runInProcess(f_held);
  ASSERT_TRUE(h.failure.empty()) << h.failure;
  EXPECT_EQ(h.final_state, "done");
  ASSERT_TRUE(h.captured);
  EXPECT_NEAR(h.capture_time_s, kTin, 1.5e-3);  // within a tick or so (the loop's 1 ms)
  const auto& s = h.series;
  ASSERT_FALSE(s.t_s.empty());
  std::size_t first_in = s.t_s.size();
  for (std::size_t i = 0; i < s.t_s.size(); ++i) {
    if (dist(s.relative_pose[i]) <= 0.002) {
      first_in = i;
      break;
    }
  }
  ASSERT_LT(first_in, s.t_s.size());
  EXPECT_EQ(s.t_s[first_in], h.capture_time_s);
  double approach = 0.0, after = 0.0;
  for (std::size_t i = 0; i < s.t_s.size(); ++i) {
    const double t = s.t_s[i];
    if (t >= h.capture_time_s && t <= h.capture_time_s + held) {
      EXPECT_LE(dist(s.relative_pose[i]), 0.002) << t;
    }
    if (t <= h.capture_time_s) {
      approach = std::max(approach, norm3(s.wrench[i]));
    } else {
      after = std::max(after, norm3(s.wrench[i]));
    }
  }
  // The impact (0.5 s) lies within the dwell: after the capture's start, not the approach's.
  EXPECT_DOUBLE_EQ(h.quantities.at("peak_contact_force_N"), approach);
  EXPECT_DOUBLE_EQ(h.quantities.at("peak_force_after_capture_N"), after);
  EXPECT_GT(after, 30.0);   // the undamped impact: v sqrt(k mu) = 0.01 sqrt(1e5 * 150) = 38.7 N
  EXPECT_LT(approach, 1.0);  // before it: the sensor's noise
  // The run ends end_after_s after the capture's start.
  EXPECT_NEAR(s.t_s.back(), h.capture_time_s + held, 2.5e-3);

  const ScenarioResult p = runInProcess(f_passed);
  ASSERT_TRUE(p.failure.empty()) << p.failure;
  EXPECT_EQ(p.final_state, "done");
  EXPECT_FALSE(p.captured);
  EXPECT_EQ(p.quantities.count("capture_time_s"), 0u);
  EXPECT_EQ(p.quantities.count("peak_force_after_capture_N"), 0u);
  double whole = 0.0;
  for (const auto& w : p.series.wrench) whole = std::max(whole, norm3(w));
  // The stay broke off: its ticks, the impact among them, are the approach's.
  EXPECT_DOUBLE_EQ(p.quantities.at("peak_contact_force_N"), whole);
  EXPECT_NEAR(p.series.t_s.back(), 1.0, 2.5e-3);  // its whole duration

  // The rig-less reference: the same outcomes, the sub-steps' times not the loop's ticks.
  const ScenarioSpec spec_h = loadScenario(f_held);
  const ScenarioResult mh = runScenarioMultibody(spec_h, {}, true);
  ASSERT_TRUE(mh.failure.empty()) << mh.failure;
  ASSERT_TRUE(mh.captured);
  EXPECT_NEAR(mh.capture_time_s, kTin, 1e-3);  // the apart sub-steps are at most 1 ms
  EXPECT_NEAR(mh.capture_time_s, h.capture_time_s, 1.5e-3);
  EXPECT_LT(mh.quantities.at("peak_contact_force_N"), 1e-9);  // no contact before the capture's start
  EXPECT_NEAR(mh.quantities.at("peak_force_after_capture_N"), 0.01 * std::sqrt(1e5 * 150.0), 0.01 * 38.73);
  EXPECT_NEAR(h.quantities.at("peak_force_after_capture_N"), mh.quantities.at("peak_force_after_capture_N"),
              0.03 * mh.quantities.at("peak_force_after_capture_N"));
  // Its end: the first sub-step at or past the capture's start + end_after_s (here = the dwell).
  EXPECT_GE(mh.quantities.at("final_time_s"), mh.capture_time_s + held - 1e-9);
  EXPECT_LE(mh.quantities.at("final_time_s"), mh.capture_time_s + held + 1e-3);
  const ScenarioSpec spec_p = loadScenario(f_passed);
  const ScenarioResult mp = runScenarioMultibody(spec_p, {}, false);
  ASSERT_TRUE(mp.failure.empty()) << mp.failure;
  EXPECT_FALSE(mp.captured);
  EXPECT_NEAR(mp.quantities.at("peak_contact_force_N"), 0.01 * std::sqrt(1e5 * 150.0), 0.01 * 38.73);
  EXPECT_DOUBLE_EQ(mp.quantities.at("peak_contact_force_N"), mp.quantities.at("peak_contact_force_whole_run_N"));
}

// dwell_s: 0 is the run without the key: the whole JSON result (series included) equal, in
// process and on the rig-less reference.
TEST(CaptureDwell, ZeroDwellIsTheRunWithoutTheKey) {
  const std::string without = write("z.yaml", scenario("  end_after_s: 0.3\n"), "without");
  const std::string with = write("z.yaml", scenario("  end_after_s: 0.3\n  dwell_s: 0\n"), "with");
  std::vector<ScenarioResult> a{runInProcess(without)}, b{runInProcess(with)};
  ASSERT_TRUE(a[0].captured) << a[0].failure;
  EXPECT_GT(a[0].quantities.at("peak_force_after_capture_N"), 30.0);  // the impact after the capture
  judgeFigures(a);
  judgeFigures(b);
  EXPECT_EQ(toJsonValue(a[0], true).dump(), toJsonValue(b[0], true).dump());
  std::vector<ScenarioResult> ma{runScenarioMultibody(loadScenario(without), {}, true)};
  std::vector<ScenarioResult> mb{runScenarioMultibody(loadScenario(with), {}, true)};
  ASSERT_TRUE(ma[0].captured) << ma[0].failure;
  judgeFigures(ma);
  judgeFigures(mb);
  EXPECT_EQ(toJsonValue(ma[0], true).dump(), toJsonValue(mb[0], true).dump());
}

TEST(CaptureDwell, BadDwellsAreRefusedWithFileLineAndKey) {
  const auto refused = [](const std::string& name, const std::string& extra, const std::string& what) {
    const std::string msg = expectConfigError(write(name, scenario(extra)));
    EXPECT_NE(msg.find(name + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find("capture.dwell_s"), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  };
  refused("d1.yaml", "  dwell_s: -0.1\n", "got -0.1");
  refused("d2.yaml", "  dwell_s: .nan\n", "expected a number");
  refused("d3.yaml", "  dwell_s: .inf\n", "expected a number");
  refused("d4.yaml", "  dwell_s: 1.0\n  end_after_s: 1.0\n", "below duration_s");
  refused("d5.yaml", "  dwell_s: 0.2\n", "end_after_s 0.05 s (the default) is below dwell_s 0.2");
  refused("d6.yaml", "  dwell_s: 0.2\n  end_after_s: 0.1\n", "end_after_s 0.1 s is below dwell_s 0.2");
  refused("d7.yaml",
          "  dwell_s: 0.1\n  end_after_s: 0.4\n  release_after_s: 0.3\n"
          "  latch: {stiffness_N_per_m: 2.0e4}\n",
          "cannot be combined with a latch");
  refused("d8.yaml", "  dwell_s: fast\n", "expected a number");
  // The line and column of the key.
  const std::string text = scenario("  dwell_s: -1\n");
  const long line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(text.find("dwell_s")), '\n');
  const std::string msg = expectConfigError(write("d9.yaml", text));
  EXPECT_NE(msg.find("d9.yaml:" + std::to_string(line) + ":12: capture.dwell_s"), std::string::npos) << msg;
  // A dwell of 0 with a latch is today's capture: accepted.
  EXPECT_NO_THROW((void)loadScenario(write("d10.yaml", scenario("  dwell_s: 0\n  end_after_s: 0.4\n  release_after_s: 0.3\n"
                                                                 "  latch: {stiffness_N_per_m: 2.0e4}\n"))));
}

}  // namespace
}  // namespace dockhil::validation
