// Interval arithmetic and the box enclosures of the sound verifier:
// every enclosure must hold the exact value at every point of its box.
#include "core/math/interval.h"

#include <gtest/gtest.h>

#include <random>

#include "core/clf/network_clf.h"
#include "core/clf/sos_clf.h"
#include "core/control/closed_loop.h"
#include "core/math/interval_product.h"
#include "core/nn/mlp.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "verify/sound/structured_sup.h"

namespace lyap {
namespace {

// Random points of [x]: its ends, its midpoint, uniform ones.
std::vector<double> PointsOf(const Interval& x, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(x.lo, x.hi);
  std::vector<double> p = {x.lo, x.hi, x.mid()};
  for (int i = 0; i < 20; ++i) p.push_back(u(rng));
  return p;
}

TEST(IntervalTest, ElementaryFunctionsEncloseTheirValues) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> centre(-7.0, 7.0), width(0.0, 3.0);
  int checked = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const double c = centre(rng), w = std::pow(10.0, -6.0 * width(rng) / 3.0) * width(rng);
    const Interval x(c - w, c + w), y(-c * 0.3 - w, -c * 0.3 + 2 * w);
    for (double p : PointsOf(x, rng)) {
      const double q = y.mid();
      EXPECT_TRUE(sin(x).contains(std::sin(p))) << p;
      EXPECT_TRUE(cos(x).contains(std::cos(p))) << p;
      EXPECT_TRUE(tanh(x).contains(std::tanh(p)));
      EXPECT_TRUE(exp(x).contains(std::exp(p)));
      EXPECT_TRUE(Square(x).contains(p * p));
      EXPECT_TRUE((x * y).contains(p * q));
      EXPECT_TRUE((x - y).contains(p - q));
      EXPECT_TRUE((x / Interval(2.0, 3.0)).contains(p / 2.5));
      if (x.lo > -1.0) {
        EXPECT_TRUE(log1p(x).contains(std::log1p(p)));
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 40000);
  // Critical points inside: sin reaches +-1, a product's sign flips are covered.
  EXPECT_EQ(sin(Interval(1.0, 2.0)).hi, 1.0);
  EXPECT_EQ(sin(Interval(4.0, 5.0)).lo, -1.0);
  EXPECT_EQ(cos(Interval(-0.1, 0.1)).hi, 1.0);
  EXPECT_LE((Interval(-1.0, 2.0) * Interval(-3.0, 1.0)).lo, -6.0);
  // Outward rounding: 0.1 + 0.2 is not a double; the sum's interval holds it strictly.
  const Interval s = Interval(0.1) + Interval(0.2);
  EXPECT_LT(s.lo, 0.1 + 0.2);
  EXPECT_GT(s.hi, 0.1 + 0.2);
  EXPECT_TRUE(std::isinf((Interval(1.0) / Interval(-1.0, 1.0)).hi));
}

// Point operands: exact results stay points (so f(s*) = 0 can be shown), inexact ones are
// enclosed; the exact value is p + e with e the fma / TwoSum error term.
TEST(IntervalTest, PointArithmeticKeepsExactResultsExact) {
  EXPECT_EQ((Interval(3.0) * Interval(0.5)).width(), 0.0);
  EXPECT_EQ((Interval(1.0) + Interval(2.0)).width(), 0.0);
  EXPECT_EQ((Interval(6.0) / Interval(3.0)).width(), 0.0);
  // 0 over a wide interval that excludes 0 is exactly 0 (a cart-pole f(s*) has this form).
  EXPECT_EQ((Interval(0.0) / Interval(1.5, 2.5)).lo, 0.0);
  EXPECT_EQ((Interval(0.0) / Interval(-2.5, -1.5)).hi, 0.0);
  EXPECT_EQ((Interval(-1.0) * 1.0 + Interval(1.0)).hi, 0.0);
  EXPECT_EQ(sin(Interval(0.0)).width(), 0.0);
  EXPECT_EQ(cos(Interval(0.0)).lo, 1.0);
  EXPECT_GT((Interval(0.1) + Interval(0.2)).width(), 0.0);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (int trial = 0; trial < 20000; ++trial) {
    const double x = trial % 3 == 0 ? std::round(u(rng)) : u(rng),
                 y = trial % 5 == 0 ? std::round(u(rng)) : u(rng);
    const Interval p = Interval(x) * Interval(y);
    const double prod = x * y, e = std::fma(x, y, -prod);
    EXPECT_TRUE(p.lo <= prod && prod <= p.hi && (e <= 0.0 || p.hi > prod) &&
                (e >= 0.0 || p.lo < prod))
        << x << " " << y;
    const Interval s = Interval(x) + Interval(y);
    const double sum = x + y, yy = sum - x, es = (x - (sum - yy)) + (y - yy);
    EXPECT_TRUE(s.lo <= sum && sum <= s.hi && (es <= 0.0 || s.hi > sum) &&
                (es >= 0.0 || s.lo < sum))
        << x << " " << y;
    if (y != 0.0) {
      const Interval q = Interval(x) / Interval(y);
      const double quo = x / y,
                   r = std::fma(quo, y, -x);  // quo y - x: the sign of quo - x/y times sign(y)
      const double sign = r * (y > 0 ? 1.0 : -1.0);
      EXPECT_TRUE(q.lo <= quo && quo <= q.hi && (sign >= 0.0 || q.hi > quo) &&
                  (sign <= 0.0 || q.lo < quo))
          << x << " " << y;
    }
  }
}

// V, grad V, a = grad V . f_tilde and c = g^T grad V over random boxes of several sizes hold
// the point values at points of the box, for the SOS CLF on both built-in systems, the
// quadratic CLF and the network CLFs (tanh, and ReLU and leaky ReLU with the l1 term, with
// R = I and a learned 4 x 2 R).
TEST(IntervalTest, BoxEnclosuresHoldThePointValues) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  std::mt19937_64 rng(2);
  int boxes = 0;
  double width_natural = 0.0, width_mean_value = 0.0;
  for (const std::string name : {"pendulum", "path_following"}) {
    const Problem p = Problem::Default(registry.Create(name, {}));
    SosClfOptions o;
    o.hidden = {16, 16};
    o.output_dim = 8;
    std::vector<std::unique_ptr<Clf>> clfs;
    clfs.push_back(std::make_unique<SosClf>(SosClf::Random(o, p.s_star, 3)));
    clfs.push_back(
        std::make_unique<QuadraticClf>((Mat(2, 2) << 3.0, 1.0, 1.0, 2.0).finished(), p.s_star));
    clfs.push_back(std::make_unique<NetworkClf>(
        Mlp::Random(2, {6}, 1, Activation::kTanh, Activation::kTanh, 4)));
    clfs.push_back(std::make_unique<NetworkClf>(
        Mlp::Random(2, {8, 8}, 1, Activation::kRelu, Activation::kIdentity, 5), true, 0.1,
        p.s_star));
    clfs.push_back(std::make_unique<NetworkClf>(
        Mlp::Random(2, {8, 8, 6}, 1, Activation::kLeakyRelu, Activation::kIdentity, 6), true, 0.8,
        p.s_star));
    // LSNNC as published: |R ds|_1 with a 4 x 2 R.
    clfs.push_back(std::make_unique<NetworkClf>(
        Mlp::Random(2, {8, 8, 6}, 1, Activation::kLeakyRelu, Activation::kIdentity, 7), true, 0.8,
        p.s_star, (Mat(4, 2) << 1.0, 0.2, -0.1, 1.0, 0.9, 1.1, 1.0, -0.8).finished()));
    // The SOS CLF with a quadratic prior.
    clfs.push_back(std::make_unique<SosClf>(SosClf::Random(o, p.s_star, 8).phi(), 0.5, p.s_star,
                                            (Mat(2, 2) << 2.0, -0.7, -0.7, 1.5).finished()));
    const LqrController zero(Mat::Zero(1, 2), p.input_bounds, p.u_star);
    for (const auto& clf : clfs) {
      const ClosedLoop loop(p, *clf, zero);
      auto ws = loop.CreateWorkspace(1);
      for (double half : {0.3, 1e-2, 1e-4, 1e-7}) {
        for (int trial = 0; trial < 30; ++trial) {
          const Vec c = testing::RandomPoint(p.domain, rng);
          Interval box[2];
          for (int j = 0; j < 2; ++j)
            box[j] = Interval(std::max(c[j] - half, p.domain.lo[j]),
                              std::min(c[j] + half, p.domain.hi[j]));
          ClosedLoop::BoxTerms natural, t;
          loop.EncloseBox(box, natural, ClosedLoop::BoxForm::kNatural);
          loop.EncloseBox(box, t);  // with the mean-value form where V is twice differentiable
          ++boxes;
          for (int k = 0; k < 12; ++k) {
            std::uniform_real_distribution<double> u0(box[0].lo, box[0].hi),
                u1(box[1].lo, box[1].hi);
            const double s[2] = {k == 0 ? box[0].lo : u0(rng), k == 0 ? box[1].hi : u1(rng)};
            StateBuffer s_dot(2);
            double u;
            loop.VectorField(s, s_dot.data(), &u, ws);
            // The point values carry their own rounding: allow it, relative 1e-12.
            auto holds = [](const Interval& x, double v) {
              const double slack = 1e-12 * (1.0 + std::abs(v));
              return x.lo - slack <= v && v <= x.hi + slack;
            };
            for (const ClosedLoop::BoxTerms* e : {&natural, &t}) {
              const char* form = e == &t ? "mean-value" : "natural";
              EXPECT_TRUE(holds(e->V, ws.V[0]))
                  << name << " " << clf->kind() << " half " << half << " " << form;
              EXPECT_TRUE(holds(e->grad_V[0], ws.grad_V(0, 0)) &&
                          holds(e->grad_V[1], ws.grad_V(1, 0)))
                  << name << " " << clf->kind() << " " << form;
              EXPECT_TRUE(holds(e->a, ws.point.a))
                  << name << " " << clf->kind() << " half " << half << " " << form;
              EXPECT_TRUE(holds(e->c[0], ws.point.c[0]))
                  << name << " " << clf->kind() << " " << form;
              EXPECT_TRUE(holds(e->f_tilde[1], s_dot[1] - ws.point.g(1, 0) * ws.point.u_tilde[0]))
                  << form;
            }
          }
          // Small boxes give tight enclosures (the natural extension converges), and the
          // mean-value form is much tighter than the natural one (its excess width is O(r^2)).
          if (half == 1e-7 && clf->kind() == "sos") {
            EXPECT_LT(t.V.width(), 1e-4 * (1.0 + std::abs(t.V.mid())));
          }
          if (half <= 1e-4 && clf->kind() == "sos") {
            width_natural += natural.a.width() + natural.c[0].width();
            width_mean_value += t.a.width() + t.c[0].width();
          }
          if (clf->kind() == "mlp") {
            EXPECT_EQ(t.a.lo, natural.a.lo);  // not twice differentiable: natural only
          }
        }
      }
    }
  }
  EXPECT_EQ(boxes, 2 * 7 * 4 * 30);  // systems x CLFs x box sizes x trials
  EXPECT_LT(width_mean_value, 0.5 * width_natural);
}

// The enclosed product W X (midpoint-radius, two GEMMs) holds W x for points x of X, computed
// in long double, including a cancellation whose double result is wrong; it is about as
// tight as one outward-rounded scalar operation after another (the template AffineLayer), and
// a non-finite entry gives the whole line.
TEST(IntervalTest, EnclosedMatrixProductHoldsThePointProducts) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int checked = 0;
  double width_product = 0.0, width_scalar = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 20), K = 1 + static_cast<int>(rng() % 40),
              columns = 1 + static_cast<int>(rng() % 5);
    const double scale = std::pow(10.0, static_cast<int>(rng() % 13) - 6);
    Mat W(rows, K);
    for (long i = 0; i < W.size(); ++i) W.data()[i] = unit(rng) * scale;
    std::vector<Interval> x(K * columns), z(rows * columns);
    for (Interval& v : x) {
      const double c = unit(rng) * std::pow(10.0, static_cast<int>(rng() % 9) - 4),
                   r = rng() % 4 == 0 ? 0.0 : std::abs(unit(rng)) * std::abs(c);
      v = Interval(c - r, c + r);
    }
    EnclosePointTimesInterval(W, x.data(), columns, z.data());
    for (int sample = 0; sample < 10; ++sample)
      for (int j = 0; j < columns; ++j) {
        std::vector<double> point(K);
        for (int k = 0; k < K; ++k) {
          const Interval& v = x[k + j * K];
          point[k] = sample == 0   ? v.lo
                     : sample == 1 ? v.hi
                                   : v.lo + (v.hi - v.lo) * 0.5 * (1 + unit(rng));
          point[k] = std::clamp(point[k], v.lo, v.hi);
        }
        for (int i = 0; i < rows; ++i) {
          long double exact = 0.0L, magnitude = 0.0L;
          for (int k = 0; k < K; ++k) {
            exact += static_cast<long double>(W(i, k)) * point[k];
            magnitude += std::abs(static_cast<long double>(W(i, k)) * point[k]);
          }
          const long double slack = 4.0L * K * 0x1p-64L * magnitude;  // the long double's own
          const Interval& e = z[i + j * rows];
          EXPECT_TRUE(e.lo - slack <= exact && exact <= e.hi + slack)
              << "trial " << trial << " row " << i << ": [" << e.lo << ", " << e.hi << "] vs "
              << static_cast<double>(exact);
          ++checked;
        }
      }
    // Against the scalar interval arithmetic of the same layer (one column: h, no tangents).
    DenseLayer layer{W, Vec::Zero(rows), Activation::kIdentity};
    std::vector<Interval> z_scalar(rows), unused;
    AffineLayer<Interval>(layer, 0, x.data(), nullptr, z_scalar.data(), unused.data());
    for (int i = 0; i < rows; ++i) {
      width_product += z[i].width();
      width_scalar += z_scalar[i].width();
    }
  }
  EXPECT_GT(checked, 10000);
  EXPECT_LT(width_product, 1.01 * width_scalar);
  // 1e16 - 1e16 + 1 = 1 exactly; in double, left to right, the 1 survives by luck only when
  // the order is right: the enclosure must hold 1 whatever the GEMM's order.
  const Mat W = (Mat(1, 3) << 1.0, -1.0, 1.0).finished();
  Interval x[3] = {Interval(1e16), Interval(1e16), Interval(1.0)}, z;
  EnclosePointTimesInterval(W, x, 1, &z);
  EXPECT_TRUE(z.lo <= 1.0 && 1.0 <= z.hi) << z.lo << " " << z.hi;
  Interval y[3] = {Interval(1e16 + 2.0), Interval(1e16), Interval(-1.0)};
  EnclosePointTimesInterval(W, y, 1, &z);
  EXPECT_TRUE(z.lo <= 1.0 && 1.0 <= z.hi) << z.lo << " " << z.hi;
  // A non-finite entry: the whole line.
  const double inf = std::numeric_limits<double>::infinity();
  Interval bad[3] = {Interval(0.0, inf), Interval(1.0), Interval(1.0)};
  EnclosePointTimesInterval(W, bad, 1, &z);
  EXPECT_TRUE(z.lo == -inf && z.hi == inf);
}

// Jets over a box enclose the derivatives at its points: the SOS CLF's Hessian (the
// derivatives of grad V) against forward-mode AD of its exact gradient, and Df of both
// systems against their AD Jacobians.
TEST(IntervalTest, JetsEncloseTheHessianOfVAndTheJacobianOfF) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  std::mt19937_64 rng(3);
  int checked = 0;
  for (const std::string name : {"pendulum", "path_following"}) {
    const Problem p = Problem::Default(registry.Create(name, {}));
    const SosClf clf = SosClf::Random(SosClfOptions{}, p.s_star, 11);
    for (double half : {0.2, 1e-3, 1e-6}) {
      for (int trial = 0; trial < 20; ++trial) {
        const Vec c = testing::RandomPoint(p.domain, rng);
        IntervalJet x[2], V, grad_V[2], f[2], g[2];
        for (int j = 0; j < 2; ++j)
          x[j] = IntervalJet::Variable(Interval(std::max(c[j] - half, p.domain.lo[j]),
                                                std::min(c[j] + half, p.domain.hi[j])),
                                       2, j);
        ASSERT_TRUE(clf.EvaluateBoxJet(x, V, grad_V));
        p.system->EvaluateIntervalJet(x, f, g);
        for (int k = 0; k < 5; ++k) {
          std::uniform_real_distribution<double> u0(x[0].v.lo, x[0].v.hi), u1(x[1].v.lo, x[1].v.hi);
          const double s[2] = {u0(rng), u1(rng)};
          ADScalar sa[2] = {Independent(s[0], 2, 0), Independent(s[1], 2, 1)}, Va, ga[2], fa[2],
                   gga[2];
          clf.EvaluatePointAD(sa, Va, ga);
          p.system->EvaluateAD(sa, fa, gga);
          for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j) {
              const double h = Derivative(ga[i], j), df = Derivative(fa[i], j),
                           slack = 1e-10 * (1.0 + std::abs(h));
              EXPECT_TRUE(grad_V[i].d[j].lo - slack <= h && h <= grad_V[i].d[j].hi + slack)
                  << name << " H" << i << j;
              EXPECT_TRUE(f[i].Derivative(j).lo - 1e-12 <= df &&
                          df <= f[i].Derivative(j).hi + 1e-12)
                  << name;
              ++checked;
            }
        }
      }
    }
  }
  EXPECT_EQ(checked, 2 * 3 * 20 * 5 * 4);
}

// The structured bound against V' of the implemented controller (its own Compute) sampled
// densely over random rectangles: never below a sample, and attained (a_hi, nearest b) when
// a_hi >= 0.
TEST(IntervalTest, StructuredSupBoundsTheControllersVdot) {
  const Box bounds{Vec::Constant(1, -20.0), Vec::Constant(1, 20.0)};
  ClfControllerOptions o;
  o.q1 = Vec::Constant(1, 2.0);
  o.q2 = Vec::Constant(1, 1000.0);
  const ClfBoundedController u(o, bounds, Vec::Constant(1, 3.0));  // u* = 3: L = -21, H = 15
  auto vdot = [&](double a, double b) {
    double ut;
    u.Compute(nullptr, a, &b, &ut, nullptr);
    return a + b * ut;
  };
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> centre(-1.0, 1.0), unit(0.0, 1.0);
  int attained = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const double scale = std::pow(10.0, -8.0 * unit(rng));  // rectangles from 1 down to 1e-8 wide
    const Interval a(centre(rng), 0.0), b(centre(rng) * scale, 0.0);
    const Interval A(a.lo, a.lo + scale * unit(rng)), Bi(b.lo, b.lo + scale * unit(rng));
    const double bound = ClfVdotUpperBound(A, Bi, u);
    for (int i = 0; i <= 8; ++i)
      for (int j = 0; j <= 8; ++j) {
        const double x = A.lo + A.width() * i / 8.0, y = Bi.lo + Bi.width() * j / 8.0;
        EXPECT_LE(vdot(x, y), bound + 1e-15 * (1.0 + std::abs(bound))) << x << " " << y;
      }
    if (A.hi >= 0.0) {
      const double nearest = Bi.contains(0.0) ? 0.0 : (Bi.lo > 0.0 ? Bi.lo : Bi.hi);
      EXPECT_NEAR(vdot(A.hi, nearest), bound, 1e-12 * (1.0 + std::abs(bound)));
      ++attained;
    }
    if (A.hi < 0.0) {
      EXPECT_LT(bound, 0.0);
    }
  }
  EXPECT_GT(attained, 500);
}

}  // namespace
}  // namespace lyap
