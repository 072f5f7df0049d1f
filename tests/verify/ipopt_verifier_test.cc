#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/clf/quadratic_clf.h"
#include "core/math/riccati.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/loop/trainer.h"
#include "verify/grid/grid_verifier.h"
#include "verify/search/ipopt_verifier.h"

namespace lyap {
namespace {

double BlockVdot(const ClosedLoop& loop, const Vec& s, double* V_out = nullptr) {
  auto ws = loop.CreateWorkspace(1);
  Vec V(1), V_dot(1);
  loop.EvaluateBlock(s, V, V_dot, ws);
  if (V_out) *V_out = V[0];
  return V_dot[0];
}

TEST(IpoptVerifierTest, KnownGoodClfHasNoViolation) {
  const Model m = testing::LinearLqrModel();
  const IpoptVerificationSummary s = IpoptVerifier({}).Verify(m.closed_loop());
  EXPECT_FALSE(s.violation_found) << s.BriefReport();
  EXPECT_LT(s.max_vdot, 0.0);
  EXPECT_GT(s.min_v, 0.0);
  EXPECT_EQ(s.solves, 2 * (32 + 32));
  EXPECT_EQ(s.failed_solves, 0) << s.BriefReport();
  // The best maximum is at least the worst V' of the seed grid (spacing 0.02) around s*.
  GridVerifierOptions g;
  g.spacing = 0.02;
  g.random_points = 0;
  EXPECT_GE(s.max_vdot, GridVerifier(g).Verify(m.closed_loop()).max_vdot - 1e-12);
}

// A violation of radius ~0.0105 between the points of a 0.02 grid: the grid misses it, the
// solver started from the seed grid's least-decaying cell climbs into it.
TEST(IpoptVerifierTest, FindsViolationBetweenGridPoints) {
  const Vec center = (Vec(2) << 0.611, 0.371).finished();
  const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>(center, 0.01, 3.0));
  const QuadraticClf clf(Mat::Identity(2, 2), p.s_star);
  const LqrController zero(Mat::Zero(1, 2), p.input_bounds, p.u_star);
  const ClosedLoop loop(p, clf, zero);
  GridVerifierOptions g;
  g.spacing = 0.02;
  g.random_points = 0;
  EXPECT_TRUE(GridVerifier(g).Verify(loop).domain_verified);  // the grid sees nothing

  IpoptVerifierOptions o;
  o.seed_spacing = 0.02;
  const IpoptVerificationSummary s = IpoptVerifier(o).Verify(loop);
  EXPECT_TRUE(s.violation_found) << s.BriefReport();
  EXPECT_GT(s.max_vdot, 0.0);
  EXPECT_LT((s.argmax_vdot - center).norm(), 0.01);
  // The reported maximum is re-evaluated independently.
  EXPECT_NEAR(BlockVdot(loop, s.argmax_vdot), s.max_vdot, 1e-12);
  for (const LocalOptimum& opt : s.optima)
    if (opt.violates) {
      EXPECT_EQ(opt.objective, "max_vdot");
      EXPECT_GE(BlockVdot(loop, opt.location), 0.0);
    }
}

// On a neural CLF with the CLF controller: every reported value is what the closed loop
// gives at the reported point, inside the region and the sublevel constraint.
TEST(IpoptVerifierTest, ReportsConsistentOptimaOnNeuralClf) {
  const Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("pendulum", {}));
  TrainerOptions t;
  t.sos.network.hidden = {16, 16};
  t.sos.network.output_dim = 8;
  const Model model = Trainer(t).InitialModel(p);
  const ClosedLoop loop = model.closed_loop();
  IpoptVerifierOptions o;
  o.grid_starts = 8;
  o.random_starts = 8;
  const double rho = 2.0;
  const IpoptVerificationSummary s = IpoptVerifier(o).Verify(loop, rho);
  EXPECT_EQ(s.solves, 32);
  for (const LocalOptimum& opt : s.optima) {
    if (!opt.feasible) continue;
    double V = 0.0;
    const double V_dot = BlockVdot(loop, opt.location, &V);
    EXPECT_NEAR(opt.value, opt.objective == "max_vdot" ? V_dot : V,
                1e-9 * (1 + std::abs(opt.value)));
    EXPECT_LE(V, rho * (1 + 1e-6));
    EXPECT_TRUE(p.domain.Contains(opt.location));
  }
}

TEST(IpoptVerifierTest, RejectsBadOptions) {
  IpoptVerifierOptions o;
  o.grid_starts = 0;
  o.random_starts = 0;
  EXPECT_THROW(IpoptVerifier{o}, InputError);
  o.random_starts = 4;
  o.exclusion_radius = -1;
  EXPECT_THROW(IpoptVerifier{o}, InputError);
}

}  // namespace
}  // namespace lyap
