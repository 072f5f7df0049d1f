#include <gtest/gtest.h>

#include <cmath>

#include "core/base/error.h"
#include "core/clf/quadratic_clf.h"
#include "core/math/riccati.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/loop/trainer.h"
#include "verify/grid/grid_verifier.h"
#include "verify/report/certificate_json.h"
#include "verify/search/ipopt_verifier.h"
#include "verify/verify_model.h"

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

// LSNNC's discrete-time criterion by the solver, on s' = A s with two inputs at zero and
// V = |s|^2, where V(s+) - V(s) + rate V(s) = s^T [(I + dt A)^T (I + dt A) - (1 - rate) I] s:
// the step change's gradient against central differences; a slow spiral that an Euler step
// of 0.5 s makes grow (largest at the corners, 0.1525 |s|^2 = 0.305) is refuted, and with a
// step of 0.01 s it is not.
TEST(IpoptVerifierTest, EulerStepSearchHasItsKnownAnswer) {
  Mat A(2, 2);
  A << -0.1, 1.0, -1.0, -0.1;
  const Problem p =
      Problem::Default(std::make_shared<testing::LinearSystem>(A, Mat::Identity(2, 2), 1.0, 10.0));
  const QuadraticClf clf(Mat::Identity(2, 2), p.s_star);
  const Mat K = (Mat(2, 2) << -0.3, 0.1, 0.2, -0.4).finished();
  const LqrController law(K, p.input_bounds, p.u_star);
  const ClosedLoop loop(p, clf, law);
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 10; ++trial) {
    const Vec s = testing::RandomPoint(p.domain, rng);
    Vec grad(2);
    const double value = loop.EulerStepChangeWithGradient(s.data(), 0.5, 0.01, grad.data());
    const Mat M = Mat::Identity(2, 2) + 0.5 * (A + K);
    EXPECT_NEAR(value, s.dot((M.transpose() * M - 0.99 * Mat::Identity(2, 2)) * s), 1e-12);
    for (int j = 0; j < 2; ++j) {
      const double fd = testing::CentralDifference(
          [&](const Vec& x) {
            Vec g(2);
            return loop.EulerStepChangeWithGradient(x.data(), 0.5, 0.01, g.data());
          },
          s, j, 1e-6);
      EXPECT_NEAR(grad[j], fd, 1e-7);
    }
  }
  const LqrController zero(Mat::Zero(2, 2), p.input_bounds, p.u_star);
  const ClosedLoop open(p, clf, zero);
  IpoptVerifierOptions o;
  o.grid_starts = 8;
  o.random_starts = 8;
  o.step_dt = 0.5;
  const IpoptVerificationSummary coarse = IpoptVerifier(o).Verify(open);
  EXPECT_TRUE(coarse.step_violation_found) << coarse.BriefReport();
  EXPECT_NEAR(coarse.max_step_change, 0.1525 * 2.0, 1e-6);
  EXPECT_FALSE(coarse.violation_found);  // V' = -0.2 |s|^2: lyap's verdict is not changed
  EXPECT_EQ(coarse.solves, 3 * 16);
  // Inside a small {V <= rho} the continuous-time searches stay there, and the step's search
  // still covers the whole domain (its maximum is at the corners).
  const IpoptVerificationSummary within = IpoptVerifier(o).Verify(open, 0.25);
  EXPECT_NEAR(within.max_step_change, 0.1525 * 2.0, 1e-6);
  EXPECT_LE(within.argmin_v.squaredNorm(), 0.25 * (1 + 1e-4));
  o.step_dt = 0.01;
  o.step_rate = 0.0018;
  const IpoptVerificationSummary fine = IpoptVerifier(o).Verify(open);
  EXPECT_FALSE(fine.step_violation_found) << fine.BriefReport();
  EXPECT_LT(fine.max_step_change, 0.0);
  o.step_rate = 1.0;
  EXPECT_THROW(IpoptVerifier{o}, InputError);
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

// A violation at the edge of {V <= rho}: the bump straddles the level set, so V' is largest
// on V = rho, which Ipopt meets only to its tolerance. Every optimum it reports lies in the set
// and Omega, with the objective's value there, so the comparison with a grid that claims that
// level (too coarse to see the bump) counts each violation as refuting the claim.
TEST(IpoptVerifierTest, ViolationsAtTheEdgeOfTheSetLieInsideIt) {
  const Vec center = (Vec(2) << 0.611, 0.371).finished();
  const double width = 0.05, beta = 3.0, radius = width * std::sqrt(std::log(beta));
  const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>(center, width, beta));
  const Model model(p, std::make_unique<QuadraticClf>(Mat::Identity(2, 2), p.s_star),
                    std::make_unique<LqrController>(Mat::Zero(1, 2), p.input_bounds, p.u_star));
  const ClosedLoop loop = model.closed_loop();
  const double rho = std::pow(center.norm() - radius / 2, 2);
  IpoptVerifierOptions o;
  o.seed_spacing = 0.02;
  const IpoptVerificationSummary s = IpoptVerifier(o).Verify(loop, rho);
  ASSERT_TRUE(s.violation_found) << s.BriefReport();
  size_t violations = 0;
  for (const LocalOptimum& opt : s.optima) {
    if (!opt.feasible) continue;
    double V = 0.0;
    const double vdot = BlockVdot(loop, opt.location, &V);
    EXPECT_LE(V, rho) << opt.objective << " at " << opt.location.transpose();
    EXPECT_TRUE(p.domain.Contains(opt.location));
    if (opt.objective != "max_vdot") continue;
    EXPECT_NEAR(vdot, opt.value, 1e-12);
    if (opt.violates) {
      ++violations;
      EXPECT_GE(vdot, 0.0);
      EXPECT_LT((opt.location - center).norm(), radius);
    }
  }
  EXPECT_GT(violations, 0u);

  GridVerificationSummary grid;
  grid.rho = rho;
  grid.spacing = Vec::Constant(2, 0.1);
  const VerifierComparison cmp = CompareVerifiers(model, grid, s);
  EXPECT_EQ(cmp.inside_roa.size(), violations);
  EXPECT_EQ(cmp.missed_by_grid.size(), violations);
}

// The bump's violating region is the ball |s - c| <= R = w sqrt(ln beta) (V = |s|^2, no input:
// V' = 2 |s|^2 (beta exp(-|s - c|^2 / w^2) - 1)), whose lowest V is (|c| - R)^2. From a
// violating start Ipopt finds that bottom; from none there is nothing.
TEST(IpoptVerifierTest, LowestViolatingVFindsTheBottomOfAViolatingRegion) {
  const Vec center = (Vec(3) << 0.5, 0.3, -0.2).finished();
  const double w = 0.05, beta = 20.0, R = w * std::sqrt(std::log(beta));
  const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>(center, w, beta));
  const QuadraticClf clf(Mat::Identity(3, 3), p.s_star);
  const LqrController zero(Mat::Zero(1, 3), p.input_bounds, p.u_star);
  const ClosedLoop loop(p, clf, zero);
  const double bottom = std::pow(center.norm() - R, 2);
  const IpoptVerifierOptions o;
  Mat starts(3, 2);
  starts.col(0) = center;
  starts.col(1) = center + Vec::Constant(3, 0.02);
  const double lowest = LowestViolatingV(loop, starts, o);
  EXPECT_LT(lowest, center.squaredNorm() - 0.05);  // well below the starts
  EXPECT_NEAR(lowest, bottom, 1e-4 * bottom);
  EXPECT_GE(lowest, bottom * (1 - 1e-6));  // never below the true bottom
  EXPECT_EQ(LowestViolatingV(loop, Mat(3, 0), o), std::numeric_limits<double>::infinity());
  EXPECT_THROW(LowestViolatingV(loop, Mat::Zero(2, 1), o), InputError);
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

// `lyap verify --verifier both` (VerifyModel): a bump of width 0.03 at (0.55, 0.35), V' > 0
// there, lies between the points of a grid of spacing 0.1, so the grid verifies V = |s|^2 on
// its level; the solver finds the bump inside that set. The grid's verdict is labelled as
// such, and the last line, the certificate and the result all say NOT verified. Without the
// bump (beta = 0) both agree and the last line says so.
TEST(VerifyModelTest, BothEndsWithTheVerdictOfBothVerifiers) {
  for (const double beta : {3.0, 0.0}) {
    const Vec c = (Vec(2) << 0.55, 0.35).finished();
    const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>(c, 0.03, beta));
    const Model model(p, std::make_unique<QuadraticClf>(Mat::Identity(2, 2), p.s_star),
                      std::make_unique<LqrController>(Mat::Zero(1, 2), p.input_bounds, p.u_star));
    VerifyModelOptions o;
    o.verifier = GridOrSolver::kBoth;
    o.grid.spacing = 0.1;
    o.grid.random_points = 0;
    const ModelVerification v = VerifyModel(model, o);
    const std::string& text = v.report;
    EXPECT_NE(text.find("grid check: ROA VERIFIED by the dense grid"), std::string::npos) << text;
    EXPECT_EQ(text.find("certificate: ROA VERIFIED by the dense grid (spacing"), std::string::npos);
    const std::string last = text.substr(text.rfind('\n', text.size() - 2) + 1);
    if (beta > 0) {
      EXPECT_FALSE(v.verified) << text;
      EXPECT_EQ(v.certificate.at("verified"), false);
      EXPECT_EQ(last, "certificate: ROA NOT VERIFIED: the solver refutes the dense grid's ROA\n")
          << text;
    } else {
      EXPECT_TRUE(v.verified) << text;
      EXPECT_EQ(v.certificate.at("verified"), true);
      EXPECT_EQ(last,
                "certificate: ROA VERIFIED by the dense grid, and the solver found no violation "
                "inside it\n")
          << text;
    }
  }
}

}  // namespace
}  // namespace lyap
