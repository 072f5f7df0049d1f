// The learned dynamics: the fit's exact gradient, the learned model's equilibrium and
// Jacobians, and fits of known systems (one and two inputs) to a stated error.
#include "train/dynamics/dynamics_fit.h"

#include <gtest/gtest.h>

#include "core/math/interval.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

using testing::CentralDifference;
using testing::RandomPoints;

Problem BuiltIn(const std::string& name, const ParameterValues& overrides = {}) {
  return Problem::Default(SystemRegistry::WithBuiltins().Create(name, overrides));
}

// A 2-input, 2-state test system: damped oscillator with a state-dependent input matrix.
Problem TwoInputProblem() {
  Mat A(2, 2), B(2, 2);
  A << 0.0, 1.0, -1.0, -0.5;
  B << 1.0, 0.5, -0.3, 1.0;
  return Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 2.0));
}

TEST(DynamicsFitTest, GradientMatchesCentralDifferences) {
  for (const Problem& p : {BuiltIn("path_following"), TwoInputProblem()}) {
    const int n = p.n(), m = p.m();
    Mlp A = Mlp::Random(n, {5}, n * n, Activation::kTanh, Activation::kIdentity, 3);
    Mlp G = Mlp::Random(n, {4}, n * m, Activation::kTanh, Activation::kIdentity, 4);
    const Mat S = RandomPoints(p.domain, 37, 5);
    const Mat U = RandomPoints(p.input_bounds, 37, 6);
    const Mat Sdot = RandomPoints(p.domain, 37, 7) * 3.0;
    Vec grad;
    DynamicsFitLoss(A, G, p.s_star, p.u_star, S, U, Sdot, BlockPrecision::kDouble, &grad, 1);
    const int PA = A.num_parameters();
    Vec theta(PA + G.num_parameters());
    theta << A.parameters(), G.parameters();
    auto loss = [&](const Vec& t) {
      Mlp a = A, g = G;
      a.set_parameters(t.head(PA));
      g.set_parameters(t.tail(t.size() - PA));
      return DynamicsFitLoss(a, g, p.s_star, p.u_star, S, U, Sdot, BlockPrecision::kDouble, nullptr,
                             1);
    };
    for (int j = 0; j < theta.size(); ++j)
      EXPECT_NEAR(grad[j], CentralDifference(loss, theta, j, 1e-6), 1e-6 * (1 + std::abs(grad[j])))
          << "parameter " << j;
    // The float passes give the same gradient to float accuracy.
    Vec grad_float;
    DynamicsFitLoss(A, G, p.s_star, p.u_star, S, U, Sdot, BlockPrecision::kFloat, &grad_float, 2);
    EXPECT_LT((grad_float - grad).norm(), 1e-4 * (1 + grad.norm()));
  }
}

TEST(DynamicsFitTest, LearnedModelKeepsTheEquilibriumExactly) {
  // Path following has u* = v != 0: s* must stay an equilibrium with u* to the last bit,
  // in double and in interval arithmetic (the sound verifier's equilibrium test).
  const Problem p = BuiltIn("path_following", {{"v", 1.5}});
  const int n = p.n(), m = p.m();
  LearnedSystem learned(
      p.system, Mlp::Random(n, {7}, n * n, Activation::kTanh, Activation::kIdentity, 1),
      Mlp::Random(n, {7}, n * m, Activation::kTanh, Activation::kIdentity, 2), p.s_star, p.u_star);
  Problem lp = p;
  lp.system = std::make_shared<LearnedSystem>(learned);
  Interval s[2] = {Interval(0.0), Interval(0.0)}, out[2];
  learned.EncloseDriftWithInput(s, p.u_star.data(), out);
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(out[i].lo, 0.0);
    EXPECT_EQ(out[i].hi, 0.0);
  }
  // The enclosure holds the point values elsewhere.
  std::mt19937_64 rng(9);
  for (int t = 0; t < 50; ++t) {
    const Vec x = testing::RandomPoint(p.domain, rng);
    double f[2], g[2];
    learned.Evaluate(x.data(), f, g);
    Interval xi[2] = {Interval(x[0]), Interval(x[1])};
    learned.EncloseDriftWithInput(xi, p.u_star.data(), out);
    for (int i = 0; i < n; ++i) {
      const double drift = f[i] + g[i] * p.u_star[0];
      EXPECT_LE(out[i].lo, drift + 1e-12);
      EXPECT_GE(out[i].hi, drift - 1e-12);
    }
  }
  EXPECT_NO_THROW(lp.Validate());
  // Jacobians by automatic differentiation against central differences.
  const Vec x = (Vec(2) << 0.3, -0.2).finished();
  double Df[4], Dg[4];
  learned.EvaluateJacobians(x.data(), Df, Dg);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      auto fi = [&](const Vec& y) {
        double f[2], g[2];
        learned.Evaluate(y.data(), f, g);
        return f[i];
      };
      auto gi = [&](const Vec& y) {
        double f[2], g[2];
        learned.Evaluate(y.data(), f, g);
        return g[i];
      };
      EXPECT_NEAR(Df[i + j * n], CentralDifference(fi, x, j, 1e-6), 1e-7);
      EXPECT_NEAR(Dg[i + j * n], CentralDifference(gi, x, j, 1e-6), 1e-7);
    }
}

TEST(DynamicsFitTest, FitsKnownSystemsToAStatedError) {
  DynamicsFitOptions o;
  o.samples = 4096;
  o.iterations = 600;
  o.fine_iterations = 300;
  o.test_samples = 5000;
  struct Case {
    Problem problem;
    double max_rms;  // relative to the rms of s' on the test box
  };
  for (const Case& c : {Case{BuiltIn("pendulum"), 0.02}, Case{BuiltIn("path_following"), 0.02},
                        Case{TwoInputProblem(), 0.02}}) {
    const LearnedDynamics fit = FitDynamics(c.problem, o, 10);
    // The scale of s' on Omega x U, from the same kind of samples.
    const Mat S = RandomPoints(c.problem.domain, 2000, 1);
    const Mat U = RandomPoints(c.problem.input_bounds, 2000, 2);
    double sum = 0.0;
    for (int i = 0; i < S.cols(); ++i) {
      double f[kMaxStateDim], g[kMaxStateDim * kMaxInputDim];
      c.problem.system->Evaluate(S.col(i).data(), f, g);
      for (int r = 0; r < c.problem.n(); ++r) {
        double v = f[r];
        for (int k = 0; k < c.problem.m(); ++k) v += g[r + k * c.problem.n()] * U(k, i);
        sum += v * v;
      }
    }
    const double scale = std::sqrt(sum / S.cols());
    SCOPED_TRACE(c.problem.system->name());
    EXPECT_LT(fit.report.test_rms_error, c.max_rms * scale);
    EXPECT_LE(fit.report.test_rms_error, fit.report.test_max_error);
    EXPECT_LT(fit.report.test_max_error, 0.1 * scale);
    EXPECT_GT(fit.report.test_max_error, 0.0);
    EXPECT_EQ(fit.system->input_dim(), c.problem.m());
    // The learned model is a valid problem of its own (finite, s* an equilibrium).
    Problem lp = c.problem;
    lp.system = fit.system;
    EXPECT_NO_THROW(lp.Validate());
  }
}

TEST(DynamicsFitTest, BadOptionsAreRefused) {
  DynamicsFitOptions o;
  o.samples = 3;
  EXPECT_THROW(o.Validate(), InputError);
  o = {};
  o.lr = -1.0;
  EXPECT_THROW(o.Validate(), InputError);
  o = {};
  o.hidden = {};
  EXPECT_THROW(o.Validate(), InputError);
}

}  // namespace
}  // namespace lyap
