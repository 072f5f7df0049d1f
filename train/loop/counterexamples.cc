#include "train/loop/counterexamples.h"

#include <algorithm>
#include <vector>

namespace lyap {

Mat TrainingCounterexamples(const Mat& points, const Vec& s_star, double overlooked_radius,
                            int64_t cap) {
  std::vector<long> keep;
  for (long j = 0; j < points.cols(); ++j)
    if (overlooked_radius <= 0.0 || (points.col(j) - s_star).norm() >= overlooked_radius)
      keep.push_back(j);
  const int64_t k = static_cast<int64_t>(keep.size()),
                take = std::min(k, std::max<int64_t>(cap, 0));
  Mat out(points.rows(), take);
  for (int64_t i = 0; i < take; ++i) out.col(i) = points.col(keep[i * k / take]);
  return out;
}

}  // namespace lyap
