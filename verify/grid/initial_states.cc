#include "verify/grid/initial_states.h"

#include <cmath>

#include "core/base/error.h"
#include "core/math/random_points.h"

namespace lyap {

Mat SampleBox(const Box& box, int count, uint64_t seed) {
  Mat S(box.dim(), count);
  for (int j = 0; j < count; ++j) UniformPointInBox(box, seed, j, S.col(j).data());
  return S;
}

Mat SampleSublevelSet(const Clf& clf, const Box& box, double rho, int count, uint64_t seed,
                      int64_t max_draws) {
  if (!std::isfinite(rho) || !(rho > 0.0))
    throw InputError(
        StrCat("cannot sample {V <= rho} for rho = ", rho, ": there is no certified region"));
  constexpr int kBlock = 1024;
  const int n = box.dim();
  auto ws = clf.CreateWorkspace(kBlock);
  Mat block(n, kBlock), grad(n, kBlock);
  Vec V(kBlock);
  Mat S(n, count);
  int found = 0;
  for (int64_t first = 0; found < count && first < max_draws; first += kBlock) {
    for (int c = 0; c < kBlock; ++c) UniformPointInBox(box, seed, first + c, block.col(c).data());
    clf.Evaluate(block, V, grad, *ws);
    for (int c = 0; c < kBlock && found < count; ++c)
      if (V[c] <= rho) S.col(found++) = block.col(c);
  }
  if (found < count)
    throw InputError(StrCat("found only ", found, " of ", count, " states with V <= ", rho, " in ",
                            max_draws, " uniform draws over the domain"));
  return S;
}

}  // namespace lyap
