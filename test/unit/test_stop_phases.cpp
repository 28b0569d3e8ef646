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

}  // namespace
}  // namespace dockhil::validation
