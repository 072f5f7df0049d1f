#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <random>

#include "core/base/error.h"
#include "core/math/riccati.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

TEST(RiccatiTest, ResidualIsSmallOnRandomSystems) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int n : {1, 2, 3, 5}) {
    for (int trial = 0; trial < 5; ++trial) {
      Mat A(n, n), B(n, 2);
      for (auto* M : {&A, &B})
        for (long i = 0; i < M->size(); ++i) M->data()[i] = N(rng);
      const Mat Q = Mat::Identity(n, n), R = Mat::Identity(2, 2);
      const Mat P = SolveContinuousRiccati(A, B, Q, R);
      EXPECT_LT(RiccatiResidual(A, B, Q, R, P), 1e-9 * (1.0 + P.norm()));
      // Stabilising: A - B R^-1 B^T P is Hurwitz.
      const Mat Acl = A - B * R.llt().solve(B.transpose() * P);
      EXPECT_LT(Acl.eigenvalues().real().maxCoeff(), 0.0);
    }
  }
}

// A^T P + P A + Q = 0 on random Hurwitz A (A - (max Re lambda + 1) I), and the known answer
// of a scalar: P = q / (-2 a).
TEST(RiccatiTest, LyapunovSolutionMeetsItsEquation) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int n : {1, 3, 6}) {
    Mat A(n, n), G(n, n);
    for (auto* M : {&A, &G})
      for (long i = 0; i < M->size(); ++i) M->data()[i] = N(rng);
    A -= (A.eigenvalues().real().maxCoeff() + 1.0) * Mat::Identity(n, n);
    const Mat Q = G * G.transpose() + Mat::Identity(n, n);
    const Mat P = SolveContinuousLyapunov(A, Q);
    EXPECT_LT((A.transpose() * P + P * A + Q).norm(), 1e-10 * (1.0 + P.norm()));
    EXPECT_EQ(Eigen::LLT<Mat>(P).info(), Eigen::Success);
  }
  const Mat scalar = SolveContinuousLyapunov(Mat::Constant(1, 1, -2.0), Mat::Constant(1, 1, 3.0));
  EXPECT_NEAR(scalar(0, 0), 0.75, 1e-15);
  EXPECT_THROW(SolveContinuousLyapunov(Mat::Zero(2, 3), Mat::Identity(2, 2)), InputError);
}

TEST(RiccatiTest, DoubleIntegratorKnownSolution) {
  Mat A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const Mat P = SolveContinuousRiccati(A, B, Mat::Identity(2, 2), Mat::Identity(1, 1));
  Mat expected(2, 2);
  expected << std::sqrt(3.0), 1.0, 1.0, std::sqrt(3.0);
  EXPECT_LT((P - expected).norm(), 1e-12);
}

// docs/methods.md: IP m = l = 1, Q = I, R = 1 gives K = [-19.67, -6.25] (u = K s).
TEST(RiccatiTest, PendulumGainAsMeasured) {
  const Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("pendulum", {}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  EXPECT_NEAR(lqr.K(0, 0), -19.67, 0.01);
  EXPECT_NEAR(lqr.K(0, 1), -6.25, 0.01);
}

// The NLC repository's pendulum (m = 0.15, l = 0.5, b = 0.1, Q = I, R = 1): the correct gain
// is K = [1.9773, 0.9762] in its u = -K s convention.
TEST(RiccatiTest, NlcPendulumGain) {
  const Problem p = Problem::Default(
      SystemRegistry::WithBuiltins().Create("pendulum", {{"m", 0.15}, {"l", 0.5}, {"D", 0.1}}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  EXPECT_NEAR(-lqr.K(0, 0), 1.9773, 1e-4);
  EXPECT_NEAR(-lqr.K(0, 1), 0.9762, 1e-4);
}

}  // namespace
}  // namespace lyap

namespace lyap {
namespace {

// The share of Omega that {ds^T P ds <= rho} takes, against a uniform sample of Omega, and
// the volume design on hcw: at least the Q = I, R = I share (20.6 %), here about 28 %, and
// the designed P solves its own Riccati equation.
TEST(RiccatiTest, VolumeDesignEnlargesTheLargestLevelSetInsideOmega) {
  const Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("hcw", {}));
  const int n = p.n();
  const Mat P_unit = DesignLqr(p, Mat::Identity(n, n), Mat::Identity(2, 2)).P;
  const VolumeLqrDesign design = DesignLqrForVolume(p);
  const double unit = SublevelVolumeFraction(P_unit, p);
  EXPECT_NEAR(unit, 0.2056, 2e-3);
  EXPECT_GT(design.volume_fraction, 0.27);
  const Linearization lin = Linearize(p);
  EXPECT_LT(RiccatiResidual(lin.A, lin.B, design.Q, design.r * Mat::Identity(2, 2), design.lqr.P),
            1e-8 * (1.0 + design.lqr.P.norm()));
  // The formula against a sample: the share of uniform points with V <= rho.
  const Vec inverse_diagonal = design.lqr.P.inverse().diagonal();
  const double rho = inverse_diagonal.cwiseInverse().minCoeff();  // Omega = [-1, 1]^4
  const Mat S = testing::RandomPoints(p.domain, 200000, 7);
  int inside = 0;
  for (int k = 0; k < S.cols(); ++k) inside += S.col(k).dot(design.lqr.P * S.col(k)) <= rho;
  const double share = inside / 200000.0;
  EXPECT_NEAR(share, design.volume_fraction, 4.0 * std::sqrt(share * (1 - share) / 200000.0));
}

// On cartpole the diagonal weights give 5.5 % of Omega and the tilted ellipsoid of a full
// Q = L L^T more (7.4 %, docs/training.md); the design still solves its own Riccati equation
// with that Q. On hcw the full stage finds nothing better and Q stays diagonal.
TEST(RiccatiTest, VolumeDesignTiltsTheEllipsoidWhereThatGains) {
  const Problem cartpole = Problem::Default(SystemRegistry::WithBuiltins().Create("cartpole", {}));
  const VolumeLqrDesign d = DesignLqrForVolume(cartpole, /*tilt=*/true);
  EXPECT_GT(d.volume_fraction, 0.07);
  EXPECT_GT((d.Q - Mat(d.Q.diagonal().asDiagonal())).norm(), 1e-3 * d.Q.norm());  // tilted
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat>(d.Q).eigenvalues().minCoeff(), 0.0);
  const Linearization lin = Linearize(cartpole);
  EXPECT_LT(RiccatiResidual(lin.A, lin.B, d.Q, d.r * Mat::Identity(1, 1), d.lqr.P),
            1e-8 * (1.0 + d.lqr.P.norm()));
  const Problem hcw = Problem::Default(SystemRegistry::WithBuiltins().Create("hcw", {}));
  const Mat Q = DesignLqrForVolume(hcw, /*tilt=*/true).Q;
  EXPECT_EQ((Q - Mat(Q.diagonal().asDiagonal())).norm(), 0.0);
  // Without the tilt cartpole's Q is diagonal, and its share smaller.
  const VolumeLqrDesign diagonal = DesignLqrForVolume(cartpole);
  EXPECT_EQ((diagonal.Q - Mat(diagonal.Q.diagonal().asDiagonal())).norm(), 0.0);
  EXPECT_LT(diagonal.volume_fraction, d.volume_fraction);
}

}  // namespace
}  // namespace lyap
