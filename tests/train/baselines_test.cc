// The baselines NLC, ULC and LSNNC: the network CLF's and controller's evaluation, the
// losses' exact gradients (against finite differences), model.json round trips, and short
// training runs.
#include <gtest/gtest.h>

#include <algorithm>

#include "core/base/error.h"
#include "core/clf/network_clf.h"
#include "core/clf/quadratic_clf.h"
#include "core/control/closed_loop.h"
#include "core/io/model_io.h"
#include "core/math/riccati.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/loop/baseline_loop.h"
#include "train/losses/lsnnc_loss.h"
#include "train/losses/lsnnc_pretraining.h"
#include "train/losses/nlc_loss.h"
#include "train/methods/lsnnc.h"
#include "train/methods/methods.h"
#include "train/methods/nlc_trainer.h"
#include "verify/grid/initial_states.h"

namespace lyap {
namespace {

Problem Pendulum() {
  return Problem::Default(SystemRegistry::WithBuiltins().Create("pendulum", {}));
}

NetworkClf RandomNetwork(uint64_t seed) {
  return NetworkClf(Mlp::Random(2, {6}, 1, Activation::kTanh, Activation::kTanh, seed));
}

TEST(BaselinesTest, NetworkClfGradientMatchesFiniteDifferences) {
  const NetworkClf clf = RandomNetwork(4);
  std::mt19937_64 rng(1);
  const Box box = Pendulum().domain;
  for (int trial = 0; trial < 20; ++trial) {
    const Vec s = testing::RandomPoint(box, rng);
    Vec grad;
    testing::EvaluateV(clf, s, &grad);
    for (int j = 0; j < 2; ++j) {
      const double fd = testing::CentralDifference(
          [&](const Vec& x) { return testing::EvaluateV(clf, x); }, s, j, 1e-6);
      EXPECT_NEAR(grad[j], fd, 1e-7 * (1 + std::abs(fd)));
    }
    // The AD path (solver verifier, simulator) agrees with the batched one.
    ADScalar x[2] = {Independent(s[0], 2, 0), Independent(s[1], 2, 1)}, V, g[2];
    clf.EvaluatePointAD(x, V, g);
    EXPECT_NEAR(V.value(), testing::EvaluateV(clf, s), 1e-14);
    EXPECT_NEAR(g[1].value(), grad[1], 1e-12);
  }
  EXPECT_THROW(NetworkClf(Mlp::Random(2, {6}, 2, Activation::kTanh, Activation::kTanh, 1)),
               InputError);
}

// d loss / d [theta; vec K] against central differences, for the clipped LQR (NLC) and the
// tanh-LQR (ULC) laws.
TEST(BaselinesTest, LossGradientMatchesFiniteDifferences) {
  const Problem p = Pendulum();
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  std::mt19937_64 rng(3);
  Mat points(2, 60);
  for (int c = 0; c < points.cols(); ++c) points.col(c) = testing::RandomPoint(p.domain, rng);
  for (int law = 0; law < 2; ++law) {
    NetworkClf clf = RandomNetwork(7 + law);
    std::unique_ptr<GainController> u;
    // Small gains keep the clip inactive at the sample points (its kink has no derivative).
    const Mat K = 0.05 * lqr.K;
    if (law == 0)
      u = std::make_unique<LqrController>(K, p.input_bounds, p.u_star);
    else
      u = std::make_unique<TanhLqrController>(K, Vec(), p.input_bounds, p.u_star);
    NlcLossOptions options;
    options.w_grad_samples = law == 1 ? 0.3 : 0.0;  // ULC's sample-gradient term, weighted up
    const NlcLoss loss(options, p);
    Vec gradient;
    const NlcLossTerms t = loss.Evaluate(clf, *u, points, &gradient);
    EXPECT_NEAR(t.total, t.risk + t.tune + t.origin + t.grad_samples, 1e-12);
    EXPECT_EQ(t.grad_samples > 0.0, law == 1);
    const int P = clf.num_parameters();
    ASSERT_EQ(gradient.size(), P + 2);
    Vec theta(P + 2);
    theta << clf.parameters(), Eigen::Map<const Vec>(u->K().data(), 2);
    auto value = [&](const Vec& th) {
      NetworkClf c = clf;
      c.set_parameters(th.head(P));
      std::unique_ptr<GainController> v(static_cast<GainController*>(u->Clone().release()));
      v->set_K(Eigen::Map<const Mat>(th.tail(2).data(), 1, 2));
      return loss.Evaluate(c, *v, points, nullptr).total;
    };
    int close = 0;
    for (int i = 0; i < theta.size(); ++i) {
      const double fd = testing::CentralDifference(value, theta, i, 1e-6);
      close += std::abs(gradient[i] - fd) < 1e-5 * (1 + std::abs(fd));
    }
    // relu's kinks can sit within a step of a sample; nearly every entry must agree.
    EXPECT_GE(close, theta.size() - 1) << "law " << law;
  }
}

// Which entries of the LSNNC loss's gradient, d loss / d [V's parameters; the controller's],
// agree with central differences (relative 1e-5).
std::vector<bool> LsnncGradientAgreement(const LsnncLoss& loss, const NetworkClf& clf,
                                         const NetworkController& u, const Mat& points,
                                         const Vec& gradient) {
  const int P = clf.num_parameters(), Q = u.num_parameters();
  Vec theta(P + Q);
  theta << clf.parameters(), u.parameters();
  auto value = [&](const Vec& th) {
    NetworkClf c = clf;
    NetworkController v = u;
    c.set_parameters(th.head(P));
    v.set_parameters(th.tail(Q));
    return loss.Evaluate(c, v, points, nullptr).total;
  };
  std::vector<bool> agree(theta.size());
  for (int i = 0; i < theta.size(); ++i) {
    const double fd = testing::CentralDifference(value, theta, i, 1e-6);
    agree[i] = std::abs(gradient[i] - fd) < 1e-5 * (1 + std::abs(fd));
  }
  return agree;
}

// LSNNC's V = phi(s) - phi(s*) + lambda |ds|_1 and u = clip(psi(s) - psi(s*) + u*): the loss
// gradient w.r.t. both networks, smooth activations (exact check) and ReLU (its kinks can
// sit within a step of a sample, so nearly every entry must agree).
TEST(BaselinesTest, LsnncLossGradientMatchesFiniteDifferences) {
  const Problem p = Pendulum();
  std::mt19937_64 rng(9);
  Mat points(2, 50);
  for (int c = 0; c < points.cols(); ++c) points.col(c) = testing::RandomPoint(p.domain, rng);
  for (const Activation act : {Activation::kSoftplus, Activation::kRelu, Activation::kLeakyRelu}) {
    NetworkClf clf(Mlp::Random(2, {8, 8}, 1, act, Activation::kIdentity, 3), true, 0.1, p.s_star);
    NetworkController u(Mlp::Random(2, {8}, 1, act, Activation::kIdentity, 4), p.input_bounds,
                        p.s_star, p.u_star);
    EXPECT_NEAR(testing::EvaluateV(clf, p.s_star), 0.0, 1e-14);  // V(s*) = 0 by construction
    double u_star_tilde;
    const double zero[2] = {0.0, 0.0};
    u.Compute(zero, 0.0, nullptr, &u_star_tilde, nullptr);
    EXPECT_NEAR(u_star_tilde, 0.0, 1e-14);  // u(s*) = u*
    LsnncOptions o;
    o.decay = 0.5;
    o.positivity = 0.5;  // both hinges active somewhere
    const LsnncLoss loss(o, p);
    Vec gradient;
    const LsnncLossTerms t = loss.Evaluate(clf, u, points, &gradient);
    EXPECT_GT(t.fraction_active, 0.0);
    const std::vector<bool> agree = LsnncGradientAgreement(loss, clf, u, points, gradient);
    const int close = static_cast<int>(std::count(agree.begin(), agree.end(), true));
    if (act == Activation::kSoftplus)
      EXPECT_EQ(close, agree.size());
    else
      EXPECT_GE(close, 0.9 * agree.size());
  }
}

// LSNNC's 4 x 2 R: the problem's two-state pendulum and a two-input linear system.
Mat PublishedR() { return (Mat(4, 2) << 1.0, 0.2, -0.1, 1.0, 0.9, 1.1, 1.0, -0.8).finished(); }

Problem TwoInputLinear() {
  Mat A(2, 2);
  A << 0.0, 1.0, 2.0, -1.0;
  return Problem::Default(
      std::make_shared<testing::LinearSystem>(A, Mat::Identity(2, 2), 1.0, 2.0));
}

// V = phi(s) - phi(s*) + lambda |R ds|_1 with a learned R: grad V against central differences,
// the AD path, and R among the parameters.
TEST(BaselinesTest, LearnedL1MatrixClfMatchesFiniteDifferencesAndItsAdPath) {
  const Problem p = Pendulum();
  NetworkClf clf(Mlp::Random(2, {8, 8, 6}, 1, Activation::kLeakyRelu, Activation::kIdentity, 3),
                 true, 0.8, p.s_star, PublishedR());
  EXPECT_EQ(clf.num_parameters(), clf.phi().num_parameters() + 8);
  Vec theta = clf.parameters();
  EXPECT_EQ(theta.tail(8), PublishedR().reshaped());
  theta.tail(8) *= 2.0;
  NetworkClf doubled = clf;
  doubled.set_parameters(theta);
  EXPECT_EQ(doubled.l1_matrix(), 2.0 * PublishedR());
  std::mt19937_64 rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec s = testing::RandomPoint(p.domain, rng);
    Vec grad;
    const double v = testing::EvaluateV(clf, s, &grad);
    // The l1 term by hand: V - (phi(s) - phi(s*)) = 0.8 |R ds|_1.
    const NetworkClf no_l1(clf.phi(), true, 0.0, p.s_star);
    EXPECT_NEAR(v - testing::EvaluateV(no_l1, s), 0.8 * (PublishedR() * s).lpNorm<1>(), 1e-12);
    for (int j = 0; j < 2; ++j) {
      const double fd = testing::CentralDifference(
          [&](const Vec& x) { return testing::EvaluateV(clf, x); }, s, j, 1e-7);
      EXPECT_NEAR(grad[j], fd, 1e-5 * (1 + std::abs(fd)));  // piecewise linear: exact off kinks
    }
    ADScalar x[2] = {Independent(s[0], 2, 0), Independent(s[1], 2, 1)}, V, g[2];
    clf.EvaluatePointAD(x, V, g);
    EXPECT_NEAR(V.value(), v, 1e-12);
    EXPECT_NEAR(g[0].value(), grad[0], 1e-12);
    EXPECT_NEAR(V.derivative(1), grad[1], 1e-12);
  }
  EXPECT_THROW(NetworkClf(clf.phi(), true, 0.8, p.s_star, Mat::Ones(4, 3)), InputError);
  Mat bad = PublishedR();
  bad(2, 1) = std::nan("");
  EXPECT_THROW(NetworkClf(clf.phi(), true, 0.8, p.s_star, bad), InputError);
}

// LSNNC's discrete-time loss, mean relu(V(s + dt s') - V(s) + decay V(s)) + mean relu(eps |R
// ds|_1 - V), against central differences in every parameter (phi, R, psi), with one input
// (the pendulum) and two (a linear system); smooth activations must agree exactly, leaky ReLU
// on nearly every entry (its kinks can sit within a step of a sample).
TEST(BaselinesTest, DiscreteTimeLsnncLossGradientMatchesFiniteDifferences) {
  for (const Problem& p : {Pendulum(), TwoInputLinear()}) {
    const int m = p.m();
    std::mt19937_64 rng(5);
    Mat points(2, 50);
    for (int c = 0; c < points.cols(); ++c) points.col(c) = testing::RandomPoint(p.domain, rng);
    for (const Activation act : {Activation::kSoftplus, Activation::kLeakyRelu}) {
      SCOPED_TRACE(StrCat(m, " inputs, ", ToString(act)));
      NetworkClf clf(Mlp::Random(2, {8, 6}, 1, act, Activation::kIdentity, 3), true, 0.8, p.s_star,
                     PublishedR());
      NetworkController u(Mlp::Random(2, {8}, m, act, Activation::kIdentity, 4), p.input_bounds,
                          p.s_star, p.u_star);
      LsnncOptions o;
      o.dt = 0.05;
      o.decay = 0.02;
      o.positivity = 0.9;  // both hinges active somewhere
      const LsnncLoss loss(o, p);
      Vec gradient;
      const LsnncLossTerms t = loss.Evaluate(clf, u, points, &gradient);
      EXPECT_GT(t.fraction_active, 0.0);
      EXPECT_LT(t.fraction_active, 1.0);
      EXPECT_GT(t.positive, 0.0);
      const int P = clf.num_parameters();
      const std::vector<bool> agree = LsnncGradientAgreement(loss, clf, u, points, gradient);
      const int close = static_cast<int>(std::count(agree.begin(), agree.end(), true));
      const int close_R =
          static_cast<int>(std::count(agree.begin() + P - 8, agree.begin() + P, true));
      EXPECT_GT(gradient.segment(P - 8, 8).norm(), 0.0);  // R is trained
      if (act == Activation::kSoftplus)
        EXPECT_EQ(close, agree.size());
      else
        EXPECT_GE(close, 0.9 * agree.size());
      EXPECT_GE(close_R, 7);
    }
  }
}

// The published settings, from the method table, and the loss they define on fixed points,
// the expected value written from the formula with V, s' and |R ds|_1 computed here.
TEST(BaselinesTest, PublishedLsnncLossIsItsFormulaOnFixedPoints) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const TrainerOptions o = MethodTrainerOptions(registry.Find("pendulum"), FindMethod("lsnnc"));
  EXPECT_EQ(o.lsnnc.hidden, (std::vector<int>{8, 8, 6}));
  EXPECT_EQ(o.lsnnc.activation, Activation::kLeakyRelu);
  EXPECT_EQ(o.lsnnc.lambda, 0.8);
  EXPECT_TRUE(o.lsnnc.learn_l1_matrix);
  EXPECT_EQ(o.lsnnc.l1_extra_rows, 2);  // R is 4 x 2
  EXPECT_EQ(o.lsnnc.dt, 0.01);
  EXPECT_EQ(o.lsnnc.decay, 0.001);
  EXPECT_EQ(o.lsnnc.positivity, 0.5);
  EXPECT_GT(o.lsnnc.pretrain_iterations, 0);
  EXPECT_EQ(o.baseline.criterion, "step");
  EXPECT_EQ(o.overlooked_radius, 0.0);
  // lyap's continuous-time variant keeps the old settings.
  const TrainerOptions ct = MethodTrainerOptions(registry.Find("pendulum"), FindMethod("lsnnc-ct"));
  EXPECT_EQ(ct.lsnnc.dt, 0.0);
  EXPECT_FALSE(ct.lsnnc.learn_l1_matrix);
  EXPECT_EQ(ct.baseline.criterion, "domain");

  const Problem p = Pendulum();
  const NetworkClf clf(
      Mlp::Random(2, o.lsnnc.hidden, 1, Activation::kLeakyRelu, Activation::kIdentity, 8), true,
      0.8, p.s_star, PublishedR());
  const NetworkController u(
      Mlp::Random(2, {8, 8}, 1, Activation::kLeakyRelu, Activation::kIdentity, 9), p.input_bounds,
      p.s_star, p.u_star);
  Mat points(2, 5);
  points << -1.0, 0.3, 0.05, 0.7, -0.2,  //
      0.5, -0.4, 0.1, 0.2, -0.6;
  points *= 3.0;
  const ClosedLoop loop(p, clf, u);
  auto ws = loop.CreateWorkspace(1);
  double expected = 0.0;
  for (int j = 0; j < 5; ++j) {
    const Vec s = points.col(j);
    StateBuffer s_dot(2);
    double input;
    loop.VectorField(s.data(), s_dot.data(), &input, ws);
    const double v = testing::EvaluateV(clf, s);
    const double v_next = testing::EvaluateV(clf, Vec(s + 0.01 * s_dot));
    expected += std::max(v_next - v + 0.001 * v, 0.0) / 5.0;
    expected += std::max(0.5 * (PublishedR() * (s - p.s_star)).lpNorm<1>() - v, 0.0) / 5.0;
  }
  const LsnncLossTerms t = LsnncLoss(o.lsnnc, p).Evaluate(clf, u, points, nullptr);
  EXPECT_NEAR(t.total, expected, 1e-12 * (1.0 + expected));
  EXPECT_GT(expected, 0.0);
}

// The two pre-training stages: exact gradients, and the cost-to-go as its sum along the
// Euler steps (a linear system under its clipped LQR law, two inputs), NaN where a
// trajectory leaves the domain.
TEST(BaselinesTest, PretrainingLossesHaveExactGradientsAndTheCostToGoItsSum) {
  const Problem p = TwoInputLinear();
  std::mt19937_64 rng(6);
  Mat points(2, 40);
  for (int c = 0; c < points.cols(); ++c) points.col(c) = testing::RandomPoint(p.domain, rng);
  NetworkController u(Mlp::Random(2, {8}, 2, Activation::kSoftplus, Activation::kIdentity, 4),
                      p.input_bounds, p.s_star, p.u_star);
  const Mat targets = Mat::Random(2, 40);
  NetworkClf clf(Mlp::Random(2, {8}, 1, Activation::kSoftplus, Activation::kIdentity, 3), true, 0.8,
                 p.s_star, PublishedR());
  Vec J = Vec::Random(40).array() + 2.0;
  J[3] = std::nan("");  // left out
  Vec g_u, g_v;
  ImitationLoss(u, p, points, targets, &g_u);
  CostToGoLoss(clf, points, J, &g_v);
  auto check = [](const auto& value, const Vec& theta, const Vec& gradient) {
    for (int i = 0; i < theta.size(); ++i) {
      const double fd = testing::CentralDifference(value, theta, i, 1e-6);
      EXPECT_NEAR(gradient[i], fd, 1e-6 * (1 + std::abs(fd))) << i;
    }
  };
  check(
      [&](const Vec& th) {
        NetworkController c = u;
        c.set_parameters(th);
        return ImitationLoss(c, p, points, targets, nullptr);
      },
      u.parameters(), g_u);
  check(
      [&](const Vec& th) {
        NetworkClf c = clf;
        c.set_parameters(th);
        return CostToGoLoss(c, points, J, nullptr);
      },
      clf.parameters(), g_v);

  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(2, 2));
  const LqrController law(lqr.K, p.input_bounds, p.u_star);
  Mat starts(2, 2);
  starts << 0.1, 0.99,  //
      -0.2, 0.99;
  const double dt = 0.05;
  const Vec cost = CostToGo(p, clf, law, starts, dt, 3);
  // By hand for the first start: s_{t+1} = s_t + dt (A s_t + clip(K s_t)), |u| <= 2.
  Mat A(2, 2);
  A << 0.0, 1.0, 2.0, -1.0;
  Vec s = starts.col(0);
  double expected = 0.0;
  for (int t = 0; t < 3; ++t) {
    const Vec input = (lqr.K * s).cwiseMax(-2.0).cwiseMin(2.0);
    expected += dt * (s.squaredNorm() + input.squaredNorm());
    s += dt * (A * s + input);
  }
  EXPECT_NEAR(cost[0], expected, 1e-12);
  // Without feedback the unstable corner leaves [-1, 1]^2 at the first step.
  const LqrController none(Mat::Zero(2, 2), p.input_bounds, p.u_star);
  const Vec open = CostToGo(p, clf, none, starts, dt, 3);
  EXPECT_TRUE(std::isfinite(open[0]));
  EXPECT_TRUE(std::isnan(open[1]));
}

// Pre-training's demonstrations: the clipped LQR law, or on the pendulum the LQR law inside
// the largest LQR ellipse in Omega and outside it the energy-shaping law, written here from
// its formula; energy shaping on another system is an error, not a silent LQR.
TEST(BaselinesTest, DemonstrationsAreTheirLawsAndEnergyShapingNeedsThePendulum) {
  const Problem p = Pendulum();  // m = l = 1, g = 9.81, D = 0.1, |u| <= 20
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  const double level = LargestLevelInside(lqr.P, p);
  Mat points(2, 4);
  points << 0.05, 3.0, -2.5, 1.0,  //
      -0.1, 0.5, 3.5, -3.9;
  LsnncOptions o;
  o.energy_gain = 0.7;
  const Mat by_lqr = Demonstration(p, o, points);
  o.demonstration = "energy_shaping";
  const Mat by_energy = Demonstration(p, o, points);
  int inside = 0;
  for (int j = 0; j < points.cols(); ++j) {
    const Vec s = points.col(j);
    const double u_lqr = std::clamp((lqr.K * s)(0), -20.0, 20.0);
    EXPECT_NEAR(by_lqr(0, j), u_lqr, 1e-12) << j;
    if (s.dot(lqr.P * s) <= level) {
      ++inside;
      EXPECT_NEAR(by_energy(0, j), u_lqr, 1e-12) << j;
      continue;
    }
    const double excess = 0.5 * s[1] * s[1] + 9.81 * (std::cos(s[0]) - 1.0);
    EXPECT_NEAR(by_energy(0, j), std::clamp(0.1 * s[1] - 0.7 * s[1] * excess, -20.0, 20.0), 1e-12)
        << j;
  }
  EXPECT_EQ(inside, 1);  // (0.05, -0.1) only: the others exercise the energy law
  // The LQR demonstration is the m-input law: with two inputs, clip(u* + K ds) per input.
  const Problem two = TwoInputLinear();
  const LqrDesign lqr2 = DesignLqr(two, Mat::Identity(2, 2), Mat::Identity(2, 2));
  Mat starts(2, 3);
  starts << 2.5, -0.5, 0.1,  // the first far enough out for the bounds to act
      2.5, 0.7, 0.05;
  const Mat u2 = Demonstration(two, LsnncOptions{}, starts);
  ASSERT_EQ(u2.rows(), 2);
  int clipped = 0;
  for (int j = 0; j < starts.cols(); ++j) {
    const Vec raw = two.u_star + lqr2.K * (starts.col(j) - two.s_star);
    const Vec expected = raw.cwiseMax(two.input_bounds.lo).cwiseMin(two.input_bounds.hi);
    clipped += (expected - raw).norm() > 0.0;
    EXPECT_LT((u2.col(j) - expected).norm(), 1e-12) << j;
  }
  EXPECT_GT(clipped, 0);  // the bounds act at some start
  const Problem other =
      Problem::Default(SystemRegistry::WithBuiltins().Create("path_following", {}));
  EXPECT_THROW(Demonstration(other, o, Mat::Zero(2, 3)), InputError);
  TrainerOptions t;
  EXPECT_THROW(SetTrainerOption(t, "lsnnc_demonstration", "swing"), InputError);
  SetTrainerOption(t, "lsnnc_energy_gain", "-1");
  EXPECT_THROW(t.Validate(), InputError);
  // LSNNC's pendulum imitates the energy-shaping law (its published demonstrations).
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  EXPECT_EQ(
      MethodTrainerOptions(registry.Find("pendulum"), FindMethod("lsnnc")).lsnnc.demonstration,
      "energy_shaping");
  EXPECT_EQ(MethodTrainerOptions(registry.Find("path_following"), FindMethod("lsnnc"))
                .lsnnc.demonstration,
            "lqr");
}

TEST(BaselinesTest, NetworkControllerMatchesItsAdPathAndStaysInBounds) {
  const Problem p = Pendulum();
  NetworkController u(Mlp::Random(2, {16, 16}, 1, Activation::kRelu, Activation::kIdentity, 5),
                      p.input_bounds, p.s_star, p.u_star);
  NetworkController big = u;
  big.set_parameters(50.0 * u.parameters());  // large outputs: the clip acts
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec s = testing::RandomPoint(p.domain, rng);
    for (const NetworkController* c : {&u, &big}) {
      double value;
      c->Compute(s.data(), 0.0, nullptr, &value, nullptr);
      EXPECT_LE(std::abs(value), 20.0);
      ADScalar ds[2] = {Independent(s[0], 2, 0), Independent(s[1], 2, 1)},
               a = ConstantLike(ds[0], 0.0), out;
      c->ComputeAD(ds, a, nullptr, &out);
      EXPECT_NEAR(out.value(), value, 1e-12);
    }
  }
}

TEST(BaselinesTest, ModelJsonRoundTrip) {
  const Problem p = Pendulum();
  Model m(p, std::make_unique<NetworkClf>(RandomNetwork(2)),
          std::make_unique<LqrController>(Mat::Constant(1, 2, -3.0), p.input_bounds, p.u_star));
  m.method = "nlc";
  m.overlooked_radius = 0.2;
  const Model back = ParseModel(ModelToJson(m).dump(), SystemRegistry::WithBuiltins(), "test");
  EXPECT_EQ(back.clf->kind(), "mlp");
  EXPECT_EQ(back.method, "nlc");
  EXPECT_EQ(back.overlooked_radius, 0.2);
  const Vec s = (Vec(2) << 0.3, -1.1).finished();
  EXPECT_EQ(testing::EvaluateV(*back.clf, s), testing::EvaluateV(*m.clf, s));

  // LSNNC's pair: the l1 term, phi(s*) and the network controller survive the round trip.
  Model l(
      p,
      std::make_unique<NetworkClf>(
          Mlp::Random(2, {4}, 1, Activation::kRelu, Activation::kIdentity, 1), true, 0.3, p.s_star),
      std::make_unique<NetworkController>(
          Mlp::Random(2, {4}, 1, Activation::kRelu, Activation::kIdentity, 2), p.input_bounds,
          p.s_star, p.u_star));
  const Model l2 = ParseModel(ModelToJson(l).dump(), SystemRegistry::WithBuiltins(), "test");
  EXPECT_EQ(l2.controller->kind(), "network");
  EXPECT_EQ(testing::EvaluateV(*l2.clf, s), testing::EvaluateV(*l.clf, s));
  double u1, u2;
  l.controller->Compute(s.data(), 0.0, nullptr, &u1, nullptr);
  l2.controller->Compute(s.data(), 0.0, nullptr, &u2, nullptr);
  EXPECT_EQ(u1, u2);
  EXPECT_EQ(l2.step_dt, 0.0);

  // As published: R and the discrete-time criterion's step survive too.
  Model pub = l;
  pub.clf = std::make_unique<NetworkClf>(
      Mlp::Random(2, {8, 8, 6}, 1, Activation::kLeakyRelu, Activation::kIdentity, 3), true, 0.8,
      p.s_star, PublishedR());
  pub.step_dt = 0.01;
  pub.step_rate = 0.001;
  const std::string text = ModelToJson(pub).dump();
  const Model pub2 = ParseModel(text, SystemRegistry::WithBuiltins(), "test");
  EXPECT_EQ(static_cast<const NetworkClf&>(*pub2.clf).l1_matrix(), PublishedR());
  EXPECT_EQ(testing::EvaluateV(*pub2.clf, s), testing::EvaluateV(*pub.clf, s));
  EXPECT_EQ(pub2.step_dt, 0.01);
  EXPECT_EQ(pub2.step_rate, 0.001);
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"\"rate\":0.001", "\"rate\":1.5"}, {"\"dt\":0.01", "\"dt\":0"}}) {
    std::string broken = text;
    ASSERT_NE(broken.find(from), std::string::npos) << from;
    broken.replace(broken.find(from), from.size(), to);
    EXPECT_THROW(ParseModel(broken, SystemRegistry::WithBuiltins(), "test"), InputError) << to;
  }
}

TEST(BaselinesTest, ShortTrainingRunsToAVerdictWithTheBall) {
  TrainerOptions o;
  o.controller = "tanh_lqr";
  o.overlooked_radius = 0.2;
  o.check_spacing = 0.1;
  o.verify_spacing = 0.05;
  o.random_points = 1000;
  o.baseline.max_epochs = 30;
  o.quiet = true;
  const TrainResult r = TrainNlc(Pendulum(), o);
  EXPECT_EQ(r.model.clf->kind(), "mlp");
  EXPECT_EQ(r.model.controller->kind(), "tanh_lqr");
  EXPECT_EQ(r.model.overlooked_radius, 0.2);
  EXPECT_EQ(r.certificate.overlooked_radius, 0.2);
  EXPECT_FALSE(r.stop_reason.empty());
  EXPECT_EQ(r.certified, r.certificate.domain_verified_outside_ball);
  // The gain moved from the LQR gain: K is trained.
  const LqrDesign lqr = DesignLqr(Pendulum(), Mat::Identity(2, 2), Mat::Identity(1, 1));
  EXPECT_GT((static_cast<const GainController&>(*r.model.controller).K() - lqr.K).norm(), 1e-6);
  // ... unless nlc_train_gain is false: then V alone is trained and K stays the LQR gain.
  TrainerOptions fixed = o;
  SetTrainerOption(fixed, "nlc_train_gain", "false");
  const TrainResult f = TrainNlc(Pendulum(), fixed);
  EXPECT_EQ(static_cast<const GainController&>(*f.model.controller).K(), lqr.K);
  const NetworkClf initial(
      Mlp::Random(2, {o.nlc.hidden}, 1, Activation::kTanh, Activation::kTanh, o.seed));
  EXPECT_GT(
      (static_cast<const NetworkClf&>(*f.model.clf).parameters() - initial.parameters()).norm(),
      1e-6);  // V trained
  // Shaping is the circle-tuning term: on by default, gone with `shaping = false`.
  ASSERT_FALSE(r.history.empty());
  EXPECT_GT(r.history.front().loss.shape, 0.0);
  TrainerOptions unshaped = o;
  SetTrainerOption(unshaped, "shaping", "false");
  EXPECT_FALSE(unshaped.shaping);
  const TrainResult u = TrainNlc(Pendulum(), unshaped);
  ASSERT_FALSE(u.history.empty());
  for (const EpochRecord& e : u.history) EXPECT_EQ(e.loss.shape, 0.0);
  // NLC's own stop rule: the disc up to the largest one inside the domain ([-4, 4]^2: 4).
  o.baseline.criterion = "disc";
  const TrainResult own = TrainNlc(Pendulum(), o);
  EXPECT_EQ(own.certificate.disc_outer_radius, 4.0);
  EXPECT_GT(own.certificate.disc_points, 0);
  EXPECT_EQ(own.certified, own.certificate.disc_verified);
  o.baseline.criterion = "box";
  EXPECT_THROW(TrainNlc(Pendulum(), o), InputError);
  o.baseline.criterion = "domain";
  o.controller = "clf_bounded";
  EXPECT_THROW(TrainNlc(Pendulum(), o), InputError);

  o.overlooked_radius = 0.0;
  const TrainResult l = TrainLsnnc(Pendulum(), o);
  EXPECT_EQ(l.model.controller->kind(), "network");
  EXPECT_EQ(l.certificate.overlooked_radius, 0.0);
  EXPECT_EQ(l.certified, l.certificate.domain_verified);
  EXPECT_EQ(l.certificate.step_dt, 0.0);

  // As published: its discrete-time stop rule, stated in the certificate and the model; R
  // learned; the pre-training brings the controller near the law it imitates.
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  TrainerOptions pub = MethodTrainerOptions(registry.Find("pendulum"), FindMethod("lsnnc"));
  pub.check_spacing = 0.1;
  pub.verify_spacing = 0.05;
  pub.random_points = 1000;
  pub.baseline.max_epochs = 20;
  pub.lsnnc.pretrain_iterations = 300;
  pub.lsnnc.pretrain_horizon = 100;
  pub.quiet = true;
  const TrainResult d = TrainLsnnc(Pendulum(), pub);
  EXPECT_EQ(d.certificate.step_dt, 0.01);
  EXPECT_EQ(d.certificate.step_rate, 0.001);
  EXPECT_EQ(d.model.step_dt, 0.01);
  EXPECT_EQ(d.certified, d.certificate.step_domain_verified);
  const auto& v = static_cast<const NetworkClf&>(*d.model.clf);
  ASSERT_EQ(v.l1_matrix().rows(), 4);
  EXPECT_GT((v.l1_matrix() - (Mat(4, 2) << 1, 0, 0, 1, 1, 1, 1, -1).finished()).norm(), 1e-6);
  // The pre-training alone (no epoch of the loop after it).
  TrainerOptions pre = pub;
  pre.baseline.max_epochs = 0;
  const TrainResult pretrained = TrainLsnnc(Pendulum(), pre);
  const auto& net = static_cast<const NetworkController&>(*pretrained.model.controller);
  const Problem p = Pendulum();
  const Mat samples = SampleBox(p.domain, 500, 1);
  const Mat targets = Demonstration(p, pub.lsnnc, samples);  // energy shaping on the pendulum
  NetworkController fresh(
      Mlp::Random(2, {8, 8}, 1, Activation::kLeakyRelu, Activation::kIdentity, pub.seed + 1),
      p.input_bounds, p.s_star, p.u_star);
  EXPECT_LT(ImitationLoss(net, p, samples, targets, nullptr),
            0.5 * ImitationLoss(fresh, p, samples, targets, nullptr));
  pub.baseline.criterion = "step";
  pub.lsnnc.dt = 0.0;
  EXPECT_THROW(TrainLsnnc(Pendulum(), pub), InputError);  // a step criterion needs a step
}

// The originals' risks with their own weights (train/methods/methods.cc), the expected values
// written here from each formula: NLC's pendulum and path-following codes and ULC's
// path-following code (which has no relu(-V) term).
TEST(BaselinesTest, LossIsEachOriginalsFormulaOnFixedPoints) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  struct Case {
    std::string method, system;
    std::function<double(double v, double v_dot, double r)> per_point;
    double w_origin;
    double w_grad_samples = 0.0;  // times the Frobenius norm of the points' dV/ds
  } cases[] = {
      {"nlc", "pendulum",  // its code's weights with the paper's tuned alpha, 4 (not 6)
       [](double v, double vd, double r) {
         return std::max(-v, 0.0) + 1.5 * std::max(vd + 0.5, 0.0) + 2.2 * std::pow(r - 4 * v, 2);
       },
       1.0},
      {"nlc", "path_following",
       [](double v, double vd, double r) {
         return std::max(-v, 0.0) + 2.0 * std::max(vd + 0.8, 0.0) + 1.5 * std::pow(r - v, 2);
       },
       1.2},
      {"ulc", "path_following",
       [](double v, double vd, double r) {
         return 1.2 * std::max(vd + 0.2, 0.0) + 0.5 * std::pow(r - v, 2);
       },
       1.2, 1e-4},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.method + " on " + c.system);
    const Problem p = Problem::Default(registry.Create(c.system, {}));
    const TrainerOptions o = MethodTrainerOptions(registry.Find(c.system), FindMethod(c.method));
    EXPECT_EQ(o.baseline.attempts, 2);
    EXPECT_EQ(o.baseline.counterexamples_per_check, 10);
    const NetworkClf clf = RandomNetwork(21);
    const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
    std::unique_ptr<GainController> u;
    if (o.controller == "lqr")
      u = std::make_unique<LqrController>(lqr.K, p.input_bounds, p.u_star);
    else
      u = std::make_unique<TanhLqrController>(lqr.K, Vec(), p.input_bounds, p.u_star);
    Mat points(2, 5);
    points << -1.0, 0.3, 0.05, 0.7, -0.2,  //
        0.5, -0.4, 0.1, 0.2, -0.6;
    points *= 0.5;
    const ClosedLoop loop(p, clf, *u);
    auto ws = loop.CreateWorkspace(5);
    Vec V(5), V_dot(5);
    loop.EvaluateBlock(points, V, V_dot, ws);
    double expected = 0.0;
    for (int j = 0; j < 5; ++j)
      expected += c.per_point(V[j], V_dot[j], (points.col(j) - p.s_star).norm()) / 5.0;
    const double v_star = testing::EvaluateV(clf, p.s_star);
    expected += c.w_origin * v_star * v_star;  // no |grad V(s*)| term in either original
    double squared_gradients = 0.0;
    for (int j = 0; j < 5; ++j) {
      Vec grad(2);
      loop.VWithGradient(points.col(j).data(), grad.data());
      squared_gradients += grad.squaredNorm();
    }
    expected += c.w_grad_samples * std::sqrt(squared_gradients);
    const NlcLossTerms t = NlcLoss(o.nlc.loss, p).Evaluate(clf, *u, points, nullptr);
    EXPECT_NEAR(t.total, expected, 1e-9 * (1.0 + std::abs(expected)));
  }
  // NLC's pendulum keeps the LQR gain (the paper's "LQR controller"); path following trains it
  // as NLC's code does.
  EXPECT_FALSE(MethodTrainerOptions(registry.Find("pendulum"), FindMethod("nlc")).nlc.train_gain);
  EXPECT_TRUE(
      MethodTrainerOptions(registry.Find("path_following"), FindMethod("nlc")).nlc.train_gain);
  // ULC's pendulum: margin 0.2 and 3000 iterations.
  const TrainerOptions ulc = MethodTrainerOptions(registry.Find("pendulum"), FindMethod("ulc"));
  EXPECT_EQ(ulc.nlc.loss.vdot_margin, 0.2);
  EXPECT_EQ(ulc.baseline.max_epochs, 3000);
  // The balls each method leaves unchecked, from the method table (the paper's r0).
  const struct {
    const char* method;
    const char* system;
    double radius;
  } balls[] = {{"nlc", "pendulum", 0.2},          {"ulc", "pendulum", 0.2},
               {"ours", "pendulum", 0.0},         {"nlc", "path_following", 0.1},
               {"ours-t", "path_following", 0.1}, {"ours-l", "path_following", 0.1},
               {"ours", "path_following", 0.0},   {"ours-t", "pendulum", 0.0},
               {"lsnnc", "pendulum", 0.0}};
  for (const auto& b : balls)
    EXPECT_EQ(MethodTrainerOptions(registry.Find(b.system), FindMethod(b.method)).overlooked_radius,
              b.radius)
        << b.method << " on " << b.system;
}

// A violation the check grid cannot see and the dense grid can (a narrow bump on a dense grid
// point, between check points): once the dense grid has refuted the model, the loop's checks
// include that counterexample, so they stop passing (and calling the dense grid) while it
// still violates.
TEST(BaselinesTest, ChecksIncludeTheCounterexamplesFoundSoFar) {
  const Vec center = (Vec(2) << 0.55, 0.35).finished();
  const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>(center, 0.004, 2.0));
  TrainerOptions o;
  o.baseline.samples = 20;
  o.baseline.verify_every = 2;
  o.baseline.max_epochs = 12;
  o.check_spacing = 0.1;
  o.verify_spacing = 0.05;
  o.random_points = 0;
  o.quiet = true;
  Vec theta = Vec::Zero(1);
  BaselineLearner learner;
  learner.parameters = [&] { return theta; };
  learner.set_parameters = [&](const Vec& t) { theta = t; };
  learner.loss = [&](const Mat&, Vec* gradient) {
    *gradient = Vec::Zero(1);
    return BaselineLossTerms{};
  };
  learner.model = [&] {
    return Model(p, std::make_unique<QuadraticClf>(Mat::Identity(2, 2), p.s_star),
                 std::make_unique<LqrController>(Mat::Zero(1, 2), p.input_bounds, p.u_star));
  };
  const TrainResult r = RunBaselineLoop(p, o, learner, nullptr, nullptr);
  EXPECT_FALSE(r.certified);
  std::vector<int64_t> checks;
  for (const EpochRecord& e : r.history)
    if (e.checked) checks.push_back(e.check_violations);
  ASSERT_GE(checks.size(), 3u);
  EXPECT_EQ(checks[0], 0);  // the grid alone misses it; the dense grid refutes the model
  for (size_t i = 1; i < checks.size(); ++i) EXPECT_GE(checks[i], 1) << "check " << i;
  EXPECT_GT(r.history.back().train_points, 20);
}

// NLC's loop: counterexamples keep arriving after the cap (the oldest leave), and a second
// attempt restarts from the same initialisation with them kept.
TEST(BaselinesTest, LoopKeepsReplacingCounterexamplesAndRetriesFromTheSameStart) {
  const Problem p = Pendulum();
  TrainerOptions o;
  o.controller = "lqr";
  o.baseline.samples = 20;
  o.baseline.counterexamples_per_check = 5;
  o.max_train_counterexamples = 12;
  o.baseline.verify_every = 2;
  o.baseline.max_epochs = 16;
  o.baseline.attempts = 2;
  o.check_spacing = 0.4;
  o.verify_spacing = 0.2;
  o.random_points = 0;
  o.lr = 0.3;
  o.quiet = true;
  const Vec theta0 = (Vec(1) << 1.0).finished();
  Vec theta = theta0;
  std::vector<Mat> seen;      // the training set of every loss call
  std::vector<Vec> restarts;  // every set_parameters argument
  BaselineLearner learner;
  learner.parameters = [&] { return theta; };
  learner.set_parameters = [&](const Vec& t) {
    theta = t;
    restarts.push_back(t);
  };
  learner.loss = [&](const Mat& points, Vec* gradient) {
    seen.push_back(points);
    *gradient = Vec::Ones(1);
    return BaselineLossTerms{};
  };
  // No feedback: the upright pendulum falls, so every check finds counterexamples; V's shape
  // follows theta, so they move as it trains.
  learner.model = [&] {
    Mat P = Mat::Identity(2, 2);
    P(1, 1) = 1.0 + theta[0] * theta[0];
    return Model(p, std::make_unique<QuadraticClf>(P, p.s_star),
                 std::make_unique<LqrController>(Mat::Zero(1, 2), p.input_bounds, p.u_star));
  };
  const TrainResult r = RunBaselineLoop(p, o, learner, nullptr, nullptr);
  EXPECT_FALSE(r.certified);
  EXPECT_NE(r.stop_reason.find("each of 2 attempts"), std::string::npos) << r.stop_reason;
  ASSERT_EQ(seen.size(), 32u);  // 16 steps per attempt
  size_t full = seen.size();
  for (size_t i = 0; i < seen.size(); ++i) {
    EXPECT_LE(seen[i].cols(), 20 + 12);
    EXPECT_EQ(seen[i].leftCols(20), seen[0].leftCols(20));  // the uniform samples stay
    if (seen[i].cols() == 32 && full == seen.size()) full = i;
  }
  ASSERT_LT(full, 10u) << "the cap was never reached";
  bool replaced = false;
  for (size_t i = full + 1; i < seen.size(); ++i)
    replaced = replaced || seen[i].rightCols(12) != seen[full].rightCols(12);
  EXPECT_TRUE(replaced) << "the set froze at the cap";
  // The second attempt's first call: theta back at theta0, counterexamples still there.
  ASSERT_GE(restarts.size(), 17u);
  EXPECT_EQ(restarts[16], theta0);
  EXPECT_EQ(seen[16].cols(), 32);
}

}  // namespace
}  // namespace lyap
