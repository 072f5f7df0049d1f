// Second-order interval jets (core/math/interval_hessian_jet.h): at a point they give the
// value, gradient and Hessian (checked against finite differences); over a box their
// enclosures hold the values, gradients and Hessians at points of the box; the second-order
// form holds the function over the box and is tighter than the mean-value form there; and
// the closed loop's second-order enclosures of V, a and c hold the point values on the
// two-input quadrotor.
#include "core/math/interval_hessian_jet.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/clf/sos_clf.h"
#include "core/control/closed_loop.h"
#include "core/control/controller.h"
#include "core/math/autodiff.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

constexpr int kN = 3;

// Every operation the jets define, in one smooth function of three variables (abs and the
// divisions stay away from their kinks and poles on the boxes below).
template <typename T>
T Mixed(const T* x) {
  using std::abs;
  using std::cos;
  using std::exp;
  using std::log;
  using std::log1p;
  using std::sin;
  using std::sqrt;
  using std::tanh;
  const T a = sin(x[0]) * cos(x[1]) + exp(0.3 * x[2]);
  const T b = log1p(Square(x[0])) + sqrt(2.0 + x[1] * x[2]);
  const T c = tanh(x[0] - 2.0 * x[1]) / (3.0 + Square(x[2]));
  const T d = log(4.0 + x[0] * x[1]) - x[2] / 1.7;
  return a * b + c - d + abs(2.0 + x[0]) * x[1];
}

double MixedAt(const double* x) { return Mixed(x); }

// Central differences of the function, of its gradient (Hessian).
double Partial(const double* x, int j, double h) {
  double p[kN], q[kN];
  for (int i = 0; i < kN; ++i) p[i] = q[i] = x[i];
  p[j] += h;
  q[j] -= h;
  return (MixedAt(p) - MixedAt(q)) / (2.0 * h);
}
double SecondPartial(const double* x, int i, int j, double h) {
  double p[kN], q[kN];
  for (int k = 0; k < kN; ++k) p[k] = q[k] = x[k];
  p[i] += h;
  q[i] -= h;
  return (Partial(p, j, h) - Partial(q, j, h)) / (2.0 * h);
}

bool Holds(const Interval& x, double v, double slack) {
  return x.lo - slack <= v && v <= x.hi + slack;
}

IntervalHessianJet MixedOverBox(const Interval* box) {
  IntervalHessianJet x[kN];
  for (int j = 0; j < kN; ++j) x[j] = IntervalHessianJet::Variable(box[j], kN, j);
  return Mixed(x);
}

TEST(IntervalHessianJetTest, AtAPointGivesTheValueGradientAndHessian) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const double x[kN] = {u(rng), u(rng), u(rng)};
    Interval box[kN];
    for (int j = 0; j < kN; ++j) box[j] = Interval(x[j]);
    const IntervalHessianJet y = MixedOverBox(box);
    EXPECT_TRUE(Holds(y.v, MixedAt(x), 1e-14)) << trial;
    EXPECT_LT(y.v.width(), 1e-12);
    for (int i = 0; i < kN; ++i) {
      const double fd = Partial(x, i, 1e-6);
      EXPECT_NEAR(y.d[i].mid(), fd, 1e-7 * (1.0 + std::abs(fd))) << trial << " " << i;
      EXPECT_LT(y.d[i].width(), 1e-12);
      for (int j = 0; j <= i; ++j) {
        const double fd2 = SecondPartial(x, i, j, 1e-4);
        EXPECT_NEAR(y.Hessian(i, j).mid(), fd2, 1e-5 * (1.0 + std::abs(fd2)))
            << trial << " " << i << " " << j;
        EXPECT_EQ(y.Hessian(i, j).lo, y.Hessian(j, i).lo);
      }
    }
  }
}

TEST(IntervalHessianJetTest, OverABoxHoldsTheDerivativesAtItsPoints) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0), unit(0.0, 1.0);
  for (double half : {0.2, 1e-2}) {
    for (int trial = 0; trial < 30; ++trial) {
      Interval box[kN];
      for (int j = 0; j < kN; ++j) {
        const double c = u(rng);
        box[j] = Interval(c - half, c + half);
      }
      const IntervalHessianJet y = MixedOverBox(box);
      for (int k = 0; k < 20; ++k) {
        double x[kN];
        for (int j = 0; j < kN; ++j) x[j] = box[j].lo + unit(rng) * (box[j].hi - box[j].lo);
        EXPECT_TRUE(Holds(y.v, MixedAt(x), 1e-12));
        for (int i = 0; i < kN; ++i) {
          EXPECT_TRUE(Holds(y.d[i], Partial(x, i, 1e-6), 1e-6)) << half << " " << i;
          for (int j = 0; j <= i; ++j)
            EXPECT_TRUE(Holds(y.Hessian(i, j), SecondPartial(x, i, j, 1e-4), 1e-4))
                << half << " " << i << " " << j;
        }
      }
    }
  }
}

// The range of g t + H t^2 / 2 over t in [-r, r] and the coefficients' intervals: it holds
// every sampled value and its ends are reached (to a grid's resolution), for parabolas that
// turn inside the interval and outside it.
TEST(IntervalHessianJetTest, OneVariableQuadraticRangeIsTheExactRange) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0), unit(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const double g0 = u(rng), H0 = u(rng), r = 0.1 + unit(rng);
    const Interval g(g0, g0 + (trial % 3 ? 0.0 : 0.3 * unit(rng)));
    const Interval H(H0, H0 + (trial % 2 ? 0.0 : 0.5 * unit(rng)));
    const Interval range = OneVariableQuadraticRange(g, H, r);
    double lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k <= 2000; ++k) {
      const double t = -r + 2.0 * r * k / 2000;
      for (double gv : {g.lo, g.hi})
        for (double Hv : {H.lo, H.hi}) {
          const double v = gv * t + 0.5 * Hv * t * t;
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
    }
    EXPECT_LE(range.lo, lo) << trial;
    EXPECT_GE(range.hi, hi) << trial;
    const double tolerance = 1e-5 * (1.0 + std::abs(g0) + std::abs(H0));
    EXPECT_NEAR(range.lo, lo, tolerance) << trial;
    EXPECT_NEAR(range.hi, hi, tolerance) << trial;
  }
}

// The second-order form about the centre holds the function on the box and is narrower than
// the mean-value form there; as the box shrinks the two converge to the same range.
TEST(IntervalHessianJetTest, SecondOrderFormHoldsTheRangeAndIsTighter) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0), unit(0.0, 1.0);
  double width_mean_value = 0.0, width_second_order = 0.0;
  for (int trial = 0; trial < 40; ++trial) {
    const double half = trial % 2 ? 0.1 : 0.02;
    Interval box[kN], centre[kN], offset[kN];
    for (int j = 0; j < kN; ++j) {
      const double c = u(rng);
      box[j] = Interval(c - half, c + half);
      centre[j] = Interval(c);
      offset[j] = box[j] - c;
    }
    const IntervalHessianJet over_box = MixedOverBox(box), at_centre = MixedOverBox(centre);
    Interval gradient[kN], hessian[kHessianEntries], mean_value = at_centre.v;
    for (int j = 0; j < kN; ++j) {
      gradient[j] = at_centre.d[j];
      mean_value += over_box.d[j] * offset[j];
    }
    for (int k = 0; k < HessianEntries(kN); ++k) hessian[k] = over_box.h[k];
    const Interval second = TaylorForm(at_centre.v, gradient, hessian, offset, kN);
    for (int k = 0; k < 200; ++k) {
      double x[kN];
      for (int j = 0; j < kN; ++j) x[j] = box[j].lo + unit(rng) * (box[j].hi - box[j].lo);
      EXPECT_TRUE(Holds(second, MixedAt(x), 1e-13)) << trial;
    }
    width_mean_value += mean_value.width();
    width_second_order += second.width();
  }
  EXPECT_LT(width_second_order, 0.9 * width_mean_value);
}

// The closed loop's second-order enclosures (ClosedLoop::NarrowBySecondOrder) of V, a and c
// hold the point values on random boxes of the six-state, two-input quadrotor with an SOS CLF
// carrying a network, a quadratic prior and block powers, and are no wider than the
// mean-value ones.
TEST(IntervalHessianJetTest, ClosedLoopSecondOrderEnclosuresHoldThePointValues) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("quadrotor2d", {}));
  const int n = p.n(), m = p.m();
  ASSERT_EQ(m, 2);
  SosClfOptions o;
  o.hidden = {8};
  o.output_dim = 4;
  Mat prior = Mat::Identity(n, n);
  prior(0, 3) = prior(3, 0) = 0.3;
  SosClf clf(SosClf::Random(o, p.s_star, 5).phi(), 0.0, p.s_star, prior);
  Mat block_a = Mat::Zero(n, n), block_b = Mat::Zero(n, n);
  block_a(0, 0) = block_a(3, 3) = 4.0;
  block_b(2, 2) = block_b(5, 5) = 3.0;
  clf.SetPriorPowers(PowerTerms({block_a, block_b}, 3, 2.0, p.s_star));
  ClfControllerOptions co;
  co.q1 = Vec::Constant(m, 0.5);
  co.q2 = Vec::Constant(m, 1000.0);
  const ClfBoundedController u(co, p.input_bounds, p.u_star);
  const ClosedLoop loop(p, clf, u);
  auto ws = loop.CreateWorkspace(1);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double excess_mean_value = 0.0, excess_second_order = 0.0;
  for (double half : {0.02, 0.005}) {
    for (int trial = 0; trial < 25; ++trial) {
      const Vec c = testing::RandomPoint(p.domain, rng);
      Interval box[kMaxStateDim];
      for (int j = 0; j < n; ++j) box[j] = Interval(c[j] - half, c[j] + half);
      ClosedLoop::BoxTerms first, second;
      loop.EncloseBox(box, first, ClosedLoop::BoxForm::kMeanValue);
      loop.EncloseBox(box, second, ClosedLoop::BoxForm::kMeanValue);
      ASSERT_TRUE(loop.NarrowBySecondOrder(box, second));
      ASSERT_TRUE(second.has_hessians);
      EXPECT_FALSE(first.has_hessians);
      EXPECT_LE(second.a.width(), first.a.width());
      // The sampled ranges of a, c_0 and c_1 (corners and random points), for the excess
      // widths of the enclosures over them.
      double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
      for (int k = 0; k < 400; ++k) {
        StateBuffer s(n), s_dot(n);
        for (int j = 0; j < n; ++j)
          s[j] = k < 64 ? ((k >> j) & 1 ? box[j].hi : box[j].lo)
                        : box[j].lo + unit(rng) * (box[j].hi - box[j].lo);
        InputBuffer input(m);
        loop.VectorField(s.data(), s_dot.data(), input.data(), ws);
        auto holds = [](const Interval& x, double v) {
          return Holds(x, v, 1e-12 * (1.0 + std::abs(v)));
        };
        EXPECT_TRUE(holds(second.V, ws.V[0])) << half;
        EXPECT_TRUE(holds(second.a, ws.point.a)) << half;
        for (int l = 0; l < m; ++l) EXPECT_TRUE(holds(second.c[l], ws.point.c[l])) << half;
        const double values[3] = {ws.point.a, ws.point.c[0], ws.point.c[1]};
        for (int q = 0; q < 3; ++q)
          lo[q] = std::min(lo[q], values[q]), hi[q] = std::max(hi[q], values[q]);
      }
      const Interval* firsts[3] = {&first.a, &first.c[0], &first.c[1]};
      const Interval* seconds[3] = {&second.a, &second.c[0], &second.c[1]};
      for (int q = 0; q < 3; ++q) {
        excess_mean_value += firsts[q]->width() - (hi[q] - lo[q]);
        excess_second_order += seconds[q]->width() - (hi[q] - lo[q]);
      }
    }
    EXPECT_LT(excess_second_order, 0.7 * excess_mean_value) << half;
    excess_mean_value = excess_second_order = 0.0;
  }
}

}  // namespace
}  // namespace lyap
