#include "train/losses/clf_ellipsoid.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <random>

#include "core/base/error.h"

namespace lyap {
namespace {

// V' + 2 decay V = ds^T (A^T P + P A + 2 decay P) ds at random points of {B^T P ds = 0}: the
// condition the ellipsoid promises where the input cannot act.
double WorstSwitchingDecrease(const Mat& A, const Mat& B, const Mat& P, double decay) {
  const Mat N = Eigen::FullPivLU<Mat>(B.transpose() * P).kernel();
  std::mt19937_64 rng(4);
  std::normal_distribution<double> normal;
  double worst = -1e300;
  for (int trial = 0; trial < 2000; ++trial) {
    Vec w(N.cols());
    for (int i = 0; i < w.size(); ++i) w[i] = normal(rng);
    const Vec ds = N * w;
    const double V = ds.dot(P * ds);
    worst = std::max(worst, (ds.dot((A.transpose() * P + P * A) * ds) + 2.0 * decay * V) / V);
  }
  return worst;
}

// A double integrator in the box |z| <= 2, |v| <= 0.5, z_n' = v_n, v' = u: in box-normalised
// coordinates the condition is X_zv <= -decay X_zz, so the largest ellipsoid has X = [1, -a;
// -a, 1] and covers pi / 4 sqrt(1 - a^2) of the box.
TEST(ClfEllipsoidTest, DoubleIntegratorKnownAnswer) {
  const double a = 0.3;
  const Vec d = (Vec(2) << 2.0, 0.5).finished();
  // z' = (d_z / d_v) v, so that the normalised system is z_n' = v_n.
  const Mat A_unit = (Mat(2, 2) << 0, d[0] / d[1], 0, 0).finished();
  const Mat B = (Mat(2, 1) << 0, 1).finished();
  ClfEllipsoidOptions o;
  o.decay = a;
  const ClfEllipsoid e = LargestClfEllipsoid(A_unit, B, d, Mat::Identity(2, 2), o);
  ASSERT_TRUE(e.feasible);
  const Mat X = (d.asDiagonal() * e.P * d.asDiagonal()).inverse();
  EXPECT_NEAR(X(0, 0), 1.0, 1e-4);
  EXPECT_NEAR(X(1, 1), 1.0, 1e-4);
  EXPECT_NEAR(X(0, 1), -a, 1e-4);
  EXPECT_NEAR(e.box_fraction, M_PI / 4.0 * std::sqrt(1.0 - a * a), 1e-4);
  EXPECT_LE(WorstSwitchingDecrease(A_unit, B, e.P, a), 1e-6);
}

// Two double integrators with two inputs on [-1, 1]^4: feasible, the promise holds on the
// switching set, the ellipsoid lies in the box and touches it, and it is at least as large as
// the decoupled candidate (X_{x_i v_i} = -a) and no larger than the inscribed ball.
TEST(ClfEllipsoidTest, TwoInputsHoldTheConditionAndBeatTheDecoupledCandidate) {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = 1.0;
  B(3, 0) = 0.5;  // the inputs mix
  const Vec d = Vec::Ones(4);
  ClfEllipsoidOptions o;
  o.decay = 0.2;
  Mat start = Mat::Identity(4, 4);
  start(0, 2) = start(2, 0) = 0.5;
  start(1, 3) = start(3, 1) = 0.5;
  const ClfEllipsoid e = LargestClfEllipsoid(A, B, d, start, o);
  ASSERT_TRUE(e.feasible);
  EXPECT_LE(WorstSwitchingDecrease(A, B, e.P, o.decay), 1e-6);
  const Vec reach = e.P.inverse().diagonal().cwiseSqrt();  // max |ds_i| on {ds^T P ds <= 1}
  EXPECT_LE(reach.maxCoeff(), 1.0 + 1e-12);
  EXPECT_NEAR(reach.maxCoeff(), 1.0, 1e-12);
  const double ball = M_PI * M_PI / 32.0;
  EXPECT_GE(e.box_fraction, 0.999 * ball * (1.0 - o.decay * o.decay));
  EXPECT_LE(e.box_fraction, ball);
}

// A fully actuated block has no switching set: the inscribed ball. An unstable block the
// input cannot reach has no CLF ellipsoid at all.
TEST(ClfEllipsoidTest, FullyActuatedIsTheBallAndUnreachableIsInfeasible) {
  const Vec d = (Vec(2) << 1.0, 3.0).finished();
  const ClfEllipsoid ball =
      LargestClfEllipsoid(Mat::Zero(2, 2), Mat::Identity(2, 2), d, Mat::Identity(2, 2), {});
  ASSERT_TRUE(ball.feasible);
  EXPECT_NEAR(ball.box_fraction, M_PI / 4.0, 1e-4);
  EXPECT_NEAR(ball.P(0, 0), 1.0, 1e-4);
  EXPECT_NEAR(ball.P(1, 1), 1.0 / 9.0, 1e-4);
  const ClfEllipsoid none =
      LargestClfEllipsoid(Mat::Identity(2, 2), Mat::Zero(2, 1), d, Mat::Identity(2, 2), {});
  EXPECT_FALSE(none.feasible);
}

// The bounded variant on z' = u, |u| <= ubar, |z| <= 1: u = K z decays at rate a when
// K <= -a, and |K z| <= ubar on {|z| <= sqrt(X)} needs K^2 X <= ubar^2, so X = min(1,
// (ubar / a)^2) with K = -a.
TEST(ClfEllipsoidTest, BoundedIntegratorKnownAnswer) {
  ClfEllipsoidOptions o;
  o.decay = 0.1;
  o.input_bounds = Vec::Constant(1, 0.05);
  const Mat one = Mat::Identity(1, 1);
  const ClfEllipsoid tight = LargestClfEllipsoid(Mat::Zero(1, 1), one, Vec::Ones(1), one, o);
  ASSERT_TRUE(tight.feasible);
  EXPECT_NEAR(tight.P(0, 0), 4.0, 1e-4);
  EXPECT_NEAR(tight.K(0, 0), -0.1, 1e-4);
  EXPECT_NEAR(tight.box_fraction, 0.5, 1e-4);
  o.input_bounds[0] = 1.0;
  const ClfEllipsoid loose = LargestClfEllipsoid(Mat::Zero(1, 1), one, Vec::Ones(1), one, o);
  ASSERT_TRUE(loose.feasible);
  EXPECT_NEAR(loose.P(0, 0), 1.0, 1e-6);
  EXPECT_NEAR(loose.box_fraction, 1.0, 1e-6);
}

// Two double integrators whose two bounded inputs mix, in a box: the feedback's closed loop
// decays at the rate on the whole ellipsoid, each input stays within its bound there, the
// ellipsoid lies in the box, and it is no larger than the unbounded variant's (whose
// condition the feedback implies) and grows as the bounds do.
TEST(ClfEllipsoidTest, BoundedFeedbackKeepsItsPromiseWithTwoInputs) {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = 1.0;
  B(3, 0) = 0.5;
  const Vec d = (Vec(4) << 1.0, 2.0, 0.5, 1.0).finished();
  ClfEllipsoidOptions o;
  o.decay = 0.2;
  o.input_bounds = (Vec(2) << 0.1, 0.2).finished();
  const Mat I = Mat::Identity(4, 4);
  const ClfEllipsoid e = LargestClfEllipsoid(A, B, d, I, o);
  ASSERT_TRUE(e.feasible);
  ASSERT_EQ(e.K.rows(), 2);
  ASSERT_EQ(e.K.cols(), 4);
  const Mat closed = A + B * e.K;
  const Mat X = e.P.inverse();
  const Eigen::LLT<Mat> llt(e.P);
  const Mat L_inverse = Mat(llt.matrixL()).inverse();  // P = L L^T
  const Mat condition = L_inverse *
                        (closed.transpose() * e.P + e.P * closed + 2.0 * o.decay * e.P) *
                        L_inverse.transpose();
  EXPECT_LE(Eigen::SelfAdjointEigenSolver<Mat>(condition).eigenvalues().maxCoeff(), 1e-6);
  for (int j = 0; j < 2; ++j)
    EXPECT_LE(std::sqrt(e.K.row(j).dot(X * e.K.row(j).transpose())),
              o.input_bounds[j] * (1.0 + 1e-6));
  for (int i = 0; i < 4; ++i) EXPECT_LE(std::sqrt(X(i, i)), d[i] * (1.0 + 1e-9));

  ClfEllipsoidOptions unbounded = o;
  unbounded.input_bounds.resize(0);
  const double unbounded_fraction = LargestClfEllipsoid(A, B, d, I, unbounded).box_fraction;
  EXPECT_LT(e.box_fraction, 0.95 * unbounded_fraction);  // these bounds bind
  ClfEllipsoidOptions looser = o;
  looser.input_bounds *= 2.0;
  const double looser_fraction = LargestClfEllipsoid(A, B, d, I, looser).box_fraction;
  EXPECT_GT(looser_fraction, 1.05 * e.box_fraction);
  EXPECT_LE(looser_fraction, unbounded_fraction * 1.001);
}

TEST(ClfEllipsoidTest, BadInputIsRefused) {
  const Mat A = Mat::Zero(2, 2), B = Mat::Ones(2, 1), I = Mat::Identity(2, 2);
  const Vec d = Vec::Ones(2);
  EXPECT_THROW(LargestClfEllipsoid(Mat::Zero(3, 3), B, d, I, {}), InputError);
  EXPECT_THROW(LargestClfEllipsoid(A, B, Vec::Zero(2), I, {}), InputError);
  EXPECT_THROW(LargestClfEllipsoid(A, B, d, -I, {}), InputError);
  ClfEllipsoidOptions o;
  o.decay = -1.0;
  EXPECT_THROW(LargestClfEllipsoid(A, B, d, I, o), InputError);
  o.decay = std::nan("");
  EXPECT_THROW(LargestClfEllipsoid(A, B, d, I, o), InputError);
  o.decay = 0.1;
  for (const Vec& bounds : {Vec(Vec::Ones(2)), Vec(Vec::Zero(1)), Vec(Vec::Constant(1, NAN))}) {
    o.input_bounds = bounds;
    EXPECT_THROW(LargestClfEllipsoid(A, B, d, I, o), InputError);
  }
}

}  // namespace
}  // namespace lyap
