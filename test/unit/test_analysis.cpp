// Validation metrics against synthetic signals with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "dockhil/validation/analysis.h"

namespace dockhil::validation {
namespace {

// A unilateral bounce: constant approach, half-sine force of frequency w, exit at R * |v_in|.
Signals halfSine(double w, double v_in, double R, double t_contact, double fmax, double T = 1e-3, double dur = 1.0) {
  Signals s;
  s.period_s = T;
  const int n = static_cast<int>(dur / T);
  const double D = M_PI / w;
  for (int k = 0; k < n; ++k) {
    const double t = k * T;
    double f = 0.0, v = v_in;
    if (t >= t_contact && t <= t_contact + D) {
      f = fmax * std::sin(w * (t - t_contact));
      v = v_in + (1.0 + R) * (-v_in) * (1.0 - std::cos(w * (t - t_contact))) / 2.0;
    } else if (t > t_contact + D) {
      v = -R * v_in;
    }
    s.force_N.push_back(f);
    s.velocity_mps.push_back(v);
  }
  return s;
}

TEST(Analysis, NaturalFrequencyOfTwoMassesAndASpring) {
  // Equal masses: reduced mass m/2, wn = sqrt(2K/m).
  EXPECT_NEAR(naturalFrequency(1e5, 300.0, 300.0), std::sqrt(2e5 / 300.0), 1e-12);
  // One infinite mass: wn -> sqrt(K/m).
  EXPECT_NEAR(naturalFrequency(1e5, 300.0, 1e12), std::sqrt(1e5 / 300.0), 1e-6);
}

TEST(Analysis, UnilateralRecoversFrequencyAndReboundFromAHalfSine) {
  const double w = 25.8199, v_in = -0.01;
  for (const double thr : {0.2, 0.5, 2.0}) {
    for (const double t0 : {0.4003, 0.41537}) {  // contact between samples
      const Signals s = halfSine(w, v_in, 0.97, t0, 38.7);
      const Metrics m = analyseUnilateral(s, thr, 25.0);
      ASSERT_TRUE(m.ok) << m.error;
      EXPECT_NEAR(m.wnc_radps / w, 1.0, 2e-4) << "threshold " << thr;
      EXPECT_NEAR(m.rebound, 0.97, 1e-12);
      EXPECT_NEAR(m.rebound_error, 0.03, 1e-12);
      EXPECT_NEAR(m.frequency_error, std::abs(25.0 - m.wnc_radps) / 25.0, 1e-15);
      EXPECT_NEAR(m.peak_force_N, 38.7, 0.01);
      EXPECT_NEAR(m.v_in_mps, v_in, 1e-15);
    }
  }
}

TEST(Analysis, UnilateralIgnoresNoiseSpikesAboveTheThreshold) {
  const double w = 25.8199;
  Signals s = halfSine(w, -0.01, 1.0, 0.5, 38.7);
  s.force_N[100] = 0.9;  // two isolated spikes above a 0.5 N threshold, before and after the pulse
  s.force_N[101] = 0.7;
  s.force_N[900] = 0.8;
  const Metrics m = analyseUnilateral(s, 0.5, w);
  ASSERT_TRUE(m.ok) << m.error;
  EXPECT_NEAR(m.contact_start_s, 0.5, 1e-4);
  EXPECT_NEAR(m.wnc_radps / w, 1.0, 2e-4);
}

TEST(Analysis, UnilateralReportsWhyItCannotMeasure) {
  Signals none = halfSine(25.0, -0.01, 1.0, 0.4, 0.1);  // never above threshold
  EXPECT_FALSE(analyseUnilateral(none, 0.5, 25.0).ok);
  EXPECT_NE(analyseUnilateral(none, 0.5, 25.0).error.find("no contact"), std::string::npos);
  Signals late = halfSine(25.0, -0.01, 1.0, 0.95, 40.0);  // pulse cut by the end of the run
  EXPECT_NE(analyseUnilateral(late, 0.5, 25.0).error.find("did not end"), std::string::npos);
}

TEST(Analysis, BilateralRecoversFrequencyAndGrowthPerHalfCycle) {
  const double w = 25.8199, g = 1.02;  // amplitude grows 2 % per half cycle
  const double sigma = std::log(g) * w / M_PI;
  Signals s;
  for (int k = 0; k < 2000; ++k) {
    const double t = k * 1e-3;
    s.force_N.push_back(40.0 * std::exp(sigma * t) * std::sin(w * t + 0.3));
    s.velocity_mps.push_back(0.0);
  }
  const Metrics m = analyseBilateral(s, w);
  ASSERT_TRUE(m.ok) << m.error;
  EXPECT_NEAR(m.wnc_radps / w, 1.0, 1e-3);
  EXPECT_NEAR(m.rebound, g, 2e-3);
  EXPECT_GT(m.cycles, 10);
}

// ---- the streaming analyser equals the batch analysis --------------------------------------

Metrics streamed(const Signals& s, bool unilateral, double threshold, double wn) {
  ContactAnalyser a(unilateral, s.period_s, threshold, wn);
  a.reset(s.t0_s);
  for (std::size_t k = 0; k < s.force_N.size(); ++k) a.push(s.force_N[k], s.velocity_mps[k]);
  EXPECT_EQ(a.samples(), s.force_N.size());
  return a.result();
}

void expectSame(const Metrics& batch, const Metrics& stream, const char* what) {
  EXPECT_EQ(batch.ok, stream.ok) << what << ": " << batch.error << " / " << stream.error;
  EXPECT_EQ(batch.error, stream.error) << what;
  // The same arithmetic on the same samples: equal, not merely close.
  EXPECT_EQ(batch.wnc_radps, stream.wnc_radps) << what;
  EXPECT_EQ(batch.rebound, stream.rebound) << what;
  EXPECT_EQ(batch.peak_force_N, stream.peak_force_N) << what;
  EXPECT_EQ(batch.contact_start_s, stream.contact_start_s) << what;
  EXPECT_EQ(batch.contact_duration_s, stream.contact_duration_s) << what;
  EXPECT_EQ(batch.v_in_mps, stream.v_in_mps) << what;
  EXPECT_EQ(batch.v_out_mps, stream.v_out_mps) << what;
  EXPECT_EQ(batch.cycles, stream.cycles) << what;
}

TEST(ContactAnalyser, EqualsTheBatchAnalysisOnUnilateralPulsesAndTheirFailures) {
  const double w = 25.8;
  struct Case {
    const char* what;
    Signals s;
  };
  std::vector<Case> cases;
  cases.push_back({"reference pulse", halfSine(w, -0.01, 1.0, 0.3, 38.7)});
  cases.push_back({"rebound 0.8, t0 offset", halfSine(w, -0.01, 0.8, 0.25, 20.0)});
  cases.back().s.t0_s = 1.234;
  cases.push_back({"long pulse (> the ring)", halfSine(2.0, -0.01, 1.0, 0.1, 5.0, 1e-3, 3.0)});
  cases.push_back({"no contact", halfSine(w, -0.01, 1.0, 5.0, 38.7)});
  cases.push_back({"contact at the start", halfSine(w, -0.01, 1.0, 0.0, 38.7)});
  cases.push_back({"contact not ended", halfSine(w, -0.01, 1.0, 0.95, 38.7)});
  cases.push_back({"a pulse still rising in the last samples", halfSine(w, -0.01, 1.0, 0.998, 38.7)});
  cases.push_back({"receding", halfSine(w, 0.01, 1.0, 0.3, 38.7)});
  // Two humps more than the analyser's history apart, the first higher: the peak is the first.
  Signals humps = halfSine(w, -0.01, 1.0, 0.3, 1.0);
  for (std::size_t k = 300; k < 520; ++k) {
    const double x = static_cast<double>(k - 300);
    humps.force_N[k] = 40.0 * std::exp(-0.5 * (x - 10.0) * (x - 10.0) / 9.0) + 5.0 +
                       20.0 * std::exp(-0.5 * (x - 150.0) * (x - 150.0) / 100.0);
  }
  cases.push_back({"two humps far apart", humps});
  Signals noisy = halfSine(w, -0.01, 1.0, 0.3, 38.7);
  unsigned seed = 7;
  for (double& f : noisy.force_N) {  // deterministic noise around the threshold
    seed = seed * 1103515245u + 12345u;
    f += 0.6 * (static_cast<double>(seed % 1000) / 1000.0 - 0.5);
  }
  cases.push_back({"noise crossing the threshold", noisy});
  for (const auto& c : cases) expectSame(analyseUnilateral(c.s, 0.5, w), streamed(c.s, true, 0.5, w), c.what);
}

TEST(ContactAnalyser, EqualsTheBatchAnalysisOnBilateralOscillations) {
  for (const double zeta : {0.0, 0.02, -0.01}) {
    Signals s;
    s.period_s = 1e-3;
    s.t0_s = 0.5;
    const double w = 25.8;
    for (int k = 0; k < 2500; ++k) {
      const double t = k * s.period_s;
      s.force_N.push_back(30.0 * std::exp(-zeta * w * t) * std::sin(w * t + 0.3));
      s.velocity_mps.push_back(-0.01 * std::cos(w * t));
    }
    expectSame(analyseBilateral(s, w), streamed(s, false, 0.5, w), "damped/growing oscillation");
  }
  Signals short_s;
  short_s.period_s = 1e-3;
  for (int k = 0; k < 100; ++k) {
    short_s.force_N.push_back(std::sin(0.05 * k));
    short_s.velocity_mps.push_back(0.0);
  }
  expectSame(analyseBilateral(short_s, 1.0), streamed(short_s, false, 0.5, 1.0), "fewer than two cycles");
}

// ---- the fit survives noise --------------------------------------------------------------

TEST(AnalysisFit, RecoversFrequencyAndReboundFromAHalfSineUnderNoiseWithinItsConfidence) {
  const double w = 25.8, R = 0.97;
  const Signals clean = halfSine(w, -0.01, R, 0.4, 38.7);
  const Metrics c = analyseUnilateralFit(clean, w);
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_NEAR(c.wnc_radps, w, 1e-6 * w) << "a clean half sine is the model";
  EXPECT_NEAR(c.rebound, R, 1e-6);
  EXPECT_NEAR(c.peak_force_N, 38.7, 1e-6);
  for (const double sigma : {0.5, 1.0}) {
    int inside_w = 0, inside_r = 0;
    const int trials = 20;
    for (int seed = 1; seed <= trials; ++seed) {
      Signals s = clean;
      std::mt19937 rng(static_cast<unsigned>(seed));
      std::normal_distribution<double> noise(0.0, sigma);
      for (double& f : s.force_N) f += noise(rng);
      // The velocities are the simulated bodies' (the force noise enters them through the
      // dynamics): a random walk of the noise impulse on the reduced mass, 150 kg, from where the
      // analysis starts to look (100 ms before the contact; the walk before that is part of the
      // approach velocity itself).
      double dv = 0.0;
      for (std::size_t k = 295; k < s.velocity_mps.size(); ++k) {
        dv -= s.force_N[k] - clean.force_N[k] == 0.0 ? 0.0 : (s.force_N[k] - clean.force_N[k]) * s.period_s / 150.0;
        s.velocity_mps[k] += dv;
      }
      const Metrics m = analyseUnilateralFit(s, w);
      ASSERT_TRUE(m.ok) << "sigma " << sigma << " seed " << seed << ": " << m.error;
      EXPECT_GT(m.rebound, 0.0);
      EXPECT_LT(m.frequency_error, 0.03) << "sigma " << sigma << " seed " << seed;
      EXPECT_LT(m.wnc_ci95_radps, 0.02 * w) << "about 1 % at 1 N on a 38.7 N pulse";
      EXPECT_NEAR(m.noise_N, sigma, 0.3 * sigma) << "the residuals are the noise";
      inside_w += std::abs(m.wnc_radps - w) <= m.wnc_ci95_radps ? 1 : 0;
      inside_r += std::abs(m.rebound - R) <= m.rebound_ci95 ? 1 : 0;
    }
    // 95 % intervals: at least 15 of 20 cover the truth (P(fewer) < 0.3 % if they are honest).
    EXPECT_GE(inside_w, 15) << "sigma " << sigma;
    EXPECT_GE(inside_r, 15) << "sigma " << sigma;
  }
}

TEST(AnalysisFit, ReportsWhyItCannotMeasure) {
  Signals flat;
  flat.period_s = 1e-3;
  flat.force_N.assign(1000, 0.0);
  flat.velocity_mps.assign(1000, -0.01);
  EXPECT_FALSE(analyseUnilateralFit(flat, 25.8).ok);
  const Signals late = halfSine(25.8, -0.01, 1.0, 0.95, 38.7);
  const Metrics m = analyseUnilateralFit(late, 25.8);
  EXPECT_FALSE(m.ok);
  EXPECT_FALSE(m.error.empty());
}

}  // namespace
}  // namespace dockhil::validation
