#include "verify/simulate/horizon.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Eigenvalues>

#include "core/base/error.h"

namespace lyap {

namespace {

void ValidateHorizonOptions(const SimulationHorizonOptions& options) {
  if (!(options.minimum > 0.0) || !(options.maximum >= options.minimum) ||
      !(options.margin > 0.0) || !(options.max_samples >= 1.0) || !(options.min_interval > 0.0))
    throw InputError(
        "simulation horizon: need 0 < minimum <= maximum, margin > 0, "
        "max_samples >= 1 and min_interval > 0");
}

}  // namespace

SimulationHorizon GivenSimulationHorizon(double time_limit,
                                         const SimulationHorizonOptions& options) {
  ValidateHorizonOptions(options);
  if (!(time_limit > 0.0)) throw InputError("simulation horizon: time limit must be > 0");
  SimulationHorizon out;
  out.time_limit = time_limit;
  out.output_interval = std::max(options.min_interval, time_limit / options.max_samples);
  out.slowest_rate = std::numeric_limits<double>::quiet_NaN();
  out.reason = StrCat(time_limit, " s: given");
  return out;
}

SimulationHorizon ChooseSimulationHorizon(const ClosedLoop& loop, const Mat& starts,
                                          double convergence_radius,
                                          const SimulationHorizonOptions& options) {
  ValidateHorizonOptions(options);
  if (!(convergence_radius > 0.0)) throw InputError("simulation horizon: radius must be > 0");
  const Vec& s_star = loop.problem().s_star;
  const int n = loop.problem().n();
  Mat jacobian(n, n);
  loop.VectorFieldJacobian(s_star.data(), jacobian.data());
  double slowest_rate = std::numeric_limits<double>::quiet_NaN();
  if (jacobian.allFinite()) {
    const Eigen::EigenSolver<Mat> eigen(jacobian, /*computeEigenvectors=*/false);
    if (eigen.info() == Eigen::Success)
      slowest_rate = (-eigen.eigenvalues().real().array()).minCoeff();
  }
  double farthest = 0.0;
  for (long c = 0; c < starts.cols(); ++c)
    farthest = std::max(farthest, (starts.col(c) - s_star).norm());

  const double e_folds = std::log(std::max(farthest / convergence_radius, 1.0));
  char line[256];
  double time_limit = options.minimum;
  if (slowest_rate > 0.0) {
    const double linear = e_folds / slowest_rate;
    time_limit = std::clamp(options.margin * linear, options.minimum, options.maximum);
    std::snprintf(line, sizeof line,
                  "%.4g s: %g times the %.3g s the slowest linear mode at s* (rate %.3g / s) takes "
                  "from |s - s*| = %.3g to %g, within [%g, %g] s",
                  time_limit, options.margin, linear, slowest_rate, farthest, convergence_radius,
                  options.minimum, options.maximum);
  } else {
    std::snprintf(line, sizeof line,
                  "%.4g s: the closed loop's linearisation at s* has no decaying mode (slowest "
                  "rate %.3g / s), so no rate to scale by",
                  time_limit, slowest_rate);
  }
  SimulationHorizon out = GivenSimulationHorizon(time_limit, options);
  out.slowest_rate = slowest_rate;
  out.reason = line;
  return out;
}

}  // namespace lyap
