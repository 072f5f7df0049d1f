#pragma once
// The range of a convex quadratic form q(s) = ds^T P ds, ds = s - s*, over a box, enclosed
// rigorously and close to exactly. The natural interval extension of the sum over P's entries
// ignores that the cross terms ds_i ds_j share their factors: over a box across a form's
// level set its lower end can fall to 0 and its upper end rise far above the true maximum, and
// a power q^p of that range (core/clf/power_terms.h) widens by the p-th power of the ratio.
//
// For P + P^T + 2 slack I positive semidefinite (ProveConvex shows it once per form):
//   - the maximum of the convex q + slack |s - m|^2 (m the box's centre) is at a vertex, so
//     max q <= the largest vertex value + slack sum_j (w_j / 2)^2;
//   - q + slack |s - y|^2 lies above its tangent at any point y of the box, so
//     q(s) >= q(y) + grad q(y) . (s - y) - slack |s - y|^2, minimised over the box
//     coordinate by coordinate; with y near the box's minimiser (cyclic coordinate descent,
//     exact for this convex q at its limit) the bound is near the minimum.
// Every value is computed in interval arithmetic from the points' doubles, so rounding only
// widens the range. The form depends only on the coordinates of `support` (the rows of P that
// are not zero), whose vertices alone are visited: 2^|support| of them.
#include <optional>
#include <vector>

#include "core/base/types.h"
#include "core/math/interval.h"

namespace lyap {

// What the range needs of a form besides P and s*: the coordinates with a nonzero row or
// column of P (ascending), and the slack of its convexity.
struct ConvexForm {
  std::vector<int> support;
  double slack = 0.0;
};

// Shows P + P^T + 2 s I positive definite (core/math/definite_form.h) for s = 1e-9 of P's
// largest entry, far below the form's scale (the range loses s |box|^2); nothing when it is
// not shown (P indefinite, zero, or larger than kMaxStateDim).
std::optional<ConvexForm> ProveConvex(const Mat& P);

// The enclosure of q = (s - s*)^T P (s - s*) over the box (n intervals), lower end >= 0, for
// the ConvexForm that ProveConvex gave for P.
Interval QuadraticFormRange(const Mat& P, const Vec& s_star, const ConvexForm& form,
                            const Interval* box);

}  // namespace lyap
