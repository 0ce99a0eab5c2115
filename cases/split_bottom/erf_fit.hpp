#pragma once
// Least-squares fit of the split-bottom velocity profile at one height,
//   omega(r) / Omega = 1/2 + 1/2 erf((r - R_c) / W),
// through the project's generic fitter (analysis/fits/least_squares.hpp, fit_curve).
#include <vector>

namespace rheodem {

struct ErfFitResult {
  double centre = 0, width = 0;          // R_c, W
  double centre_err = 0, width_err = 0;  // one standard deviation
  double chi2 = 0;                       // weighted sum of squared residuals
  int dof = 0;
  bool converged = false;
};

// r, y = omega/Omega, sigma = standard errors of y (0 or empty: unit weights, and the
// parameter errors are scaled by the residual variance chi2/dof).
ErfFitResult fit_erf_profile(const std::vector<double>& r, const std::vector<double>& y,
                             const std::vector<double>& sigma, double centre_guess, double width_guess);

}  // namespace rheodem
