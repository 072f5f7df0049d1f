#include <gtest/gtest.h>

#include "core/control/closed_loop.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/losses/clf_loss.h"

namespace lyap {
namespace {

using testing::RandomPoints;
using LossCase = testing::SosClfCase;

LossCase Make(const std::string& system, uint64_t seed) {
  return testing::MakeSosClfCase(system, seed, {12, 10}, 6);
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
// points and on s* and the domain's corners (saturated input there).
TEST(ClfLossTest, GradientMatchesFiniteDifferences) {
  for (const std::string system : {"pendulum", "path_following"}) {
    for (ClipLoss clip : {ClipLoss::kSurrogate, ClipLoss::kPaper}) {
      LossCase s = Make(system, 5);
      ClfLossOptions o;
      o.clip_loss = clip;
      o.block_size = 16;  // several blocks
      o.margin_b = 5.0;   // most points inside the active part of the risk
      const ClfLoss loss(o, s.problem);
      Mat S = RandomPoints(s.problem.domain, 60, 2);
      S.col(0) = s.problem.s_star;
      S.col(1) = s.problem.domain.hi;
      S.col(2) = s.problem.domain.lo;
      Vec grad;
      const LossTerms terms = loss.Evaluate(s.clf, s.controller, S, &grad);
      EXPECT_GT(terms.lyapunov, 0.0);
      EXPECT_GT(terms.shape, 0.0);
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
            << system << " " << ToString(clip) << " trial " << trial;
      }
    }
  }
}

TEST(ClfLossTest, DeterministicAcrossThreadCounts) {
  LossCase s = Make("pendulum", 8);
  const Mat S = RandomPoints(s.problem.domain, 3000, 4);
  ClfLossOptions o;
  o.threads = 1;
  Vec g1, g2;
  const double l1 = ClfLoss(o, s.problem).Evaluate(s.clf, s.controller, S, &g1).total;
  o.threads = 2;
  const double l2 = ClfLoss(o, s.problem).Evaluate(s.clf, s.controller, S, &g2).total;
  EXPECT_EQ(l1, l2);
  EXPECT_EQ((g1 - g2).norm(), 0.0);
}

}  // namespace
}  // namespace lyap
