#pragma once
// Rigorous definiteness of a symmetric interval quadratic form, for the sound verifier's local
// certificate (verify/sound/local_certificate.h) and the quadratic CLF's lower bounds
// (core/clf/quadratic_clf.h).
#include "core/base/types.h"
#include "core/math/interval.h"

namespace lyap {

// An n x n interval matrix (row i, column j).
struct IntervalMatrix {
  Interval e[kMaxStateDim][kMaxStateDim];
};

// sign = +1: d^T S d > 0 for every d != 0 and every matrix S in [S]; -1: < 0. The symmetric
// part of [S] is taken to the eigenbasis T of its midpoint (floating point: any T will do),
// T^T [Sym S] T enclosed, and Gershgorin's discs of that interval matrix must lie on the
// wanted side of 0. Then T is nonsingular (a singular one would leave an eigenvalue 0) and
// the form has the sign for all d.
bool FormIsDefinite(const IntervalMatrix& S, int n, int sign);

}  // namespace lyap
