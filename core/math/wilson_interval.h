#pragma once
// The 95 % Wilson score interval of a proportion: the share of uniform points inside a set
// (the sampled volume) or of simulated starts that converge (the coverage). Unlike the normal
// approximation it stays inside [0, 1] and is not empty when the share is 0 or 1.
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace lyap {

struct ProportionInterval {
  double lo = 0.0, hi = 1.0;
};

// `successes` of `trials` (trials > 0).
inline ProportionInterval WilsonInterval95(int64_t successes, int64_t trials) {
  const double N = static_cast<double>(trials), p = successes / N, z = 1.96;
  const double center = (p + z * z / (2 * N)) / (1 + z * z / N);
  const double half = z * std::sqrt(p * (1 - p) / N + z * z / (4 * N * N)) / (1 + z * z / N);
  // Exactly 0 and 1 at the ends, where the formula meets them only up to rounding.
  return {successes == 0 ? 0.0 : std::max(0.0, center - half),
          successes == trials ? 1.0 : std::min(1.0, center + half)};
}

}  // namespace lyap
