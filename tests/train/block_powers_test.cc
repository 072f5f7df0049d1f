#include "train/losses/block_powers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/base/error.h"
#include "core/control/closed_loop.h"
#include "core/math/riccati.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "verify/grid/grid_verifier.h"

namespace lyap {
namespace {

using testing::LinearSystem;

ClfBoundedController Law(const Problem& p, double q1) {
  ClfControllerOptions o;
  o.q1 = Vec::Constant(p.m(), q1);
  o.q2 = Vec::Constant(p.m(), 1000.0);
  return ClfBoundedController(o, p.input_bounds, p.u_star);
}

SosClf NetworkOf(const Problem& p) {
  SosClfOptions o;
  o.hidden = {8};
  o.output_dim = 4;
  o.k = 0.0;
  return SosClf::Random(o, p.s_star, 3);
}

// Two double integrators with |u_i| <= 1 (two inputs) on [-1, 1]^4, s = (x_1, x_2, v_1, v_2).
Problem DoubleIntegratorPair() {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = 1.0;
  return Problem::Default(std::make_shared<LinearSystem>(A, B, 1.0, 1.0));
}

TEST(BlockPowersTest, DecoupledBlocksAreTheLinearisationsComponents) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const auto blocks_of = [&](const std::string& name) {
    return DecoupledBlocks(Linearize(Problem::Default(registry.Create(name, {}))).A);
  };
  using Blocks = std::vector<std::vector<int>>;
  // (x, y, theta, v_x, v_y, w): the horizontal chain and the vertical one.
  EXPECT_EQ(blocks_of("quadrotor2d"), (Blocks{{0, 2, 3, 5}, {1, 4}}));
  EXPECT_EQ(blocks_of("cartpole"), (Blocks{{0, 1, 2, 3}}));
  EXPECT_EQ(blocks_of("hcw"), (Blocks{{0, 1, 2, 3}}));
  EXPECT_EQ(blocks_of("pendulum"), (Blocks{{0, 1}}));
  EXPECT_EQ(DecoupledBlocks(Linearize(DoubleIntegratorPair()).A), (Blocks{{0, 2}, {1, 3}}));
  Mat A = Mat::Zero(5, 5);
  A(4, 0) = 2.0;  // one-way coupling joins a block too
  A(2, 3) = -1.0;
  EXPECT_EQ(DecoupledBlocks(A), (Blocks{{0, 4}, {1}, {2, 3}}));
}

// On the pair of double integrators the design's blocks are the two integrators, each form
// lives on its block and touches its faces, both are blended towards the box, and its
// level set holds more of Omega than any ellipsoid inside the box can (pi^2 / 32 in four
// dimensions), which fresh uniform points, not the design's, confirm: no violation below the
// faces' level and about the design's volume.
TEST(BlockPowersTest, DesignOnTwoDoubleIntegratorsBeatsEveryEllipsoid) {
  const Problem p = DoubleIntegratorPair();
  const ClfBoundedController law = Law(p, 0.5);
  const SosClf base = NetworkOf(p);
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(4, 4), Mat::Identity(2, 2));
  BlockPowersOptions o;
  o.check_points = 200000;
  o.switching_points = 4000;
  const BlockPowersDesign d = DesignBlockPowers(p, law, base, lqr.P, o);
  ASSERT_EQ(d.blocks.size(), 2u);
  ASSERT_EQ(d.forms.size(), 2u);
  EXPECT_GT(std::min(d.blends[0], d.blends[1]), 0.0);   // both blocks leave their LQR shape
  EXPECT_EQ(d.trials.size(), 2 * 2 * o.blends.size());  // blocks x paths x blends
  for (size_t k = 0; k < 2; ++k) {
    const std::vector<int>& block = d.blocks[k];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        const bool inside =
            std::count(block.begin(), block.end(), i) && std::count(block.begin(), block.end(), j);
        if (!inside) {
          EXPECT_EQ(d.forms[k](i, j), 0.0);
        }
      }
    const Mat Q = (Mat(2, 2) << d.forms[k](block[0], block[0]), d.forms[k](block[0], block[1]),
                   d.forms[k](block[1], block[0]), d.forms[k](block[1], block[1]))
                      .finished();
    const Vec inverse_diagonal = Q.inverse().diagonal();
    EXPECT_NEAR(std::min(1.0 / inverse_diagonal[0], 1.0 / inverse_diagonal[1]), 1.0, 1e-12);
  }
  EXPECT_LT((d.P - d.forms[0] - d.forms[1]).norm(), 1e-12);
  const double ellipsoid_bound = M_PI * M_PI / 32.0;
  EXPECT_GT(d.volume_fraction, ellipsoid_bound);
  EXPECT_GT(d.volume_fraction, 1.5 * d.start_fraction);

  SosClf clf(base.phi(), 0.0, p.s_star, d.P);
  clf.ScaleOutputLayer(0.0);
  clf.SetPriorPowers(PowerTerms(d.forms, o.power, o.weight, p.s_star));
  GridVerifierOptions fresh;
  UseSampledCheck(fresh, 400000, 77);
  const GridVerificationSummary s = GridVerifier(fresh).Verify(ClosedLoop(p, clf, law));
  EXPECT_TRUE(s.verified);
  EXPECT_NEAR(s.rho_outside_ball, s.min_v_boundary, 1e-5 * s.min_v_boundary);
  EXPECT_NEAR(s.roa_volume_sampled / p.domain.Volume(), d.volume_fraction, 0.01);
}

// With s* off Omega's centre (x_1 in [-0.4, 1]) the forms touch the nearer faces: V0 = sum_k
// (q_k + w q_k^p) is at least 1 + w on every face of Omega, so its level set at 1 + w lies
// inside Omega, which fresh points confirm.
TEST(BlockPowersTest, FormsTouchTheNearerFacesWhenSStarIsOffCentre) {
  Problem p = DoubleIntegratorPair();
  p.domain.lo[0] = -0.4;
  p.Validate();
  const ClfBoundedController law = Law(p, 0.5);
  const SosClf base = NetworkOf(p);
  BlockPowersOptions o;
  o.check_points = 100000;
  o.switching_points = 2000;
  const BlockPowersDesign d =
      DesignBlockPowers(p, law, base, DesignLqr(p, Mat::Identity(4, 4), Mat::Identity(2, 2)).P, o);
  ASSERT_EQ(d.forms.size(), 2u);
  SosClf clf(base.phi(), 0.0, p.s_star, d.P);
  clf.ScaleOutputLayer(0.0);
  clf.SetPriorPowers(PowerTerms(d.forms, o.power, o.weight, p.s_star));
  GridVerifierOptions fresh;
  UseSampledCheck(fresh, 200000, 78);
  const GridVerificationSummary s = GridVerifier(fresh).Verify(ClosedLoop(p, clf, law));
  EXPECT_GE(s.min_v_boundary, (1.0 + o.weight) * (1.0 - 1e-9));
  // The x_1 face at -0.4 is touched: V there comes down to 1 + w (within the search's reach).
  Vec face = Vec::Zero(4);
  face[0] = -0.4;
  double lowest = std::numeric_limits<double>::infinity();
  for (double v = -1.0; v <= 1.0; v += 1e-3) {
    face[2] = v;
    lowest = std::min(lowest, testing::EvaluateV(clf, face));
  }
  EXPECT_LT(lowest, (1.0 + o.weight) * 1.01);
}

// One block (the cart-pole's linearisation couples all four states): no powers, the start kept.
TEST(BlockPowersTest, OneBlockKeepsTheQuadratic) {
  const Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("cartpole", {}));
  const ClfBoundedController law = Law(p, 1.0);
  const Mat P = DesignLqr(p, Mat::Identity(4, 4), Mat::Identity(1, 1)).P;
  const BlockPowersDesign d = DesignBlockPowers(p, law, NetworkOf(p), P, {});
  EXPECT_EQ(d.blocks.size(), 1u);
  EXPECT_TRUE(d.forms.empty());
  EXPECT_EQ(d.P, P);
  EXPECT_EQ(d.checks, 0);
}

TEST(BlockPowersTest, BadOptionsAreRefused) {
  const Problem p = DoubleIntegratorPair();
  const ClfBoundedController law = Law(p, 0.5);
  const SosClf base = NetworkOf(p);
  const Mat P = Mat::Identity(4, 4);
  auto refused = [&](const BlockPowersOptions& o, const Mat& start) {
    EXPECT_THROW(DesignBlockPowers(p, law, base, start, o), InputError);
  };
  BlockPowersOptions o;
  o.power = 1;
  refused(o, P);
  o = {};
  o.weight = 0.0;
  refused(o, P);
  o = {};
  o.blends = {0.5, 1.5};
  refused(o, P);
  o = {};
  o.blends.clear();
  refused(o, P);
  o = {};
  o.check_points = 0;
  refused(o, P);
  o = {};
  o.switching_points = -1;
  refused(o, P);
  refused({}, Mat::Identity(3, 3));
  Mat indefinite = P;
  indefinite(2, 2) = -1.0;
  refused({}, indefinite);
}

}  // namespace
}  // namespace lyap
