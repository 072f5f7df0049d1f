#pragma once
// Points of a sublevel set {s in domain : V(s) <= rho} (the certified ROA): its bounding box,
// estimated by sampling (where the sampled check and the solver look), and initial states for
// simulation, uniform in the domain or in the set; all reproducible by seed.
#include <cstdint>

#include "core/clf/clf.h"
#include "core/math/box.h"

namespace lyap {

// `count` points uniform in `box` (columns of an n x count matrix).
Mat SampleBox(const Box& box, int count, uint64_t seed);

// The columns of `points` with V <= rho, in order (V evaluated in blocks).
Mat PointsInSublevelSet(const Clf& clf, const Mat& points, double rho);

// An estimate of the bounding box of {s in box : V(s) <= rho} about `center` (s*), from
// `samples` uniform points a round: while fewer than 64 fall inside, the search box halves
// about center; while the points inside come within two sample spacings of a side of the
// search box that is not a side of `box`, it doubles. The result is the points' bounding box
// widened by two sample spacings, within `box`. Sampled, not proven: a part of the set thinner
// than the spacing can stick out of it. Throws InputError if rho is not positive and finite.
Box SublevelBoundingBox(const Clf& clf, const Box& box, double rho, const Vec& center,
                        uint64_t seed, int samples = 1 << 14);

// `count` points uniform in {s in box : V(s) <= rho}; `center` (s*) lies in the set. Throws
// InputError if rho is not positive and finite, or if fewer than `count` are found in `max_draws`
// draws. The draws are uniform in `box` while that finds the set often enough (1 in 1000), else
// uniform in its estimated bounding box (SublevelBoundingBox), so a set that is a tiny part of a
// high-dimensional box is still sampled quickly.
Mat SampleSublevelSet(const Clf& clf, const Box& box, const Vec& center, double rho, int count,
                      uint64_t seed, int64_t max_draws = 100'000'000);

}  // namespace lyap
