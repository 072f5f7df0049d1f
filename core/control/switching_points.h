#pragma once
// Points on the closed loop's switching set {c(s) = g^T grad V = 0} (codimension m): there the
// input cannot act on V, V' = a, and a > 0 makes a violating slab whose width shrinks with
// |c|, thinner than any sample's spacing (docs/training.md, "Growing a certified set"). The
// training's risk learns a < 0 there only from points on the set itself, and the sampled
// check sees such a violation only there (GridVerifierOptions::switching_starts).
#include "core/base/types.h"
#include "core/control/closed_loop.h"
#include "core/math/box.h"

namespace lyap {

struct SwitchingPointsOptions {
  int newton_steps = 6;     // Gauss-Newton steps s <- s - J^T (J J^T)^-1 c from each start
  double tolerance = 1e-9;  // accepted when max |c_i| <= tolerance (1 + max |grad V_j|)
  int threads = 0;          // OpenMP threads, 0 = all
};

// The converged points (n x k, k <= starts.cols()) reached from the columns of `starts`,
// those that stay in `domain`; a start whose J J^T is singular is dropped.
Mat SwitchingSurfacePoints(const ClosedLoop& loop, const Mat& starts, const Box& domain,
                           const SwitchingPointsOptions& options = {});

}  // namespace lyap
