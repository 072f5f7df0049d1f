#include "train/loop/switching_points.h"

#include <omp.h>

#include <cmath>
#include <vector>

#include "core/base/threads.h"

namespace lyap {

Mat SwitchingSurfacePoints(const ClosedLoop& loop, const Mat& starts, const Box& domain,
                           const SwitchingPointsOptions& options) {
  const int n = loop.problem().n(), m = loop.problem().m();
  const long count = starts.cols();
  std::vector<char> converged(count, 0);
  Mat points = starts;
  // Stack-sized buffers: no heap allocation per point or step.
  using Jacobian = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxInputDim,
                                 kMaxStateDim>;  // m x n
#pragma omp parallel num_threads(ResolveThreads(options.threads))
  {
    InputBuffer c(m);
    StateBuffer grad_V(n);
    Jacobian J(m, n);
#pragma omp for schedule(dynamic, 64)
    for (long p = 0; p < count; ++p) {
      auto s = points.col(p);
      for (int step = 0; step <= options.newton_steps; ++step) {
        loop.SwitchingFunction(s.data(), c.data(), J.data(), grad_V.data());
        if (c.cwiseAbs().maxCoeff() <= options.tolerance * (1.0 + grad_V.cwiseAbs().maxCoeff())) {
          converged[p] =
              (s.array() >= domain.lo.array()).all() && (s.array() <= domain.hi.array()).all();
          break;
        }
        if (step == options.newton_steps) break;
        const Eigen::LDLT<InputSquareBuffer> normal(InputSquareBuffer(J * J.transpose()));
        if (normal.info() != Eigen::Success || !(normal.vectorD().cwiseAbs().minCoeff() > 0.0))
          break;
        const InputBuffer multiplier = normal.solve(c);
        s -= J.transpose() * multiplier;
        if (!s.allFinite()) break;
      }
    }
  }
  long kept = 0;
  for (long p = 0; p < count; ++p) kept += converged[p];
  Mat out(n, kept);
  for (long p = 0, k = 0; p < count; ++p)
    if (converged[p]) out.col(k++) = points.col(p);
  return out;
}

}  // namespace lyap
