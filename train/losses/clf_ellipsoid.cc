#include "train/losses/clf_ellipsoid.h"

#include <nlopt.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/base/error.h"
#include "core/math/lower_factor.h"
#include "core/math/riccati.h"

namespace lyap {

namespace {

// The margin the searches keep on the conditions (COBYLA's end meets its constraints only to a
// tolerance), and the largest constraint value of a point that still keeps most of it.
constexpr double kConditionMargin = 1e-7;
constexpr double kWithinMargin = 0.9 * kConditionMargin;

// In box-normalised coordinates z = ds / d: the box is the unit cube.
struct Search {
  Mat A;  // D^-1 A D
  Mat N;  // null space of (D^-1 B)^T
  double decay;
  int b;
  // The bounded variant: D^-1 B, the bounds, and Y (m x b) after X's factor in the parameters.
  Mat B;
  Vec bounds;
  int m = 0;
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
  if (count > static_cast<unsigned>(s.b))
    c[s.b] = LargestConditionEigenvalue(s, X) + kConditionMargin;
}

Mat FeedbackTerm(const Search& s, const double* x) {
  Mat Y(s.m, s.b);
  for (int i = 0, k = s.b * (s.b + 1) / 2; i < s.m; ++i)
    for (int j = 0; j < s.b; ++j) Y(i, j) = x[k++];
  return Y;
}

double LargestFeedbackEigenvalue(const Search& s, const Mat& X, const Mat& Y) {
  const Mat M =
      s.A * X + X * s.A.transpose() + s.B * Y + Y.transpose() * s.B.transpose() + 2.0 * s.decay * X;
  return Eigen::SelfAdjointEigenSolver<Mat>(0.5 * (M + M.transpose())).eigenvalues().maxCoeff();
}

// Y_j X^-1 Y_j^T - ubar_j^2: the feedback's largest |u_j| on the ellipsoid, squared, less the
// bound's (infinite where X is not positive definite).
Vec InputExcess(const Search& s, const Mat& X, const Mat& Y) {
  const Eigen::LLT<Mat> llt(X);
  Vec excess(s.m);
  for (int j = 0; j < s.m; ++j)
    excess[j] = llt.info() == Eigen::Success
                    ? Y.row(j).dot(llt.solve(Vec(Y.row(j).transpose()))) - s.bounds[j] * s.bounds[j]
                    : std::numeric_limits<double>::infinity();
  return excess;
}

void BoundedConstraints(unsigned, double* c, unsigned, const double* x, double*, void* data) {
  const Search& s = *static_cast<const Search*>(data);
  const Mat X = FromLowerFactor(x, s.b), Y = FeedbackTerm(s, x);
  for (int i = 0; i < s.b; ++i) c[i] = X(i, i) - 1.0;
  c[s.b] = LargestFeedbackEigenvalue(s, X, Y) + kConditionMargin;
  const Vec excess = InputExcess(s, X, Y);
  // Relative to the bound, with the same margin.
  for (int j = 0; j < s.m; ++j)
    c[s.b + 1 + j] = std::min(excess[j] / (s.bounds[j] * s.bounds[j]), 1e300) + kConditionMargin;
}

// COBYLA (NLopt) from x, restarted from its end while that gains: on the Cholesky factor the
// convex problem is not convex, and one run can stall short of the optimum. A stop by the
// evaluation limit is a normal end.
void MaximiseLogDeterminant(Search* s, nlopt_mfunc constraints, unsigned count, int max_evaluations,
                            std::vector<double>& x) {
  const std::vector<double> tolerance(count, 1e-10);
  auto Feasible = [&](std::vector<double>& point) {
    std::vector<double> c(count);
    constraints(count, c.data(), static_cast<unsigned>(point.size()), point.data(), nullptr, s);
    return *std::max_element(c.begin(), c.end()) <= kWithinMargin;
  };
  double previous = -std::numeric_limits<double>::infinity();
  for (int run = 0; run < 8; ++run) {
    nlopt_opt opt = nlopt_create(NLOPT_LN_COBYLA, static_cast<unsigned>(x.size()));
    nlopt_set_max_objective(opt, LogDeterminant, s);
    nlopt_add_inequality_mconstraint(opt, count, constraints, s, tolerance.data());
    nlopt_set_maxeval(opt, max_evaluations);
    nlopt_set_xtol_rel(opt, 1e-9);
    double value = 0.0;
    std::vector<double> trial = x;
    nlopt_optimize(opt, trial.data(), &value);
    nlopt_destroy(opt);
    // An end that breaks the constraints replaces x only when x breaks them too (the plain
    // search's start may): then the caller's check of the end decides.
    if (!Feasible(trial) && Feasible(x)) break;
    x = trial;
    if (value <= previous + 1e-6) break;
    previous = value;
  }
}

double UnitBallVolume(int b) { return std::pow(M_PI, 0.5 * b) / std::tgamma(0.5 * b + 1.0); }

ClfEllipsoid LargestBoundedClfEllipsoid(const Mat& A, const Mat& B, const Vec& d,
                                        const ClfEllipsoidOptions& options) {
  const int b = static_cast<int>(A.rows()), m = static_cast<int>(B.cols());
  const Vec inverse_d = d.cwiseInverse();
  Search s;
  s.A = inverse_d.asDiagonal() * A * d.asDiagonal();
  s.B = inverse_d.asDiagonal() * B;
  s.bounds = options.input_bounds;
  s.decay = options.decay;
  s.b = b;
  s.m = m;
  ClfEllipsoid out;
  // Strictly feasible starts: the Riccati feedback K = -B^T P of the system shifted by the
  // decay, with X = P^-1, meets A X + X A^T + B Y + Y^T B^T + 2 decay X = -X (Q + K^T K) X < 0,
  // and scaled (the conditions are homogeneous in (X, Y)) the box and the bounds; a small
  // state weight Q = q I asks for a low gain, which tight bounds favour. COBYLA stalls short
  // of the optimum from some starts, so it runs from each, and by continuation: first with
  // the bounds 8, 4 and 2 times larger, each stage's best, scaled by 1/4 (feasible for the
  // halved bounds), one more start of the next.
  const unsigned constraints = static_cast<unsigned>(b + 1 + m);
  auto riccati_start = [&](double q, std::vector<double>& x_q) {
    Mat P;
    try {
      P = SolveContinuousRiccati(s.A + s.decay * Mat::Identity(b, b), s.B, q * Mat::Identity(b, b),
                                 Mat::Identity(m, m));
    } catch (const InputError&) {
      return false;  // not stabilisable with this decay
    }
    Mat X_q = P.inverse();
    const Mat K_q = -s.B.transpose() * P;
    X_q /= 1.01 * X_q.diagonal().maxCoeff();
    for (int j = 0; j < m; ++j) {
      const double usage = K_q.row(j).dot(X_q * K_q.row(j).transpose());
      const double allowed = 0.99 * s.bounds[j] * s.bounds[j];  // strictly inside the margins
      if (usage > allowed) X_q *= allowed / usage;
    }
    const Eigen::LLT<Mat> llt(X_q);
    if (!X_q.allFinite() || llt.info() != Eigen::Success) return false;
    x_q = LowerFactorParameters(Mat(llt.matrixL()));
    const Mat Y_q = K_q * X_q;
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < b; ++j) x_q.push_back(Y_q(i, j));
    return true;
  };
  std::vector<double> x;
  for (double stretch : {8.0, 4.0, 2.0, 1.0}) {
    s.bounds = stretch * options.input_bounds;
    std::vector<std::vector<double>> starts;
    if (!x.empty()) {
      for (double& value : x) value *= 0.5;  // X's factor by 1/2, Y by 1/4 below
      for (size_t i = b * (b + 1) / 2; i < x.size(); ++i) x[i] *= 0.5;
      starts.push_back(x);
    }
    for (double q : {1.0, 1e-2, 1e-4})
      if (std::vector<double> x_q; riccati_start(q, x_q)) starts.push_back(x_q);
    double best_log_det = -std::numeric_limits<double>::infinity();
    x.clear();
    for (std::vector<double>& start : starts) {
      // More parameters than the plain search: more evaluations.
      MaximiseLogDeterminant(&s, BoundedConstraints, constraints, 2 * options.max_evaluations,
                             start);
      std::vector<double> c(constraints);
      BoundedConstraints(constraints, c.data(), 0, start.data(), nullptr, &s);
      const double log_det = LogDeterminant(0, start.data(), nullptr, &s);
      if (*std::max_element(c.begin(), c.end()) <= kWithinMargin && log_det > best_log_det) {
        best_log_det = log_det;
        x = start;
      }
    }
    if (x.empty()) return out;
  }

  Mat X = FromLowerFactor(x.data(), b);
  Mat Y = FeedbackTerm(s, x.data());
  // Into the cube (COBYLA's constraints hold to its tolerance): shrinking (X, Y) together
  // keeps the inequality and lowers the input's use. Growing would not, so it is not done.
  const double shrink = std::max(1.0, X.diagonal().maxCoeff());
  X /= shrink;
  Y /= shrink;
  const Vec excess = InputExcess(s, X, Y);
  out.feasible = std::isfinite(X.sum() + Y.sum()) && Eigen::LLT<Mat>(X).info() == Eigen::Success &&
                 LargestFeedbackEigenvalue(s, X, Y) <= 1e-9 * X.norm() &&
                 (excess.array() <= 1e-9 * s.bounds.array().square()).all();
  if (!out.feasible) return out;
  out.box_fraction = UnitBallVolume(b) * std::sqrt(X.determinant()) / std::pow(2.0, b);
  const Mat X_inverse = X.inverse();
  out.P = inverse_d.asDiagonal() * X_inverse * inverse_d.asDiagonal();
  out.P = 0.5 * (out.P + out.P.transpose());
  out.K = Y * X_inverse * inverse_d.asDiagonal();
  return out;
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
  if (options.input_bounds.size() > 0) {
    if (options.input_bounds.size() != B.cols() || !(options.input_bounds.minCoeff() > 0.0) ||
        !options.input_bounds.allFinite())
      throw InputError(StrCat("CLF ellipsoid: needs ", B.cols(), " finite input bounds > 0"));
    return LargestBoundedClfEllipsoid(A, B, d, options);
  }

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
  MaximiseLogDeterminant(&s, Constraints, static_cast<unsigned>(b + (s.N.cols() > 0 ? 1 : 0)),
                         options.max_evaluations, x);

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
  out.box_fraction = UnitBallVolume(b) * std::sqrt(X.determinant()) / std::pow(2.0, b);
  out.P = inverse_d.asDiagonal() * X.inverse() * inverse_d.asDiagonal();
  out.P = 0.5 * (out.P + out.P.transpose());
  return out;
}

}  // namespace lyap
