#include "core/math/interval_product.h"

#include <cmath>
#include <limits>
#include <vector>

namespace lyap {

// Let u = 2^-53 (round to nearest), eta = 2^-1074 (the smallest subnormal) and K = cols(W).
// Each interval [lo, hi] of X becomes a midpoint m = fl(lo/2 + hi/2), which lies in
// [lo, hi], and a radius r = Up(max(fl(hi - m), fl(m - lo))) >= the exact distances (one
// rounding, then a step outward), so every x in it satisfies |x - m| <= r. Then for the exact
// product,
//   W x = W m + W (x - m),  |W (x - m)| <= |W| r.
// C = fl(W M), in any order and with or without fma, satisfies (Higham, Accuracy and
// Stability of Numerical Algorithms, 2nd ed., 3.1 and 3.5; plus eta/2 per product for
// underflow)
//   |C - W M| <= gamma_K |W| |M| + K eta,  gamma_K = K u / (1 - K u) <= 2 K u =: g_K.
// So R >= |W| r + g |W| |M| + K eta with g >= g_K suffices. S = fl(|W| T), T = fl(r + fl(g
// |M|)), is a sum of nonnegative products computed to nearest, so S >= (1 - gamma_{K+2})
// |W| (r + g |M|) - (K + 2) (1 + max|W|) eta, and 1 / (1 - gamma_{K+2}) <= 1 + 4 (K + 2) u
// while (K + 2) u <= 1/4. Hence
//   R = SumUp(Up(fl(S F)) + mu),  F = 1 + 4 (K + 4) u,  mu = 4 (K + 2) (1 + max|W|) 2^-1022,
// bounds the error (mu, a normal number, covers every eta term many times over; subnormal
// operands would slow this CPU down, core/math/interval.h). The enclosure is
// [SumDown(C - R), SumUp(C + R)], each difference rounded once and moved outward.
void EnclosePointTimesInterval(const Mat& W, const Interval* x, int columns, Interval* z) {
  const long rows = W.rows(), K = W.cols();
  const double inf = std::numeric_limits<double>::infinity();
  // Scratch that only grows: the layers of one network differ in size, and the prover calls
  // this for every box.
  thread_local std::vector<double> storage;
  const size_t need = static_cast<size_t>(2 * K * columns + 3 * rows * columns + rows * K);
  if (storage.size() < need) storage.resize(need);
  double* next = storage.data();
  auto take = [&](long r, long c) {
    Eigen::Map<Mat> map(next, r, c);
    next += r * c;
    return map;
  };
  Eigen::Map<Mat> M = take(K, columns), T = take(K, columns), C = take(rows, columns),
                  S = take(rows, columns), R = take(rows, columns), abs_W = take(rows, K);
  const double g = 2.0 * static_cast<double>(K + 1) * 0x1p-53;
  abs_W = W.cwiseAbs();
  const double max_W = abs_W.size() > 0 ? abs_W.maxCoeff() : 0.0;
  const double F = 1.0 + 4.0 * static_cast<double>(K + 4) * 0x1p-53;
  const double mu = 4.0 * static_cast<double>(K + 2) * (1.0 + max_W) * 0x1p-1022;
  // The ends of X as strided views of the Interval array; the same steps as the scalar
  // Up, SumUp and SumDown of core/math/interval.h (for finite values), a column at a time.
  static_assert(sizeof(Interval) == 2 * sizeof(double));
  using Strided = Eigen::Stride<Eigen::Dynamic, 2>;
  const Eigen::Map<const Mat, 0, Strided> lo(&x[0].lo, K, columns, Strided(2 * K, 2)),
      hi(&x[0].hi, K, columns, Strided(2 * K, 2));
  auto up = [](const auto& v) { return v + 2.0 * (v.abs() * 0x1p-52 + 0x1p-1022); };
  auto sum_up = [](const auto& v) { return v + 0x1p-51 * v.abs(); };
  if (lo.allFinite() && hi.allFinite()) {
    M = 0.5 * lo + 0.5 * hi;
    const auto r = up((hi - M).cwiseMax(M - lo).array());
    T = (r + g * M.array().abs()).matrix();
    C.noalias() = W * M;
    S.noalias() = abs_W * T;
    R = sum_up(up(S.array() * F) + mu).matrix();
    if (C.allFinite() && R.allFinite()) {
      Eigen::Map<Mat, 0, Strided> out_lo(&z[0].lo, rows, columns, Strided(2 * rows, 2)),
          out_hi(&z[0].hi, rows, columns, Strided(2 * rows, 2));
      const auto below = C.array() - R.array();
      const auto above = C.array() + R.array();
      out_lo = (below - 0x1p-51 * below.abs()).matrix();
      out_hi = sum_up(above).matrix();
      return;
    }
  }
  // Non-finite entries or results: entry by entry, the whole line where they reach.
  thread_local std::vector<char> column_finite;
  column_finite.assign(columns, 1);
  for (int j = 0; j < columns; ++j)
    for (long k = 0; k < K; ++k) {
      const Interval& v = x[k + j * K];
      if (!(std::isfinite(v.lo) && std::isfinite(v.hi))) {
        column_finite[j] = 0;
        M(k, j) = T(k, j) = 0.0;
        continue;
      }
      const double m = 0.5 * v.lo + 0.5 * v.hi;
      const double r = Up(std::max(v.hi - m, m - v.lo));
      M(k, j) = m;
      T(k, j) = r + g * std::abs(m);
    }
  C.noalias() = W * M;
  S.noalias() = abs_W * T;
  for (int j = 0; j < columns; ++j)
    for (long i = 0; i < rows; ++i) {
      Interval& out = z[i + j * rows];
      const double c = C(i, j);
      const double radius = SumUp(Up(S(i, j) * F) + mu);
      if (!column_finite[j] || !std::isfinite(c) || !std::isfinite(radius)) {
        out = Interval(-inf, inf);
        continue;
      }
      out = Interval(SumDown(c - radius), SumUp(c + radius));
    }
}

}  // namespace lyap
