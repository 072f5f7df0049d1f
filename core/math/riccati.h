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

}  // namespace lyap
