#include "analysis/series/time_series.hpp"

#include <cmath>

namespace rheodem {

void TimeSeriesObserver::observe(const Simulation& sim) {
  SystemSample s;
  s.time = sim.time();
  s.m = sim.measure();
  const PeriodicCell& c = sim.cell();
  s.strain = sim.cell().shear_rate() * sim.time() - strain_offset;
  const double V = c.volume();
  // Power of the boundaries: Lees-Edwards shear does V tau gamma_dot (tau includes the kinetic
  // part, both from the same stress tensor).
  const double power = V * s.m.tau * c.shear_rate();
  const double e_mech = s.m.kinetic_energy + s.m.rotational_energy + s.m.elastic_energy + s.m.potential_energy;
  if (first_) {
    e0_ = e_mech;
    first_ = false;
  } else {
    work_ += 0.5 * (power + last_power_) * (s.time - last_time_);
  }
  last_power_ = power;
  last_time_ = s.time;
  const double dissipated = work_ - (e_mech - e0_);
  samples_.push_back(s);
  rows_.append(file_.get(), row_of(sim, s, dissipated));
}

void WrittenRows::append(RunFile* file, const std::vector<std::pair<std::string, double>>& row) {
  if (columns_.empty())
    for (const auto& c : row) columns_.push_back(c.first);
  for (const auto& c : row) rows_.push_back(c.second);
  if (file) file->append_time_series(row);
}

void WrittenRows::save(CheckpointExtras& x, const std::string& key) const {
  x.arrays[key + ".rows"] = rows_;
  std::string names;
  for (const auto& c : columns_) names += c + "\n";
  x.strings[key + ".columns"] = names;
}

void WrittenRows::load(const CheckpointExtras& x, const std::string& key, RunFile* file) {
  columns_.clear();
  const std::string& names = x.string(key + ".columns");
  for (std::size_t pos = 0; pos < names.size();) {
    const std::size_t e = names.find('\n', pos);
    columns_.push_back(names.substr(pos, e - pos));
    pos = e + 1;
  }
  rows_ = x.array(key + ".rows");
  if (columns_.empty() ? !rows_.empty() : rows_.size() % columns_.size() != 0)
    throw CheckpointError("checkpoint: " + key + ".rows does not match its columns");
  if (!file) return;
  std::vector<std::pair<std::string, double>> row(columns_.size());
  for (std::size_t k = 0; k < rows_.size(); k += columns_.size()) {
    for (std::size_t c = 0; c < columns_.size(); ++c) row[c] = {columns_[c], rows_[k + c]};
    file->append_time_series(row);
  }
}

std::vector<std::pair<std::string, double>> TimeSeriesObserver::row_of(const Simulation& sim, const SystemSample& s,
                                                                       double dissipated) const {
  const PeriodicCell& c = sim.cell();
  const Mat3& S = s.m.stress;
  return {
      {"time", s.time}, {"step", static_cast<double>(sim.step_count())}, {"strain", s.strain},
      {"kinetic_energy", s.m.kinetic_energy}, {"rotational_energy", s.m.rotational_energy},
      {"elastic_energy", s.m.elastic_energy}, {"potential_energy", s.m.potential_energy},
      {"boundary_work", work_}, {"dissipated_energy", dissipated},
      {"contacts", static_cast<double>(s.m.contacts)}, {"coordination", s.m.coordination},
      {"coordination_no_rattlers", s.m.coordination_no_rattlers}, {"rattler_fraction", s.m.rattler_fraction},
      {"volume_fraction", s.m.volume_fraction}, {"pressure", s.m.pressure}, {"tau", s.m.tau}, {"mu", s.mu()},
      {"stress_xx", S.m[0][0]}, {"stress_xy", S.m[0][1]}, {"stress_xz", S.m[0][2]},
      {"stress_yx", S.m[1][0]}, {"stress_yy", S.m[1][1]}, {"stress_yz", S.m[1][2]},
      {"stress_zx", S.m[2][0]}, {"stress_zy", S.m[2][1]}, {"stress_zz", S.m[2][2]},
      {"box_x", c.length().x}, {"box_y", c.length().y}, {"box_z", c.length().z},
      {"shear_offset", c.shear_offset()},
  };
}

namespace {

// A sample as a fixed list of numbers (order shared by save and load).
constexpr std::size_t kSampleWidth = 2 + 27 + 11;

void flatten(const SystemSample& s, std::vector<double>& out) {
  out.push_back(s.time);
  out.push_back(s.strain);
  for (const Mat3* m : {&s.m.stress, &s.m.contact_stress, &s.m.kinetic_stress})
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) out.push_back(m->m[a][b]);
  for (double v : {s.m.pressure, s.m.tau, s.m.kinetic_energy, s.m.rotational_energy, s.m.elastic_energy,
                   s.m.potential_energy, static_cast<double>(s.m.contacts), s.m.coordination,
                   s.m.coordination_no_rattlers, s.m.rattler_fraction, s.m.volume_fraction})
    out.push_back(v);
}

SystemSample unflatten(const double* v) {
  SystemSample s;
  s.time = *v++;
  s.strain = *v++;
  for (Mat3* m : {&s.m.stress, &s.m.contact_stress, &s.m.kinetic_stress})
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) m->m[a][b] = *v++;
  s.m.pressure = *v++; s.m.tau = *v++; s.m.kinetic_energy = *v++; s.m.rotational_energy = *v++;
  s.m.elastic_energy = *v++; s.m.potential_energy = *v++; s.m.contacts = static_cast<long>(*v++);
  s.m.coordination = *v++; s.m.coordination_no_rattlers = *v++; s.m.rattler_fraction = *v++;
  s.m.volume_fraction = *v++;
  return s;
}

}  // namespace

void TimeSeriesObserver::save(CheckpointExtras& x) const {
  std::vector<double> flat;
  flat.reserve(samples_.size() * kSampleWidth);
  for (const auto& s : samples_) flatten(s, flat);
  x.arrays["time_series.samples"] = std::move(flat);
  rows_.save(x, "time_series");
  x.numbers["time_series.work"] = work_;
  x.numbers["time_series.e0"] = e0_;
  x.numbers["time_series.last_power"] = last_power_;
  x.numbers["time_series.last_time"] = last_time_;
  x.numbers["time_series.first"] = first_ ? 1 : 0;
  x.numbers["time_series.strain_offset"] = strain_offset;
}

void TimeSeriesObserver::load(const CheckpointExtras& x) {
  const auto& flat = x.array("time_series.samples");
  if (flat.size() % kSampleWidth != 0) throw CheckpointError("checkpoint: time_series.samples has a bad length");
  samples_.clear();
  for (std::size_t k = 0; k < flat.size(); k += kSampleWidth) samples_.push_back(unflatten(&flat[k]));
  work_ = x.number("time_series.work");
  e0_ = x.number("time_series.e0");
  last_power_ = x.number("time_series.last_power");
  last_time_ = x.number("time_series.last_time");
  first_ = x.number("time_series.first") != 0;
  strain_offset = x.number("time_series.strain_offset");
  rows_.load(x, "time_series", file_.get());
}

namespace {

// The two halves of a series agree within max(tolerance |mean|, 3 combined standard errors).
bool halves_agree(const std::vector<double>& x, double tolerance) {
  const std::size_t h = x.size() / 2;
  if (h < 8) return false;
  const MeanError a = block_average(std::span(x).first(h)), b = block_average(std::span(x).subspan(h));
  const double allowed = std::max(tolerance * std::abs(0.5 * (a.mean + b.mean)), 3.0 * std::hypot(a.error, b.error));
  return std::abs(a.mean - b.mean) <= allowed;
}

struct WindowSeries {
  std::vector<double> p, tau, mu, muyy, phi, C, C4, rat, I, ps, syy;
};

WindowSeries window_series(const std::vector<SystemSample>& samples, double from, double to, double d,
                           double rho, double k, double shear_rate) {
  WindowSeries w;
  for (const auto& s : samples) {
    if (s.strain < from || s.strain > to) continue;
    w.p.push_back(s.m.pressure);
    w.tau.push_back(s.m.tau);
    w.mu.push_back(s.mu());
    w.syy.push_back(s.m.stress.m[1][1]);
    w.muyy.push_back(s.m.tau / s.m.stress.m[1][1]);
    w.phi.push_back(s.m.volume_fraction);
    w.C.push_back(s.m.coordination);
    w.C4.push_back(s.m.coordination_no_rattlers);
    w.rat.push_back(s.m.rattler_fraction);
    w.I.push_back(shear_rate * d / std::sqrt(std::abs(s.m.pressure) / rho));
    w.ps.push_back(s.m.pressure * d / k);
  }
  return w;
}

}  // namespace

SteadyState detect_steady_state(const std::vector<SystemSample>& samples, double min_strain,
                                double window, double tolerance, double d, double rho, double k,
                                double shear_rate) {
  SteadyState st;
  if (samples.empty()) { st.reason = "no samples"; return st; }
  const double end = samples.back().strain;
  const double start = std::max(min_strain, end - window);
  st.window_start_strain = start;
  st.window_end_strain = end;
  const WindowSeries w = window_series(samples, start, end, d, rho, k, shear_rate);
  st.pressure = block_average(w.p); st.tau = block_average(w.tau); st.mu = block_average(w.mu);
  st.mu_yy = block_average(w.muyy); st.phi = block_average(w.phi); st.C = block_average(w.C);
  st.C_no_rattlers = block_average(w.C4); st.rattler_fraction = block_average(w.rat);
  st.I = block_average(w.I); st.p_star = block_average(w.ps); st.sigma_yy = block_average(w.syy);

  // Onset: the first start (in steps of window/20) from which a window of the same length
  // already passes the test; a measure of the strain needed to reach steady state.
  for (double s0 = 0; s0 + window <= end + 1e-9; s0 += window / 20) {
    const WindowSeries o = window_series(samples, s0, s0 + window, d, rho, k, shear_rate);
    if (halves_agree(o.p, tolerance) && halves_agree(o.mu, tolerance) && halves_agree(o.phi, tolerance)) {
      st.onset_strain = s0;
      break;
    }
  }
  if (end - start < 0.99 * window) {
    st.reason = "run too short: window " + std::to_string(end - start) + " < " + std::to_string(window) + " strain";
    return st;
  }
  for (auto [x, name] : {std::pair{&w.p, "p"}, std::pair{&w.mu, "mu"}, std::pair{&w.phi, "phi"}})
    if (!halves_agree(*x, tolerance)) st.reason += std::string(st.reason.empty() ? "" : "; ") + name + " drifts between window halves";
  st.reached = st.reason.empty();
  if (st.reached) st.reason = "halves of the window agree";
  return st;
}

}  // namespace rheodem
