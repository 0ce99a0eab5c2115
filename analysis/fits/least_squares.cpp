#include "analysis/fits/least_squares.hpp"

#include <cmath>
#include <stdexcept>

namespace rheodem {

namespace {

double cost(const Eigen::VectorXd& r) { return r.allFinite() ? r.squaredNorm() : INFINITY; }

// Central-difference Jacobian dr/dp; the step is relative to |p_j| (absolute near zero).
Eigen::MatrixXd jacobian(const ResidualFunction& f, const Eigen::VectorXd& p, std::size_t n, double rel_step) {
  Eigen::MatrixXd J(n, p.size());
  for (Eigen::Index j = 0; j < p.size(); ++j) {
    const double h = rel_step * std::max(std::abs(p[j]), 1e-6);
    Eigen::VectorXd up = p, down = p;
    up[j] += h;
    down[j] -= h;
    J.col(j) = (f(up) - f(down)) / (2 * h);
  }
  return J;
}

}  // namespace

LeastSquaresResult least_squares(const ResidualFunction& residuals, const Eigen::VectorXd& p0,
                                 const LeastSquaresOptions& o) {
  LeastSquaresResult out;
  Eigen::VectorXd p = p0, r = residuals(p);
  const auto n = static_cast<std::size_t>(r.size());
  if (r.size() < p.size())
    throw std::invalid_argument("least squares: " + std::to_string(r.size()) + " residuals for " +
                                std::to_string(p.size()) + " parameters (need at least as many data as parameters)");
  if (!r.allFinite()) throw std::invalid_argument("least squares: the residuals are not finite at the start values");
  double c = cost(r), lambda = o.initial_lambda;
  Eigen::MatrixXd J = jacobian(residuals, p, n, o.jacobian_step);
  out.message = "reached the iteration limit";
  for (out.iterations = 0; out.iterations < o.max_iterations; ++out.iterations) {
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    if (g.lpNorm<Eigen::Infinity>() == 0) {
      out.converged = true;
      out.message = "zero gradient";
      break;
    }
    // Marquardt: damp each direction by its own curvature, so parameter scales do not matter.
    Eigen::MatrixXd damped = A;
    damped.diagonal() += lambda * A.diagonal().cwiseMax(1e-300);
    const Eigen::VectorXd step = damped.ldlt().solve(-g);
    const Eigen::VectorXd trial = p + step;
    const Eigen::VectorXd r_trial = residuals(trial);
    const double c_trial = cost(r_trial);
    if (c_trial < c) {
      const double decrease = (c - c_trial) / std::max(c, 1e-300);
      const double step_size = step.norm() / std::max(p.norm(), 1e-300);
      p = trial;
      r = r_trial;
      c = c_trial;
      lambda = std::max(lambda / 10, 1e-12);
      J = jacobian(residuals, p, n, o.jacobian_step);
      if (decrease < o.tolerance || step_size < o.tolerance) {
        out.converged = true;
        out.message = "converged";
        break;
      }
    } else {
      lambda *= 10;
      if (lambda > 1e16) {  // no downhill step left: at a minimum to round-off
        out.converged = true;
        out.message = "converged (no further decrease)";
        break;
      }
    }
  }
  out.params = p;
  out.residuals = r;
  out.chi2 = c;
  out.residual_norm = std::sqrt(c);
  out.dof = static_cast<int>(n) - static_cast<int>(p.size());
  out.reduced_chi2 = out.dof > 0 ? c / out.dof : NAN;
  const Eigen::MatrixXd A = J.transpose() * J;
  out.covariance = A.completeOrthogonalDecomposition().pseudoInverse();
  if (o.scale_errors) out.covariance *= out.dof > 0 ? out.reduced_chi2 : NAN;
  out.errors = out.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  return out;
}

LeastSquaresResult fit_curve(const ModelFunction& model, const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                             const Eigen::VectorXd& sigma, const Eigen::VectorXd& p0, const LeastSquaresOptions& o) {
  if (x.rows() != y.size() || sigma.size() != y.size())
    throw std::invalid_argument("fit_curve: " + std::to_string(x.rows()) + " coordinate rows, " +
                                std::to_string(y.size()) + " values and " + std::to_string(sigma.size()) +
                                " errors (must be equal)");
  for (Eigen::Index i = 0; i < sigma.size(); ++i)
    if (!(sigma[i] > 0)) throw std::invalid_argument("fit_curve: error " + std::to_string(i) + " is not positive");
  auto residuals = [&](const Eigen::VectorXd& p) {
    Eigen::VectorXd r(y.size());
    for (Eigen::Index i = 0; i < y.size(); ++i) r[i] = (y[i] - model(x.row(i).transpose(), p)) / sigma[i];
    return r;
  };
  return least_squares(residuals, p0, o);
}

}  // namespace rheodem
