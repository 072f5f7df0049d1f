#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <vector>

#include "core/control/closed_loop.h"
#include "core/math/random_points.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/losses/clf_loss.h"

namespace lyap {
namespace {

using testing::RandomPoints;
using LossCase = testing::SosClfCase;

LossCase Make(const std::string& system, uint64_t seed) {
  return testing::MakeSosClfCase(system, seed, {12, 10}, 6, system == "hcw" ? 0.5 : 2.0);
}

// V' = grad V . s' equals the derivative of V along the closed-loop velocity.
TEST(ClfLossTest, VdotMatchesDirectionalDerivative) {
  for (const std::string system : {"pendulum", "path_following"}) {
    LossCase s = Make(system, 3);
    const ClosedLoop loop(s.problem, s.clf, s.controller);
    const Mat S = RandomPoints(s.problem.domain, 50, 9);
    for (int c = 0; c < S.cols(); ++c) {
      Vec grad;
      testing::EvaluateV(s.clf, S.col(c), &grad);
      PointTerms pt;
      loop.EvaluatePoint(S.col(c).data(), grad.data(), pt);
      const Vec velocity = pt.f_tilde + pt.g * pt.u_tilde;
      const double h = 1e-6;
      const double fd = (testing::EvaluateV(s.clf, S.col(c) + h * velocity) -
                         testing::EvaluateV(s.clf, S.col(c) - h * velocity)) /
                        (2 * h);
      EXPECT_NEAR(pt.V_dot, fd, 1e-6 * (1 + std::abs(fd)));
    }
  }
}

// d(loss)/d(theta) against central differences, for both clip terms, with shaping, on random
// points and on s* and the domain's corners (saturated input there); with the soft-area
// objective once per system (its level depends on theta through V on the faces); once with a
// trainable quadratic prior and a risk level (the risk and clip term on V <= level only); hcw
// has 4 states and 2 inputs.
TEST(ClfLossTest, GradientMatchesFiniteDifferences) {
  for (const std::string system : {"pendulum", "path_following", "hcw"}) {
    for (int variant = 0; variant < 5; ++variant) {
      const ClipLoss clip = variant == 1 ? ClipLoss::kPaper : ClipLoss::kSurrogate;
      LossCase s = Make(system, 5);
      ClfLossOptions o;
      o.precision = BlockPrecision::kDouble;  // central differences need double
      o.clip_loss = clip;
      if (variant == 2) {
        o.soft_area = true;
        o.roa_weight = 3.0;
        o.roa_temperature = 0.5;  // wide enough that most points have a sizeable slope
        o.roa_face_points = 700;  // two blocks of 512
      }
      o.block_size = 16;  // several blocks
      o.margin_b = 5.0;   // most points inside the active part of the risk
      if (variant == 3) {
        o.decay_rate = 2.0;  // the risk is then max(V' + 2 V + b, 0)^2
        o.margin_b = 0.5;
      }
      ClfLoss loss(o, s.problem);
      Mat S = RandomPoints(s.problem.domain, 60, 2);
      S.col(0) = s.problem.s_star;
      S.col(1) = s.problem.domain.hi;
      S.col(2) = s.problem.domain.lo;
      double level = std::numeric_limits<double>::infinity();
      if (variant == 4) {
        const int n = s.problem.n();
        const Mat L = Mat::Random(n, n);
        s.clf = SosClf(s.clf.phi(), s.clf.k(), s.problem.s_star,
                       L * L.transpose() + Mat::Identity(n, n));
        s.clf.MakePriorTrainable();
        std::vector<double> V;
        for (int c = 0; c < S.cols(); ++c) V.push_back(testing::EvaluateV(s.clf, S.col(c)));
        std::sort(V.begin(), V.end());
        // Half the points count; no point within the differences' reach of the level.
        level = 0.5 * (V[V.size() / 2] + V[V.size() / 2 + 1]);
        loss.set_risk_level(level);
      }
      Vec grad;
      const LossTerms terms = loss.Evaluate(s.clf, s.controller, S, &grad);
      EXPECT_GT(terms.lyapunov, 0.0);
      // The risk against its formula, point by point.
      const ClosedLoop loop(s.problem, s.clf, s.controller);
      double risk = 0.0;
      for (int c = 0; c < S.cols(); ++c) {
        Vec scratch(s.problem.n());
        if (loop.VWithGradient(S.col(c).data(), scratch.data()) > level) continue;
        const double excess = loop.VdotWithGradient(S.col(c).data(), scratch.data()) +
                              o.decay_rate * loop.VWithGradient(S.col(c).data(), scratch.data()) +
                              o.margin_b;
        risk += std::max(excess, 0.0) * std::max(excess, 0.0) / static_cast<double>(S.cols());
      }
      EXPECT_NEAR(terms.lyapunov, risk, 1e-9 * (1.0 + risk)) << system << " variant " << variant;
      EXPECT_GT(terms.shape, 0.0);
      if (variant == 2) {
        EXPECT_GT(terms.soft_area, 0.01);
        EXPECT_LT(terms.soft_area, 0.99);
        EXPECT_NEAR(terms.roa, 3.0 * (1.0 - terms.soft_area), 1e-12);
      }
      const Vec theta = s.clf.parameters();
      std::mt19937_64 rng(1);
      // Directional derivatives along random directions and along single coordinates.
      for (int trial = 0; trial < 12; ++trial) {
        Vec dir = Vec::Zero(theta.size());
        if (trial < 6) {
          dir[std::uniform_int_distribution<int>(0, theta.size() - 1)(rng)] = 1.0;
        } else {
          for (long i = 0; i < dir.size(); ++i) dir[i] = std::normal_distribution<double>()(rng);
          dir.normalize();
        }
        const double h = 1e-6;
        SosClf plus = s.clf, minus = s.clf;
        plus.set_parameters(theta + h * dir);
        minus.set_parameters(theta - h * dir);
        const double fd = (loss.Evaluate(plus, s.controller, S, nullptr).total -
                           loss.Evaluate(minus, s.controller, S, nullptr).total) /
                          (2 * h);
        EXPECT_NEAR(grad.dot(dir), fd, 2e-5 * (1 + std::abs(fd)))
            << system << " variant " << variant << " trial " << trial;
      }
    }
  }
}

// The soft-area term is scale-free (V -> alpha V changes neither it nor its share) and its
// share is that of the points below a level at most min V on the faces.
TEST(ClfLossTest, SoftAreaIsScaleFreeAndBelowTheFaceMinimum) {
  LossCase s = Make("pendulum", 4);
  ClfLossOptions o;
  o.precision = BlockPrecision::kDouble;  // scale-free to double rounding
  o.shaping = false;
  o.lambda1 = o.lambda2 = 0.0;
  o.soft_area = true;
  o.roa_temperature = 1e-4;  // nearly a step: the share is that of {V < rho_soft}
  const ClfLoss loss(o, s.problem);
  const Mat S = RandomPoints(s.problem.domain, 4000, 3);
  const LossTerms terms = loss.Evaluate(s.clf, s.controller, S, nullptr);
  EXPECT_DOUBLE_EQ(terms.total, terms.roa);
  // min V on a fine sample of the faces bounds the share from above.
  const Box& box = s.problem.domain;
  double face_min = std::numeric_limits<double>::infinity();
  for (int j = 0; j < 20000; ++j) {
    Vec f(2);
    HaltonPointOnBoxBoundary(box, 20000, j, f.data());
    EXPECT_TRUE(f[0] == box.lo[0] || f[0] == box.hi[0] || f[1] == box.lo[1] || f[1] == box.hi[1]);
    face_min = std::min(face_min, testing::EvaluateV(s.clf, f));
  }
  double below = 0.0;
  for (int c = 0; c < S.cols(); ++c) below += testing::EvaluateV(s.clf, S.col(c)) < face_min;
  EXPECT_GT(terms.soft_area, 0.0);
  EXPECT_LE(terms.soft_area, below / S.cols() + 1e-3);
  // alpha V: scale the last layer of phi by sqrt(alpha) and k by alpha.
  const double alpha = 7.0;
  // (identity output layer: phi's last W and b times sqrt(alpha) scale phi - phi* by it).
  std::vector<DenseLayer> layers = s.clf.phi().layers();
  ASSERT_EQ(layers.back().activation, Activation::kIdentity);
  layers.back().W *= std::sqrt(alpha);
  layers.back().b *= std::sqrt(alpha);
  const SosClf scaled_clf(Mlp(layers), alpha * s.clf.k(), s.problem.s_star);
  for (int c = 0; c < 20; ++c)
    ASSERT_NEAR(testing::EvaluateV(scaled_clf, S.col(c)),
                alpha * testing::EvaluateV(s.clf, S.col(c)),
                1e-9 * (1 + testing::EvaluateV(scaled_clf, S.col(c))));
  const LossTerms scaled_terms = loss.Evaluate(scaled_clf, s.controller, S, nullptr);
  EXPECT_NEAR(scaled_terms.soft_area, terms.soft_area, 1e-12);
}

// The training default (float network passes) gives the double loss and gradient to float
// rounding, with every term on, for 1 and 2 inputs.
TEST(ClfLossTest, FloatPassesGiveTheDoubleLossToFloatRounding) {
  for (const std::string system : {"pendulum", "path_following", "hcw"}) {
    LossCase s = Make(system, 6);
    ClfLossOptions o;
    ASSERT_EQ(o.precision, BlockPrecision::kFloat);  // the default
    o.soft_area = true;
    o.roa_temperature = 0.5;
    o.margin_b = 5.0;
    const Mat S = RandomPoints(s.problem.domain, 2000, 5);
    Vec g_float, g_double;
    const LossTerms f = ClfLoss(o, s.problem).Evaluate(s.clf, s.controller, S, &g_float);
    o.precision = BlockPrecision::kDouble;
    const LossTerms d = ClfLoss(o, s.problem).Evaluate(s.clf, s.controller, S, &g_double);
    EXPECT_NE(f.total, d.total) << system;  // float really ran
    EXPECT_NEAR(f.total, d.total, 1e-5 * d.total) << system;
    EXPECT_NEAR(f.soft_area, d.soft_area, 1e-5) << system;
    EXPECT_LT((g_float - g_double).norm(), 1e-4 * g_double.norm()) << system;
  }
}

TEST(ClfLossTest, DeterministicAcrossThreadCounts) {
  LossCase s = Make("pendulum", 8);
  const Mat S = RandomPoints(s.problem.domain, 3000, 4);
  for (BlockPrecision precision : {BlockPrecision::kFloat, BlockPrecision::kDouble}) {
    ClfLossOptions o;
    o.precision = precision;
    o.threads = 1;
    Vec g1, g2;
    const double l1 = ClfLoss(o, s.problem).Evaluate(s.clf, s.controller, S, &g1).total;
    o.threads = 2;
    const double l2 = ClfLoss(o, s.problem).Evaluate(s.clf, s.controller, S, &g2).total;
    EXPECT_EQ(l1, l2);
    EXPECT_EQ((g1 - g2).norm(), 0.0);
  }
}

}  // namespace
}  // namespace lyap
