#include "core/control/switching_points.h"

#include <omp.h>

#include <cmath>
#include <vector>

#include "core/base/threads.h"

namespace lyap {

Mat SwitchingSurfacePoints(const ClosedLoop& loop, const Mat& starts, const Box& domain,
                           const SwitchingPointsOptions& options) {
  const int n = loop.problem().n();
  const long count = starts.cols();
  std::vector<char> converged(count, 0);
  Mat points = starts;
#pragma omp parallel num_threads(ResolveThreads(options.threads))
  {
    ClosedLoop::SwitchingTerms t;  // stack-sized: no heap allocation per point or step
#pragma omp for schedule(dynamic, 64)
    for (long p = 0; p < count; ++p) {
      auto s = points.col(p);
      for (int step = 0; step <= options.newton_steps; ++step) {
        loop.EvaluateSwitching(s.data(), t);
        const auto& c = t.c;
        const auto& J = t.dc_ds;
        if (c.cwiseAbs().maxCoeff() <= options.tolerance * (1.0 + t.grad_V.cwiseAbs().maxCoeff())) {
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
