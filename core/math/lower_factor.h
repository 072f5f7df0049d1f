#pragma once
// A symmetric positive semidefinite matrix L L^T parametrised by the lower triangle of L, row
// by row (n (n + 1) / 2 numbers): the parameters of the local searches over quadratic forms
// (train/losses/volume_quadratic.h, train/losses/clf_ellipsoid.h).
#include <vector>

#include "core/base/types.h"

namespace lyap {

// The index of L(i, i) among the parameters.
inline int LowerFactorDiagonalIndex(int i) { return i * (i + 1) / 2 + i; }

// L's lower triangle, row by row.
inline std::vector<double> LowerFactorParameters(const Mat& L) {
  std::vector<double> x;
  for (int i = 0; i < L.rows(); ++i)
    for (int j = 0; j <= i; ++j) x.push_back(L(i, j));
  return x;
}

// L L^T from the parameters of an n x n factor.
inline Mat FromLowerFactor(const double* x, int n) {
  Mat L = Mat::Zero(n, n);
  for (int i = 0, k = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j) L(i, j) = x[k++];
  return L * L.transpose();
}

}  // namespace lyap
