#include "boundaries/stress_control.hpp"

#include <algorithm>

namespace rheodem {

void StressControl::apply(Simulation& sim, double dt) {
  // The stress of the previous step's forces: contact virial plus kinetic part.
  const Mat3 stress = sim.stress_tensor();
  const double sigma = mode_ == Mode::yy ? stress.m[1][1] : stress.trace() / 3.0;
  const double e = (sigma - p_.target) / p_.target;
  last_error_ = e;
  integral_ += e * dt;
  const double scale = p_.target * p_.diameter / p_.stiffness / p_.contact_time;
  double rate = (p_.gain_p * e + p_.gain_i * integral_ / p_.contact_time) * scale + p_.gain_shear * e * p_.shear_rate;
  if (p_.max_rate > 0) rate = std::clamp(rate, -p_.max_rate, p_.max_rate);
  const double factor = 1.0 + rate * dt;
  if (mode_ == Mode::yy) {
    sim.remap_length(1, sim.cell().length().y * factor);
  } else {
    for (int d = 0; d < 3; ++d) sim.remap_length(d, sim.cell().length()[d] * factor);
  }
}

}  // namespace rheodem
