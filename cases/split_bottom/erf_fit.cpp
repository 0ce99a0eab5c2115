#include "cases/split_bottom/erf_fit.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <numbers>

namespace rheodem {

namespace {

double model(double r, double c, double w) { return 0.5 + 0.5 * std::erf((r - c) / w); }

}  // namespace

ErfFitResult fit_erf_profile(const std::vector<double>& r, const std::vector<double>& y,
                             const std::vector<double>& sigma, double centre_guess, double width_guess) {
  ErfFitResult out;
  const int n = static_cast<int>(r.size());
  if (n < 3) return out;
  bool weighted = sigma.size() == r.size();
  for (double s : sigma) weighted = weighted && s > 0;
  Eigen::VectorXd wts(n);
  for (int k = 0; k < n; ++k) wts[k] = weighted ? 1.0 / (sigma[k] * sigma[k]) : 1.0;

  Eigen::Vector2d p(centre_guess, std::abs(width_guess));
  auto chi2_of = [&](const Eigen::Vector2d& q) {
    double s = 0;
    for (int k = 0; k < n; ++k) {
      const double d = y[k] - model(r[k], q[0], q[1]);
      s += wts[k] * d * d;
    }
    return s;
  };
  // Jacobian of the model: d/dc = -g, d/dw = -g (r - c)/w, g = exp(-u^2) / (sqrt(pi) w).
  auto normal_equations = [&](const Eigen::Vector2d& q, Eigen::Matrix2d& JtJ, Eigen::Vector2d& Jtr) {
    JtJ.setZero();
    Jtr.setZero();
    for (int k = 0; k < n; ++k) {
      const double u = (r[k] - q[0]) / q[1];
      const double g = std::exp(-u * u) / (std::sqrt(std::numbers::pi) * q[1]);
      const Eigen::Vector2d J(-g, -g * u);
      JtJ += wts[k] * J * J.transpose();
      Jtr += wts[k] * J * (y[k] - model(r[k], q[0], q[1]));
    }
  };
  double lambda = 1e-3, chi2 = chi2_of(p);
  Eigen::Matrix2d JtJ;
  Eigen::Vector2d Jtr;
  for (int it = 0; it < 200; ++it) {
    normal_equations(p, JtJ, Jtr);
    Eigen::Matrix2d A = JtJ;
    A.diagonal() *= 1.0 + lambda;
    const Eigen::Vector2d step = A.ldlt().solve(Jtr);
    Eigen::Vector2d trial = p + step;
    if (trial[1] <= 0) trial[1] = 0.5 * p[1];  // the width stays positive
    const double c2 = chi2_of(trial);
    if (c2 < chi2) {
      const bool small = std::abs(chi2 - c2) <= 1e-12 * (1 + chi2) && step.norm() <= 1e-10 * (1 + p.norm());
      p = trial;
      chi2 = c2;
      lambda = std::max(lambda * 0.3, 1e-12);
      if (small) { out.converged = true; break; }
    } else {
      lambda *= 10;
      if (lambda > 1e12) { out.converged = true; break; }  // no downhill step left: at the minimum
    }
  }
  normal_equations(p, JtJ, Jtr);
  out.centre = p[0];
  out.width = p[1];
  out.chi2 = chi2;
  out.dof = n - 2;
  Eigen::Matrix2d cov = JtJ.inverse();
  // Unit weights: errors from the residual variance. Weighted: scaled up when the residuals
  // exceed their stated errors (correlated samples make those too small).
  if (out.dof > 0) cov *= weighted ? std::max(1.0, chi2 / out.dof) : chi2 / out.dof;
  out.centre_err = std::sqrt(std::max(0.0, cov(0, 0)));
  out.width_err = std::sqrt(std::max(0.0, cov(1, 1)));
  out.converged = out.converged && std::isfinite(out.centre) && std::isfinite(out.width);
  return out;
}

}  // namespace rheodem
