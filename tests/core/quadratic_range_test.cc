#include "core/math/quadratic_range.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <random>

#include "core/clf/quadratic_clf.h"
#include "core/math/interval_jet.h"

namespace lyap {
namespace {

double FormValue(const Mat& P, const Vec& s_star, const Vec& s) {
  return (s - s_star).dot(P * (s - s_star));
}

// The minimum over the box by projected gradient descent, run to convergence: an independent
// check of the range's lower end.
double ProjectedGradientMinimum(const Mat& P, const Vec& s_star, const Vec& lo, const Vec& hi) {
  const double step = 0.5 / std::max(1e-12, P.eigenvalues().real().maxCoeff());
  Vec s = s_star.cwiseMax(lo).cwiseMin(hi);
  for (int it = 0; it < 20000; ++it)
    s = (s - step * 2.0 * P * (s - s_star)).cwiseMax(lo).cwiseMin(hi);
  return FormValue(P, s_star, s);
}

// Random positive semidefinite forms of rank r on a random support, over random boxes (some
// around s*, some far from it): the range holds every sampled value, its upper end is the
// largest vertex value (to 1e-7 of the form's scale) and its lower end within a thousandth of
// the range of the box's minimum.
TEST(QuadraticRangeTest, EnclosesTheFormAndIsNearItsRange) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 2 + trial % 5;
    std::vector<int> support;
    for (int j = 0; j < n; ++j)
      if (j == trial % n || uniform(rng) > -0.3) support.push_back(j);
    const int rank = 1 + trial % static_cast<int>(support.size());
    Mat L = Mat::Zero(n, rank);
    for (int j : support)
      for (int k = 0; k < rank; ++k) L(j, k) = normal(rng);
    const Mat P = L * L.transpose();
    Vec s_star(n), lo(n), hi(n);
    for (int j = 0; j < n; ++j) {
      s_star[j] = 0.3 * uniform(rng);
      const double centre = (trial % 3 == 0 ? 0.0 : 2.0) * uniform(rng);
      const double half = 0.05 + 0.5 * std::abs(uniform(rng));
      lo[j] = centre - half, hi[j] = centre + half;
    }
    // Positive semidefinite in exact arithmetic, so shown convex up to the slack.
    const std::optional<ConvexForm> form = ProveConvex(P);
    ASSERT_TRUE(form.has_value()) << "trial " << trial;
    EXPECT_EQ(form->support, support) << "trial " << trial;
    Interval box[kMaxStateDim];
    for (int j = 0; j < n; ++j) box[j] = Interval(lo[j], hi[j]);
    const Interval range = QuadraticFormRange(P, s_star, *form, box);
    const double scale = 1.0 + P.cwiseAbs().maxCoeff() * (hi - lo).squaredNorm();
    double vertex_max = 0.0;
    for (int bits = 0; bits < (1 << n); ++bits) {
      Vec v(n);
      for (int j = 0; j < n; ++j) v[j] = (bits >> j) & 1 ? hi[j] : lo[j];
      vertex_max = std::max(vertex_max, FormValue(P, s_star, v));
    }
    for (int k = 0; k < 500; ++k) {
      Vec s(n);
      for (int j = 0; j < n; ++j) s[j] = lo[j] + 0.5 * (1.0 + uniform(rng)) * (hi[j] - lo[j]);
      const double q = FormValue(P, s_star, s);
      ASSERT_LE(range.lo, q) << "trial " << trial;
      ASSERT_GE(range.hi, q) << "trial " << trial;
    }
    EXPECT_NEAR(range.hi, vertex_max, 1e-7 * scale) << "trial " << trial;
    const double minimum = ProjectedGradientMinimum(P, s_star, lo, hi);
    EXPECT_LE(range.lo, minimum + 1e-9 * scale) << "trial " << trial;
    // Near the minimum: within a thousandth of the range (the descent's limit on valleys).
    EXPECT_GE(range.lo, minimum - 1e-3 * (vertex_max - minimum) - 1e-9 * scale)
        << "trial " << trial;
  }
}

// q = x^2 + 1.98 x y + y^2 on [0.5, 1] x [-1, -0.5]: the natural extension gives about
// [-1.48, 1.51]; the range is [0.005, 0.26] (the corner (0.5, -0.5) and the vertices (1, -0.5),
// (0.5, -1)). The CLF's box and jet evaluations narrow V to it.
TEST(QuadraticRangeTest, QuadraticClfNarrowsToTheKnownRange) {
  Mat P(2, 2);
  P << 1.0, 0.99, 0.99, 1.0;
  const QuadraticClf clf(P, Vec::Zero(2));
  const Interval box[2] = {Interval(0.5, 1.0), Interval(-1.0, -0.5)};
  Interval V, grad[2];
  clf.EvaluateBox(box, V, grad);
  EXPECT_NEAR(V.lo, 0.005, 1e-8);  // the slack, 1e-9 of P, widens it
  EXPECT_NEAR(V.hi, 0.26, 1e-9);
  EXPECT_LE(V.lo, 0.005);
  EXPECT_GE(V.hi, 0.26);
  const IntervalJet x[2] = {IntervalJet::Variable(box[0], 2, 0),
                            IntervalJet::Variable(box[1], 2, 1)};
  IntervalJet Vj, gradj[2];
  clf.EvaluateBoxJet(x, Vj, gradj);
  EXPECT_NEAR(Vj.v.lo, 0.005, 1e-8);
  EXPECT_NEAR(Vj.v.hi, 0.26, 1e-9);
}

// An indefinite form is not convex: its maximum over [-1, 1]^2 (1, at (1, 0)) is no vertex's
// (each gives 0), so it is not shown convex and the CLF must not narrow it to the vertices'
// range.
TEST(QuadraticRangeTest, IndefiniteFormIsNotNarrowed) {
  Mat P(2, 2);
  P << 1.0, 0.0, 0.0, -1.0;
  EXPECT_FALSE(ProveConvex(P).has_value());
  const QuadraticClf clf(P, Vec::Zero(2));
  const Interval box[2] = {Interval(-1.0, 1.0), Interval(-1.0, 1.0)};
  Interval V, grad[2];
  clf.EvaluateBox(box, V, grad);
  EXPECT_LE(V.lo, -1.0);
  EXPECT_GE(V.hi, 1.0);
}

}  // namespace
}  // namespace lyap
