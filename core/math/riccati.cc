#include "core/math/riccati.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "core/base/error.h"

namespace lyap {

double RiccatiResidual(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& P) {
  const Mat S = B * R.llt().solve(B.transpose());
  return (A.transpose() * P + P * A - P * S * P + Q).norm();
}

Mat SolveContinuousLyapunov(const Mat& A, const Mat& Q) {
  const long n = A.rows();
  if (A.cols() != n || Q.rows() != n || Q.cols() != n)
    throw InputError("Lyapunov: A and Q have inconsistent sizes");
  // vec(A^T P + P A) = (I kron A^T + A^T kron I) vec(P); n is small.
  Mat L = Mat::Zero(n * n, n * n);
  for (long i = 0; i < n; ++i) {
    L.block(i * n, i * n, n, n) += A.transpose();
    for (long j = 0; j < n; ++j) L.block(i * n, j * n, n, n).diagonal().array() += A(j, i);
  }
  const Vec p = L.fullPivLu().solve(-Q.reshaped());
  Mat P = p.reshaped(n, n);
  return 0.5 * (P + P.transpose());
}

Mat SolveContinuousRiccati(const Mat& A, const Mat& B, const Mat& Q, const Mat& R) {
  const long n = A.rows(), m = B.cols();
  if (A.cols() != n || B.rows() != n || Q.rows() != n || Q.cols() != n || R.rows() != m ||
      R.cols() != m)
    throw InputError("Riccati: A, B, Q, R have inconsistent sizes");
  Eigen::LLT<Mat> R_llt(R);
  if (R_llt.info() != Eigen::Success) throw InputError("Riccati: R must be positive definite");
  const Mat S = B * R_llt.solve(B.transpose());
  // Hamiltonian H = [A -S; -Q -A^T]; sign(H) by Newton's iteration with determinant scaling.
  Mat Z(2 * n, 2 * n);
  Z << A, -S, -Q, -A.transpose();
  for (int it = 0; it < 100; ++it) {
    Eigen::PartialPivLU<Mat> lu(Z);
    const double det_abs = std::abs(lu.determinant());
    if (!std::isfinite(det_abs) || det_abs == 0.0)
      throw InputError(
          "Riccati: the Hamiltonian has eigenvalues on the imaginary axis "
          "(is (A, B) stabilisable and (A, Q) detectable?)");
    const double c = std::pow(det_abs, -1.0 / (2.0 * n));
    const Mat Z_next = 0.5 * (c * Z + lu.inverse() / c);
    const double change = (Z_next - Z).norm() / Z.norm();
    Z = Z_next;
    if (change < 1e-13) break;
  }
  // P solves [W12; W22 + I] P = -[W11 + I; W21] in the least-squares sense.
  const Mat I = Mat::Identity(n, n);
  Mat M(2 * n, n), rhs(2 * n, n);
  M << Z.topRightCorner(n, n), Z.bottomRightCorner(n, n) + I;
  rhs << -(Z.topLeftCorner(n, n) + I), -Z.bottomLeftCorner(n, n);
  Mat P = M.colPivHouseholderQr().solve(rhs);
  P = 0.5 * (P + P.transpose());
  // Newton-Kleinman polish: the Lyapunov equation of the closed loop.
  for (int it = 0; it < 5; ++it) {
    const Mat K = R_llt.solve(B.transpose() * P);
    const Mat Acl = A - B * K;
    Mat P_next = SolveContinuousLyapunov(Acl, Q + K.transpose() * R * K);
    if (!P_next.allFinite()) break;
    const bool better = RiccatiResidual(A, B, Q, R, P_next) < RiccatiResidual(A, B, Q, R, P);
    if (!better) break;
    P = P_next;
  }
  if (!P.allFinite() || P.llt().info() != Eigen::Success)
    throw InputError("Riccati: no positive definite stabilising solution found");
  return P;
}

Linearization Linearize(const Problem& problem) {
  const int n = problem.n(), m = problem.m();
  Mat Df(n, n), Dg(n, n * m), f(n, 1), g(n, m);
  problem.system->EvaluateJacobians(problem.s_star.data(), Df.data(), Dg.data());
  problem.system->Evaluate(problem.s_star.data(), f.data(), g.data());
  Linearization lin{Df, g};
  for (int k = 0; k < m; ++k) lin.A += problem.u_star[k] * Dg.middleCols(k * n, n);
  return lin;
}

LqrDesign DesignLqr(const Problem& problem, const Mat& Q, const Mat& R) {
  const Linearization lin = Linearize(problem);
  LqrDesign design;
  design.P = SolveContinuousRiccati(lin.A, lin.B, Q, R);
  design.K = -R.llt().solve(lin.B.transpose() * design.P);
  return design;
}

Vec FaceDistances(const Problem& problem) {
  return (problem.s_star - problem.domain.lo).cwiseMin(problem.domain.hi - problem.s_star);
}

double LargestLevelInside(const Mat& P, const Vec& face_distance) {
  const Vec inverse_diagonal = P.inverse().diagonal();
  double rho = std::numeric_limits<double>::infinity();
  for (long i = 0; i < face_distance.size(); ++i)
    rho = std::min(rho, face_distance[i] * face_distance[i] / inverse_diagonal[i]);
  return rho;
}

double LargestLevelInside(const Mat& P, const Problem& problem) {
  return LargestLevelInside(P, FaceDistances(problem));
}

double SublevelVolumeFraction(const Mat& P, const Problem& problem, double rho) {
  const int n = problem.n();
  // Volume of {x^T P x <= rho}: pi^(n/2) / Gamma(n/2 + 1) rho^(n/2) / sqrt(det P).
  const double log_volume = 0.5 * n * std::log(std::numbers::pi) - std::lgamma(0.5 * n + 1.0) +
                            0.5 * n * std::log(rho) - 0.5 * std::log(P.determinant());
  double log_omega = 0.0;
  for (int i = 0; i < n; ++i) log_omega += std::log(problem.domain.hi[i] - problem.domain.lo[i]);
  return std::exp(log_volume - log_omega);
}

double SublevelVolumeFraction(const Mat& P, const Problem& problem) {
  return SublevelVolumeFraction(P, problem, LargestLevelInside(P, problem));
}

VolumeLqrDesign DesignLqrForVolume(const Problem& problem, bool tilt) {
  const int n = problem.n(), m = problem.m();
  const Linearization lin = Linearize(problem);
  // The share of the Riccati quadratic of weights (Q, r I); -1 where none exists.
  auto share_of = [&](const Mat& Q, double r) {
    try {
      const Mat P = SolveContinuousRiccati(lin.A, lin.B, Q, r * Mat::Identity(m, m));
      const double f = SublevelVolumeFraction(P, problem);
      return std::isfinite(f) ? f : -1.0;
    } catch (const InputError&) {
      return -1.0;
    }
  };
  auto pow10 = [](const Vec& x) {
    return Vec(x.unaryExpr([](double v) { return std::pow(10.0, v); }));
  };
  // log10 of q_1 .. q_n, then of r.
  Vec w = Vec::Zero(n + 1);
  auto share = [&](const Vec& weights) {
    if ((weights.array().abs() > 4.0).any()) return -1.0;
    return share_of(pow10(weights.head(n)).asDiagonal(), std::pow(10.0, weights[n]));
  };
  // Moves of one step in every subset of the weights (random signs in {-1, 0, 1} per weight,
  // reproducible): the share couples the weights through the smallest face level, so moving
  // one weight alone stalls where moving several together still gains (hcw: the velocity
  // weights up together).
  double best = share(w);
  std::mt19937_64 rng(1);
  for (double step : {1.0, 0.5, 0.25, 0.125}) {
    for (int failures = 0; failures < 40 * (n + 1);) {
      Vec trial = w;
      bool moved = false;
      for (int i = 0; i <= n; ++i) {
        const int sign = static_cast<int>(rng() % 3) - 1;
        trial[i] += sign * step;
        moved = moved || sign != 0;
      }
      const double f = moved ? share(trial) : -1.0;
      if (f > best * (1.0 + 1e-9)) {
        best = f;
        w = trial;
        failures = 0;
      } else {
        ++failures;
      }
    }
  }
  // With `tilt`, then Q = L L^T with L lower triangular: diagonal weights cannot tilt the
  // ellipsoid (cartpole: 5.5 % of Omega with the diagonal, 7.4 % with L). Each step perturbs
  // every entry of L by a normal variate times the step and the larger of its two diagonal
  // entries.
  const double r = std::pow(10.0, w[n]);
  Mat Q = pow10(w.head(n)).asDiagonal();  // exactly diagonal unless a tilt gains
  if (tilt) {
    Mat L = pow10(0.5 * w.head(n)).asDiagonal();
    std::normal_distribution<double> normal(0.0, 1.0);
    for (double step : {0.3, 0.1, 0.03}) {
      for (int trial_count = 0; trial_count < 3000; ++trial_count) {
        Mat trial = L;
        for (int i = 0; i < n; ++i)
          for (int j = 0; j <= i; ++j)
            trial(i, j) += step * normal(rng) * std::max(std::abs(L(i, i)), std::abs(L(j, j)));
        // Q must stay positive definite: a vanishing diagonal entry of L would make it singular.
        if ((trial.diagonal().array().abs() < 1e-6).any()) continue;
        const Mat trial_Q = trial * trial.transpose();
        const double f = share_of(trial_Q, r);
        if (f > best * (1.0 + 1e-9)) {
          best = f;
          L = trial;
          Q = trial_Q;
        }
      }
    }
  }
  VolumeLqrDesign out;
  out.Q = Q;
  out.r = r;
  out.lqr = DesignLqr(problem, out.Q, out.r * Mat::Identity(m, m));
  out.volume_fraction = SublevelVolumeFraction(out.lqr.P, problem);
  return out;
}

}  // namespace lyap
