// The coordination-number model C_jamming (sweeps/rheology_fit.hpp) fitted to synthetic data.
// The data come from the formula written out here, independently of the fitter's value
// function, on the study's grid (shear rates 1e-3 .. 1 mapped to I, p* = 0.0025 .. 0.1), so a
// wrong exponent, sign or parameter order in the model would show as constants not recovered.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sweeps/rheology_fit.hpp"

namespace rheodem {
namespace {

struct JammingTruth {
  double C_J = 6.6, A = 13.0, B = 4.3, beta = 0.32, gamma = -0.10;
};

// C = C_J + A sqrt(p*) - B I^beta p*^gamma, written without the model's code.
double coordination(const JammingTruth& t, double I, double ps) {
  const double softness_term = t.A * std::sqrt(ps);
  const double shear_term = t.B * std::exp(t.beta * std::log(I) + t.gamma * std::log(ps));
  return t.C_J + softness_term - shear_term;
}

SweepTable synthetic_table(const JammingTruth& truth, double rel_noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, rel_noise);
  SweepTable t;
  t.names = {"I", "p_star", "C"};
  t.columns.resize(3);
  for (double I : {0.002, 0.005, 0.01, 0.03, 0.1, 0.2, 0.35})
    for (double ps : {0.0025, 0.005, 0.01, 0.02, 0.05, 0.09}) {
      t.variant.push_back("w2");
      t.point.push_back("p");
      t.columns[0].push_back(I);
      t.columns[1].push_back(ps);
      t.columns[2].push_back(coordination(truth, I, ps) * (1 + noise(rng)));
    }
  return t;
}

double truth_at(const JammingTruth& t, int j) {
  const double v[] = {t.C_J, t.A, t.B, t.beta, t.gamma};
  return v[j];
}

TEST(CModelFit, NoiselessDataGiveTheConstantsExactly) {
  const JammingTruth truth;
  const ModelFit f = fit_model(synthetic_table(truth, 0.0, 1), "w2", rheology_model("C_jamming"), FitCuts{});
  ASSERT_TRUE(f.result.converged) << f.result.message;
  for (int j = 0; j < 5; ++j) EXPECT_NEAR(f.result.params[j], truth_at(truth, j), 1e-6 * std::abs(truth_at(truth, j)));
  EXPECT_LT(std::max(std::abs(f.min_relative), std::abs(f.max_relative)), 1e-9);
}

TEST(CModelFit, NoisyDataRecoverTheConstantsWithinTheirErrors) {
  // 1 % relative noise, about the scatter of the measured C around the model.
  const JammingTruth truth;
  int within_one = 0, total = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const ModelFit f = fit_model(synthetic_table(truth, 0.01, seed), "w2", rheology_model("C_jamming"), FitCuts{});
    ASSERT_TRUE(f.result.converged) << f.result.message;
    ASSERT_EQ(f.points, 42u);
    for (int j = 0; j < 5; ++j) {
      const double deviation = std::abs(f.result.params[j] - truth_at(truth, j));
      EXPECT_LT(deviation, 4 * f.result.errors[j]) << "constant " << j << ", seed " << seed;
      // On the study's grid every constant is determined to better than 30 %.
      EXPECT_LT(f.result.errors[j] / std::abs(truth_at(truth, j)), 0.3) << "constant " << j;
      within_one += deviation < f.result.errors[j];
      ++total;
    }
    EXPECT_NEAR(f.rms_relative, 0.01, 0.004);
  }
  // About 68 % within one standard error (100 estimates: binomial sd ~5 %).
  EXPECT_GT(double(within_one) / total, 0.5);
  EXPECT_LT(double(within_one) / total, 0.85);
}

}  // namespace
}  // namespace rheodem
