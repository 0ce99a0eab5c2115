#pragma once
// Halo of ghost particles: every image of an owned particle that lies within `width` of the
// domain becomes a ghost, whatever kind of periodicity made the image (periodic translation,
// Lees-Edwards shift, wedge rotation: the Cell decides). One mechanism for all of them.
//
// Forward: ghosts take position, velocity and spin from their source through the image map
// every step. Reverse: forces and torques that the pair kernel put on ghosts (each physical
// pair is computed once, by the lower global id) go back to the source, in ghost order, so the
// sum is deterministic.
#include <cstdint>
#include <vector>

#include "boundaries/image.hpp"
#include "core/particles.hpp"

namespace rheodem {

class Halo {
 public:
  template <class Cell>
  void build(Particles& p, const Cell& cell, double width) {
    p.drop_ghosts();
    source_.clear();
    image_.clear();
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      cell.for_each_image(p.x[i], width, [&](Image im) {
        source_.push_back(static_cast<std::uint32_t>(i));
        image_.push_back(im);
      });
    }
    for (std::size_t g = 0; g < source_.size(); ++g) p.push_copy(source_[g]);
    update(p, cell);
  }

  template <class Cell>
  void update(Particles& p, const Cell& cell) const {
    const std::size_t n0 = p.n_owned;
#pragma omp parallel for schedule(static)
    for (std::size_t g = 0; g < source_.size(); ++g) {
      const std::size_t s = source_[g];
      p.x[n0 + g] = cell.image_position(p.x[s], image_[g]);
      p.v[n0 + g] = cell.image_velocity(p.v[s], image_[g]);
      p.w[n0 + g] = cell.image_spin(p.w[s], image_[g]);
    }
  }

  template <class Cell>
  void reverse_forces(Particles& p, const Cell& cell) const {
    const std::size_t n0 = p.n_owned;
    for (std::size_t g = 0; g < source_.size(); ++g) {
      const std::size_t s = source_[g];
      p.f[s] += cell.original_frame_vector(p.f[n0 + g], image_[g]);
      p.t[s] += cell.original_frame_vector(p.t[n0 + g], image_[g]);
    }
  }

  std::size_t size() const { return source_.size(); }
  std::uint32_t source(std::size_t g) const { return source_[g]; }
  Image image(std::size_t g) const { return image_[g]; }

 private:
  std::vector<std::uint32_t> source_;  // local index of the original (serial; MPI adds ranks)
  std::vector<Image> image_;
};

}  // namespace rheodem
