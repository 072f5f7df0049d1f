#pragma once
// The counterexamples a training loop learns from: the verifier's violating points outside
// the method's overlooked ball (the method does not ask for the ball), at most `cap` of
// them, an even subsample in the verifier's order.
#include <cstdint>

#include "core/base/types.h"

namespace lyap {

Mat TrainingCounterexamples(const Mat& points, const Vec& s_star, double overlooked_radius,
                            int64_t cap);

}  // namespace lyap
