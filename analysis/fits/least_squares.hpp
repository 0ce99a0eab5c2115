#pragma once
// Generic nonlinear least squares (Levenberg-Marquardt on Eigen's dense solvers), for the
// rheology fits (sweeps/rheology_fit.hpp) and any other curve: a model function of the
// coordinates of one data point and a parameter vector, e.g. a shear-band profile
// 1/2 + 1/2 erf((r - Rc)/W) with parameters (Rc, W).
//
// Parameter standard errors come from the covariance (J^T J)^-1 of the weighted residuals at the
// minimum, scaled by the reduced chi^2 (residual variance) unless the data errors are known to
// be the true ones (scale_errors = false).
#include <functional>
#include <string>

#include <Eigen/Dense>

namespace rheodem {

// Residuals r(p); the fit minimises |r|^2.
using ResidualFunction = std::function<Eigen::VectorXd(const Eigen::VectorXd& params)>;
// Model value at one data point with coordinates x (one row of the coordinate matrix).
using ModelFunction = std::function<double(const Eigen::VectorXd& x, const Eigen::VectorXd& params)>;

struct LeastSquaresOptions {
  int max_iterations = 500;
  double tolerance = 1e-12;      // stop when the relative decrease of |r|^2 and the step are below this
  double initial_lambda = 1e-3;  // Marquardt damping, relative to diag(J^T J)
  double jacobian_step = 1e-6;   // relative central-difference step
  bool scale_errors = true;      // multiply the covariance by chi^2 / (n - p)
};

struct LeastSquaresResult {
  Eigen::VectorXd params, errors;  // best fit and standard errors
  Eigen::MatrixXd covariance;
  Eigen::VectorXd residuals;       // weighted residuals at the best fit
  double chi2 = 0;                 // |r|^2
  double residual_norm = 0;        // |r|
  double reduced_chi2 = 0;         // chi2 / dof
  int dof = 0;                     // n - p
  int iterations = 0;
  bool converged = false;
  std::string message;             // why it stopped
};

// Minimises |r(p)|^2 from p0. Throws std::invalid_argument if there are fewer residuals than
// parameters or r(p0) is not finite.
LeastSquaresResult least_squares(const ResidualFunction& residuals, const Eigen::VectorXd& p0,
                                 const LeastSquaresOptions& options = {});

// Fits y_i = model(x_i, p) with weights 1/sigma_i; x holds one data point per row.
LeastSquaresResult fit_curve(const ModelFunction& model, const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                             const Eigen::VectorXd& sigma, const Eigen::VectorXd& p0,
                             const LeastSquaresOptions& options = {});

}  // namespace rheodem
