#pragma once
// Rheology models mu(I, p*), phi(I, p*), C(I, p*) of docs/science.md and the proposed
// coordination-number forms, fitted to a sweep table with the generic least-squares fitter.
//
// Every fit minimises the residuals normalised by the model's data, (y - f)/y, so the fitted
// constants describe the relative scatter the mission's +-3 % / +-5 % bands are about; standard
// errors come from the covariance scaled by that scatter (analysis/fits/least_squares.hpp).
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "analysis/fits/least_squares.hpp"
#include "sweeps/sweep_table.hpp"

namespace rheodem {

struct RheologyModel {
  std::string name;        // "mu_soft", "C_published", ...
  std::string quantity;    // table column it describes: "mu", "phi", "C", "C_no_rattlers"
  std::string formula;     // as printed and stored
  std::vector<std::string> params;
  std::function<double(double I, double p_star, const Eigen::VectorXd& p)> value;
  Eigen::VectorXd start;   // start values for typical dense-flow data
};

// All models, in report order: mu_classical, mu_soft, phi_soft, C_published, the proposed C
// forms, and the same C forms for C_no_rattlers (rattler-corrected coordination).
const std::vector<RheologyModel>& rheology_models();
const RheologyModel& rheology_model(const std::string& name);  // throws std::invalid_argument

// The coordination-number model used by default: of the proposals on the default sweep, the one
// whose constants are all determined (to better than 30 % at w = 2) with residuals within +-5 %.
inline constexpr const char* kDefaultCModel = "C_jamming";

// Fits of C_no_rattlers use only points with fewer rattlers than this (a rigid network exists).
inline constexpr double kMaxRattlerFraction = 0.5;

struct FitCuts {
  double I_max = 0.5;       // validity of the first-order corrections: I < 0.5
  double p_star_max = 0.1;  // and p* < 0.1
};

struct ModelFit {
  std::string model, variant;
  LeastSquaresResult result;
  std::size_t points = 0;
  // data / model - 1 at each fitted point
  std::vector<double> relative_residuals, I, p_star;
  std::vector<std::string> point_names;
  double rms_relative = 0, min_relative = 0, max_relative = 0;
};

// Fits `model` to the rows of `t` whose variant is `variant`, that lie inside the cuts and
// whose value is finite and positive. Throws std::runtime_error with too few points.
ModelFit fit_model(const SweepTable& t, const std::string& variant, const RheologyModel& model, const FitCuts& cuts);

// Every model for every variant of the table. A model with too few points inside the cuts is
// left out with its reason in `skipped` (or throws if `skipped` is null).
std::vector<ModelFit> fit_all(const SweepTable& t, const FitCuts& cuts, std::vector<std::string>* skipped = nullptr);

// Writes the fits as JSON (docs/results/simple_shear_fit.json) and HDF5 (/fit/VARIANT/MODEL).
void write_fits_json(const std::vector<ModelFit>& fits, const FitCuts& cuts, const std::string& table,
                     const std::string& path);
void write_fits_hdf5(const std::vector<ModelFit>& fits, const FitCuts& cuts, const std::string& path);
// Human-readable summary: constants +- errors, residual norm, normalised-residual range.
std::string describe_fits(const std::vector<ModelFit>& fits);

}  // namespace rheodem
