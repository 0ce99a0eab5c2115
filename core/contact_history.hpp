#pragma once
// Per-contact memory. It belongs to the pair of global ids (lower id owns it) and travels
// with the owning particle when histories are carried across neighbour-list rebuilds or ranks.
#include <cstdint>

#include "core/vec3.hpp"

namespace rheodem {

struct ContactHistory {
  Vec3 tangential_spring;  // xi_t, kept in the current tangent plane
  Vec3 rolling_spring;     // xi_r
  double torsion_spring = 0;  // xi_o, along the normal
  double max_overlap = 0;     // delta_max of the hysteretic normal law

  bool is_fresh() const {
    return max_overlap == 0 && torsion_spring == 0 && norm2(tangential_spring) == 0 &&
           norm2(rolling_spring) == 0;
  }
};

// The parts of a history other than the tangential spring, which only laws with rolling or
// torsion resistance or the hysteretic normal force use. The pair list keeps them apart from the
// springs, so the pair loop of a law without them streams 24 bytes per contact, not 64; for such
// a law the list holds none (NeighborList::keep_rest_history).
struct HistoryRest {
  Vec3 rolling_spring;
  double torsion_spring = 0;
  double max_overlap = 0;
};
inline ContactHistory joined(const Vec3& tangential_spring, const HistoryRest& r) {
  return {tangential_spring, r.rolling_spring, r.torsion_spring, r.max_overlap};
}
inline HistoryRest rest_of(const ContactHistory& h) { return {h.rolling_spring, h.torsion_spring, h.max_overlap}; }

// A history stored away from the pair list, keyed by the partner's global id.
struct StoredHistory {
  std::int64_t partner = -1;
  ContactHistory history;
};

}  // namespace rheodem
