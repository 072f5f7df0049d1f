#pragma once
// Reproducible points of a box, each computed from its own index, so any thread can produce
// any point and a run's points do not depend on the thread count: independent uniform points
// (splitmix64; for estimates with confidence intervals) in the box or on its faces, and the
// Halton sequence (quasi-random: evenly spread, for training sets and solver starts).
#include <cstdint>

#include "core/math/box.h"

namespace lyap {

// splitmix64's output function alone: a bijection of 64-bit words that mixes every bit.
inline uint64_t Mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

inline uint64_t SplitMix64(uint64_t& x) { return Mix64(x += 0x9e3779b97f4a7c15ull); }

// Point `index` of the stream `seed`, uniform in `box` (box.dim() entries into s).
// Each point's generator starts at a hash of (seed, index). A start linear in the index (as
// before 2026-12-23) met the next point's start after one draw whenever seed's bits did not
// disturb the carries, so point j + 1 repeated point j's coordinates shifted by one: always
// for seed 0, for half the points with seed 2, which made the points far from independent.
inline void UniformPointInBox(const Box& box, uint64_t seed, int64_t index, double* s) {
  uint64_t state = Mix64(Mix64(seed) ^ (0x9e3779b97f4a7c15ull * static_cast<uint64_t>(index + 1)));
  for (int i = 0; i < box.dim(); ++i) {
    const double u = static_cast<double>(SplitMix64(state) >> 11) * 0x1.0p-53;
    s[i] = box.lo[i] + u * (box.hi[i] - box.lo[i]);
  }
}

// Point `index` of the stream `seed`, uniform on the boundary of `box`: a face is drawn with
// probability proportional to its (n-1)-volume, then a point uniform on it.
inline void UniformPointOnBoxBoundary(const Box& box, uint64_t seed, int64_t index, double* s) {
  UniformPointInBox(box, seed, index, s);
  const int n = box.dim();
  uint64_t state = ~seed ^ (0xd1b54a32d192ed03ull * static_cast<uint64_t>(index + 1));
  const double u = static_cast<double>(SplitMix64(state) >> 11) * 0x1.0p-53;
  // Face (i, side) has area prod_{j != i} w_j, i.e. V / w_i: pick i with weight 1 / w_i.
  double total = 0.0;
  for (int i = 0; i < n; ++i) total += 1.0 / (box.hi[i] - box.lo[i]);
  double acc = 0.0;
  int face = n - 1;
  for (int i = 0; i < n; ++i) {
    acc += 1.0 / (box.hi[i] - box.lo[i]) / total;
    if (u < acc) {
      face = i;
      break;
    }
  }
  const bool upper = (SplitMix64(state) >> 63) != 0;
  s[face] = upper ? box.hi[face] : box.lo[face];
}

// Coordinate of Halton point `index` (0, 1, ...) in dimension `dim` (bases 2, 3, 5, ...),
// in [0, 1).
inline double HaltonCoordinate(int64_t index, int dim) {
  static constexpr int kPrimes[16] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53};
  static_assert(sizeof(kPrimes) / sizeof(kPrimes[0]) == kMaxStateDim);
  const int base = kPrimes[dim];
  double f = 1.0, r = 0.0;
  for (int64_t k = index + 1; k > 0; k /= base) {
    f /= base;
    r += f * static_cast<double>(k % base);
  }
  return r;
}

// Point `index` (0, 1, ...) of the Halton sequence, scaled to `box`.
inline void HaltonPointInBox(const Box& box, int64_t index, double* s) {
  for (int i = 0; i < box.dim(); ++i)
    s[i] = box.lo[i] + HaltonCoordinate(index, i) * (box.hi[i] - box.lo[i]);
}

// Point `index` of `count` points spread evenly over the faces of `box`: face (i, side) gets a
// share of the indices proportional to its (n-1)-volume (V / w_i), and its points are the
// Halton sequence of the other n-1 coordinates (in 2-D: van der Corput points on each edge).
// Deterministic, no seed: for loss terms that need a fixed sample of the boundary.
inline void HaltonPointOnBoxBoundary(const Box& box, int64_t count, int64_t index, double* s) {
  const int n = box.dim();
  double total = 0.0;
  for (int i = 0; i < n; ++i) total += 2.0 / (box.hi[i] - box.lo[i]);
  // Faces 0..2n-1 = (i, lower), (i, upper), ...; face f owns [first_f, first_{f+1}).
  double acc = 0.0;
  int face = 2 * n - 1;
  int64_t first = 0, next = 0;
  for (int f = 0; f < 2 * n; ++f) {
    acc += 1.0 / (box.hi[f / 2] - box.lo[f / 2]) / total;
    next = f == 2 * n - 1 ? count : static_cast<int64_t>(acc * static_cast<double>(count));
    if (index < next) {
      face = f;
      break;
    }
    first = next;
  }
  // The face's own coordinates are the Halton sequence of the other n-1 dimensions.
  for (int i = 0, j = 0; i < n; ++i) {
    if (i == face / 2)
      s[i] = face % 2 ? box.hi[i] : box.lo[i];
    else
      s[i] = box.lo[i] + HaltonCoordinate(index - first, j++) * (box.hi[i] - box.lo[i]);
  }
}

}  // namespace lyap
