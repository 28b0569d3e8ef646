// Cost of one geometric-contact query (contact::GeometricContact::evaluate, called at every plant
// sub-step, 10 per 1 kHz tick) for the shipped scenarios' geometries, apart (distance query) and
// in contact. Figures, not gates (docs/scenarios.md).
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "dockhil/exec/interference.h"
#include "dockhil/exec/safety.h"
#include "dockhil/validation/scenario.h"

namespace {

using dockhil::model::Pose;
using dockhil::model::Twist;
using dockhil::model::Vec3;

dockhil::contact::GeometricContactParams geometry(const char* scenario) {
  return dockhil::validation::loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/" + scenario + ".yaml")
      .cfg.plant.geometric;
}

Pose at(double x, double y, double z) {
  Pose p;  // identity orientation
  p.position_m = Vec3(x, y, z);
  return p;
}

void run(benchmark::State& state, const char* scenario, const Pose& P_in_A) {
  dockhil::contact::GeometricContact gc(geometry(scenario));
  Twist tw;
  tw.linear_mps = Vec3(0.0, 0.0, -0.05);
  double t = 0.0;  // s
  int points = 0;
  for (auto _ : state) {
    const auto& st = gc.evaluate(t, P_in_A, tw);
    points = st.num_points;
    benchmark::DoNotOptimize(st.on_active_in_A.force_N.data());
    benchmark::DoNotOptimize(t);  // time fixed: prescribed motions stay at their start
  }
  state.counters["contact_points"] = points;
}

void ProbeConeApart(benchmark::State& s) { run(s, "seed001_condition1", at(0.1, 0.0, 0.16)); }
void ProbeConeInContact(benchmark::State& s) { run(s, "seed001_condition1", at(0.1, 0.0, 0.137)); }
void ThreeJawApart(benchmark::State& s) { run(s, "seed000_frontal", at(0.0, 0.0, 0.05)); }
void ThreeJawSeated(benchmark::State& s) { run(s, "seed000_frontal", at(0.0, 0.0, -0.0001)); }

// The safety monitor's interference check of one commanded pose (15 leg pairs, the plates),
// on the reference platform (config/stewart.urdf): once per tick.
void InterferenceCheckPerPose(benchmark::State& state) {
  const auto spec = dockhil::validation::loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition1.yaml");
  const dockhil::model::StewartGeometry g = dockhil::config::loadPlatform(spec.cfg);
  dockhil::exec::InterferenceConfig cfg;
  cfg.enabled = true;
  dockhil::exec::InterferenceCheck check(cfg, g);
  Pose top = g.home_top_in_base;
  double yaw = 0.0;
  for (auto _ : state) {
    top.orientation = dockhil::model::Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
    yaw = yaw > 0.5 ? 0.0 : yaw + 1e-4;
    benchmark::DoNotOptimize(check.check(top).clearance_m);
  }
}

// The same with the rig's frame (four columns beside the legs and a beam over the top) and the
// seed-000 mechanisms (6 spheres fixed at A_in_base, 7 boxes on the top at P_in_top): 15 + 1 +
// 5 x 7 + 6 x 7 + 7 x 12 = 177 pairs (SafetyMonitor::checkClearance), most of them bounded out.
void InterferenceCheckWithFrameAndMechanisms(benchmark::State& state) {
  auto spec = dockhil::validation::loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed000_frontal.yaml");
  const dockhil::model::StewartGeometry g = dockhil::config::loadPlatform(spec.cfg);
  dockhil::config::resolveMounting(spec.cfg, g);
  dockhil::config::SafetyConfig s;
  s.interference = true;
  s.min_clearance_m = 0.0;
  s.interference_mechanisms = true;
  for (int k = 0; k < 4; ++k) {
    dockhil::contact::ShapeSpec column;
    column.name = "column" + std::to_string(k + 1);
    column.type = dockhil::contact::ShapeType::kBox;
    column.box_size_m = Vec3(0.1, 0.1, 2.0);
    const double a = k * M_PI / 2.0 + M_PI / 4.0;
    column.pose.position_m = Vec3(1.4 * std::cos(a), 1.4 * std::sin(a), 1.0);
    s.frame_shapes.push_back(column);
  }
  dockhil::contact::ShapeSpec beam;
  beam.name = "beam";
  beam.type = dockhil::contact::ShapeType::kBox;
  beam.box_size_m = Vec3(2.8, 0.2, 0.1);
  beam.pose.position_m = Vec3(0.0, 0.6, 2.05);
  s.frame_shapes.push_back(beam);
  const auto& p = spec.cfg.plant;
  dockhil::exec::SafetyMonitor monitor(
      s, g, 1e-3, dockhil::exec::MountedMechanisms{&p.geometric.active, p.A_in_base, &p.geometric.passive, p.P_in_top});
  Pose top = g.home_top_in_base;
  double yaw = 0.0, t = 0.0;
  for (auto _ : state) {
    top.orientation = dockhil::model::Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
    yaw = yaw > 0.2 ? 0.0 : yaw + 1e-4;
    benchmark::DoNotOptimize(monitor.checkClearance(t, top));
    t += 1e-3;
  }
  state.counters["clearance_m"] = monitor.lastClearance();
}

// The shipped seed-001 check (condition 2's file and start pose): the probe's head fixed at
// A_in_base, the drogue on the top as its stand-ins (the cone shell's hull cone, the socket
// floor's 50 mm disc; contact/interference_standin.h), the legs, the base plate and the top plate
// with its opening (against the head, a sphere, its closed form): 15 + 1 + 3 x 6 + 1 + 2 = 37 pairs.
void InterferenceCheckWithSeed001Drogue(benchmark::State& state) {
  auto spec = dockhil::validation::loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition2.yaml");
  const dockhil::model::StewartGeometry g = dockhil::validation::resolveScenario(spec);
  const dockhil::model::StewartKinematics kin(g);
  dockhil::config::SafetyConfig s = spec.cfg.executive.safety;
  s.min_clearance_m = 0.0;
  const auto& p = spec.cfg.plant;
  dockhil::exec::SafetyMonitor monitor(
      s, g, 1e-3, dockhil::exec::MountedMechanisms{&p.geometric.active, p.A_in_base, &p.geometric.passive, p.P_in_top});
  const Pose start = dockhil::config::scenarioStartPose(spec.cfg, kin);
  Pose top = start;
  double yaw = 0.0, t = 0.0;
  for (auto _ : state) {
    top.orientation = dockhil::model::Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ())) * start.orientation;
    yaw = yaw > 0.2 ? 0.0 : yaw + 1e-4;
    benchmark::DoNotOptimize(monitor.checkClearance(t, top));
    t += 1e-3;
  }
  state.counters["clearance_m"] = monitor.lastClearance();
}

BENCHMARK(InterferenceCheckPerPose);
BENCHMARK(InterferenceCheckWithSeed001Drogue);
BENCHMARK(InterferenceCheckWithFrameAndMechanisms);
BENCHMARK(ProbeConeApart);
BENCHMARK(ProbeConeInContact);
BENCHMARK(ThreeJawApart);
BENCHMARK(ThreeJawSeated);

}  // namespace

BENCHMARK_MAIN();
