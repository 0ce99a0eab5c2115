#include "cases/split_bottom/erf_fit.hpp"

#include <algorithm>
#include <cmath>

#include "analysis/fits/least_squares.hpp"

namespace rheodem {

ErfFitResult fit_erf_profile(const std::vector<double>& r, const std::vector<double>& y,
                             const std::vector<double>& sigma, double centre_guess, double width_guess) {
  ErfFitResult out;
  const int n = static_cast<int>(r.size());
  if (n < 3) return out;
  bool weighted = sigma.size() == r.size();
  for (double s : sigma) weighted = weighted && s > 0;
  Eigen::MatrixXd x(n, 1);
  Eigen::VectorXd values(n), errors(n);
  for (int k = 0; k < n; ++k) {
    x(k, 0) = r[k];
    values[k] = y[k];
    errors[k] = weighted ? sigma[k] : 1.0;
  }
  // The width enters as |W|, so the fit cannot leave W > 0 (the profile is even in W's sign).
  auto profile = [](const Eigen::VectorXd& at, const Eigen::VectorXd& p) {
    return 0.5 + 0.5 * std::erf((at[0] - p[0]) / std::abs(p[1]));
  };
  // Unit weights: errors from the residual variance. Weighted: scaled up (below) only when the
  // residuals exceed their stated errors (correlated samples make those too small).
  LeastSquaresOptions options;
  options.scale_errors = !weighted;
  const LeastSquaresResult fit =
      fit_curve(profile, x, values, errors, Eigen::Vector2d(centre_guess, std::abs(width_guess)), options);
  Eigen::MatrixXd cov = fit.covariance;
  if (weighted && fit.dof > 0) cov *= std::max(1.0, fit.reduced_chi2);
  out.centre = fit.params[0];
  out.width = std::abs(fit.params[1]);
  out.chi2 = fit.chi2;
  out.dof = fit.dof;
  out.centre_err = std::sqrt(std::max(0.0, cov(0, 0)));
  out.width_err = std::sqrt(std::max(0.0, cov(1, 1)));
  out.converged = fit.converged && std::isfinite(out.centre) && std::isfinite(out.width);
  return out;
}

}  // namespace rheodem
