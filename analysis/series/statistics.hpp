#pragma once
// Means of correlated samples: block averaging (Flyvbjerg & Petersen 1989). The standard
// error grows with block size while blocks are shorter than the correlation time and then
// plateaus; we take the largest estimate over block sizes that leave at least 8 blocks.
#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

namespace rheodem {

struct MeanError {
  double mean = 0, error = 0;
  std::size_t samples = 0;
};

inline MeanError block_average(std::span<const double> x) {
  MeanError r;
  r.samples = x.size();
  if (x.empty()) return r;
  double s = 0;
  for (double v : x) s += v;
  r.mean = s / x.size();
  std::vector<double> b(x.begin(), x.end());
  while (b.size() >= 8) {
    double var = 0;
    for (double v : b) var += (v - r.mean) * (v - r.mean);
    var /= (b.size() - 1);
    r.error = std::max(r.error, std::sqrt(var / b.size()));
    std::vector<double> next(b.size() / 2);
    for (std::size_t i = 0; i < next.size(); ++i) next[i] = 0.5 * (b[2 * i] + b[2 * i + 1]);
    b.swap(next);
  }
  return r;
}

}  // namespace rheodem
