#pragma once
// Continuous-time algebraic Riccati equation and LQR gains.
#include "core/base/types.h"
#include "core/systems/problem.h"

namespace lyap {

// The stabilising solution P = P^T > 0 of  A^T P + P A - P B R^-1 B^T P + Q = 0, by the
// matrix sign function of the Hamiltonian (with determinant scaling) followed by Newton-
// Kleinman refinement. Throws InputError if (A, B) is not stabilisable enough for the
// iteration to converge, or the dimensions disagree, or R is not positive definite.
Mat SolveContinuousRiccati(const Mat& A, const Mat& B, const Mat& Q, const Mat& R);
// The solution P of A^T P + P A + Q = 0 (Kronecker products: for small n), symmetrised; P is
// positive definite when A is Hurwitz and Q is. Throws InputError on inconsistent sizes.
Mat SolveContinuousLyapunov(const Mat& A, const Mat& Q);
// || A^T P + P A - P B R^-1 B^T P + Q ||_F.
double RiccatiResidual(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& P);

struct Linearization {
  Mat A;  // d f_tilde / ds at s*, with f_tilde = f + g u*
  Mat B;  // g(s*)
};
// Exact (automatic differentiation) linearisation about (s*, u*).
Linearization Linearize(const Problem& problem);

struct LqrDesign {
  Mat K;  // u = u* + K (s - s*),  K = -R^-1 B^T P
  Mat P;
};
LqrDesign DesignLqr(const Problem& problem, const Mat& Q, const Mat& R);

// The largest level rho with {ds^T P ds <= rho} inside Omega: the smallest d^2 / (P^-1)_ii
// over the faces ds_i = d.
double LargestLevelInside(const Mat& P, const Problem& problem);
// The same for the box |ds_i| <= face_distance[i] (the nearer face on each side of s*).
double LargestLevelInside(const Mat& P, const Vec& face_distance);
// The distance from s* to Omega's nearer face in each coordinate, min(s* - lo, hi - s*).
Vec FaceDistances(const Problem& problem);
// {ds^T P ds <= rho}'s share of Omega's volume (P positive definite; the set's volume,
// whether or not it lies inside Omega); without rho, at LargestLevelInside.
double SublevelVolumeFraction(const Mat& P, const Problem& problem, double rho);
double SublevelVolumeFraction(const Mat& P, const Problem& problem);

// A Riccati quadratic chosen for that share, from Q = I, R = I: Q = diag(q), R = r I by random
// steps of 1, 1/2, 1/4, 1/8 on log10 of several weights at once (weights kept in [1e-4, 1e4]);
// with `tilt`, then a full Q = L L^T by random steps of L's lower triangle from diag(sqrt(q)),
// relative sizes 0.3, 0.1, 0.03 (both reproducible). Q = I, R = I fits s* well but can give a
// thin ellipsoid: on hcw's [-1, 1]^4 it takes 20.6 % of Omega, the chosen weights 30.8 % (the
// tilt gains nothing there; on cartpole 5.5 % -> 7.4 %, on the quadrotor 0.29 % -> 0.69 %).
// Whether V' < 0 holds on it with bounded inputs is not part of the search: the quadrotor's
// tilted set is refuted with the CLF controller, its diagonal one is not (docs/systems.md).
struct VolumeLqrDesign {
  LqrDesign lqr;
  Mat Q;  // the state weight of lqr
  double r = 1.0;
  double volume_fraction = 0.0;
};
VolumeLqrDesign DesignLqrForVolume(const Problem& problem, bool tilt = false);

}  // namespace lyap
