#include "analysis/time_series.hpp"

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
  if (!file_) return;
  const Mat3& S = s.m.stress;
  file_->append_time_series({
      {"time", s.time}, {"step", static_cast<double>(sim.step_count())}, {"strain", s.strain},
      {"kinetic_energy", s.m.kinetic_energy}, {"rotational_energy", s.m.rotational_energy},
      {"elastic_energy", s.m.elastic_energy}, {"potential_energy", s.m.potential_energy},
      {"boundary_work", work_}, {"dissipated_energy", dissipated},
      {"contacts", static_cast<double>(s.m.contacts)}, {"coordination", s.m.coordination},
      {"volume_fraction", s.m.volume_fraction}, {"pressure", s.m.pressure}, {"tau", s.m.tau}, {"mu", s.mu()},
      {"stress_xx", S.m[0][0]}, {"stress_xy", S.m[0][1]}, {"stress_xz", S.m[0][2]},
      {"stress_yx", S.m[1][0]}, {"stress_yy", S.m[1][1]}, {"stress_yz", S.m[1][2]},
      {"stress_zx", S.m[2][0]}, {"stress_zy", S.m[2][1]}, {"stress_zz", S.m[2][2]},
      {"box_x", c.length().x}, {"box_y", c.length().y}, {"box_z", c.length().z},
      {"shear_offset", c.shear_offset()},
  });
}

SteadyState detect_steady_state(const std::vector<SystemSample>& samples, double min_strain,
                                double window, double tolerance, double d, double rho, double k,
                                double shear_rate) {
  SteadyState st;
  if (samples.empty()) { st.reason = "no samples"; return st; }
  const double end = samples.back().strain;
  const double start = std::max(min_strain, end - window);
  st.window_start_strain = start;
  st.window_end_strain = end;
  std::vector<double> p, tau, mu, muyy, phi, C, I, ps, syy;
  for (const auto& s : samples) {
    if (s.strain < start) continue;
    p.push_back(s.m.pressure);
    tau.push_back(s.m.tau);
    mu.push_back(s.mu());
    syy.push_back(s.m.stress.m[1][1]);
    muyy.push_back(s.m.tau / s.m.stress.m[1][1]);
    phi.push_back(s.m.volume_fraction);
    C.push_back(s.m.coordination);
    I.push_back(shear_rate * d / std::sqrt(std::abs(s.m.pressure) / rho));
    ps.push_back(s.m.pressure * d / k);
  }
  st.pressure = block_average(p); st.tau = block_average(tau); st.mu = block_average(mu);
  st.mu_yy = block_average(muyy); st.phi = block_average(phi); st.C = block_average(C);
  st.I = block_average(I); st.p_star = block_average(ps); st.sigma_yy = block_average(syy);
  if (end - start < 0.99 * window) {
    st.reason = "run too short: window " + std::to_string(end - start) + " < " + std::to_string(window) + " strain";
    return st;
  }
  auto halves_agree = [&](const std::vector<double>& x, const char* name) {
    const std::size_t h = x.size() / 2;
    const MeanError a = block_average(std::span(x).first(h)), b = block_average(std::span(x).subspan(h));
    const double allowed = std::max(tolerance * std::abs(0.5 * (a.mean + b.mean)),
                                    3.0 * std::hypot(a.error, b.error));
    if (std::abs(a.mean - b.mean) <= allowed) return true;
    st.reason += std::string(st.reason.empty() ? "" : "; ") + name + " drifts between window halves";
    return false;
  };
  const bool ok_p = halves_agree(p, "p"), ok_mu = halves_agree(mu, "mu"), ok_phi = halves_agree(phi, "phi");
  st.reached = ok_p && ok_mu && ok_phi;
  if (st.reached) st.reason = "halves of the window agree";
  return st;
}

}  // namespace rheodem
