// Least-squares fits recover known parameters from synthetic noisy data within their reported
// errors: the generic fitter on a shear-band profile (known noise), and every rheology model on
// a synthetic sweep table (noise of unknown size, errors from the residual scatter).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "analysis/fits/least_squares.hpp"
#include "sweeps/rheology_fit.hpp"

namespace rheodem {
namespace {

TEST(LeastSquares, ShearBandProfileWithKnownNoise) {
  // 1/2 + 1/2 erf((r - Rc)/W), the split-bottom band profile; sigma known: unscaled covariance.
  const double Rc = 62.0, W = 7.5, sigma = 0.01;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, sigma);
  const int n = 60;
  Eigen::MatrixXd r(n, 1);
  Eigen::VectorXd y(n), s = Eigen::VectorXd::Constant(n, sigma);
  for (int i = 0; i < n; ++i) {
    r(i, 0) = 20.0 + i * 1.5;
    y[i] = 0.5 + 0.5 * std::erf((r(i, 0) - Rc) / W) + noise(rng);
  }
  auto profile = [](const Eigen::VectorXd& x, const Eigen::VectorXd& p) { return 0.5 + 0.5 * std::erf((x[0] - p[0]) / p[1]); };
  LeastSquaresOptions o;
  o.scale_errors = false;
  const LeastSquaresResult f = fit_curve(profile, r, y, s, Eigen::Vector2d(50.0, 3.0), o);
  ASSERT_TRUE(f.converged) << f.message;
  EXPECT_LT(std::abs(f.params[0] - Rc), 3 * f.errors[0]);
  EXPECT_LT(std::abs(f.params[1] - W), 3 * f.errors[1]);
  // chi^2 / dof of a correct model with the true sigma is 1 within sqrt(2/dof) (3 standard deviations)
  EXPECT_NEAR(f.reduced_chi2, 1.0, 3 * std::sqrt(2.0 / f.dof));
  EXPECT_GT(f.errors[0], 0);
}

TEST(LeastSquares, TooFewDataIsAnError) {
  auto r = [](const Eigen::VectorXd& p) { return Eigen::VectorXd::Constant(1, p[0] + p[1]); };
  EXPECT_THROW(least_squares(r, Eigen::Vector2d(1, 1)), std::invalid_argument);
}

// True parameters of the synthetic data: realistic dense-flow values, away from the start values.
Eigen::VectorXd true_params(const RheologyModel& m) { return 1.15 * m.start; }

// The models as docs/science.md and docs/sweeps.md write them, typed here again apart from
// analysis/rheology_fit.cpp (rearranged, by parameter name) so that the synthetic data do not
// come from the fitter's own value(): a wrong formula there fits these data badly.
double independent_value(const std::string& model, double I, double ps, const Eigen::VectorXd& p) {
  if (model == "mu_classical") {  // mu0 + (mu_inf - mu0) / (1 + I0/I)
    const double mu0 = p[0], mu_inf = p[1], I0 = p[2];
    return (mu0 * I0 + mu_inf * I) / (I0 + I);
  }
  if (model == "mu_soft") {  // mu0 (1 + (mu_inf/mu0 - 1) / (1 + I_mu/I)) (1 - (p*/p*_mu)^0.5)
    const double mu0 = p[0], mu_inf = p[1], I_mu = p[2], ps_mu = p[3];
    return (mu0 + (mu_inf - mu0) * I / (I + I_mu)) * (1 - std::sqrt(ps) / std::sqrt(ps_mu));
  }
  if (model == "phi_soft") {  // phi0 (1 - I/I_phi) (1 + p*/p*_phi)
    const double phi0 = p[0], I_phi = p[1], ps_phi = p[2];
    return phi0 * (I_phi - I) / I_phi * (ps_phi + ps) / ps_phi;
  }
  const double C0 = p[0], I_C = p[1], ps_C = p[2], alpha = p[3];
  const double softness = 1 + std::exp(alpha * std::log(ps / ps_C));  // 1 + (p*/p*_C)^alpha
  if (model == "C_published") return C0 * (1 - I / I_C) * softness;
  if (model == "C_sqrt") return C0 * (1 - std::sqrt(I) / std::sqrt(I_C)) * softness;
  const double beta = p[4], drop = std::exp(beta * std::log(I / I_C));  // (I/I_C)^beta
  if (model == "C_power") return C0 * (1 - drop) * softness;
  if (model == "C_exp") return C0 * softness / std::exp(drop);
  if (model == "C_additive") return C0 * (softness - drop);
  throw std::invalid_argument("no independent formula for " + model);
}

// A synthetic sweep table: I x p* grid, every quantity drawn from its model with relative noise.
SweepTable synthetic_table(const RheologyModel& m, double rel_noise, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, rel_noise);
  SweepTable t;
  t.names = {"I", "p_star", m.quantity};
  t.columns.resize(3);
  const Eigen::VectorXd p = true_params(m);
  for (double I : {0.003, 0.01, 0.03, 0.1, 0.2, 0.3, 0.6})  // 0.6: outside the cut, garbage value
    for (double ps : {0.0025, 0.01, 0.025, 0.05}) {
      t.variant.push_back("w2");
      t.point.push_back("p");
      t.columns[0].push_back(I);
      t.columns[1].push_back(ps);
      t.columns[2].push_back(I > 0.5 ? 123.0 : independent_value(m.name, I, ps, p) * (1 + noise(rng)));
    }
  return t;
}

class ModelRecovery : public ::testing::TestWithParam<std::string> {};

// The fitter's formula is the documented one, point by point, over the fitted range.
TEST_P(ModelRecovery, ModelValueIsTheDocumentedFormula) {
  const RheologyModel& m = rheology_model(GetParam());
  const Eigen::VectorXd p = true_params(m);
  for (double I : {0.003, 0.03, 0.3})
    for (double ps : {0.0025, 0.025, 0.1}) {
      const double want = independent_value(m.name, I, ps, p);
      EXPECT_NEAR(m.value(I, ps, p), want, 1e-12 * std::abs(want)) << m.name << " at I = " << I << ", p* = " << ps;
    }
}

TEST_P(ModelRecovery, WithinReportedErrorsAndErrorsMatchScatter) {
  const RheologyModel& m = rheology_model(GetParam());
  const Eigen::VectorXd truth = true_params(m);
  const int trials = 100;
  const double rel_noise = 0.01;
  std::mt19937 rng(12345);
  Eigen::VectorXd within(m.start.size()), sum = Eigen::VectorXd::Zero(m.start.size()),
      sum2 = Eigen::VectorXd::Zero(m.start.size()), err = Eigen::VectorXd::Zero(m.start.size());
  within.setZero();
  for (int k = 0; k < trials; ++k) {
    const ModelFit f = fit_model(synthetic_table(m, rel_noise, rng), "w2", m, FitCuts{});
    ASSERT_TRUE(f.result.converged) << f.result.message;
    ASSERT_EQ(f.points, 24u);  // the I = 0.6 row is cut
    for (Eigen::Index j = 0; j < truth.size(); ++j) {
      within[j] += std::abs(f.result.params[j] - truth[j]) < f.result.errors[j];
      sum[j] += f.result.params[j];
      sum2[j] += f.result.params[j] * f.result.params[j];
      err[j] += f.result.errors[j];
    }
    if (k == 0) {
      EXPECT_NEAR(f.rms_relative, rel_noise, 0.5 * rel_noise);
    }
  }
  for (Eigen::Index j = 0; j < truth.size(); ++j) {
    const double mean = sum[j] / trials, spread = std::sqrt(sum2[j] / trials - mean * mean);
    // 68 % of the fits within one reported error (binomial sd 4.7 % at 100 trials), and the
    // reported error equal to the actual scatter of the estimates.
    EXPECT_GT(within[j] / trials, 0.5) << m.params[j];
    EXPECT_LT(within[j] / trials, 0.85) << m.params[j];
    EXPECT_NEAR(spread / (err[j] / trials), 1.0, 0.35) << m.params[j];
    EXPECT_LT(std::abs(mean - truth[j]), 4 * spread / std::sqrt(trials) + 0.05 * spread) << m.params[j];
  }
}

INSTANTIATE_TEST_SUITE_P(AllModels, ModelRecovery,
                         ::testing::Values("mu_classical", "mu_soft", "phi_soft", "C_published", "C_power", "C_sqrt",
                                           "C_exp", "C_additive"));

}  // namespace
}  // namespace rheodem
