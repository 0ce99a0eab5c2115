#pragma once
// "A agrees with B" for the serial-against-parallel and restart tests: entry by entry, both
// sides finite and |got - ref| within the entry's allowed difference. NaN or infinity on either
// side fails (std::max(worst, |a - b|) would skip a NaN), and so does a particle missing on
// one side; the message names the quantity and the particle (or node). A reference entry that
// is zero gets the caller's absolute tolerance like any other: callers state it from the
// scale of the field, never from the entry's own value.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <span>
#include <sstream>
#include <string>

namespace rheodem::test {

// Position and velocity by global id (tests/gather_state.hpp).
using ParticleStates = std::map<std::int64_t, std::array<double, 6>>;

// The largest difference seen, for the tests' printed summaries.
struct Difference {
  double largest = 0;               // max |got - ref| over the finite entries
  double largest_of_allowed = 0;    // max |got - ref| / allowed (<= 1 when all agree)
};

namespace detail {
inline constexpr int kReportedProblems = 5;

class Problems {
 public:
  void add(const std::string& what) {
    if (count_++ < kReportedProblems) text_ << "\n  " << what;
  }
  ::testing::AssertionResult verdict(const std::string& subject) const {
    if (count_ == 0) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << subject << ": " << count_ << " entries disagree" << text_.str()
                                         << (count_ > kReportedProblems ? "\n  ..." : "");
  }

 private:
  long count_ = 0;
  std::ostringstream text_;
};

// One entry: appends a problem naming `name()` if it disagrees; updates `d`.
template <class Name>
void compare_entry(double ref, double got, double allowed, Name&& name, Problems& problems, Difference& d) {
  if (!std::isfinite(ref) || !std::isfinite(got)) {
    std::ostringstream o;
    o << name() << ": reference " << ref << ", got " << got << " (not finite)";
    problems.add(o.str());
    return;
  }
  const double diff = std::abs(got - ref);
  d.largest = std::max(d.largest, diff);
  if (allowed > 0) d.largest_of_allowed = std::max(d.largest_of_allowed, diff / allowed);
  if (diff > allowed) {
    std::ostringstream o;
    o.precision(17);
    o << name() << ": reference " << ref << ", got " << got << ", difference " << diff << " > allowed " << allowed;
    problems.add(o.str());
  }
}
}  // namespace detail

// Every entry k: |got[k] - ref[k]| <= allowed(k), both finite; name(k) names it in the message.
template <class Allowed, class Name>
::testing::AssertionResult values_agree(const std::string& subject, std::span<const double> ref,
                                        std::span<const double> got, Allowed&& allowed, Name&& name,
                                        Difference* difference = nullptr) {
  if (ref.size() != got.size())
    return ::testing::AssertionFailure() << subject << ": " << got.size() << " values, reference has " << ref.size();
  detail::Problems problems;
  Difference d;
  for (std::size_t k = 0; k < ref.size(); ++k)
    detail::compare_entry(ref[k], got[k], allowed(k), [&] { return name(k); }, problems, d);
  if (difference) *difference = d;
  return problems.verdict(subject);
}

// The same particles (by id) with positions (and, with components = 6, velocities) within
// `tolerance` of the reference, absolutely.
inline ::testing::AssertionResult states_agree(const ParticleStates& ref, const ParticleStates& got,
                                               double tolerance, int components = 6,
                                               Difference* difference = nullptr) {
  static constexpr const char* kNames[6] = {"x", "y", "z", "v_x", "v_y", "v_z"};
  detail::Problems problems;
  Difference d;
  for (const auto& entry : ref) {
    const auto id = entry.first;  // a plain variable: Clang 14 cannot capture a structured binding
    const auto& r = entry.second;
    const auto it = got.find(id);
    if (it == got.end()) {
      problems.add("particle " + std::to_string(id) + " missing");
      continue;
    }
    for (int c = 0; c < components; ++c)
      detail::compare_entry(r[c], it->second[c], tolerance,
                            [&] { return std::string(kNames[c]) + " of particle " + std::to_string(id); }, problems, d);
  }
  for (const auto& [id, s] : got)
    if (!ref.count(id)) problems.add("particle " + std::to_string(id) + " not in the reference");
  if (difference) *difference = d;
  return problems.verdict("particle states");
}

// Two runs' particles bitwise the same, index by index: positions, velocities and angular
// velocities (the thread-count promise), and finite (two runs that both went NaN fail too).
// The message names the field, component and particle.
template <class ParticlesT>
::testing::AssertionResult same_motion_bits(const ParticlesT& a, const ParticlesT& b) {
  if (a.n_owned != b.n_owned)
    return ::testing::AssertionFailure() << a.n_owned << " against " << b.n_owned << " owned particles";
  auto same = [](double p, double q) { return std::isfinite(p) && std::memcmp(&p, &q, sizeof p) == 0; };
  for (std::size_t i = 0; i < a.n_owned; ++i)
    for (int d = 0; d < 3; ++d) {
      const char* field = !same(a.x[i][d], b.x[i][d]) ? "x" : !same(a.v[i][d], b.v[i][d]) ? "v" : !same(a.w[i][d], b.w[i][d]) ? "w" : nullptr;
      if (field) return ::testing::AssertionFailure() << field << "[" << d << "] of particle " << i << " differs";
    }
  return ::testing::AssertionSuccess();
}

}  // namespace rheodem::test
