#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "core/base/error.h"
#include "core/clf/quadratic_clf.h"
#include "core/math/riccati.h"
#include "tests/test_utilities.h"
#include "verify/grid/boundary_minimum.h"
#include "verify/grid/contour_area.h"
#include "verify/grid/grid_verifier.h"

namespace lyap {
namespace {

GridVerificationSummary VerifyOnGrid(const ClosedLoop& loop, double spacing, int threads = 0,
                                     int64_t max_cex = 100000, int64_t random_points = 0) {
  GridVerifierOptions o;
  o.random_points = random_points;
  o.spacing = spacing;
  o.threads = threads;
  o.max_counterexamples = max_cex;
  return GridVerifier(o).Verify(loop);
}

// V = |s|^2 without feedback (every input at u*) on `system`'s 2-D box, checked with `o`.
GridVerificationSummary VerifyUnitQuadratic(std::shared_ptr<const ControlAffineSystem> system,
                                            const GridVerifierOptions& o) {
  const Problem p = Problem::Default(std::move(system));
  const QuadraticClf clf(Mat::Identity(2, 2), p.s_star);
  const LqrController zero(Mat::Zero(p.m(), 2), p.input_bounds, p.u_star);
  return GridVerifier(o).Verify(ClosedLoop(p, clf, zero));
}

// The same on a 0.01 grid with no random points, the overlooked ball and the disc criterion as
// given.
GridVerificationSummary VerifyUnitQuadratic(std::shared_ptr<const ControlAffineSystem> system,
                                            double overlooked_radius, double disc_outer_radius) {
  GridVerifierOptions o;
  o.spacing = 0.01;
  o.random_points = 0;
  o.overlooked_radius = overlooked_radius;
  o.disc_outer_radius = disc_outer_radius;
  return VerifyUnitQuadratic(std::move(system), o);
}

// V = |s|^2 without feedback on a 2-D system whose drift has a planted bump at `center`
// (testing::BumpSystem): V' > 0 there.
struct PlantedBump {
  PlantedBump(const Vec& center, double width, double height)
      : problem(Problem::Default(std::make_shared<testing::BumpSystem>(center, width, height))),
        clf(Mat::Identity(2, 2), problem.s_star),
        zero(Mat::Zero(1, 2), problem.input_bounds, problem.u_star),
        loop(problem, clf, zero) {}
  Problem problem;
  QuadraticClf clf;
  LqrController zero;
  ClosedLoop loop;
};

TEST(GridVerifierTest, CertifiesKnownGoodQuadraticClf) {
  const Model c = testing::LinearLqrModel();
  const ClosedLoop loop = c.closed_loop();
  const GridVerificationSummary s = VerifyOnGrid(loop, 0.005);
  EXPECT_TRUE(s.verified) << s.BriefReport();
  EXPECT_TRUE(s.domain_verified);
  EXPECT_EQ(s.violations, 0);
  EXPECT_TRUE(s.equilibrium_on_grid);
  EXPECT_EQ(s.points_checked, 401 * 401 - 1);
  EXPECT_LT(s.max_vdot, 0.0);
  // rho: min of s^T P s on the box faces is min_i 1 / (P^-1)_ii; the grid sees it from above
  // within its resolution.
  const Mat& P = testing::RiccatiP(c);
  const Mat Pinv = P.inverse();
  const double rho_exact = std::min(1.0 / Pinv(0, 0), 1.0 / Pinv(1, 1));
  EXPECT_GE(s.rho, rho_exact * (1 - 1e-5));
  EXPECT_LT(s.rho, rho_exact * (1 + 1e-3));
  // Area of the ellipse {s^T P s <= rho} is pi rho / sqrt(det P); cell count within 1 %.
  const double area = M_PI * s.rho / std::sqrt(P.determinant());
  EXPECT_NEAR(s.roa_area, area, 0.01 * area);
  EXPECT_NEAR(s.roa_area_contour, area, 1e-3 * area);  // the contour is far more accurate
  // The sampled volume's 95 % interval holds the true area.
  const GridVerificationSummary sampled = VerifyOnGrid(loop, 0.005, 0, 100000, 200000);
  EXPECT_LE(sampled.roa_volume_ci_lo, area);
  EXPECT_GE(sampled.roa_volume_ci_hi, area);
  EXPECT_LT(sampled.roa_volume_ci_hi - sampled.roa_volume_ci_lo, 0.05 * area);
  EXPECT_NEAR(s.roa_fraction, s.roa_area / 4.0, 1e-12);
}

// s' = (|s|^2 - R^2)(|s|^2 - r0^2) s on [-1, 1]^2: V = |s|^2 decreases exactly on the annulus
// r0 < |s| < R, and rises inside the ball and in the box's corners.
class AnnulusSystem final : public testing::CubeTestSystem<AnnulusSystem> {
 public:
  AnnulusSystem(double r0, double R) : CubeTestSystem(2, 1, 1.0, 1.0), r0_(r0), R_(R) {}
  std::string name() const override { return "annulus"; }
  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    const T r2 = s[0] * s[0] + s[1] * s[1];
    const T k = (r2 - R_ * R_) * (r2 - r0_ * r0_);
    f[0] = k * s[0];
    f[1] = k * s[1];
    g[0] = T(0.0);
    g[1] = T(1.0);
  }

 private:
  double r0_, R_;
};

// NLC's own criterion (V >= 0, V' <= 0 on r0 <= |s| <= R) accepts a CLF valid only on that
// disc; lyap's (the whole box outside the ball) rejects it, and a larger disc fails with
// counterexamples inside it.
TEST(GridVerifierTest, DiscCriterionAcceptsACertificateValidOnlyOnItsDisc) {
  const auto annulus = std::make_shared<AnnulusSystem>(0.2, 0.9);
  const GridVerificationSummary s = VerifyUnitQuadratic(annulus, 0.2, 0.85);
  EXPECT_TRUE(s.disc_verified);
  EXPECT_EQ(s.disc_violations, 0);
  EXPECT_GT(s.disc_points, 10000);
  EXPECT_FALSE(s.domain_verified_outside_ball);  // the corners
  EXPECT_GT(s.violations - s.ball_violations, 0);

  const GridVerificationSummary wide = VerifyUnitQuadratic(annulus, 0.2, 1.0);
  EXPECT_FALSE(wide.disc_verified);
  ASSERT_GT(wide.disc_counterexamples.cols(), 0);
  EXPECT_EQ(wide.disc_counterexamples.cols(), wide.disc_violations);
  for (long j = 0; j < wide.disc_counterexamples.cols(); ++j) {
    const double r = wide.disc_counterexamples.col(j).norm();
    EXPECT_GE(r, 0.9 - 1e-9);
    EXPECT_LE(r, 1.0 + 1e-12);
  }
  EXPECT_THROW(VerifyUnitQuadratic(annulus, 0.2, 0.1), InputError);            // inside the ball
  const GridVerificationSummary off = VerifyUnitQuadratic(annulus, 0.2, 0.0);  // not stated
  EXPECT_FALSE(off.disc_verified);
  EXPECT_EQ(off.disc_points, 0);
}

// LSNNC's discrete-time criterion, V(s + dt s') - V(s) < -rate V(s), on s' = A s with two
// inputs left at zero and V = |s|^2, where it reads (I + dt A)^T (I + dt A) < (1 - rate) I.
GridVerificationSummary VerifyEulerStep(const Mat& A, double dt, double rate) {
  GridVerifierOptions o;
  o.spacing = 0.02;
  o.random_points = 1000;
  o.step_dt = dt;
  o.step_rate = rate;
  return VerifyUnitQuadratic(
      std::make_shared<testing::LinearSystem>(A, Mat::Identity(2, 2), 1.0, 10.0), o);
}

TEST(GridVerifierTest, EulerStepCriterionHasItsKnownAnswer) {
  // A = -I, dt = 0.1: |s+|^2 = 0.81 |s|^2, so the criterion holds exactly for rate < 0.19.
  const Mat contracting = -Mat::Identity(2, 2);
  const GridVerificationSummary holds = VerifyEulerStep(contracting, 0.1, 0.18);
  EXPECT_TRUE(holds.step_domain_verified);
  EXPECT_EQ(holds.step_violations, 0);
  // -0.01 |s|^2: largest at the checked point nearest s*.
  EXPECT_LT(holds.max_step_change, 0.0);
  EXPECT_GT(holds.max_step_change, -0.01 * 0.02 * 0.02 * (1 + 1e-9));
  EXPECT_NEAR(holds.step_rho, 1.0, 1e-5);  // the largest level inside [-1, 1]^2
  EXPECT_NEAR(holds.step_roa_area, holds.roa_area, 1e-12);
  const GridVerificationSummary fails = VerifyEulerStep(contracting, 0.1, 0.2);
  EXPECT_FALSE(fails.step_domain_verified);
  EXPECT_FALSE(fails.step_verified);
  EXPECT_LT(fails.step_rho, 0.02 * 0.02);  // below the nearest violating point: holds only s*
  EXPECT_EQ(fails.step_violations,
            fails.points_checked + fails.random_points_checked + fails.boundary_points_checked);
  ASSERT_GT(fails.step_counterexamples.cols(), 0);
  EXPECT_TRUE(fails.domain_verified);  // lyap's continuous-time verdict is not changed

  // A slow spiral: V' = -0.2 |s|^2 holds in continuous time, but an Euler step of 0.5 s
  // grows |s|^2 by 0.95^2 + 0.25 = 1.1525; a step of 0.01 s shrinks it by 0.998101.
  Mat spiral(2, 2);
  spiral << -0.1, 1.0, -1.0, -0.1;
  const GridVerificationSummary coarse = VerifyEulerStep(spiral, 0.5, 0.0);
  EXPECT_TRUE(coarse.domain_verified);
  EXPECT_FALSE(coarse.step_domain_verified);
  EXPECT_NEAR(coarse.max_step_change, 0.1525 * 2.0, 1e-9);  // at the corners, |s|^2 = 2
  EXPECT_TRUE(VerifyEulerStep(spiral, 0.01, 0.0018).step_domain_verified);
  EXPECT_FALSE(VerifyEulerStep(spiral, 0.01, 0.002).step_domain_verified);
  // Not asked: not checked.
  const GridVerificationSummary off = VerifyEulerStep(spiral, 0.0, 0.0);
  EXPECT_FALSE(off.step_domain_verified);
  EXPECT_EQ(off.step_violations, 0);
  EXPECT_THROW(VerifyEulerStep(spiral, -0.1, 0.0), InputError);
  EXPECT_THROW(VerifyEulerStep(spiral, 0.1, 1.0), InputError);
}

// A violation narrower than the grid's spacing (a bump of width 0.004 centred between grid
// points) is missed by the grid and found when its centre is given as an extra point: counted
// among the violations and returned as a counterexample, lowering rho, not counted in the area.
TEST(GridVerifierTest, GivenExtraPointsAreCheckedButNotCounted) {
  const Vec center = (Vec(2) << 0.55, 0.35).finished();
  const auto bump = std::make_shared<testing::BumpSystem>(center, 0.004, 2.0);
  GridVerifierOptions o;
  o.spacing = 0.1;
  o.random_points = 0;
  const GridVerificationSummary missed = VerifyUnitQuadratic(bump, o);
  EXPECT_TRUE(missed.domain_verified);
  EXPECT_EQ(missed.extra_points_checked, 0);
  o.extra_points = Mat(2, 2);
  o.extra_points << center[0], -0.5,  //
      center[1], 0.5;
  const GridVerificationSummary found = VerifyUnitQuadratic(bump, o);
  EXPECT_EQ(found.extra_points_checked, 2);
  EXPECT_EQ(found.violations, 1);
  ASSERT_EQ(found.counterexamples.cols(), 1);
  EXPECT_EQ(found.counterexamples.col(0), center);
  EXPECT_LT(found.rho, center.squaredNorm());
  EXPECT_LT(found.roa_area, missed.roa_area);
  // At the same level the area is the grid's count alone.
  GridVerifierOptions capped = o;
  capped.extra_points = Mat();
  capped.max_rho = found.rho;
  EXPECT_EQ(VerifyUnitQuadratic(bump, capped).roa_area, found.roa_area);
  o.extra_points = Mat::Zero(3, 1);
  EXPECT_THROW(VerifyUnitQuadratic(bump, o), InputError);
}

// A "fake" certificate in the sense of the paper's Fig. 4: V = |s|^2 rises in a bump of
// width 0.05 at s* itself, so it is a Lyapunov function only outside a ball. NLC-style
// verification with an overlooked ball of radius 0.1 passes; the whole domain does not.
TEST(GridVerifierTest, OverlookedBallFlagsACertificateThatHoldsOnlyOutsideIt) {
  const auto bump = std::make_shared<testing::BumpSystem>(Vec::Zero(2), 0.05, 2.0);
  const GridVerificationSummary ball = VerifyUnitQuadratic(bump, 0.1, 0.0);
  // V' > 0 exactly where |s| < 0.05 sqrt(ln 2) = 0.0416: all inside the ball.
  EXPECT_GT(ball.ball_violations, 0);
  EXPECT_EQ(ball.ball_violations, ball.violations);
  EXPECT_TRUE(ball.verified_outside_ball);
  EXPECT_TRUE(ball.domain_verified_outside_ball);
  EXPECT_NEAR(ball.rho_outside_ball, 1.0, 1e-5);        // min V on the faces of [-1, 1]^2
  EXPECT_NEAR(ball.roa_area_outside_ball, M_PI, 0.02);  // the unit disk
  EXPECT_FALSE(ball.verified);  // what is really shown: nothing beyond s* itself
  EXPECT_FALSE(ball.domain_verified);
  EXPECT_LT(ball.rho, 0.0416 * 0.0416);
  // Without a ball the plain verdict is the same and the outside-ball claim coincides with it.
  const GridVerificationSummary plain = VerifyUnitQuadratic(bump, 0.0, 0.0);
  EXPECT_EQ(plain.ball_violations, 0);
  EXPECT_EQ(plain.rho, ball.rho);
  EXPECT_EQ(plain.violations, ball.violations);
  EXPECT_EQ(plain.verified_outside_ball, plain.verified);
  EXPECT_EQ(plain.rho_outside_ball, plain.rho);
  EXPECT_THROW(VerifyUnitQuadratic(bump, -1.0, 0.0), InputError);
}

// A verdict lowered from its kept data equals a fresh verification capped at that level,
// on a grid with random points and on the sampled check; a cap above the level changes
// nothing.
TEST(GridVerifierTest, LoweringALevelEqualsVerifyingWithTheCap) {
  const Model c = testing::LinearLqrModel();
  const ClosedLoop loop = c.closed_loop();
  for (bool sampled : {false, true}) {
    GridVerifierOptions o;
    if (sampled)
      UseSampledCheck(o, 20000, 3);
    else
      o.spacing = 0.01, o.random_points = 5000;
    GridLevelData data;
    const GridVerificationSummary full = GridVerifier(o).Verify(loop, &data);
    ASSERT_TRUE(full.verified);
    for (double cap : {0.5 * full.rho, 0.999 * full.rho, 2.0 * full.rho}) {
      GridVerificationSummary lowered = full;
      GridVerifier(o).LowerLevel(data, cap, lowered);
      GridVerifierOptions capped = o;
      capped.max_rho = cap;
      const GridVerificationSummary fresh = GridVerifier(capped).Verify(loop);
      EXPECT_EQ(lowered.rho, fresh.rho) << sampled << " " << cap;
      EXPECT_EQ(lowered.roa_area, fresh.roa_area);
      EXPECT_EQ(lowered.roa_points, fresh.roa_points);
      EXPECT_EQ(lowered.roa_area_contour, fresh.roa_area_contour);
      EXPECT_EQ(lowered.roa_volume_sampled, fresh.roa_volume_sampled);
      EXPECT_EQ(lowered.rho_outside_ball, fresh.rho_outside_ball);
      EXPECT_EQ(lowered.verified, fresh.verified);
      EXPECT_EQ(lowered.domain_verified, fresh.domain_verified);
      EXPECT_EQ(lowered.violations, full.violations);
      if (cap > full.rho)
        EXPECT_EQ(lowered.rho, full.rho);
      else
        EXPECT_LT(lowered.roa_area, full.roa_area);
    }
  }
}

GridVerificationSummary SampledCheck(const ClosedLoop& loop, int64_t random, int64_t boundary,
                                     int64_t focus) {
  GridVerifierOptions o;
  o.spacing = 0.0;
  o.random_points = random;
  o.boundary_points = boundary;
  o.focus_points = focus;
  return GridVerifier(o).Verify(loop);
}

// A known answer in 4-D: two double integrators with their Riccati CLF. The sampled check's
// level is the boundary minimum min_i 1/(P^-1)_ii seen from above, and its volume interval
// holds the ellipsoid's volume pi^2/2 rho^2 / sqrt(det P).
TEST(GridVerifierTest, SampledCheckFindsTheKnownLevelIn4D) {
  const Model c = testing::DoubleIntegratorPairLqrModel();
  const ClosedLoop loop = c.closed_loop();
  const GridVerificationSummary s = SampledCheck(loop, 400000, 200000, 100000);
  EXPECT_EQ(s.verifier, "sampled");
  EXPECT_TRUE(s.verified) << s.BriefReport();
  EXPECT_TRUE(s.domain_verified);
  EXPECT_LT(s.max_vdot, 0.0);
  EXPECT_EQ(s.points_checked, 0);
  EXPECT_EQ(s.focus_points_checked, 100000);
  const Mat& P = testing::RiccatiP(c);
  const Vec inverse_diagonal = P.inverse().diagonal();
  const double rho_exact = 1.0 / inverse_diagonal.maxCoeff();
  EXPECT_GE(s.rho, rho_exact * (1 - 1e-5));
  EXPECT_LT(s.rho, rho_exact * 1.03);
  const double pi = 3.14159265358979;
  const double volume = pi * pi / 2 * s.rho * s.rho / std::sqrt(P.determinant());
  EXPECT_LE(s.roa_volume_ci_lo, volume);
  EXPECT_GE(s.roa_volume_ci_hi, volume);
  EXPECT_EQ(s.roa_area, s.roa_volume_sampled);
  // The focus box holds the ellipsoid: its half-widths are sqrt(rho (P^-1)_ii).
  for (int i = 0; i < 4; ++i) {
    EXPECT_LE(s.focus_box.hi[i], 1.0);
    EXPECT_GE(s.focus_box.hi[i], std::sqrt(rho_exact * inverse_diagonal[i]) * 0.99) << i;
  }
}

// A violation on the switching set alone: s' = A s + B u in 3 states and 2 inputs, with s_3'
// = s_3 out of the inputs' reach and V = |s|^2. Then c = g^T grad V = 2 (s_1, s_2), a = 2 s_3^2,
// and the CLF law cancels a wherever c != 0 (the bounds, 1e6, leave a tube of radius about 1e-6
// around the s_3 axis): V' = a > 0 only on that axis, which uniform points never hit. The
// sampled check passes; with switching-set starts it finds the axis and rho falls to nothing.
TEST(GridVerifierTest, SwitchingStartsFindAViolationOnlyTheSwitchingSetHolds) {
  Mat A = Mat::Zero(3, 3), B = Mat::Zero(3, 2);
  A(2, 2) = 1.0;
  B(0, 0) = B(1, 1) = 1.0;
  const Problem p = Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 1e6));
  const QuadraticClf clf(Mat::Identity(3, 3), p.s_star);
  ClfControllerOptions law;
  law.q1 = Vec::Constant(2, 0.5);
  law.q2 = Vec::Constant(2, 1000.0);
  const ClfBoundedController controller(law, p.input_bounds, p.u_star);
  const ClosedLoop loop(p, clf, controller);
  GridVerifierOptions o;
  UseSampledCheck(o, 200000, 3);
  EXPECT_EQ(o.switching_starts, 2000);
  o.switching_starts = 0;
  const GridVerificationSummary blind = GridVerifier(o).Verify(loop);
  EXPECT_TRUE(blind.domain_verified) << blind.BriefReport();
  EXPECT_NEAR(blind.rho, 1.0, 1e-3);
  EXPECT_EQ(blind.switching_points_checked, 0);
  o.switching_starts = 2000;
  const GridVerificationSummary seen = GridVerifier(o).Verify(loop);
  EXPECT_EQ(seen.switching_starts, 2000);
  EXPECT_GT(seen.switching_points_checked, 1900);  // one Gauss-Newton step reaches the axis
  EXPECT_EQ(seen.extra_points_checked, 0);
  EXPECT_GT(seen.vdot_violations, 1900);
  EXPECT_LT(seen.rho, 1e-4);
  ASSERT_GT(seen.counterexamples.cols(), 0);
  for (long i = 0; i < seen.counterexamples.cols(); ++i)
    EXPECT_LT(seen.counterexamples.col(i).head(2).norm(), 1e-5);  // on the axis or its tube
  o.switching_starts = -1;
  EXPECT_THROW(GridVerifier{o}, InputError);
}

// Few boundary points miss the boundary minimum, so alone they set rho too high ({V <= rho}
// would leave Omega); the local search on each face from its smallest sample finds the
// known minimum min_i 1/(P^-1)_ii, and rho falls just below it.
TEST(GridVerifierTest, SampledCheckSearchesTheFacesForTheBoundaryMinimum) {
  const Model c = testing::DoubleIntegratorPairLqrModel();
  const ClosedLoop loop = c.closed_loop();
  const double rho_exact = 1.0 / testing::RiccatiP(c).inverse().diagonal().maxCoeff();
  GridVerifierOptions o;
  o.spacing = 0.0;
  o.random_points = 20000;
  o.boundary_points = 64;
  o.boundary_searches = false;
  const GridVerificationSummary sampled_only = GridVerifier(o).Verify(loop);
  EXPECT_GT(sampled_only.rho, rho_exact * 1.001);
  EXPECT_EQ(sampled_only.boundary_search_evaluations, 0);
  o.boundary_searches = true;
  const GridVerificationSummary searched = GridVerifier(o).Verify(loop);
  EXPECT_GT(searched.boundary_search_evaluations, 0);
  EXPECT_LT(searched.rho, rho_exact);
  EXPECT_GT(searched.rho, rho_exact * (1 - 1e-5));
  EXPECT_NEAR(searched.min_v_boundary, rho_exact, 1e-9 * rho_exact);
  EXPECT_GE(FaceOf(loop.problem().domain, searched.argmin_v_boundary.data()), 0);
}

// A planted violation in 4-D: V = |s|^2 rises in a bump of radius ~0.1 around c (|c|^2 =
// 0.2025). The sampled check finds it and stops rho below it; a coarse grid misses it.
TEST(GridVerifierTest, SampledCheckRefutesAPlantedViolationIn4D) {
  const Vec c = (Vec(4) << 0.3, -0.2, 0.25, 0.1).finished();
  const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>(c, 0.1, 3.0));
  const QuadraticClf clf(Mat::Identity(4, 4), p.s_star);
  const LqrController zero(Mat::Zero(1, 4), p.input_bounds, p.u_star);
  const ClosedLoop loop(p, clf, zero);
  const GridVerificationSummary coarse = VerifyOnGrid(loop, 0.5);
  EXPECT_TRUE(coarse.domain_verified);  // 5^4 grid points, none in the bump
  EXPECT_NEAR(coarse.rho, 1.0, 1e-5);
  const GridVerificationSummary s = SampledCheck(loop, 1000000, 100000, 200000);
  EXPECT_FALSE(s.domain_verified);
  EXPECT_GT(s.vdot_violations, 0);
  EXPECT_TRUE(s.verified);  // the ROA stops short of the bump
  EXPECT_LT(s.rho, c.squaredNorm());
  EXPECT_GT(s.rho, 0.09);
  for (long i = 0; i < s.counterexamples.cols(); ++i)
    EXPECT_LT((s.counterexamples.col(i) - c).norm(), 0.15);
  // Without a grid the boundary points are required.
  GridVerifierOptions o;
  o.spacing = 0.0;
  o.random_points = 1000;
  EXPECT_THROW(GridVerifier{o}, InputError);
}

TEST(GridVerifierTest, FindsPlantedViolation) {
  // The bump at (0.62, 0.37) of width 0.05: V = |s|^2 increases there.
  const PlantedBump bump((Vec(2) << 0.62, 0.37).finished(), 0.05, 3.0);
  const ClosedLoop& loop = bump.loop;
  const GridVerificationSummary fine = VerifyOnGrid(loop, 0.01);
  EXPECT_FALSE(fine.domain_verified);
  EXPECT_GT(fine.vdot_violations, 0);
  EXPECT_EQ(fine.v_violations, 0);
  EXPECT_GT(fine.max_vdot, 0.0);
  EXPECT_LT((fine.argmax_vdot - (Vec(2) << 0.62, 0.37).finished()).norm(), 0.05);
  // Counterexamples lie in the bump; rho stays below V there, so the sublevel set is clean.
  ASSERT_EQ(fine.counterexamples.cols(), fine.violations);
  for (long i = 0; i < fine.counterexamples.cols(); ++i)
    EXPECT_LT((fine.counterexamples.col(i) - (Vec(2) << 0.62, 0.37).finished()).norm(), 0.1);
  EXPECT_TRUE(fine.verified);  // the ROA stops short of the bump
  EXPECT_LT(fine.rho, fine.min_v_violation);
  EXPECT_LT(fine.rho, 0.62 * 0.62 + 0.37 * 0.37);
  // A coarse grid (spacing 0.25) has no point in the bump and wrongly passes: the grid proves
  // nothing between its points.
  const GridVerificationSummary coarse = VerifyOnGrid(loop, 0.25);
  EXPECT_TRUE(coarse.domain_verified);
  // Random points between the grid points land in the bump (it covers ~0.2 % of Omega).
  const GridVerificationSummary sampled = VerifyOnGrid(loop, 0.25, 0, 100000, 20000);
  EXPECT_FALSE(sampled.domain_verified);
  EXPECT_GT(sampled.vdot_violations, 0);
  EXPECT_EQ(sampled.random_points_checked, 20000);
  EXPECT_EQ(sampled.points_checked, coarse.points_checked);
  EXPECT_EQ(sampled.roa_points > 0, true);
  EXPECT_LT(sampled.rho, 0.62 * 0.62 + 0.37 * 0.37);
}

TEST(GridVerifierTest, FindsNonPositiveV) {
  const Model c = testing::LinearLqrModel();
  Mat P(2, 2);
  P << 1.0, 0.0, 0.0, -0.1;  // V < 0 along the second axis
  const QuadraticClf clf(P, c.problem.s_star);
  const ClosedLoop loop(c.problem, clf, *c.controller);
  const GridVerificationSummary s = VerifyOnGrid(loop, 0.05);
  EXPECT_FALSE(s.verified);
  EXPECT_FALSE(s.domain_verified);
  EXPECT_GT(s.v_violations, 0);
  EXPECT_LT(s.min_v, 0.0);
  EXPECT_EQ(s.rho, 0.0);
  EXPECT_EQ(s.roa_area, 0.0);
}

TEST(GridVerifierTest, DeterministicAndCapsCounterexamples) {
  const PlantedBump bump((Vec(2) << 0.5, 0.5).finished(), 0.2, 3.0);
  const ClosedLoop& loop = bump.loop;
  const GridVerificationSummary a = VerifyOnGrid(loop, 0.01, 1, 100000, 5000),
                                b = VerifyOnGrid(loop, 0.01, 2, 100000, 5000);
  EXPECT_EQ(a.violations, b.violations);
  EXPECT_EQ(a.max_vdot, b.max_vdot);
  EXPECT_EQ(a.rho, b.rho);
  EXPECT_EQ((a.counterexamples - b.counterexamples).norm(), 0.0);
  const GridVerificationSummary capped = VerifyOnGrid(loop, 0.01, 2, 10, 5000);
  EXPECT_EQ(capped.violations, a.violations);
  EXPECT_EQ(capped.counterexamples.cols(), 10);
}

// lowest_v_counterexamples keeps the capped counterexamples of smallest V (those that set
// rho), where the even subsample keeps points from all over the violating set.
TEST(GridVerifierTest, LowestVCounterexamplesAreTheViolationsThatSetRho) {
  const PlantedBump bump((Vec(2) << 0.5, 0.5).finished(), 0.2, 3.0);
  const ClosedLoop& loop = bump.loop;
  GridVerifierOptions o;
  o.spacing = 0.01;
  o.random_points = 0;
  const GridVerificationSummary all = GridVerifier(o).Verify(loop);
  ASSERT_GT(all.violations, 100);
  std::vector<double> V;
  for (long i = 0; i < all.counterexamples.cols(); ++i)
    V.push_back(all.counterexamples.col(i).squaredNorm());
  std::sort(V.begin(), V.end());
  o.max_counterexamples = 10;
  o.lowest_v_counterexamples = true;
  const GridVerificationSummary lowest = GridVerifier(o).Verify(loop);
  ASSERT_EQ(lowest.counterexamples.cols(), 10);
  EXPECT_EQ(lowest.violations, all.violations);
  EXPECT_EQ(lowest.rho, all.rho);
  for (long i = 0; i < 10; ++i)
    EXPECT_EQ(lowest.counterexamples.col(i).squaredNorm(), V[i]) << "counterexample " << i;
  EXPECT_EQ(V[0], all.min_v_violation);
  o.lowest_v_counterexamples = false;
  const GridVerificationSummary even = GridVerifier(o).Verify(loop);
  EXPECT_GT(even.counterexamples.col(9).squaredNorm(), V[9]);
}

TEST(GridVerifierTest, RejectsBadOptions) {
  GridVerifierOptions o;
  o.spacing = -1.0;
  EXPECT_THROW(GridVerifier{o}, InputError);
  o.spacing = std::nan("");
  EXPECT_THROW(GridVerifier{o}, InputError);
}

}  // namespace
}  // namespace lyap

namespace lyap {
namespace {

// The contour area of an ellipse x^2/a^2 + y^2/b^2 <= 1 is pi a b to 1e-3 (relative).
// A check that does not fit the memory is refused before any point is checked; the progress
// callback sees the points counted up to the total.
TEST(GridVerifierTest, RefusesChecksThatDoNotFitAndReportsProgress) {
  const Model model = testing::LinearLqrModel();
  const ClosedLoop loop = model.closed_loop();
  GridVerifierOptions o;
  o.spacing = 0.002;  // 1001^2 points, 8 MB of V values
  o.random_points = 0;
  {
    testing::ScopedMemoryLimit limit("1e6");
    try {
      GridVerifier(o).Verify(loop);
      ADD_FAILURE() << "an 8 MB check ran in 1 MB";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("the check of 1002001 points needs about "),
                std::string::npos)
          << e.what();
    }
    EXPECT_THROW(GridVerifier(o).RequireMemory(model.problem.domain), InputError);
  }
  std::vector<int64_t> checked;
  o.progress_interval = 1e-12;
  o.threads = 2;
  o.progress = [&](int64_t done, int64_t total, double seconds) {
    EXPECT_EQ(total, 1002001);
    EXPECT_GE(seconds, 0.0);
    checked.push_back(done);
  };
  const GridVerificationSummary s = GridVerifier(o).Verify(loop);
  EXPECT_TRUE(s.verified);
  ASSERT_FALSE(checked.empty());
  for (size_t i = 1; i < checked.size(); ++i) EXPECT_GT(checked[i], checked[i - 1]);
  EXPECT_LT(checked.back(), 1002001);
  o.progress_interval = 0.0;
  EXPECT_THROW(GridVerifier{o}, InputError);
}

TEST(ContourAreaTest, EllipseArea) {
  const double a = 1.7, b = 0.9;
  const Grid grid({Vec::Constant(2, -2.0), Vec::Constant(2, 2.0)}, 0.01, 1 << 24);
  std::vector<double> V(grid.size());
  Vec s(2);
  for (int64_t i = 0; i < grid.size(); ++i) {
    grid.Point(i, s.data());
    V[i] = s[0] * s[0] / (a * a) + s[1] * s[1] / (b * b);
  }
  EXPECT_NEAR(SublevelAreaByContour(grid, V, 1.0), M_PI * a * b, 1e-3 * M_PI * a * b);
  EXPECT_NEAR(SublevelAreaByContour(grid, V, 1e9), 16.0, 1e-9);  // the whole box
  EXPECT_EQ(SublevelAreaByContour(grid, V, -1.0), 0.0);
}

}  // namespace
}  // namespace lyap

namespace lyap {
namespace {

// n = 3: no contour; the sampled volume's interval holds the ellipsoid's volume
// (4/3) pi rho^(3/2) / sqrt(det P).
TEST(GridVerifierTest, SampledVolumeInThreeDimensions) {
  Mat A(3, 3), B(3, 1);
  A << 0, 1, 0, 0, 0, 1, 1, -1, -1;
  B << 0, 0, 1;
  const Problem p = Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 1e3));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(3, 3), Mat::Identity(1, 1));
  const QuadraticClf clf(lqr.P, p.s_star);
  const LqrController u(lqr.K, p.input_bounds, p.u_star);
  GridVerifierOptions o;
  o.spacing = 0.05;
  o.random_points = 400000;
  const GridVerificationSummary s = GridVerifier(o).Verify(ClosedLoop(p, clf, u));
  EXPECT_TRUE(s.domain_verified) << s.BriefReport();
  EXPECT_EQ(s.roa_area_contour, -1.0);
  const double volume = 4.0 / 3.0 * M_PI * std::pow(s.rho, 1.5) / std::sqrt(lqr.P.determinant());
  EXPECT_LE(s.roa_volume_ci_lo, volume);
  EXPECT_GE(s.roa_volume_ci_hi, volume);
}

}  // namespace
}  // namespace lyap
