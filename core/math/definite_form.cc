#include "core/math/definite_form.h"

#include <Eigen/Eigenvalues>

namespace lyap {

bool FormIsDefinite(const IntervalMatrix& S, int n, int sign) {
  IntervalMatrix sym;
  Mat centre(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      sym.e[i][j] = Interval(0.5) * (S.e[i][j] + S.e[j][i]);
      centre(i, j) = sym.e[i][j].mid();
    }
  if (!centre.allFinite()) return false;
  const Mat T = Eigen::SelfAdjointEigenSolver<Mat>(centre).eigenvectors();
  for (int a = 0; a < n; ++a) {
    Interval diagonal(0.0);
    Interval off(0.0);  // sum of |entries| off the diagonal, rounded outward
    for (int b = 0; b < n; ++b) {
      Interval entry(0.0);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) entry += Interval(T(i, a)) * sym.e[i][j] * Interval(T(j, b));
      if (b == a)
        diagonal = entry;
      else
        off += Interval(entry.mag());
    }
    const bool ok =
        sign > 0 ? (diagonal - Interval(off.hi)).lo > 0.0 : (diagonal + Interval(off.hi)).hi < 0.0;
    if (!ok) return false;
  }
  return true;
}

}  // namespace lyap
