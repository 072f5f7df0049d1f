#include "train/losses/clf_ellipsoid.h"

#include <nlopt.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <vector>

#include "core/base/error.h"
#include "core/math/lower_factor.h"

namespace lyap {

namespace {

// In box-normalised coordinates z = ds / d: the box is the unit cube.
struct Search {
  Mat A;  // D^-1 A D
  Mat N;  // null space of (D^-1 B)^T
  double decay;
  int b;
};

double LargestConditionEigenvalue(const Search& s, const Mat& X) {
  if (s.N.cols() == 0) return -std::numeric_limits<double>::infinity();
  const Mat M = s.N.transpose() * (s.A * X + X * s.A.transpose() + 2.0 * s.decay * X) * s.N;
  return Eigen::SelfAdjointEigenSolver<Mat>(0.5 * (M + M.transpose())).eigenvalues().maxCoeff();
}

double LogDeterminant(unsigned, const double* x, double*, void* data) {
  const Search& s = *static_cast<const Search*>(data);
  double log_det = 0.0;
  for (int i = 0; i < s.b; ++i) {
    const double diagonal = x[LowerFactorDiagonalIndex(i)];
    log_det += std::log(diagonal * diagonal + 1e-300);
  }
  return log_det;
}

// c_i = X_ii - 1 <= 0 (inside the cube) and the condition's largest eigenvalue <= 0.
void Constraints(unsigned count, double* c, unsigned, const double* x, double*, void* data) {
  const Search& s = *static_cast<const Search*>(data);
  const Mat X = FromLowerFactor(x, s.b);
  for (int i = 0; i < s.b; ++i) c[i] = X(i, i) - 1.0;
  // With a margin (X's diagonal is at most 1), so that COBYLA's end, which meets its
  // constraints only to a tolerance, still meets the inequality itself.
  if (count > static_cast<unsigned>(s.b)) c[s.b] = LargestConditionEigenvalue(s, X) + 1e-7;
}

}  // namespace

ClfEllipsoid LargestClfEllipsoid(const Mat& A, const Mat& B, const Vec& d, const Mat& P_start,
                                 const ClfEllipsoidOptions& options) {
  const int b = static_cast<int>(A.rows());
  if (A.cols() != b || B.rows() != b || d.size() != b || P_start.rows() != b || P_start.cols() != b)
    throw InputError("CLF ellipsoid: A, B, d and the start disagree in size");
  if (!(d.minCoeff() > 0.0) || !d.allFinite())
    throw InputError("CLF ellipsoid: the box's half-widths must be > 0");
  if (!(options.decay >= 0.0) || !std::isfinite(options.decay) || options.max_evaluations < 1)
    throw InputError("CLF ellipsoid: needs decay >= 0 and max_evaluations >= 1");
  const Vec inverse_d = d.cwiseInverse();
  const Mat X_start_raw = (d.asDiagonal() * P_start * d.asDiagonal()).inverse();
  Eigen::LLT<Mat> start(0.5 * (X_start_raw + X_start_raw.transpose()));
  if (!P_start.allFinite() || start.info() != Eigen::Success)
    throw InputError("CLF ellipsoid: the start must be positive definite");

  Search s;
  s.A = inverse_d.asDiagonal() * A * d.asDiagonal();
  const Mat Bn = inverse_d.asDiagonal() * B;
  s.N = Bn.cols() > 0 ? Mat(Eigen::FullPivLU<Mat>(Bn.transpose()).kernel()) : Mat::Identity(b, b);
  if (Bn.cols() > 0 && Eigen::FullPivLU<Mat>(Bn.transpose()).rank() == b) s.N.resize(b, 0);
  s.decay = options.decay;
  s.b = b;

  // The start's factor, scaled so that its largest X_ii is 1.
  const double scale = std::sqrt(X_start_raw.diagonal().maxCoeff());
  const Mat L0 = Mat(start.matrixL()) / scale;
  std::vector<double> x = LowerFactorParameters(L0);
  const unsigned dim = static_cast<unsigned>(x.size());
  const unsigned constraints = static_cast<unsigned>(b + (s.N.cols() > 0 ? 1 : 0));
  nlopt_opt opt = nlopt_create(NLOPT_LN_COBYLA, dim);
  nlopt_set_max_objective(opt, LogDeterminant, &s);
  const std::vector<double> tolerance(constraints, 1e-10);
  nlopt_add_inequality_mconstraint(opt, constraints, Constraints, &s, tolerance.data());
  nlopt_set_maxeval(opt, options.max_evaluations);
  nlopt_set_xtol_rel(opt, 1e-9);
  double value = 0.0;
  nlopt_optimize(opt, x.data(), &value);  // a stop by maxeval is a normal end
  nlopt_destroy(opt);

  ClfEllipsoid out;
  Mat X = FromLowerFactor(x.data(), b);
  // Into the cube exactly (COBYLA's constraints hold to its tolerance); the condition is
  // homogeneous in X, so the scaling keeps it.
  X /= X.diagonal().maxCoeff();
  const double largest = LargestConditionEigenvalue(s, X);
  out.feasible = std::isfinite(X.sum()) && Eigen::LLT<Mat>(X).info() == Eigen::Success &&
                 largest <= 1e-9 * X.norm();
  if (!out.feasible) return out;
  // Volume of {z^T X^-1 z <= 1} over the cube's 2^b: V_b sqrt(det X) / 2^b, V_b the unit ball's.
  const double unit_ball = std::pow(M_PI, 0.5 * b) / std::tgamma(0.5 * b + 1.0);
  out.box_fraction = unit_ball * std::sqrt(X.determinant()) / std::pow(2.0, b);
  out.P = inverse_d.asDiagonal() * X.inverse() * inverse_d.asDiagonal();
  out.P = 0.5 * (out.P + out.P.transpose());
  return out;
}

}  // namespace lyap
