#include "core/math/quadratic_range.h"

#include <algorithm>

namespace lyap {

namespace {

// q at the point y (doubles), enclosed, with the same expression as QuadraticClf's.
Interval FormAt(const ConvexQuadraticForm& f, const double* y) {
  Interval q(0.0);
  for (int i : f.support) {
    const Interval di = Interval(y[i]) - f.s_star[i];
    q += f.P(i, i) * Square(di);
    for (int j : f.support) {
      if (j >= i) break;
      q += (Interval(f.P(i, j)) + f.P(j, i)) * (di * (Interval(y[j]) - f.s_star[j]));
    }
  }
  return q;
}

}  // namespace

Interval QuadraticFormRange(const ConvexQuadraticForm& f, const Interval* box) {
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
    hi = std::max(hi, FormAt(f, y).hi);
  }
  hi = (Interval(hi) + f.slack * slack_hi).hi;
  // Lower end: the tangent at a near-minimiser y of the box.
  for (int k : f.support) y[k] = std::clamp(f.s_star[k], box[k].lo, box[k].hi);
  for (int sweep = 0; sweep < 16; ++sweep) {
    for (int i : f.support) {
      if (!(f.P(i, i) > 0.0)) continue;
      double rest = 0.0;  // (P + P^T)_ij ds_j over j != i, halved
      for (int j : f.support)
        if (j != i) rest += 0.5 * (f.P(i, j) + f.P(j, i)) * (y[j] - f.s_star[j]);
      y[i] = std::clamp(f.s_star[i] - rest / f.P(i, i), box[i].lo, box[i].hi);
    }
  }
  Interval lo = FormAt(f, y), spread(0.0);
  for (int i : f.support) {
    Interval grad(0.0);
    for (int j : f.support)
      grad += (Interval(f.P(i, j)) + f.P(j, i)) * (Interval(y[j]) - f.s_star[j]);
    const Interval step = box[i] - y[i];
    lo += Interval(std::min(0.0, (grad * step).lo));
    spread += Square(Interval(step.mag()));
  }
  lo -= f.slack * spread;
  return Interval(std::max(0.0, lo.lo), std::max(hi, std::max(0.0, lo.lo)));
}

}  // namespace lyap
