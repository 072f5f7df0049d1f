#include "train/losses/block_powers.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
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

// The design's prior without the network (its output layer zeroed; the network's k is 0).
SosClf PriorAlone(const SosClf& base, const Problem& p, const BlockPowersDesign& d,
                  const BlockPowersOptions& o) {
  SosClf network_zero = base;
  network_zero.ScaleOutputLayer(0.0);
  return WithBlockPowerPrior(network_zero, p.s_star, d.P, d.forms, o.power, o.weight);
}

// The sampled check of that prior on fresh points, not the design's.
GridVerificationSummary FreshCheckOfThePriorAlone(const Problem& p, const Controller& law,
                                                  const SosClf& base, const BlockPowersDesign& d,
                                                  const BlockPowersOptions& o, int64_t points,
                                                  uint64_t seed) {
  GridVerifierOptions fresh;
  UseSampledCheck(fresh, points, seed);
  return GridVerifier(fresh).Verify(ClosedLoop(p, PriorAlone(base, p, d, o), law));
}

// Two double integrators with |u_i| <= 1 (two inputs) on [-1, 1]^4, s = (x_1, x_2, v_1, v_2).
Problem DoubleIntegratorPair(double input_gain = 1.0) {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = input_gain;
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

// On the pair of double integrators the design's blocks are the two integrators, each
// block's forms live on it, both blocks leave their start, and its level set holds more of
// Omega than any ellipsoid inside the box can (pi^2 / 32 in four dimensions), which fresh
// uniform points, not the design's, confirm: no violation below the faces' level and about
// the design's volume.
TEST(BlockPowersTest, DesignOnTwoDoubleIntegratorsBeatsEveryEllipsoid) {
  const Problem p = DoubleIntegratorPair();
  const ClfBoundedController law = Law(p, 0.5);
  const SosClf base = NetworkOf(p);
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(4, 4), Mat::Identity(2, 2));
  BlockPowersOptions o;
  o.check_points = 200000;
  o.switching_starts = 40000;
  const BlockPowersDesign d = DesignBlockPowers(p, law, base, lqr.P, o);
  ASSERT_EQ(d.blocks.size(), 2u);
  ASSERT_EQ(d.shapes.size(), 2u);
  ASSERT_FALSE(d.forms.empty());
  for (const BlockShape& shape : d.shapes) EXPECT_NE(shape.kind, BlockShape::kStart);
  // The start, then per block every decay (all feasible here), every horizon and every
  // driven ellipsoid (feasible: v drives x).
  EXPECT_EQ(d.trials.size(), 1 + 2 * (o.decays.size() + o.horizons.size() +
                                      o.driven_bound_shares.size() * o.driven_look_aheads.size()));
  for (const Mat& form : d.forms) {
    const int block = form(0, 0) != 0.0 || form(2, 2) != 0.0 ? 0 : 1;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        if (!std::count(d.blocks[block].begin(), d.blocks[block].end(), i) ||
            !std::count(d.blocks[block].begin(), d.blocks[block].end(), j)) {
          EXPECT_EQ(form(i, j), 0.0);
        }
  }
  EXPECT_EQ(Eigen::LLT<Mat>(d.P).info(), Eigen::Success);
  const double ellipsoid_bound = M_PI * M_PI / 32.0;
  EXPECT_GT(d.volume_fraction, ellipsoid_bound);
  EXPECT_GT(d.volume_fraction, 1.5 * d.start_fraction);

  const GridVerificationSummary s = FreshCheckOfThePriorAlone(p, law, base, d, o, 400000, 77);
  EXPECT_TRUE(s.verified);
  EXPECT_NEAR(s.rho_outside_ball, s.min_v_boundary, 1e-5 * s.min_v_boundary);
  EXPECT_NEAR(s.roa_volume_sampled / p.domain.Volume(), d.volume_fraction, 0.01);
}

// With a strong input (v_i' = 40 u_i) each velocity is nearly free: the position with the
// velocity as a bounded input keeps all of |x_i| <= 1, and the driven ellipsoid's level set is
// near the hexagon |x_i + tau v_i| <= 1, |x_i| <= 1, |v_i| <= 1 (tau = 6 / 40 s: 96 % of the
// square, computed), which no ellipsoid reaches, nor the look-ahead hexagon of the shortest
// horizon tried (h = 0.35: 91 %). The design takes it for both blocks, and fresh points
// confirm its volume.
TEST(BlockPowersTest, StrongInputsChooseTheDrivenEllipsoid) {
  const Problem p = DoubleIntegratorPair(40.0);
  const ClfBoundedController law = Law(p, 0.5);
  const SosClf base = NetworkOf(p);
  BlockPowersOptions o;
  o.check_points = 100000;
  o.switching_starts = 20000;
  o.driven_look_aheads = {6.0};
  o.power = 12;
  o.weight = 100.0;
  o.decays = {0.1};
  o.horizons = {0.35};
  const BlockPowersDesign d =
      DesignBlockPowers(p, law, base, DesignLqr(p, Mat::Identity(4, 4), Mat::Identity(2, 2)).P, o);
  ASSERT_EQ(d.shapes.size(), 2u);
  for (const BlockShape& shape : d.shapes) {
    EXPECT_EQ(shape.kind, BlockShape::kDrivenEllipsoid);
    EXPECT_EQ(shape.look_ahead, 6.0);
  }
  // Per block the driven ellipsoid's forms: its ellipsoid and the faces of x and v.
  EXPECT_EQ(d.forms.size(), 6u);
  EXPECT_EQ(Eigen::LLT<Mat>(d.P).info(), Eigen::Success);
  double best_other = 0.0;
  for (const BlockPowersDesign::Trial& trial : d.trials)
    if (std::none_of(trial.shapes.begin(), trial.shapes.end(),
                     [](const BlockShape& s) { return s.kind == BlockShape::kDrivenEllipsoid; }))
      best_other = std::max(best_other, trial.fraction);
  EXPECT_GT(d.volume_fraction, 0.85);
  EXPECT_GT(d.volume_fraction, best_other + 0.05);
  const GridVerificationSummary s = FreshCheckOfThePriorAlone(p, law, base, d, o, 200000, 79);
  EXPECT_TRUE(s.verified);
  EXPECT_NEAR(s.roa_volume_sampled / p.domain.Volume(), d.volume_fraction, 0.01);
}

// The look-ahead rows of a double integrator (z' = v, v' = u): the faces z and v, and
// z + h v for the position (relative degree 2); of a triple chain x' = y, y' = -2 w, w' = u:
// x + h y - h^2 w, y - 2 h w and the faces; a state the input never reaches gets its face only.
TEST(BlockPowersTest, LookAheadRowsFollowTheRelativeDegree) {
  const Mat A2 = (Mat(2, 2) << 0, 1, 0, 0).finished();
  const Mat B2 = (Mat(2, 1) << 0, 1).finished();
  const std::vector<Vec> rows = LookAheadRows(A2, B2, 0.3);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], Vec::Unit(2, 0));
  EXPECT_NEAR((rows[1] - Vec((Vec(2) << 1, 0.3).finished())).norm(), 0.0, 1e-15);
  EXPECT_EQ(rows[2], Vec::Unit(2, 1));

  const Mat A3 = (Mat(3, 3) << 0, 1, 0, 0, 0, -2, 0, 0, 0).finished();
  const Mat B3 = (Mat(3, 2) << 0, 0, 0, 0, 1, 0.5).finished();  // two inputs
  const double h = 0.4;
  const std::vector<Vec> chain = LookAheadRows(A3, B3, h);
  ASSERT_EQ(chain.size(), 5u);
  EXPECT_NEAR((chain[1] - Vec((Vec(3) << 1, h, -h * h).finished())).norm(), 0.0, 1e-15);
  EXPECT_NEAR((chain[3] - Vec((Vec(3) << 0, 1, -2 * h).finished())).norm(), 0.0, 1e-15);
  EXPECT_EQ(chain[4], Vec::Unit(3, 2));

  // With A = 0 the input never reaches the first state: both states get their faces only.
  const std::vector<Vec> free_rows = LookAheadRows(Mat::Zero(2, 2), B2, 0.5);
  ASSERT_EQ(free_rows.size(), 2u);
  EXPECT_EQ(free_rows[0], Vec::Unit(2, 0));
  EXPECT_EQ(free_rows[1], Vec::Unit(2, 1));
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
  o.switching_starts = 20000;
  const BlockPowersDesign d =
      DesignBlockPowers(p, law, base, DesignLqr(p, Mat::Identity(4, 4), Mat::Identity(2, 2)).P, o);
  ASSERT_FALSE(d.forms.empty());
  const SosClf clf = PriorAlone(base, p, d, o);
  const GridVerificationSummary s = FreshCheckOfThePriorAlone(p, law, base, d, o, 200000, 78);
  EXPECT_GE(s.min_v_boundary, (1.0 + o.weight) * (1.0 - 1e-9));
  // The x_1 face at -0.4 is touched: V there comes down to about 1 + w (the other forms of
  // the block, a look-ahead slab say, add a little; forms scaled to a farther face would
  // leave V far above it, to a nearer one below it).
  Vec face = Vec::Zero(4);
  face[0] = -0.4;
  double lowest = std::numeric_limits<double>::infinity();
  for (double v = -1.0; v <= 1.0; v += 1e-3) {
    face[2] = v;
    lowest = std::min(lowest, testing::EvaluateV(clf, face));
  }
  EXPECT_LT(lowest, (1.0 + o.weight) * 1.05);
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
  o.decays = {0.05, -0.1};
  refused(o, P);
  o = {};
  o.horizons = {0.0};
  refused(o, P);
  o = {};
  o.horizons = {std::numeric_limits<double>::quiet_NaN()};
  refused(o, P);
  o = {};
  o.driven_bound_shares = {1.5};
  refused(o, P);
  o = {};
  o.driven_look_aheads = {-1.0};
  refused(o, P);
  o = {};
  o.driven_decay = std::numeric_limits<double>::quiet_NaN();
  refused(o, P);
  o = {};
  o.check_points = 0;
  refused(o, P);
  o = {};
  o.switching_starts = -1;
  refused(o, P);
  refused({}, Mat::Identity(3, 3));
  Mat indefinite = P;
  indefinite(2, 2) = -1.0;
  refused({}, indefinite);
}

}  // namespace
}  // namespace lyap
