#include <gtest/gtest.h>

#include "core/clf/quadratic_clf.h"
#include "core/math/riccati.h"
#include "tests/test_utilities.h"
#include "verify/grid/grid_verifier.h"
#include "verify/search/level_set.h"

namespace lyap {
namespace {

// For V = s^T P s on a box [-1, 1]^2, min V on the boundary is min_i 1 / (P^-1)_ii.
TEST(LevelSetTest, QuadraticClfOfALinearSystem) {
  const Model m = testing::LinearLqrModel();
  const ClosedLoop loop = m.closed_loop();
  const Mat Pinv = testing::RiccatiP(m).inverse();
  const double exact = std::min(1.0 / Pinv(0, 0), 1.0 / Pinv(1, 1));
  LevelSetOptions o;
  o.solver.grid_starts = 8;
  o.solver.random_starts = 8;
  Vec where;
  EXPECT_NEAR(MinimumOfVOnBoundary(loop, o, &where), exact, 1e-9 * exact);
  const LevelSetSummary s = FindLevelSet(loop, o);
  EXPECT_TRUE(s.violation_free);
  EXPECT_NEAR(s.rho, exact, 2e-6 * exact);
  EXPECT_LT(s.rho, exact);
  EXPECT_EQ(s.rounds, 1);  // the boundary level itself is violation-free
  // The grid's rho agrees to its resolution (it sees the boundary minimum from above).
  GridVerifierOptions g;
  g.spacing = 0.005;
  g.random_points = 0;
  const double grid_rho = GridVerifier(g).Verify(loop).rho;
  EXPECT_NEAR(grid_rho, s.rho, 1e-3 * s.rho);
}

// Parrilo's example: bisection on rho with the solver's searches recovers gamma = 2.66673^2
// from below (to the bisection tolerance), and the grid's rho lies just above it.
TEST(LevelSetTest, ParriloExample) {
  const Problem p = Problem::Default(std::make_shared<testing::ParriloSystem>());
  const QuadraticClf clf(Mat::Identity(2, 2), p.s_star);
  const LqrController none(Mat::Zero(1, 2), p.input_bounds, p.u_star);
  const ClosedLoop loop(p, clf, none);
  const double gamma = 2.66673 * 2.66673;
  LevelSetOptions o;
  o.solver.local_boxes = false;  // climb the whole sublevel set
  o.solver.grid_starts = 8;
  o.solver.random_starts = 4;
  const LevelSetSummary s = FindLevelSet(loop, o);
  EXPECT_NEAR(s.boundary_min_v, 16.0, 1e-9);
  EXPECT_NEAR(s.rho, gamma, 1e-3 * gamma) << s.BriefReport();
  EXPECT_LE(s.rho, gamma * (1 + 1e-5)) << s.BriefReport();  // from below
  // The grid (spacing 0.01) gives rho below the lowest violating grid point: near gamma.
  GridVerifierOptions g;
  g.spacing = 0.01;
  g.random_points = 0;
  const GridVerificationSummary grid = GridVerifier(g).Verify(loop);
  EXPECT_NEAR(grid.rho, gamma, 1e-2 * gamma);
  EXPECT_GE(grid.rho, gamma * (1 - 1e-6));  // a grid can only overestimate it
}

}  // namespace
}  // namespace lyap
