#include "train/losses/volume_quadratic.h"

#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/clf/quadratic_clf.h"
#include "core/control/closed_loop.h"
#include "core/math/riccati.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/losses/clf_loss.h"

namespace lyap {
namespace {

Problem Make(const std::string& name) {
  return Problem::Default(SystemRegistry::WithBuiltins().Create(name, {}));
}

ClfBoundedController Law(const Problem& p, double q1) {
  ClfControllerOptions o;
  o.q1 = Vec::Constant(p.m(), q1);
  o.q2 = Vec::Constant(p.m(), 1000.0);
  return ClfBoundedController(o, p.input_bounds, p.u_star);
}

// Smaller than the defaults, so that a design takes about a second.
VolumeQuadraticOptions Quick() {
  VolumeQuadraticOptions o;
  o.domain_points = 20000;
  o.central_points = 5000;
  o.switching_points = 1024;
  o.evaluations_per_round = 300;
  o.check_points = 200000;
  o.max_checks = 3;
  return o;
}

// The largest V below which every point of S decreases V (V' < -margin V), with the law as
// implemented, or `cap` if none violates.
double LowestViolation(const Problem& p, const Controller& u, const Mat& P, const Mat& S,
                       double margin, double cap) {
  const QuadraticClf clf(P, p.s_star);
  const ClosedLoop loop(p, clf, u);
  double level = cap;
  for (long j = 0; j < S.cols(); ++j) {
    const Vec ds = S.col(j) - p.s_star;
    const double V = ds.dot(P * ds);
    if (!(V < level) || V <= 0.0) continue;
    const Vec grad = 2.0 * P * ds;
    PointTerms t;
    loop.EvaluatePoint(S.col(j).data(), grad.data(), t);
    if (!(t.V_dot < -margin * V)) level = V;
  }
  return level;
}

// On the cart-pole (one input) the free quadratic holds a larger share of Omega than the
// Riccati start, and fresh uniform points, which the design never saw, find no point of its
// level set where V' >= 0 with the clipped CLF law; the level lies inside Omega.
TEST(VolumeQuadraticTest, CartpoleDesignDecreasesOnALargerLevelSetThanItsStart) {
  const Problem p = Make("cartpole");
  const ClfBoundedController u = Law(p, 1.0);
  const Mat start = DesignLqrForVolume(p, /*tilt=*/true).lqr.P;
  VolumeQuadraticOptions o = Quick();
  o.margins = {1e-2, 0.1, 0.5};  // wider than the defaults: the start barely decreases at 1e-2
  const VolumeQuadratic d = DesignQuadraticForCertifiedVolume(p, u, start, o);
  EXPECT_GT(d.volume_fraction, 0.06);
  EXPECT_GT(d.volume_fraction, 2.0 * d.start_fraction);
  EXPECT_LE(d.level, LargestLevelInside(d.P, p) * (1 + 1e-12));
  EXPECT_NEAR(SublevelVolumeFraction(d.P, p, d.level), d.volume_fraction, 1e-12);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat>(d.P).eigenvalues().minCoeff(), 0.0);
  const Mat fresh = testing::RandomPoints(p.domain, 400000, 91);
  EXPECT_GE(LowestViolation(p, u, d.P, fresh, 0.0, d.level), d.level * (1 - 1e-12));
  EXPECT_EQ(d.checked_level, d.level);  // its own last check agreed
}

// Two inputs: on hcw (two double integrators up to 1e-3 couplings) V = |ds|^2 has V' = 0 on
// the switching set c = 2 (v_x, v_y) = 0 whatever the input, so every projected seed there is
// a violation at the smallest margin; uniform points (the set has measure zero) find none. The
// design from the Riccati quadratic decreases on its set at the seeds and at fresh points.
TEST(VolumeQuadraticTest, SwitchingSetOfTwoInputsIsFoundAndAvoided) {
  const Problem p = Make("hcw");
  const ClfBoundedController u = Law(p, 0.5);
  const int n = p.n();
  const Mat none(n, 0);
  const Mat ball =
      testing::RandomPoints(Box{Vec::Constant(n, -0.5), Vec::Constant(n, 0.5)}, 1024, 3);
  const Mat I = Mat::Identity(n, n);
  const SampledDecreaseLevel on_set =
      SampledCertifiedLevel(p, u, I, none, none, none, ball, {0.0, 1e-6, 1.0}, 0);
  EXPECT_EQ(on_set.face_level, 1.0);  // Omega = [-1, 1]^4
  EXPECT_LT(on_set.level, 2e-3);      // the smallest |(x, y)|^2 of 1024 projected seeds
  EXPECT_NEAR(on_set.volume_fraction, SublevelVolumeFraction(I, p, on_set.level), 1e-15);
  const SampledDecreaseLevel without =
      SampledCertifiedLevel(p, u, I, none, none, none, Mat(n, 0), {0.0, 1e-6, 1.0}, 0);
  EXPECT_EQ(without.level, 1.0);
  // 20 000 uniform points of Omega find no violation at all: the level is the face level.
  const Mat uniform = testing::RandomPoints(p.domain, 20000, 8);
  const QuadraticClf identity(I, p.s_star);
  const ClosedLoop loop(p, identity, u);
  ClosedLoop::DynamicsWorkspace ws = loop.CreateDynamicsWorkspace(20000);
  loop.EvaluateDynamicsBlock(uniform, ws);
  const SampledDecreaseLevel sampled = SampledCertifiedLevel(
      p, u, I, uniform, ws.F.leftCols(20000), ws.G.leftCols(20000), Mat(n, 0), {0.0, 1e-6, 1.0}, 0);
  EXPECT_EQ(sampled.level, 1.0);

  VolumeQuadraticOptions o = Quick();
  o.domain_points = 10000;
  o.margins.decrease = o.margins.switching = 1e-3;  // the Riccati start decays slower than 1e-2
  const Mat start = DesignLqrForVolume(p).lqr.P;
  const VolumeQuadratic d = DesignQuadraticForCertifiedVolume(p, u, start, o);
  EXPECT_GT(d.volume_fraction, 0.15);
  const Mat fresh = testing::RandomPoints(p.domain, 200000, 17);
  EXPECT_GE(LowestViolation(p, u, d.P, fresh, 0.0, d.level), d.level * (1 - 1e-12));
  Mat seeds = testing::RandomPoints(Box{Vec::Constant(n, -1.0), Vec::Constant(n, 1.0)}, 4000, 5);
  for (long j = 0; j < seeds.cols(); ++j)
    if (seeds.col(j).norm() > 1.0) seeds.col(j) /= 1.0001 * seeds.col(j).norm();
  const SampledDecreaseLevel set =
      SampledCertifiedLevel(p, u, d.P, none, none, none, seeds, {0.0, 0.0, 0.0}, 0);
  EXPECT_GE(set.level, d.level * (1 - 1e-12));
}

TEST(VolumeQuadraticTest, BadInputIsRefused) {
  const Problem p = Make("cartpole");
  const ClfBoundedController u = Law(p, 1.0);
  const Mat good = DesignLqrForVolume(p).lqr.P;
  Mat indefinite = good;
  indefinite(0, 0) = -1.0;
  EXPECT_THROW(DesignQuadraticForCertifiedVolume(p, u, indefinite, Quick()), InputError);
  EXPECT_THROW(DesignQuadraticForCertifiedVolume(p, u, Mat::Identity(3, 3), Quick()), InputError);
  Mat nan = good;
  nan(1, 2) = nan(2, 1) = std::nan("");
  EXPECT_THROW(DesignQuadraticForCertifiedVolume(p, u, nan, Quick()), InputError);
  VolumeQuadraticOptions bad = Quick();
  bad.margins.decrease = -1.0;
  EXPECT_THROW(DesignQuadraticForCertifiedVolume(p, u, good, bad), InputError);
  bad = Quick();
  bad.margins.floor = 2.0;
  EXPECT_THROW(DesignQuadraticForCertifiedVolume(p, u, good, bad), InputError);
  bad = Quick();
  bad.central_scale = 0.0;
  EXPECT_THROW(DesignQuadraticForCertifiedVolume(p, u, good, bad), InputError);
  bad = Quick();
  bad.evaluations_per_round = 0;
  EXPECT_THROW(DesignQuadraticForCertifiedVolume(p, u, good, bad), InputError);
  // The shaping target that needs the controller says so without one.
  EXPECT_THROW(ShapeTargetFactor("clf_volume", p), InputError);
}

}  // namespace
}  // namespace lyap
