#pragma once
// Reproducible uniform points of a box, each drawn from its own index (splitmix64), so any
// thread can produce any point and a run's points do not depend on the thread count.
#include <cstdint>

#include "core/math/box.h"

namespace lyap {

inline uint64_t SplitMix64(uint64_t& x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// Point `index` of the stream `seed`, uniform in `box` (box.dim() entries into s).
inline void UniformPointInBox(const Box& box, uint64_t seed, int64_t index, double* s) {
  uint64_t state = seed ^ (0x9e3779b97f4a7c15ull * static_cast<uint64_t>(index + 1));
  for (int i = 0; i < box.dim(); ++i) {
    const double u = static_cast<double>(SplitMix64(state) >> 11) * 0x1.0p-53;
    s[i] = box.lo[i] + u * (box.hi[i] - box.lo[i]);
  }
}

}  // namespace lyap
