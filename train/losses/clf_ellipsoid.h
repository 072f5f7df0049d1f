#pragma once
// The largest ellipsoid inside a box on which a linear system's control Lyapunov condition
// holds with a decay rate: for ds' = A ds + B u and V = ds^T P ds, the input cannot act on V
// where B^T P ds = 0, so there V' = ds^T (A^T P + P A) ds <= -2 decay V must hold on its
// own. With X = P^-1 and z = P ds this reads N^T (A X + X A^T + 2 decay X) N <= 0 for N a
// basis of B^T's null space: a linear matrix inequality in X, and det X (the ellipsoid's
// volume squared) is log-concave, so the largest such ellipsoid inside the box
// (X_ii <= d_i^2) is one convex problem. The block-power prior uses it for each block of the
// linearisation (train/losses/block_powers.h; docs/training.md, "Block powers").
//
// With input bounds |u_j| <= ubar_j the null-space condition is not enough: the input that
// makes V fall must also fit. The bounded variant asks for a linear feedback u = K ds that
// does it inside the ellipsoid: with Y = K X, A X + X A^T + B Y + Y^T B^T + 2 decay X <= 0
// and K_j X K_j^T = Y_j X^-1 Y_j^T <= ubar_j^2 (|K_j ds| <= ubar_j on the ellipsoid), still
// convex in (X, Y). The block-power design uses it for a block's unactuated states, driven
// by its actuated ones as bounded inputs.
#include "core/base/types.h"

namespace lyap {

struct ClfEllipsoidOptions {
  double decay = 0.05;          // [1/s]: V' <= -2 decay V wherever B^T grad V = 0
  int max_evaluations = 20000;  // of COBYLA (NLopt) on X's Cholesky factor (and Y)
  // Empty: the input is unbounded (the null-space condition). Otherwise m bounds > 0 on
  // |u_j| (about the equilibrium) and the feedback variant above.
  Vec input_bounds;
};

struct ClfEllipsoid {
  bool feasible = false;      // the inequality holds at the solution (relative tolerance 1e-9)
  Mat P;                      // X^-1: {ds^T P ds <= 1} inside the box, touching it
  double box_fraction = 0.0;  // the ellipsoid's share of the box's volume
  Mat K;  // with input_bounds: the feedback (m x b), |K_j ds| <= ubar_j on the ellipsoid
};

// A (b x b), B (b x m) and the box's half-widths d (b, > 0); P_start (b x b, positive
// definite) gives the search's start, scaled into the box. Throws InputError on mismatched
// sizes, d <= 0, decay < 0, a start that is not positive definite, or input bounds of the
// wrong size or not > 0. The bounded variant starts from the Riccati feedback (Q = R = I in
// box-normalised units) and its Lyapunov ellipsoid, scaled into the box and the bounds, and
// ignores P_start; it is infeasible when that feedback does not reach the decay.
ClfEllipsoid LargestClfEllipsoid(const Mat& A, const Mat& B, const Vec& d, const Mat& P_start,
                                 const ClfEllipsoidOptions& options);

}  // namespace lyap
