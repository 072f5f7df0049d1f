#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "core/base/error.h"
#include "core/clf/network_clf.h"
#include "core/clf/quadratic_clf.h"
#include "core/clf/sos_clf.h"
#include "core/math/interval.h"
#include "core/math/interval_jet.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

using testing::CentralDifference;
using testing::EvaluateV;

SosClf MakeClf(uint64_t seed, double weight_scale = 1.0, int n = 2) {
  SosClfOptions o;
  o.hidden = {16, 12};
  o.output_dim = 8;
  SosClf clf = SosClf::Random(o, Vec::LinSpaced(n, 0.1, 0.3), seed);
  clf.set_parameters(weight_scale * clf.parameters());
  return clf;
}

void ExpectGradientMatches(const Clf& clf, const Vec& s) {
  Vec grad;
  EvaluateV(clf, s, &grad);
  auto V = [&](const Vec& x) { return EvaluateV(clf, x); };
  for (int j = 0; j < s.size(); ++j) {
    const double h = 1e-6 * (1.0 + std::abs(s[j]));
    EXPECT_NEAR(grad[j], CentralDifference(V, s, j, h), 1e-6 * (1.0 + std::abs(grad[j])))
        << "at s = " << s.transpose() << ", component " << j;
  }
}

TEST(SosClfTest, VanishesAtEquilibriumWithZeroGradient) {
  const SosClf clf = MakeClf(3);
  Vec grad;
  EXPECT_EQ(EvaluateV(clf, clf.s_star(), &grad), 0.0);
  EXPECT_LT(grad.norm(), 1e-15);
}

TEST(SosClfTest, GradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(7);
  const Box box{Vec::Constant(3, -4.0), Vec::Constant(3, 4.0)};
  for (int n : {2, 3}) {
    const SosClf clf = MakeClf(11, 1.0, n);
    const Box b{box.lo.head(n), box.hi.head(n)};
    for (int trial = 0; trial < 30; ++trial)
      ExpectGradientMatches(clf, testing::RandomPoint(b, rng));
    ExpectGradientMatches(clf, clf.s_star() + Vec::Constant(n, 1e-3));  // near s*
    ExpectGradientMatches(clf, Vec::Constant(n, 50.0));                 // large |s|
  }
  // Saturated tanh units: large weights push |z| >> 1 almost everywhere.
  const SosClf saturated = MakeClf(5, 20.0);
  for (int trial = 0; trial < 20; ++trial)
    ExpectGradientMatches(saturated, testing::RandomPoint({box.lo.head(2), box.hi.head(2)}, rng));
}

TEST(SosClfTest, BlockEvaluationEqualsPointwise) {
  const SosClf clf = MakeClf(2);
  std::mt19937_64 rng(3);
  Mat S(2, 37);
  for (int c = 0; c < S.cols(); ++c)
    S.col(c) = testing::RandomPoint({Vec::Constant(2, -4), Vec::Constant(2, 4)}, rng);
  auto ws = clf.CreateWorkspace(64);
  Vec V(37);
  Mat G(2, 37);
  clf.Evaluate(S, V, G, *ws);
  for (int c = 0; c < S.cols(); ++c) {
    Vec g;
    EXPECT_DOUBLE_EQ(V[c], EvaluateV(clf, S.col(c), &g));
    EXPECT_NEAR((G.col(c) - g).norm(), 0.0, 1e-12);
  }
}

// The float passes (training only) agree with double to float rounding, in V, grad V and the
// parameter gradient of a loss through both, for 2 and 4 states.
TEST(SosClfTest, FloatPassesAgreeWithDoubleToFloatRounding) {
  for (int n : {2, 4}) {
    const SosClf clf = MakeClf(6, 1.0, n);
    std::mt19937_64 rng(4);
    const int B = 45;
    Mat S(n, B);
    for (int c = 0; c < B; ++c)
      S.col(c) = testing::RandomPoint({Vec::Constant(n, -3), Vec::Constant(n, 3)}, rng);
    Vec V_bar = Vec::LinSpaced(B, -1.0, 2.0);
    const Mat grad_V_bar = Mat::Random(n, B);
    struct Pass {
      Vec V, gradient, phi_star_bar;
      Mat G;
    };
    auto run = [&](BlockPrecision precision) {
      auto ws = clf.CreateWorkspace(64, precision);
      Pass p{Vec(B), Vec::Zero(clf.num_parameters()), Vec::Zero(clf.phi().output_dim()), Mat(n, B)};
      clf.Evaluate(S, p.V, p.G, *ws);
      clf.Backward(V_bar, grad_V_bar, *ws, p.gradient, p.phi_star_bar);
      return p;
    };
    const Pass d = run(BlockPrecision::kDouble), f = run(BlockPrecision::kFloat);
    // The float pass really is float: it differs, but only by rounding.
    EXPECT_GT((f.V - d.V).cwiseAbs().maxCoeff(), 0.0);
    for (int c = 0; c < B; ++c) {
      EXPECT_NEAR(f.V[c], d.V[c], 1e-5 * (1.0 + d.V[c])) << "n " << n << " point " << c;
      EXPECT_NEAR((f.G.col(c) - d.G.col(c)).norm(), 0.0, 1e-5 * (1.0 + d.G.col(c).norm()));
    }
    EXPECT_LT((f.gradient - d.gradient).norm(), 1e-5 * d.gradient.norm()) << "n " << n;
    EXPECT_LT((f.phi_star_bar - d.phi_star_bar).norm(), 1e-5 * d.phi_star_bar.norm());
  }
}

TEST(SosClfTest, RejectsBadParameters) {
  SosClf clf = MakeClf(1);
  Vec theta = clf.parameters();
  theta[3] = std::nan("");
  EXPECT_THROW(clf.set_parameters(theta), InputError);
  EXPECT_THROW(SosClf(clf.phi(), -1.0, clf.s_star()), InputError);
  EXPECT_THROW(SosClf(clf.phi(), 6.0, Vec::Zero(3)), InputError);
}

// An SOS CLF with a quadratic prior P: V = ||phi - phi*||^2 + k log(1 + sigma^2) + ds^T P ds.
SosClf MakeClfWithPrior(uint64_t seed, int n, double network_scale = 1.0) {
  SosClf base = MakeClf(seed, 1.0, n);
  Mat L = Mat::Random(n, n);
  const Mat P = L * L.transpose() + 0.5 * Mat::Identity(n, n);
  SosClf clf(base.phi(), 0.7, base.s_star(), P);
  clf.ScaleOutputLayer(network_scale);
  return clf;
}

TEST(SosClfTest, QuadraticPriorAddsItsFormAndGradient) {
  std::mt19937_64 rng(12);
  for (int n : {2, 4}) {
    const Box box{Vec::Constant(n, -3.0), Vec::Constant(n, 3.0)};
    const SosClf clf = MakeClfWithPrior(21, n);
    const SosClf without(clf.phi(), clf.k(), clf.s_star());
    // The prior is added exactly, in the block evaluation and the per-point (AD) path.
    const int B = 23;
    Mat S(n, B);
    for (int c = 0; c < B; ++c) S.col(c) = testing::RandomPoint(box, rng);
    auto ws = clf.CreateWorkspace(32);
    Vec V(B);
    Mat G(n, B);
    clf.Evaluate(S, V, G, *ws);
    for (int c = 0; c < B; ++c) {
      const Vec ds = S.col(c) - clf.s_star();
      Vec g0;
      const double V0 = EvaluateV(without, S.col(c), &g0);
      EXPECT_NEAR(V[c], V0 + ds.dot(clf.prior() * ds), 1e-12 * (1.0 + V[c]));
      EXPECT_NEAR((G.col(c) - g0 - 2.0 * clf.prior() * ds).norm(), 0.0, 1e-12 * (1.0 + G.norm()));
      Vec g;
      EXPECT_NEAR(EvaluateV(clf, S.col(c), &g), V[c], 1e-12 * (1.0 + V[c]));
      EXPECT_NEAR((g - G.col(c)).norm(), 0.0, 1e-12 * (1.0 + g.norm()));
      ExpectGradientMatches(clf, S.col(c));
    }
    Vec grad;
    EXPECT_EQ(EvaluateV(clf, clf.s_star(), &grad), 0.0);
    EXPECT_LT(grad.norm(), 1e-15);
    // A zero output layer leaves the prior alone (k = 0): V is the quadratic form itself.
    const SosClf quadratic_only(MakeClfWithPrior(21, n, 0.0).phi(), 0.0, clf.s_star(), clf.prior());
    const Vec s = testing::RandomPoint(box, rng), ds = s - clf.s_star();
    EXPECT_NEAR(EvaluateV(quadratic_only, s), ds.dot(clf.prior() * ds), 1e-12);
  }
}

// A zero output layer makes phi constant: network_constant() says so, and the point, box and
// jet evaluations are the prior's (a QuadraticClf's) up to rounding, since the network is
// skipped, not evaluated to an interval around 0. One nonzero output weight turns it off.
TEST(SosClfTest, ConstantNetworkLeavesThePrior) {
  const int n = 4;
  const SosClf with_network = MakeClfWithPrior(5, n);
  EXPECT_FALSE(with_network.network_constant());
  SosClf alone(with_network.phi(), 0.0, with_network.s_star(), with_network.prior());
  alone.ScaleOutputLayer(0.0);
  EXPECT_TRUE(alone.network_constant());
  const QuadraticClf quadratic(with_network.prior(), with_network.s_star());
  Interval box[kMaxStateDim], V, grad[kMaxStateDim], qV, qgrad[kMaxStateDim];
  for (int i = 0; i < n; ++i) box[i] = Interval(-0.3 + 0.1 * i, 0.2 + 0.15 * i);
  alone.EvaluateBox(box, V, grad);
  quadratic.EvaluateBox(box, qV, qgrad);
  // Equal up to the outward rounding of adding the network's exact 0 (a few ulps).
  auto expect_same = [](const Interval& a, const Interval& b) {
    EXPECT_NEAR(a.lo, b.lo, 1e-13 * (1.0 + std::abs(b.lo)));
    EXPECT_NEAR(a.hi, b.hi, 1e-13 * (1.0 + std::abs(b.hi)));
  };
  expect_same(V, qV);
  for (int i = 0; i < n; ++i) expect_same(grad[i], qgrad[i]);
  IntervalJet jets[kMaxStateDim], jV, jgrad[kMaxStateDim], qjV, qjgrad[kMaxStateDim];
  for (int i = 0; i < n; ++i) jets[i] = IntervalJet::Variable(box[i], n, i);
  ASSERT_TRUE(alone.EvaluateBoxJet(jets, jV, jgrad));
  ASSERT_TRUE(quadratic.EvaluateBoxJet(jets, qjV, qjgrad));
  expect_same(jV.v, qjV.v);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) expect_same(jgrad[i].Derivative(j), qjgrad[i].Derivative(j));
  const Vec s = Vec::Constant(n, 0.4);
  EXPECT_NEAR(EvaluateV(alone, s), EvaluateV(quadratic, s), 1e-15);
  Vec theta = alone.parameters();
  const DenseLayer& last = alone.phi().layers().back();
  theta[alone.phi().num_parameters() - last.W.size() - last.b.size()] = 1e-3;
  alone.set_parameters(theta);
  EXPECT_FALSE(alone.network_constant());
  EXPECT_GT(EvaluateV(alone, s), EvaluateV(quadratic, s));
}

// sum V_bar V + sum grad_V_bar . grad V over the columns of S, and with `gradient` its
// gradient in c's parameters by the reverse pass (Backward, then BackwardThroughPhiStar).
double BlockObjective(const SosClf& c, const Mat& S, const Vec& V_bar, const Mat& grad_V_bar,
                      BlockPrecision precision, Vec* gradient) {
  const int n = static_cast<int>(S.rows()), B = static_cast<int>(S.cols());
  auto ws = c.CreateWorkspace(B, precision);
  Vec V(B);
  Mat G(n, B);
  c.Evaluate(S, V, G, *ws);
  if (gradient) {
    Vec star = Vec::Zero(c.phi().output_dim());
    gradient->setZero(c.num_parameters());
    c.Backward(V_bar, grad_V_bar, *ws, *gradient, star);
    c.BackwardThroughPhiStar(star, *gradient);
  }
  return V_bar.dot(V) + (grad_V_bar.array() * G.array()).sum();
}

// The training gradient is unchanged by the fixed prior (it has no parameters), and the float
// pass agrees with double with a prior too.
TEST(SosClfTest, QuadraticPriorKeepsTheParameterGradient) {
  const int n = 4, B = 31;
  const SosClf clf = MakeClfWithPrior(8, n);
  const SosClf without(clf.phi(), clf.k(), clf.s_star());
  std::mt19937_64 rng(2);
  Mat S(n, B);
  for (int c = 0; c < B; ++c)
    S.col(c) = testing::RandomPoint({Vec::Constant(n, -2), Vec::Constant(n, 2)}, rng);
  const Vec V_bar = Vec::LinSpaced(B, -1.0, 1.0);
  const Mat grad_V_bar = Mat::Random(n, B);
  auto gradient = [&](const SosClf& c, BlockPrecision precision) {
    Vec g;
    BlockObjective(c, S, V_bar, grad_V_bar, precision, &g);
    return g;
  };
  const Vec with = gradient(clf, BlockPrecision::kDouble);
  EXPECT_LT((with - gradient(without, BlockPrecision::kDouble)).norm(), 1e-12 * with.norm());
  EXPECT_LT((gradient(clf, BlockPrecision::kFloat) - with).norm(), 1e-5 * with.norm());
}

// With a trainable prior P = L L^T the parameters end with L's lower triangle: they start at
// P's Cholesky factor (same V), round-trip, and the reverse pass's gradient of
// sum V_bar V + sum grad_V_bar . grad V matches central differences in every parameter kind.
TEST(SosClfTest, TrainablePriorGradientMatchesFiniteDifferences) {
  const int n = 4, B = 19;
  SosClf clf = MakeClfWithPrior(8, n, 0.5);
  const Mat P0 = clf.prior();
  const int network = clf.num_parameters();
  clf.MakePriorTrainable();
  EXPECT_TRUE(clf.prior_trainable());
  EXPECT_EQ(clf.num_parameters(), network + n * (n + 1) / 2);
  EXPECT_LT((clf.prior() - P0).norm(), 1e-12 * P0.norm());
  // A different L: P follows it, exactly symmetric.
  Vec theta = clf.parameters();
  theta.tail(n * (n + 1) / 2) *= 1.3;
  clf.set_parameters(theta);
  EXPECT_LT((clf.prior() - 1.69 * P0).norm(), 1e-12 * P0.norm());
  EXPECT_EQ((clf.prior() - clf.prior().transpose()).norm(), 0.0);
  EXPECT_EQ((clf.parameters() - theta).norm(), 0.0);

  std::mt19937_64 rng(4);
  Mat S(n, B);
  for (int c = 0; c < B; ++c)
    S.col(c) = testing::RandomPoint({Vec::Constant(n, -2), Vec::Constant(n, 2)}, rng);
  const Vec V_bar = Vec::LinSpaced(B, -1.0, 1.0);
  const Mat grad_V_bar = Mat::Random(n, B);
  auto objective = [&](const SosClf& c, Vec* gradient) {
    return BlockObjective(c, S, V_bar, grad_V_bar, BlockPrecision::kDouble, gradient);
  };
  Vec gradient;
  objective(clf, &gradient);
  const int P = clf.num_parameters();
  for (int i : {0, network / 2, network - 1, network, network + 3, P - 1}) {
    const double h = 1e-6;
    SosClf plus = clf, minus = clf;
    Vec t = theta;
    t[i] += h;
    plus.set_parameters(t);
    t[i] -= 2 * h;
    minus.set_parameters(t);
    const double fd = (objective(plus, nullptr) - objective(minus, nullptr)) / (2 * h);
    EXPECT_NEAR(gradient[i], fd, 1e-6 * (1.0 + std::abs(fd))) << "parameter " << i;
  }
  // Only with a prior.
  SosClf bare = MakeClf(1);
  EXPECT_THROW(bare.MakePriorTrainable(), InputError);
}

TEST(SosClfTest, RejectsBadPriors) {
  const SosClf clf = MakeClf(1);
  const Vec& s = clf.s_star();
  EXPECT_THROW(SosClf(clf.phi(), 1.0, s, Mat::Identity(3, 3)), InputError);  // wrong size
  EXPECT_THROW(SosClf(clf.phi(), 1.0, s, (Mat(2, 2) << 1, 0.5, 0, 1).finished()), InputError);
  EXPECT_THROW(SosClf(clf.phi(), 1.0, s, (Mat(2, 2) << 1, 2, 2, 1).finished()), InputError);
  EXPECT_THROW(SosClf(clf.phi(), 1.0, s, (Mat(2, 2) << 1, 0, 0, std::nan("")).finished()),
               InputError);
  EXPECT_NO_THROW(SosClf(clf.phi(), 1.0, s, (Mat(2, 2) << 1, 1, 1, 1).finished()));  // PSD
}

TEST(QuadraticClfTest, GradientAndValue) {
  Mat P(2, 2);
  P << 2.0, 0.5, 0.5, 1.0;
  const QuadraticClf clf(P, Vec::Zero(2));
  Vec s(2);
  s << 0.3, -0.7;
  EXPECT_NEAR(EvaluateV(clf, s), s.dot(P * s), 1e-15);
  ExpectGradientMatches(clf, s);
  Mat asym = P;
  asym(0, 1) = 3.0;
  EXPECT_THROW(QuadraticClf(asym, Vec::Zero(2)), InputError);
}

// The Cauchy-Schwarz bound along a coordinate: below V at every sampled point of random boxes
// (6-D, a random positive definite P, s* off the origin), equal to the known face minimum
// h^2 / (P^-1)_ii on a whole face s_i = s*_i + h, and no bound (-inf) for an indefinite P.
TEST(QuadraticClfTest, LowerBoundAlongACoordinateIsBelowVAndTightOnAFace) {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int n = 6;
  Mat L(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) L(i, j) = normal(rng);
  const Mat P = L * L.transpose() + 0.1 * Mat::Identity(n, n);
  const Vec s_star = Vec::LinSpaced(n, -0.1, 0.2);
  const QuadraticClf clf(P, s_star);
  EXPECT_EQ(clf.QuadraticMinorant(), &clf);
  const Mat P_inverse = P.inverse();
  for (int trial = 0; trial < 200; ++trial) {
    const int direction = trial % n;
    Interval box[kMaxStateDim];
    Vec lo(n), hi(n);
    for (int i = 0; i < n; ++i) {
      lo[i] = -1.0 + 2.0 * unit(rng);
      hi[i] = lo[i] + 0.5 * unit(rng);
      box[i] = Interval(lo[i], hi[i]);
    }
    const double bound = clf.LowerBoundAlong(box, direction);
    for (int k = 0; k < 50; ++k) {
      const Vec s = testing::RandomPoint({lo, hi}, rng);
      EXPECT_LE(bound, (s - s_star).dot(P * (s - s_star))) << trial;
    }
  }
  for (int i = 0; i < n; ++i) {
    const double h = 0.7;
    Interval face[kMaxStateDim];
    for (int j = 0; j < n; ++j) face[j] = Interval(-10.0, 10.0);
    face[i] = Interval(s_star[i] + h);
    const double exact = h * h / P_inverse(i, i);
    // Off the face's own coordinate the box is wide, so the residual of z ~ P^-1 e_i counts.
    EXPECT_NEAR(clf.LowerBoundAlong(face, i), exact, 1e-9 * exact) << i;
    EXPECT_LE(clf.LowerBoundAlong(face, i), exact);
  }
  const QuadraticClf indefinite((Mat(2, 2) << 1.0, 2.0, 2.0, 1.0).finished(), Vec::Zero(2));
  const Interval b[2] = {Interval(1.0), Interval(-1.0, 1.0)};
  EXPECT_EQ(indefinite.LowerBoundAlong(b, 0), -std::numeric_limits<double>::infinity());
}

// The SOS CLF offers its prior as the quadratic below V, and nothing without one.
TEST(SosClfTest, PriorIsTheQuadraticMinorant) {
  SosClfOptions o;
  o.hidden = {4};
  o.output_dim = 2;
  const Vec s_star = Vec::Zero(2);
  const SosClf plain = SosClf::Random(o, s_star, 1);
  EXPECT_EQ(plain.QuadraticMinorant(), nullptr);
  const SosClf with_prior(plain.phi(), 0.1, s_star, (Mat(2, 2) << 2.0, 0.5, 0.5, 1.0).finished());
  ASSERT_NE(with_prior.QuadraticMinorant(), nullptr);
  EXPECT_EQ(with_prior.QuadraticMinorant()->P(), with_prior.prior());
  std::mt19937_64 rng(2);
  for (int k = 0; k < 100; ++k) {
    const Vec s = testing::RandomPoint({Vec::Constant(2, -3), Vec::Constant(2, 3)}, rng);
    EXPECT_GE(EvaluateV(with_prior, s), EvaluateV(*with_prior.QuadraticMinorant(), s));
  }
}

}  // namespace
}  // namespace lyap

namespace lyap {
namespace {

// A workspace is checked against the CLF that uses it: another CLF's is an internal error.
TEST(SosClfTest, ForeignWorkspaceIsRefused) {
  SosClfOptions o;
  o.hidden = {4};
  o.output_dim = 2;
  const SosClf sos = SosClf::Random(o, Vec::Zero(2), 1);
  const NetworkClf net(Mlp::Random(2, {4}, 1, Activation::kTanh, Activation::kTanh, 2));
  auto foreign = net.CreateWorkspace(4);
  const Mat S = Mat::Zero(2, 4);
  Vec V(4);
  Mat G(2, 4);
  EXPECT_THROW(sos.Evaluate(S, V, G, *foreign), std::logic_error);
  auto own = sos.CreateWorkspace(4);
  EXPECT_NO_THROW(sos.Evaluate(S, V, G, *own));
}

}  // namespace
}  // namespace lyap
