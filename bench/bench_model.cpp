// Per-tick model work on the reference rig: figures, never a gate. Run:
//   ./build/release/bench/bench_model --benchmark_min_time=0.5
// DOCKHIL_BENCH_SET="key=value;key=value" applies config overrides (e.g. solver tolerances).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "dockhil/config/rig_config.h"
#include "dockhil/core/docking_model.h"
#include "dockhil/model/plant.h"
#include "dockhil/validation/validation_run.h"

namespace {

using namespace dockhil;

std::vector<std::string> overrides() {
  std::vector<std::string> out;
  const char* env = std::getenv("DOCKHIL_BENCH_SET");
  if (env == nullptr) return out;
  std::stringstream ss(env);
  std::string item;
  while (std::getline(ss, item, ';')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

struct Rig {
  config::RigConfig cfg;
  model::StewartGeometry geometry;
  Rig() : cfg(config::loadRigConfig(std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml", overrides())),
          geometry(config::loadPlatform(cfg)) {
    config::resolveMounting(cfg, geometry);
  }
};

const Rig& rig() {
  static const Rig r;
  return r;
}

// A contact-like wrench that changes every tick (the worst case: CVODE restarts each step).
model::Wrench contactWrench(long k) {
  model::Wrench w;
  w.force_N = model::Vec3(0.3 * std::sin(0.01 * static_cast<double>(k)), 0.0,
                          -38.0 * std::abs(std::sin(0.0258 * static_cast<double>(k))));
  w.torque_Nm = model::Vec3(0.01, -0.02, 0.0);
  return w;
}

void BM_DynamicsStep(benchmark::State& state) {
  const auto& cfg = rig().cfg;
  model::SpacecraftPair pair(cfg.active, cfg.passive, cfg.dynamics);
  model::BodyState a, p;
  config::initialStates(cfg, a, p);
  pair.reset(0.0, a, p);
  long k = 0;
  for (auto _ : state) {
    pair.step(cfg.period_s, contactWrench(k++));
    benchmark::DoNotOptimize(pair.time());
  }
  const auto st = pair.stats();
  state.counters["steps/tick"] = static_cast<double>(st.steps) / static_cast<double>(k);
  state.counters["rhs/tick"] = static_cast<double>(st.rhs_evals) / static_cast<double>(k);
}
BENCHMARK(BM_DynamicsStep);

void BM_DynamicsStepFreeFlight(benchmark::State& state) {
  const auto& cfg = rig().cfg;
  model::SpacecraftPair pair(cfg.active, cfg.passive, cfg.dynamics);
  model::BodyState a, p;
  config::initialStates(cfg, a, p);
  pair.reset(0.0, a, p);
  for (auto _ : state) {
    pair.step(cfg.period_s, model::Wrench{});
    benchmark::DoNotOptimize(pair.time());
  }
}
BENCHMARK(BM_DynamicsStepFreeFlight);

void BM_InverseKinematics(benchmark::State& state) {
  const model::StewartKinematics kin(rig().geometry);
  model::Pose pose = rig().geometry.home_top_in_base;
  double s = 0.0;
  for (auto _ : state) {
    pose.position_m.z() = rig().geometry.home_top_in_base.position_m.z() + 0.01 * std::sin(s += 0.001);
    benchmark::DoNotOptimize(kin.inverse(pose));
  }
}
BENCHMARK(BM_InverseKinematics);

void BM_ForwardKinematics(benchmark::State& state) {
  const model::StewartKinematics kin(rig().geometry);
  const model::Pose home = rig().geometry.home_top_in_base;
  model::Pose target = home;
  target.position_m += model::Vec3(0.002, -0.001, 0.003);
  target.orientation = model::quatFromRotationVector(model::Vec3(0.001, 0.002, -0.001)) * home.orientation;
  const model::LegVector L = kin.inverse(target);
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.forward(L, home));  // from the last tick's pose: a few mm away
  }
}
BENCHMARK(BM_ForwardKinematics);

void BM_CompensatorUpdate(benchmark::State& state) {
  model::Compensator comp(rig().cfg.compensation);
  model::RelativeState rs;
  comp.reset(rs);
  double t = 0.0;
  for (auto _ : state) {
    t += 1e-3;
    rs.P_in_A.position_m.z() = 0.005 * std::sin(25.8 * t);
    rs.twist_in_A.linear_mps.z() = 0.129 * std::cos(25.8 * t);
    benchmark::DoNotOptimize(comp.update(rs));
  }
}
BENCHMARK(BM_CompensatorUpdate);

void BM_WholeModelTick(benchmark::State& state) {
  const auto& cfg = rig().cfg;
  const model::StewartKinematics kin(rig().geometry);
  core::DockingModel dm(config::dockingModelParams(cfg), kin);
  model::BodyState a, p;
  config::initialStates(cfg, a, p);
  dm.reset(0.0, a, p);
  long k = 0;
  for (auto _ : state) {
    // Raw sensor reading in S (the sensor frame is flipped relative to A).
    const model::Wrench w = model::transformWrench(contactWrench(k++), cfg.plant.sensor.S_in_A.inverse());
    benchmark::DoNotOptimize(dm.tick(w));
    if (k % 2000 == 0) {
      state.PauseTiming();
      dm.reset(0.0, a, p);  // stay inside the workspace
      state.ResumeTiming();
    }
  }
}
BENCHMARK(BM_WholeModelTick);

void BM_PlantTick(benchmark::State& state) {
  const auto& cfg = rig().cfg;
  const model::StewartKinematics kin(rig().geometry);
  model::Plant plant(cfg.plant, kin);
  plant.reset(0.0, rig().geometry.home_top_in_base);
  const model::LegVector L = kin.inverse(rig().geometry.home_top_in_base);
  double t = 0.0;
  for (auto _ : state) {
    plant.commandLegs(t, L);
    t += cfg.period_s;
    plant.advance(t);
    benchmark::DoNotOptimize(plant.sensorSample(t));
  }
}
BENCHMARK(BM_PlantTick);

}  // namespace

BENCHMARK_MAIN();
