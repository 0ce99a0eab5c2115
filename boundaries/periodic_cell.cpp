#include "boundaries/periodic_cell.hpp"

namespace rheodem {

void PeriodicCell::enable_lees_edwards(double shear_rate, double initial_offset) {
  lees_edwards_ = true;
  shear_rate_ = shear_rate;
  offset_at_build_ = initial_offset;
  drift_ = 0;
  start_halo_build();
}

void PeriodicCell::start_halo_build() {
  double o = offset_at_build_ + drift_;
  o -= length_.x * std::floor(o / length_.x);  // keep in [0, L_x): precision does not decay
  if (o >= length_.x) o = 0;
  offset_at_build_ = o;
  drift_ = 0;
  length_drift_ = 0;
}

void PeriodicCell::wrap(Vec3& x, Vec3& v) const {
  if (periodic_[1]) {
    const double k = std::floor(x.y / length_.y);
    if (k != 0) {
      x.y -= k * length_.y;
      x.x -= k * shear_offset();
      v.x -= k * shear_velocity_jump();
    }
  }
  for (int d : {0, 2}) {
    if (!periodic_[d]) continue;
    const double k = std::floor(x[d] / length_[d]);
    x[d] -= k * length_[d];
  }
  // Round-off can leave a coordinate at exactly L; fold it to 0.
  for (int d = 0; d < 3; ++d)
    if (periodic_[d] && x[d] >= length_[d]) x[d] -= length_[d];
}

}  // namespace rheodem
