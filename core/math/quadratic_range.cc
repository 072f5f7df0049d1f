#include "core/math/quadratic_range.h"

#include <algorithm>
#include <cmath>

#include "core/math/definite_form.h"

namespace lyap {

namespace {

// q at the point y (doubles), enclosed, with the same expression as QuadraticClf's.
Interval FormAt(const Mat& P, const Vec& s_star, const std::vector<int>& support, const double* y) {
  Interval q(0.0);
  for (int i : support) {
    const Interval di = Interval(y[i]) - s_star[i];
    q += P(i, i) * Square(di);
    for (int j : support) {
      if (j >= i) break;
      q += (Interval(P(i, j)) + P(j, i)) * (di * (Interval(y[j]) - s_star[j]));
    }
  }
  return q;
}

}  // namespace

std::optional<ConvexForm> ProveConvex(const Mat& P) {
  const int n = static_cast<int>(P.rows());
  if (n > kMaxStateDim || P.cols() != n || P.size() == 0) return std::nullopt;
  const double scale = P.cwiseAbs().maxCoeff();
  if (!(scale > 0.0) || !std::isfinite(scale)) return std::nullopt;
  ConvexForm f{{}, 1e-9 * scale};
  IntervalMatrix shifted;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) shifted.e[i][j] = Interval(P(i, j));
    shifted.e[i][i] += Interval(f.slack);
    if (P.row(i).cwiseAbs().maxCoeff() > 0.0 || P.col(i).cwiseAbs().maxCoeff() > 0.0)
      f.support.push_back(i);
  }
  if (!FormIsDefinite(shifted, n, +1)) return std::nullopt;
  return f;
}

Interval QuadraticFormRange(const Mat& P, const Vec& s_star, const ConvexForm& f,
                            const Interval* box) {
  const int r = static_cast<int>(f.support.size());
  double y[kMaxStateDim];
  // Upper end: every vertex of the support's box, visited in binary order.
  double hi = 0.0;
  Interval slack_hi(0.0);
  for (int k : f.support)
    slack_hi += Square(0.5 * (Interval(box[k].hi) - box[k].lo));  // rounded up
  for (int bits = 0; bits < (1 << r); ++bits) {
    for (int t = 0; t < r; ++t) {
      const int k = f.support[t];
      y[k] = (bits >> t) & 1 ? box[k].hi : box[k].lo;
    }
    hi = std::max(hi, FormAt(P, s_star, f.support, y).hi);
  }
  hi = (Interval(hi) + f.slack * slack_hi).hi;
  // Lower end: the tangent at a near-minimiser y of the box.
  for (int k : f.support) y[k] = std::clamp(s_star[k], box[k].lo, box[k].hi);
  for (int sweep = 0; sweep < 16; ++sweep) {
    for (int i : f.support) {
      if (!(P(i, i) > 0.0)) continue;
      double rest = 0.0;  // (P + P^T)_ij ds_j over j != i, halved
      for (int j : f.support)
        if (j != i) rest += 0.5 * (P(i, j) + P(j, i)) * (y[j] - s_star[j]);
      y[i] = std::clamp(s_star[i] - rest / P(i, i), box[i].lo, box[i].hi);
    }
  }
  Interval lo = FormAt(P, s_star, f.support, y), spread(0.0);
  for (int i : f.support) {
    Interval grad(0.0);
    for (int j : f.support) grad += (Interval(P(i, j)) + P(j, i)) * (Interval(y[j]) - s_star[j]);
    const Interval step = box[i] - y[i];
    lo += Interval(std::min(0.0, (grad * step).lo));
    spread += Square(Interval(step.mag()));
  }
  lo -= f.slack * spread;
  return Interval(std::max(0.0, lo.lo), std::max(hi, std::max(0.0, lo.lo)));
}

}  // namespace lyap
