#pragma once
// Initial states for simulation: uniform in the domain, or uniform in a sublevel set
// {s in domain : V(s) <= rho} (the certified ROA) by rejection, both reproducible by seed.
#include <cstdint>

#include "core/clf/clf.h"
#include "core/math/box.h"

namespace lyap {

// `count` points uniform in `box` (columns of an n x count matrix).
Mat SampleBox(const Box& box, int count, uint64_t seed);

// `count` points uniform in {s in box : V(s) <= rho}. Throws InputError if rho is not
// positive and finite, or if fewer than `count` are found in `max_draws` draws (the set is
// too small a part of the box to sample this way).
Mat SampleSublevelSet(const Clf& clf, const Box& box, double rho, int count, uint64_t seed,
                      int64_t max_draws = 100'000'000);

}  // namespace lyap
