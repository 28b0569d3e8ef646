// The separating stop's records against the commanded poses themselves (validation/scenario.h,
// exec/executive.h; docs/executive.md#the-separating-stop): which tick each stop phase begins on,
// found from the motion law of the commands (independent of the executive's phase labels), must
// be the tick the series labels with that phase, and the stop's per-phase figures must come from
// the ticks of that phase.
//
// The reference: the centring, the separation and the return home are rest-to-rest quintics
// p = A + s(tau) (B - A), s = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = (t - t0) / T. Between two
// phases the command comes to rest (a local minimum of the commanded speed); A and B are the
// commands there. The interior ticks (0.05 < s < 0.95) give tau by inverting s, and a straight
// line through (t, tau) gives t0 (the tick the phase took over on, where the previous one's
// command reached its rest pose) and T; the phase's first command is the first tick after t0.
// The brake's first command is the first tick whose command leaves the running command's law:
// its third difference jumps (the run's commands, 20 ms after the contact's transients, have jerk
// below ~300 m/s^3; the brake's first one over 2000 m/s^3).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "dockhil/validation/scenario.h"

namespace dockhil::validation {
namespace {

using model::Vec3;

double smooth(double tau) { return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau)); }
double invSmooth(double s) {
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 60; ++i) {
    const double m = 0.5 * (lo + hi);
    (smooth(m) < s ? lo : hi) = m;
  }
  return 0.5 * (lo + hi);
}

Vec3 position(const std::array<double, 7>& a) { return Vec3(a[0], a[1], a[2]); }

struct Fit {
  double t0 = 0.0, T = 0.0, max_residual = 0.0;
};
// The rest-to-rest quintic through the commands a..b (A = p[a], B = p[b]).
Fit fitQuintic(const std::vector<std::array<double, 7>>& cmd, const std::vector<double>& t, std::size_t a, std::size_t b) {
  const Vec3 A = position(cmd[a]), D = position(cmd[b]) - A;
  double n = 0, st = 0, su = 0, stt = 0, stu = 0;
  std::vector<std::pair<double, double>> pts;
  for (std::size_t i = a; i <= b; ++i) {
    const double s = (position(cmd[i]) - A).dot(D) / D.squaredNorm();
    if (s <= 0.05 || s >= 0.95) continue;
    const double u = invSmooth(s);
    pts.emplace_back(t[i], u);
    n += 1; st += t[i]; su += u; stt += t[i] * t[i]; stu += t[i] * u;
  }
  Fit f;
  const double slope = (n * stu - st * su) / (n * stt - st * st);
  const double icpt = (su - slope * st) / n;
  f.T = 1.0 / slope;
  f.t0 = -icpt / slope;
  for (const auto& [ti, u] : pts) f.max_residual = std::max(f.max_residual, std::abs(u - (slope * ti + icpt)));
  return f;
}

// Seed 001 (a docking run captured, then the separating stop: brake, centre, separate, home).
TEST(StopPhases, EachTicksLabelIsThePhaseItsCommandCameFrom) {
  for (int c : {1, 3}) {
    SCOPED_TRACE("condition " + std::to_string(c));
    ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition" +
                                     std::to_string(c) + ".yaml");
    const model::StewartGeometry g = resolveScenario(spec);
    const model::StewartKinematics kin(g);
    const ScenarioResult r = runScenario(spec, kin, true);
    ASSERT_TRUE(r.failure.empty()) << r.failure;
    ASSERT_EQ(r.final_state, "done");
    const ScenarioSeries& s = r.series;
    const double dt = spec.cfg.period_s;
    const std::size_t n = s.stop_t_s.size();
    ASSERT_GT(n, 100u);
    ASSERT_EQ(s.stop_cmd_top_in_base.size(), n);
    ASSERT_EQ(s.stop_phase.size(), n);
    ASSERT_EQ(s.cmd_top_in_base.size(), s.t_s.size());
    ASSERT_FALSE(s.stop_truncated);

    // The brake: the first command whose third difference (over the run's last 20 commands and
    // the stop's, one sequence) leaves the running law.
    std::vector<Vec3> all;
    for (const auto& a : s.cmd_top_in_base) all.push_back(position(a));
    for (const auto& a : s.stop_cmd_top_in_base) all.push_back(position(a));
    const std::size_t n_run = s.cmd_top_in_base.size();
    std::size_t brake_first = all.size();
    double run_jerk = 0.0;
    for (std::size_t i = n_run - 20; i < all.size(); ++i) {
      const double j = (all[i] - 3.0 * all[i - 1] + 3.0 * all[i - 2] - all[i - 3]).norm() / (dt * dt * dt);
      if (j > 1000.0) {
        brake_first = i;
        break;
      }
      run_jerk = std::max(run_jerk, j);
    }
    ASSERT_LT(brake_first, all.size());
    EXPECT_LT(run_jerk, 500.0);
    // Its tick in the stop series (the stop series starts at the first command that is not the run's).
    ASSERT_GE(brake_first, n_run);
    const std::size_t ref_brake = brake_first - n_run;

    // The rests between the phases: local minima of the commanded speed (per tick) below 1 % of its peak.
    std::vector<double> speed(n - 1);
    for (std::size_t i = 0; i + 1 < n; ++i)
      speed[i] = (position(s.stop_cmd_top_in_base[i + 1]) - position(s.stop_cmd_top_in_base[i])).norm() / dt;
    const double peak = *std::max_element(speed.begin(), speed.end());
    std::vector<std::size_t> rests;
    for (std::size_t i = 1; i + 1 < speed.size() && rests.size() < 4; ++i)
      if (speed[i] <= speed[i - 1] && speed[i] <= speed[i + 1] && speed[i] < 1e-2 * peak) rests.push_back(i);
    ASSERT_EQ(rests.size(), 4u);  // brake | centre | separate | home | at rest at home

    // Each rest-to-rest phase's first command: the first tick after its fitted t0.
    const int order[] = {1, 3, 2, 0};  // brake, centre, separate, home (exec::StopPhase)
    std::size_t first[4] = {ref_brake, 0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      const Fit f = fitQuintic(s.stop_cmd_top_in_base, s.stop_t_s, rests[static_cast<std::size_t>(k)],
                               rests[static_cast<std::size_t>(k) + 1]);
      EXPECT_LT(f.max_residual, 1e-5);  // the commands are that law
      std::size_t i = 0;
      while (i < n && s.stop_t_s[i] <= f.t0 + 0.5 * dt) ++i;
      first[k + 1] = i;
      // t0 falls on a tick (the one the previous phase reached its rest on).
      EXPECT_NEAR(f.t0, s.stop_t_s[i - 1], 0.05 * dt);
      std::printf("condition %d: phase %d begins at tick %zu of the stop (t %.4f s), law t0 %.6f s, T %.4f s\n", c,
                  order[k + 1], i, s.stop_t_s[i], f.t0, f.T);
    }
    EXPECT_EQ(ref_brake, 0u);  // the stop was requested before the tick: its first command is the brake's

    // Every tick's label: the phase whose span (first[k] up to first[k+1]) holds it.
    int wrong = 0;
    for (std::size_t i = 0; i < n; ++i) {
      int k = 0;
      while (k < 3 && i >= first[k + 1]) ++k;
      if (s.stop_phase[i] != order[k]) {
        if (wrong++ < 5) ADD_FAILURE() << "tick " << i << " (t " << s.stop_t_s[i] << " s): labelled " << s.stop_phase[i]
                                       << ", its command came from phase " << order[k];
      }
    }
    EXPECT_EQ(wrong, 0);

    // The per-phase figures from the reference's spans: the return home's peak force and the
    // plant's gap at the return home's first command; the whole stop's peak force.
    double home_peak = 0.0, stop_peak = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& w = s.stop_wrench[i];
      const double f = Vec3(w[0], w[1], w[2]).norm();
      stop_peak = std::max(stop_peak, f);
      if (i >= first[3]) home_peak = std::max(home_peak, f);
    }
    ASSERT_EQ(r.quantities.count("peak_home_force_N"), 1u);
    EXPECT_EQ(r.quantities.at("peak_home_force_N"), home_peak);
    EXPECT_EQ(r.quantities.at("peak_stop_force_N"), stop_peak);
    ASSERT_EQ(r.quantities.count("gap_at_return_home_m"), 1u);
    EXPECT_EQ(r.quantities.at("gap_at_return_home_m"), s.stop_gap_m[first[3]]);
  }
}

// The brake starts from the running command's acceleration (docs/executive.md#the-separating-stop):
// the commands, by finite differences and by a polynomial fit, show no acceleration step at the
// stop's start. Reference: the run's acceleration is the second difference of its last three
// commands; the brake's commands (seed 001 condition 1: 15 ticks from 0.48 m/s) are a quartic in
// time from the last run command (a cubic velocity profile), fitted by least squares, whose
// second derivative at 0 is the brake's initial acceleration and third its initial jerk. Before,
// the brake started at zero acceleration: a step of the run's 0.68 m/s^2, which the legs' third
// difference sees as a_run / W (harmless only while leg_jerk >= leg_accel / W).
TEST(StopPhases, TheBrakeContinuesTheRunsAcceleration) {
  ScenarioSpec spec = loadScenario(std::string(DOCKHIL_SOURCE_DIR) + "/config/scenarios/seed001_condition1.yaml");
  const model::StewartGeometry g = resolveScenario(spec);
  const model::StewartKinematics kin(g);
  const ScenarioResult r = runScenario(spec, kin, true);
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  const ScenarioSeries& s = r.series;
  const double dt = spec.cfg.period_s;
  const std::size_t n = s.cmd_top_in_base.size();
  ASSERT_GT(n, 3u);
  const Vec3 p1 = position(s.cmd_top_in_base[n - 1]), p2 = position(s.cmd_top_in_base[n - 2]),
             p3 = position(s.cmd_top_in_base[n - 3]);
  const Vec3 v_run = (p1 - p2) / dt, a_run = (p1 - 2.0 * p2 + p3) / (dt * dt);
  // The brake's commands up to (not including) its rest tick (tau clamped at 1 there).
  std::size_t k_end = 0;
  while (k_end < s.stop_phase.size() && s.stop_phase[k_end] == 1) ++k_end;
  ASSERT_GE(k_end, 8u);
  const std::size_t K = k_end - 1;
  Eigen::MatrixXd A(static_cast<Eigen::Index>(K), 4);
  Eigen::MatrixXd b(static_cast<Eigen::Index>(K), 3);
  for (std::size_t k = 0; k < K; ++k) {
    const double t = static_cast<double>(k + 1) * dt;  // the first brake command is one period after the last run command
    const auto row = static_cast<Eigen::Index>(k);
    A.row(row) << t, t * t, t * t * t, t * t * t * t;
    b.row(row) = (position(s.stop_cmd_top_in_base[k]) - p1).transpose();
  }
  const Eigen::MatrixXd c = A.colPivHouseholderQr().solve(b);
  const double residual = (A * c - b).cwiseAbs().maxCoeff();
  const Vec3 v0 = c.row(0).transpose(), a0 = 2.0 * c.row(1).transpose(), j0 = 6.0 * c.row(2).transpose();
  std::printf("run's last command: |v| %.4f m/s, |a| %.4f m/s^2; brake fit (%zu ticks, residual %.2g m): |v(0)| %.4f m/s, "
              "|a(0)| %.4f m/s^2, |a(0) - a_run| %.3g m/s^2 (a jerk of %.3g m/s^3 over one period), |j(0)| %.4g m/s^3\n",
              v_run.norm(), a_run.norm(), K, residual, v0.norm(), a0.norm(), (a0 - a_run).norm(), (a0 - a_run).norm() / dt,
              j0.norm());
  EXPECT_LT(residual, 1e-9);                                   // the brake is that quartic
  EXPECT_LT((v0 - v_run).norm(), 1e-6);                        // no velocity step
  EXPECT_GT(a_run.norm(), 0.3);                                // the run was accelerating (else the next check is empty)
  EXPECT_LT((a0 - a_run).norm(), 1e-3 * a_run.norm() + 1e-6);  // no acceleration step (before: the whole a_run)
  EXPECT_LE(j0.norm(), 0.5 * spec.cfg.executive.safety.leg_jerk_mps3);  // the brake's own jerk: within its half
  // The legs' targets as the safety monitor sees them (third difference over the 1 ms window)
  // across the stop's start: within half the jerk limit.
  std::vector<std::array<double, 6>> legs(s.leg_target_m.end() - 3, s.leg_target_m.end());
  legs.insert(legs.end(), s.stop_leg_target_m.begin(), s.stop_leg_target_m.begin() + 4);
  double leg_jerk = 0.0;
  for (std::size_t i = 3; i < legs.size(); ++i)
    for (std::size_t l = 0; l < 6; ++l)
      leg_jerk = std::max(leg_jerk, std::abs(legs[i][l] - 3.0 * legs[i - 1][l] + 3.0 * legs[i - 2][l] - legs[i - 3][l]) /
                                        (dt * dt * dt));
  std::printf("legs across the stop's start: peak third difference %.4g m/s^3 (limit %.4g)\n", leg_jerk,
              spec.cfg.executive.safety.leg_jerk_mps3);
  EXPECT_LE(leg_jerk, 0.5 * spec.cfg.executive.safety.leg_jerk_mps3);
}

}  // namespace
}  // namespace dockhil::validation
