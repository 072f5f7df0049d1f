// The sound verifier's box prover (issue 6, first slice): a known-good certificate is proven,
// a planted violation comes back as failed boxes whose centres violate, and Parrilo's level
// gamma is proven from below and refuted from above.
#include "verify/sound_verifier.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/riccati.h"
#include "core/system_registry.h"
#include "test_utilities.h"

namespace lyap {
namespace {

ClfBoundedController ClfController(const Problem& p, double q1) {
  ClfControllerOptions o;
  o.q1 = Vec::Constant(1, q1);
  o.q2 = Vec::Constant(1, 1000.0);
  return ClfBoundedController(o, p.input_bounds, p.u_star);
}

TEST(SoundVerifierTest, ProvesTheRiccatiClfOfThePendulum) {
  const Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("pendulum", {}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  const QuadraticClf clf(lqr.P, p.s_star);
  const ClfBoundedController u = ClfController(p, 2.0);
  const ClosedLoop loop(p, clf, u);
  SoundVerifierOptions o;
  o.ball_radius = 0.05;
  const SoundVerificationSummary s = ProveDecrease(loop, 2.0, o);
  EXPECT_TRUE(s.proven) << s.failed.size() << " failed, " << s.boxes << " boxes";
  EXPECT_GT(s.delta, 0.0);
  EXPECT_GT(s.proven_leaves, 0);
  EXPECT_GT(s.outside_leaves, 0);
  EXPECT_EQ(s.counterexamples, 0);
  EXPECT_THROW(ProveDecrease(loop, 0.0, o), InputError);
  // The replayed leaves show the same; a leaf dropped or a verdict changed is caught.
  EXPECT_TRUE(ReplayProof(loop, 2.0, o, s.leaves).valid);
  std::vector<ProofLeaf> missing = s.leaves;
  missing.pop_back();
  EXPECT_FALSE(ReplayProof(loop, 2.0, o, missing).valid);
  std::vector<ProofLeaf> forged = s.leaves;
  for (ProofLeaf& leaf : forged)
    if (leaf.verdict == ProofLeaf::Verdict::kOutside) {
      leaf.verdict = ProofLeaf::Verdict::kProven;
      break;
    }
  EXPECT_FALSE(ReplayProof(loop, 2.0, o, forged).valid);
  EXPECT_FALSE(ReplayProof(loop, 2.5, o, s.leaves).valid) << "outside leaves at rho = 2 need not be at 2.5";

  // The clipped LQR law with the same V: the generic enclosure of V'.
  const LqrController lqr_u(lqr.K, p.input_bounds, p.u_star);
  const SoundVerificationSummary l = ProveDecrease(ClosedLoop(p, clf, lqr_u), 0.5, o);
  EXPECT_TRUE(l.proven) << l.failed.size() << " failed";
  EXPECT_EQ(l.vdot_bound, "interval enclosure of V'");
}

// V = |s|^2 rises in a bump of width 0.05 at (0.62, 0.37) (tests/test_utilities.h), which
// the controller cannot cancel within its bounds: failed boxes there, centres violating.
TEST(SoundVerifierTest, PlantedViolationComesBackAsFailedBoxes) {
  const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>((Vec(2) << 0.62, 0.37).finished(), 0.05, 3.0));
  const QuadraticClf clf(Mat::Identity(2, 2), p.s_star);
  const ClfBoundedController u = ClfController(p, 0.2);
  const ClosedLoop loop(p, clf, u);
  SoundVerifierOptions o;
  o.ball_radius = 0.05;
  o.min_half_width = 1e-3;
  const SoundVerificationSummary s = ProveDecrease(loop, 0.99, o);
  EXPECT_FALSE(s.proven);
  ASSERT_FALSE(s.failed.empty());
  EXPECT_GT(s.counterexamples, 0);
  for (const FailedBox& f : s.failed) EXPECT_LT((f.centre - (Vec(2) << 0.62, 0.37).finished()).norm(), 0.2);
}

// Parrilo's example (autonomous, g = 0, so b = 0 and the test is a_hi < 0): V = x^2 + y^2
// decreases on {V <= gamma}, gamma = 2.66673^2, and not beyond.
TEST(SoundVerifierTest, ParriloLevelProvenBelowAndRefutedAbove) {
  const Problem p = Problem::Default(std::make_shared<testing::ParriloSystem>());
  const QuadraticClf clf(Mat::Identity(2, 2), p.s_star);
  const ClfBoundedController u = ClfController(p, 0.5);
  const ClosedLoop loop(p, clf, u);
  const double gamma = 2.66673 * 2.66673;
  SoundVerifierOptions o;
  o.ball_radius = 0.05;
  o.min_half_width = 1e-3;
  EXPECT_TRUE(ProveDecrease(loop, 0.95 * gamma, o).proven);
  const SoundVerificationSummary above = ProveDecrease(loop, 1.05 * gamma, o);
  EXPECT_FALSE(above.proven);
  EXPECT_GT(above.counterexamples, 0);
}

}  // namespace
}  // namespace lyap
