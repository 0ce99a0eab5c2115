#include "core/periodic_cell.hpp"

#include <numbers>
#include <stdexcept>
#include <string>

namespace rheodem {

void PeriodicCell::enable_wedge(double opening) {
  if (!(opening > 0 && opening <= 0.5 * std::numbers::pi + 1e-12))
    throw std::invalid_argument("wedge opening angle " + std::to_string(opening * 180 / std::numbers::pi) +
                                " degrees: allowed (0, 90]");
  if (periodic_[0] || periodic_[1] || periodic_[2] || lees_edwards_)
    throw std::invalid_argument("a wedge cell has no translation-periodic or Lees-Edwards faces");
  wedge_ = true;
  opening_ = opening;
  cos_[0] = std::cos(opening);
  sin_[0] = std::sin(opening);
}

void PeriodicCell::throw_wedge_too_narrow(const Vec3& x, double width) const {
  throw std::invalid_argument(
      "wedge too narrow: a particle at r = " + std::to_string(std::hypot(x.x, x.y)) +
      " lies within the interaction range " + std::to_string(width) + " of both periodic faces (opening " +
      std::to_string(opening_ * 180 / std::numbers::pi) + " degrees); it would touch its own image. "
      "Use a larger inner radius or opening angle, or smaller particles");
}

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
}

Mat3 PeriodicCell::affine_deformation_since(const PeriodicCell& at_build) const {
  Mat3 M;
  for (int d = 0; d < 3; ++d) M.m[d][d] = length_[d] / at_build.length_[d] - 1.0;
  if (lees_edwards_) M.m[0][1] = drift_ / at_build.length_.y;  // drift_ restarts at each halo build
  return M;
}

int PeriodicCell::wrap(Vec3& x, Vec3& v, Vec3* v_half) const {
  if (wedge_) {
    // At most one turn per rebuild: particles move far less than the wedge's width between them.
    int k = 0;
    if (distance_to_first_face(x) < 0) k = 1;
    else if (distance_to_second_face(x) <= 0 && (x.x > 0 || x.y > 0)) k = -1;
    x = rotate(x, k);
    v = rotate(v, k);
    if (v_half) *v_half = rotate(*v_half, k);
    return k;
  }
  if (periodic_[1]) {
    const double k = std::floor(x.y / length_.y);
    if (k != 0) {
      x.y -= k * length_.y;
      x.x -= k * shear_offset();
      v.x -= k * shear_velocity_jump();
      if (v_half) v_half->x -= k * shear_velocity_jump();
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
  return 0;
}

}  // namespace rheodem
