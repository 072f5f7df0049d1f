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
// C = fl(W M), in any order and with or without fma, satisfies the standard error bound of a
// floating-point dot product (each of the K terms passes through at most K roundings of
// relative error u; plus eta/2 per product for underflow)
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
  abs_W = W.cwiseAbs();
  const double g = 2.0 * static_cast<double>(K + 1) * 0x1p-53;
  const double F = 1.0 + 4.0 * static_cast<double>(K + 4) * 0x1p-53;
  const double mu = 4.0 * static_cast<double>(K + 2) * (1.0 + abs_W.maxCoeff()) * 0x1p-1022;
  // The ends of X and Z as strided views of the Interval arrays, and the steps of Up, SumUp
  // and SumDown (core/math/interval.h) on whole arrays. A non-finite entry of X makes its
  // midpoint or radius inf or NaN, which every product it enters carries (0 * inf is NaN),
  // so the last step gives the whole line exactly where it reaches.
  static_assert(sizeof(Interval) == 2 * sizeof(double));
  using Strided = Eigen::Stride<Eigen::Dynamic, 2>;
  const Eigen::Map<const Mat, 0, Strided> lo(&x[0].lo, K, columns, Strided(2 * K, 2)),
      hi(&x[0].hi, K, columns, Strided(2 * K, 2));
  M = 0.5 * lo + 0.5 * hi;
  const auto r = (hi - M).cwiseMax(M - lo).array();
  T = (r + OutwardStep(r, 1) + g * M.array().abs()).matrix();
  C.noalias() = W * M;
  S.noalias() = abs_W * T;
  const auto scaled = S.array() * F;
  const auto padded = scaled + OutwardStep(scaled, 1) + mu;
  R = (padded + SumStep(padded)).matrix();
  const auto below = C.array() - R.array();
  const auto above = C.array() + R.array();
  const auto finite = C.array().isFinite() && R.array().isFinite();
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::Map<Mat, 0, Strided> out_lo(&z[0].lo, rows, columns, Strided(2 * rows, 2)),
      out_hi(&z[0].hi, rows, columns, Strided(2 * rows, 2));
  out_lo = finite.select(below - SumStep(below), -inf).matrix();
  out_hi = finite.select(above + SumStep(above), inf).matrix();
}

}  // namespace lyap
