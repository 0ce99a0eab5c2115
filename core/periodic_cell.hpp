#pragma once
// Cuboid cell [0, L) with ordinary periodic faces in any direction and, optionally,
// Lees-Edwards faces in y: an image across the y faces is shifted in x by the accumulated
// shear offset and carries the velocity jump gamma_dot L_y.
//
// Or a wedge (enable_wedge): the sector 0 <= phi < opening about the z axis through the origin,
// with rotational periodic faces at phi = 0 and phi = opening. An image with Image.rot = k is
// the particle rotated by k * opening about z (position, velocity and spin), and a force on it
// is rotated back by -k * opening onto the original. The length is then the wedge's bounding
// box [0, Lx) x [0, Ly) x [0, Lz) (opening <= 90 degrees keeps it in the first quadrant), over
// which the Domain splits ranks; no direction is translation-periodic.
#include <array>
#include <cmath>

#include "core/image.hpp"
#include "core/vec3.hpp"

namespace rheodem {

class PeriodicCell {
 public:
  PeriodicCell() = default;
  PeriodicCell(const Vec3& length, std::array<bool, 3> periodic) : length_(length), periodic_(periodic) {}

  const Vec3& length() const { return length_; }
  bool periodic(int d) const { return periodic_[d]; }
  // The cell's volume; a wedge's is the sector of radius L_x (its bounding box's length in x).
  double volume() const {
    return wedge_ ? 0.5 * opening_ * length_.x * length_.x * length_.z : length_.x * length_.y * length_.z;
  }

  // --- Lees-Edwards -------------------------------------------------------------------------
  void enable_lees_edwards(double shear_rate, double initial_offset = 0);
  bool lees_edwards() const { return lees_edwards_; }
  double shear_rate() const { return shear_rate_; }
  void set_shear_rate(double r) { shear_rate_ = r; }
  // Offset of the upper image relative to the lower, kept in [0, L_x).
  double shear_offset() const { return offset_at_build_ + drift_; }
  double shear_velocity_jump() const { return shear_rate_ * length_.y; }
  // Advances the offset by gamma_dot L_y dt. The part since the last halo build is kept
  // unwrapped (drift) so that existing images move continuously.
  void advance(double dt) { drift_ += shear_rate_ * length_.y * dt; }

  // Stress control: a box length changes, positions are remapped affinely by the caller.
  void set_length(int d, double L) { length_[d] = L; }

  // The mean flow's deformation since `at_build` (this cell at the last halo build), as the
  // map M with x(t) = (I + M) x(build) for a point carried by it: the box stretches on the
  // diagonal and, with Lees-Edwards faces, the offset's drift over L_y as the shear dx/dy
  // (streaming particles move by gamma_dot y dt, the upper images by gamma_dot L_y dt). Every
  // image moves exactly with M, except that the offset at build is not stretched with L_x:
  // image_drift_beyond_affine bounds that part.
  Mat3 affine_deformation_since(const PeriodicCell& at_build) const;
  double image_drift_beyond_affine(const PeriodicCell& at_build) const {
    return lees_edwards_ ? offset_at_build_ * std::abs(length_.x / at_build.length_.x - 1.0) : 0.0;
  }

  // Called when the halo is rebuilt: folds the drift into the wrapped offset.
  void start_halo_build();

  // --- checkpoint/restart: every field, so a restored cell continues bit for bit ----------
  struct State {
    Vec3 length;
    std::array<bool, 3> periodic{};
    bool lees_edwards = false;
    double shear_rate = 0, offset_at_build = 0, drift = 0;
    double wedge_opening = 0;  // 0: a cuboid cell
  };
  State state() const {
    return {length_, periodic_, lees_edwards_, shear_rate_, offset_at_build_, drift_, wedge_ ? opening_ : 0.0};
  }
  static PeriodicCell from_state(const State& s) {
    PeriodicCell c(s.length, s.periodic);
    c.lees_edwards_ = s.lees_edwards;
    c.shear_rate_ = s.shear_rate;
    c.offset_at_build_ = s.offset_at_build;
    c.drift_ = s.drift;
    if (s.wedge_opening > 0) c.enable_wedge(s.wedge_opening);
    return c;
  }

  // --- wedge --------------------------------------------------------------------------------
  // Turns the cell into the wedge 0 <= phi < opening (radians, in (0, pi/2]); the length stays
  // the bounding box given to the constructor, whose periodic flags must all be false.
  void enable_wedge(double opening);
  bool wedge() const { return wedge_; }
  double opening() const { return opening_; }
  // v rotated by k * opening about z.
  Vec3 rotate(const Vec3& v, int k) const {
    if (k == 0) return v;
    const double c = k > 0 ? cos_[k - 1] : cos_[-k - 1], s = k > 0 ? sin_[k - 1] : -sin_[-k - 1];
    return {c * v.x - s * v.y, s * v.x + c * v.y, v.z};
  }

  // --- images -------------------------------------------------------------------------------
  // Brings a particle that left the cell back in (x and v change across a Lees-Edwards face).
  // In a wedge it returns the rotation applied (0 if none): spin and contact histories stored
  // with the particle must be rotated by the same (see wrap_owned in core/wrap.hpp).
  // v_half (the velocity predictor's half-step velocity, if kept) changes as v does.
  int wrap(Vec3& x, Vec3& v, Vec3* v_half = nullptr) const;

  Vec3 image_position(const Vec3& x, Image im) const {
    const Vec3 y = rotate(x, im.rot);
    return {y.x + im.ix * length_.x + im.iy * shear_offset(), y.y + im.iy * length_.y,
            y.z + im.iz * length_.z};
  }
  Vec3 image_velocity(const Vec3& v, Image im) const {
    const Vec3 u = rotate(v, im.rot);
    return {u.x + im.iy * shear_velocity_jump(), u.y, u.z};
  }
  Vec3 image_spin(const Vec3& w, Image im) const { return rotate(w, im.rot); }
  // A force or torque on an image, in the original's frame (identity in a cuboid).
  Vec3 original_frame_vector(const Vec3& f, Image im) const { return rotate(f, -im.rot); }

  // Calls emit(image) for every image of x (identity excluded) that lies within `width` of the
  // cell, i.e. in [-width, L + width) along each periodic direction.
  template <class Emit>
  void for_each_image(const Vec3& x, double width, Emit&& emit) const;

 private:
  // Distances of x from the wedge's faces phi = 0 and phi = opening (as planes).
  double distance_to_first_face(const Vec3& x) const { return x.y; }
  double distance_to_second_face(const Vec3& x) const { return x.x * sin_[0] - x.y * cos_[0]; }
  [[noreturn]] void throw_wedge_too_narrow(const Vec3& x, double width) const;
  bool wedge_ = false;
  double opening_ = 0;
  double cos_[1] = {1}, sin_[1] = {0};  // of the opening angle (rot = +-1 only)
  Vec3 length_{1, 1, 1};
  std::array<bool, 3> periodic_{true, true, true};
  bool lees_edwards_ = false;
  double shear_rate_ = 0;
  double offset_at_build_ = 0;  // in [0, L_x)
  double drift_ = 0;
};

template <class Emit>
void PeriodicCell::for_each_image(const Vec3& x, double width, Emit&& emit) const {
  if (wedge_) {
    // Near the face phi = 0, the image rotated by +opening lies just beyond phi = opening, and
    // the other way round. A particle near both faces would meet its own image: refused.
    const bool near_first = distance_to_first_face(x) < width, near_second = distance_to_second_face(x) < width;
    if (near_first && near_second) throw_wedge_too_narrow(x, width);
    if (near_first) emit(Image{0, 0, 0, 1});
    if (near_second) emit(Image{0, 0, 0, -1});
    return;
  }
  auto range = [&](int d, double coord) {
    std::array<int, 2> r{0, 0};
    if (!periodic_[d]) return r;
    const double L = length_[d];
    if (coord < width) r[1] = 1;          // image at coord + L is near the upper face
    if (coord >= L - width) r[0] = -1;    // image at coord - L is near the lower face
    return r;
  };
  const auto ry = range(1, x.y), rz = range(2, x.z);
  for (int iy = ry[0]; iy <= ry[1]; ++iy) {
    // Across a sheared face the x position moves by iy*offset: choose the x images for that.
    const double xs = x.x + iy * shear_offset();
    const int base = static_cast<int>(std::floor(xs / length_.x));
    for (int dx = -1; dx <= 1; ++dx) {
      const int ix = dx - (periodic_[0] ? base : 0);
      if (!periodic_[0] && ix != 0) continue;
      const double xi = xs + ix * length_.x;
      if (xi < -width || xi >= length_.x + width) continue;
      for (int iz = rz[0]; iz <= rz[1]; ++iz) {
        Image im{static_cast<std::int8_t>(ix), static_cast<std::int8_t>(iy),
                 static_cast<std::int8_t>(iz), 0};
        if (!im.is_identity()) emit(im);
      }
    }
  }
}

}  // namespace rheodem
