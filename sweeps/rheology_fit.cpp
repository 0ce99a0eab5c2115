#include "sweeps/rheology_fit.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace rheodem {

namespace {

using Eigen::VectorXd;

VectorXd vec(std::initializer_list<double> v) {
  VectorXd out(v.size());
  Eigen::Index i = 0;
  for (double x : v) out[i++] = x;
  return out;
}

// The p* factor of the published C form, shared by the proposals: 1 + (p*/p*_C)^alpha.
double softness_factor(double ps, double ps_c, double alpha) { return 1 + std::pow(ps / ps_c, alpha); }

std::vector<RheologyModel> make_models() {
  std::vector<RheologyModel> m;
  m.push_back({"mu_classical", "mu", "mu0 + (mu_inf - mu0) / (1 + I0/I)", {"mu0", "mu_inf", "I0"},
               [](double I, double, const VectorXd& p) { return p[0] + (p[1] - p[0]) / (1 + p[2] / I); },
               vec({0.15, 0.5, 0.3})});
  m.push_back({"mu_soft", "mu", "mu0 (1 + (mu_inf/mu0 - 1) / (1 + I_mu/I)) (1 - (p*/p*_mu)^0.5)",
               {"mu0", "mu_inf", "I_mu", "p_star_mu"},
               [](double I, double ps, const VectorXd& p) {
                 return p[0] * (1 + (p[1] / p[0] - 1) / (1 + p[2] / I)) * (1 - std::sqrt(ps / p[3]));
               },
               vec({0.17, 0.5, 0.3, 0.5})});
  m.push_back({"phi_soft", "phi", "phi0 (1 - I/I_phi) (1 + p*/p*_phi)", {"phi0", "I_phi", "p_star_phi"},
               [](double I, double ps, const VectorXd& p) { return p[0] * (1 - I / p[1]) * (1 + ps / p[2]); },
               vec({0.65, 2.0, 0.4})});
  // Coordination number: the published form, then the proposals (docs/sweeps.md), fitted to the
  // same data. C_power frees the exponent of the I-dependence (the published form fixes it at 1);
  // C_sqrt fixes it at 1/2; C_exp keeps C positive in the collisional regime; C_additive adds the
  // I and p* corrections instead of multiplying them (the data's drop of C with I is nearly the
  // same at every p*, not proportional to C).
  const auto published = [](double I, double ps, const VectorXd& p) {
    return p[0] * (1 - I / p[1]) * softness_factor(ps, p[2], p[3]);
  };
  const auto power = [](double I, double ps, const VectorXd& p) {
    return p[0] * (1 - std::pow(I / p[1], p[4])) * softness_factor(ps, p[2], p[3]);
  };
  const auto sqrt_form = [](double I, double ps, const VectorXd& p) {
    return p[0] * (1 - std::sqrt(I / p[1])) * softness_factor(ps, p[2], p[3]);
  };
  const auto exp_form = [](double I, double ps, const VectorXd& p) {
    return p[0] * std::exp(-std::pow(I / p[1], p[4])) * softness_factor(ps, p[2], p[3]);
  };
  const auto additive = [](double I, double ps, const VectorXd& p) {
    return p[0] * (1 + std::pow(ps / p[2], p[3]) - std::pow(I / p[1], p[4]));
  };
  // C_jamming: a jammed packing's coordination number rises above its jamming value C_J as the
  // square root of the overlap (Z - Z_J ~ (phi - phi_J)^1/2 near jamming, and phi - phi_J ~ p* for
  // linear contacts), and shear at inertial number I breaks contacts, less so the softer the
  // grains (contacts last longer): C = C_J + A p*^1/2 - B I^beta p*^gamma. Every constant is an
  // amplitude or exponent the data fix directly, unlike C_additive's C0 and p*_C, which trade
  // off against each other when alpha is small. C_jamming4 fixes gamma = 0, for data with too
  // few p* values to fix it.
  const auto jamming = [](double I, double ps, const VectorXd& p) {
    return p[0] + p[1] * std::sqrt(ps) - p[2] * std::pow(I, p[3]) * std::pow(ps, p[4]);
  };
  const auto jamming4 = [](double I, double ps, const VectorXd& p) {
    return p[0] + p[1] * std::sqrt(ps) - p[2] * std::pow(I, p[3]);
  };
  const std::vector<std::string> p4{"C0", "I_C", "p_star_C", "alpha"}, p5{"C0", "I_C", "p_star_C", "alpha", "beta"};
  for (const std::string q : {"C", "C_no_rattlers"}) {
    const std::string pre = q == "C" ? "C_" : "C_no_rattlers_";
    m.push_back({pre + "published", q, "C0 (1 - I/I_C) (1 + (p*/p*_C)^alpha)", p4, published, vec({4, 0.5, 0.05, 0.33})});
    m.push_back({pre + "power", q, "C0 (1 - (I/I_C)^beta) (1 + (p*/p*_C)^alpha)", p5, power, vec({4, 0.6, 0.05, 0.33, 0.7})});
    m.push_back({pre + "sqrt", q, "C0 (1 - (I/I_C)^0.5) (1 + (p*/p*_C)^alpha)", p4, sqrt_form, vec({4, 1.5, 0.05, 0.33})});
    m.push_back({pre + "exp", q, "C0 exp(-(I/I_C)^beta) (1 + (p*/p*_C)^alpha)", p5, exp_form, vec({4, 0.5, 0.05, 0.33, 0.7})});
    m.push_back({pre + "additive", q, "C0 (1 + (p*/p*_C)^alpha - (I/I_C)^beta)", p5, additive, vec({4, 0.4, 0.05, 0.33, 0.7})});
    m.push_back({pre + "jamming", q, "C_J + A p*^0.5 - B I^beta p*^gamma", {"C_J", "A", "B", "beta", "gamma"}, jamming,
                 vec({5.5, 14, 5, 0.35, -0.05})});
    m.push_back({pre + "jamming4", q, "C_J + A p*^0.5 - B I^beta", {"C_J", "A", "B", "beta"}, jamming4,
                 vec({5.5, 17, 6.5, 0.4})});
  }
  return m;
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.8g", v);
  return buf;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += c == '"' || c == '\\' ? std::string("\\") + c : std::string(1, c);
  return out + "\"";
}

std::string json_list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + json_number(v[i]);
  return s + "]";
}

hid_t open_or_create_group(hid_t parent, const std::string& name) {
  if (H5Lexists(parent, name.c_str(), H5P_DEFAULT) > 0) return H5Gopen2(parent, name.c_str(), H5P_DEFAULT);
  return H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
}

void number_attribute(hid_t obj, const std::string& name, double v) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
  H5Aclose(a);
  H5Sclose(space);
}

void string_attribute(hid_t obj, const std::string& name, const std::string& v) {
  const hid_t space = H5Screate(H5S_SCALAR), type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, v.size() + 1);
  const hid_t a = H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, type, v.c_str());
  H5Aclose(a);
  H5Tclose(type);
  H5Sclose(space);
}

}  // namespace

const std::vector<RheologyModel>& rheology_models() {
  static const std::vector<RheologyModel> models = make_models();
  return models;
}

const RheologyModel& rheology_model(const std::string& name) {
  for (const auto& m : rheology_models())
    if (m.name == name) return m;
  throw std::invalid_argument("no rheology model '" + name + "'");
}

ModelFit fit_model(const SweepTable& t, const std::string& variant, const RheologyModel& model, const FitCuts& cuts) {
  const auto& I = t.column("I");
  const auto& ps = t.column("p_star");
  const auto& y = t.column(model.quantity);
  ModelFit fit;
  fit.model = model.name;
  fit.variant = variant;
  // C without rattlers exists only where a rigid network survives the rattler removal; where
  // most particles are rattlers (collisional flow) it is a remnant, not a coordination number.
  const bool needs_network = model.quantity == "C_no_rattlers";
  const std::vector<double>* rattlers = needs_network ? &t.column("rattler_fraction") : nullptr;
  std::vector<std::size_t> rows;
  for (std::size_t r = 0; r < t.rows(); ++r)
    if (t.variant[r] == variant && I[r] < cuts.I_max && ps[r] < cuts.p_star_max && std::isfinite(y[r]) && y[r] > 0 &&
        (!rattlers || (*rattlers)[r] < kMaxRattlerFraction))
      rows.push_back(r);
  if (rows.size() <= static_cast<std::size_t>(model.start.size()))
    throw std::runtime_error("fit " + model.name + " for " + variant + ": " + std::to_string(rows.size()) +
                             " points inside the cuts, need more than " + std::to_string(model.start.size()));
  Eigen::MatrixXd x(rows.size(), 2);
  VectorXd yv(rows.size()), sigma(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    x(k, 0) = I[rows[k]];
    x(k, 1) = ps[rows[k]];
    yv[k] = y[rows[k]];
    sigma[k] = y[rows[k]];  // residuals normalised by the data
  }
  auto f = [&](const VectorXd& xi, const VectorXd& p) { return model.value(xi[0], xi[1], p); };
  fit.result = fit_curve(f, x, yv, sigma, model.start);
  fit.points = rows.size();
  double sum2 = 0;
  fit.min_relative = INFINITY;
  fit.max_relative = -INFINITY;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const double rel = yv[k] / f(x.row(k).transpose(), fit.result.params) - 1;
    fit.relative_residuals.push_back(rel);
    fit.I.push_back(x(k, 0));
    fit.p_star.push_back(x(k, 1));
    fit.point_names.push_back(t.point[rows[k]]);
    sum2 += rel * rel;
    fit.min_relative = std::min(fit.min_relative, rel);
    fit.max_relative = std::max(fit.max_relative, rel);
  }
  fit.rms_relative = std::sqrt(sum2 / rows.size());
  return fit;
}

std::vector<ModelFit> fit_all(const SweepTable& t, const FitCuts& cuts, std::vector<std::string>* skipped) {
  std::vector<std::string> variants;
  for (const auto& v : t.variant)
    if (std::find(variants.begin(), variants.end(), v) == variants.end()) variants.push_back(v);
  std::vector<ModelFit> fits;
  for (const auto& v : variants)
    for (const auto& m : rheology_models()) {
      try {
        fits.push_back(fit_model(t, v, m, cuts));
      } catch (const std::runtime_error& e) {
        if (!skipped) throw;
        skipped->push_back(e.what());
      }
    }
  return fits;
}

std::string describe_fits(const std::vector<ModelFit>& fits) {
  std::ostringstream o;
  char buf[256];
  for (const ModelFit& f : fits) {
    const RheologyModel& m = rheology_model(f.model);
    std::snprintf(buf, sizeof buf, "%s %s: %s = %s  (%zu points, %s)\n", f.variant.c_str(), f.model.c_str(),
                  m.quantity.c_str(), m.formula.c_str(), f.points, f.result.message.c_str());
    o << buf;
    for (std::size_t j = 0; j < m.params.size(); ++j) {
      std::snprintf(buf, sizeof buf, "    %-10s = %.5g +- %.2g\n", m.params[j].c_str(), f.result.params[j],
                    f.result.errors[j]);
      o << buf;
    }
    std::snprintf(buf, sizeof buf, "    residual norm %.3g, data/model - 1: rms %.2f %%, range %+.2f %% .. %+.2f %%\n",
                  f.result.residual_norm, 100 * f.rms_relative, 100 * f.min_relative, 100 * f.max_relative);
    o << buf;
  }
  return o.str();
}

void write_fits_json(const std::vector<ModelFit>& fits, const FitCuts& cuts, const std::string& table,
                     const std::string& path) {
  std::ofstream o(path);
  if (!o) throw std::runtime_error("cannot write '" + path + "'");
  o << "{\n  \"table\": " << json_string(table) << ",\n";
  o << "  \"cuts\": {\"I_max\": " << json_number(cuts.I_max) << ", \"p_star_max\": " << json_number(cuts.p_star_max) << "},\n";
  o << "  \"residuals\": \"(data - model)/data, least squares; errors from the covariance scaled by the residual variance\",\n";
  o << "  \"default_C_model\": " << json_string(kDefaultCModel) << ",\n  \"fits\": [\n";
  for (std::size_t i = 0; i < fits.size(); ++i) {
    const ModelFit& f = fits[i];
    const RheologyModel& m = rheology_model(f.model);
    o << "    {\"variant\": " << json_string(f.variant) << ", \"model\": " << json_string(f.model)
      << ", \"quantity\": " << json_string(m.quantity) << ", \"formula\": " << json_string(m.formula) << ",\n";
    o << "     \"parameters\": {";
    for (std::size_t j = 0; j < m.params.size(); ++j)
      o << (j ? ", " : "") << json_string(m.params[j]) << ": {\"value\": " << json_number(f.result.params[j])
        << ", \"error\": " << json_number(f.result.errors[j]) << "}";
    o << "},\n";
    o << "     \"points\": " << f.points << ", \"converged\": " << (f.result.converged ? "true" : "false")
      << ", \"residual_norm\": " << json_number(f.result.residual_norm)
      << ", \"rms_relative_residual\": " << json_number(f.rms_relative)
      << ", \"relative_residual_range\": [" << json_number(f.min_relative) << ", " << json_number(f.max_relative) << "],\n";
    o << "     \"I\": " << json_list(f.I) << ",\n     \"p_star\": " << json_list(f.p_star) << ",\n";
    o << "     \"relative_residuals\": " << json_list(f.relative_residuals) << "}" << (i + 1 < fits.size() ? "," : "") << "\n";
  }
  o << "  ]\n}\n";
  if (!o) throw std::runtime_error("error writing '" + path + "'");
}

void write_fits_hdf5(const std::vector<ModelFit>& fits, const FitCuts& cuts, const std::string& path) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) throw std::runtime_error("cannot create '" + path + "' (HDF5)");
  const hid_t root = open_or_create_group(file, "fit");
  number_attribute(root, "I_max", cuts.I_max);
  number_attribute(root, "p_star_max", cuts.p_star_max);
  string_attribute(root, "default_C_model", kDefaultCModel);
  for (const ModelFit& f : fits) {
    const RheologyModel& m = rheology_model(f.model);
    const hid_t vg = open_or_create_group(root, f.variant);
    const hid_t g = open_or_create_group(vg, f.model);
    string_attribute(g, "formula", m.formula);
    string_attribute(g, "quantity", m.quantity);
    for (std::size_t j = 0; j < m.params.size(); ++j) {
      number_attribute(g, m.params[j], f.result.params[j]);
      number_attribute(g, m.params[j] + "_err", f.result.errors[j]);
    }
    number_attribute(g, "points", static_cast<double>(f.points));
    number_attribute(g, "residual_norm", f.result.residual_norm);
    number_attribute(g, "rms_relative_residual", f.rms_relative);
    number_attribute(g, "min_relative_residual", f.min_relative);
    number_attribute(g, "max_relative_residual", f.max_relative);
    number_attribute(g, "converged", f.result.converged ? 1 : 0);
    H5Gclose(g);
    H5Gclose(vg);
  }
  H5Gclose(root);
  H5Fclose(file);
}

}  // namespace rheodem
