// AffineLayer for intervals and interval jets (core/nn/mlp.h): every value and derivative
// enclosure of h and t is a column of one interval matrix, so one enclosed product
// (core/math/interval_product.h) gives z and dz, jets and all.
#include <algorithm>
#include <vector>

#include "core/math/interval_jet.h"
#include "core/math/interval_product.h"
#include "core/nn/mlp.h"

namespace lyap {

void AffineLayer(const DenseLayer& L, int n, const Interval* h, const Interval* t, Interval* z,
                 Interval* dz) {
  const int w = static_cast<int>(L.W.rows()), in = static_cast<int>(L.W.cols());
  thread_local std::vector<Interval> x, product;
  // Columns: h, then t_1 ... t_n (t is already column-major in x n).
  x.resize(static_cast<size_t>(in) * (1 + n));
  product.resize(static_cast<size_t>(w) * (1 + n));
  for (int k = 0; k < in; ++k) x[k] = h[k];
  for (int k = 0; k < in * n; ++k) x[in + k] = t[k];
  EnclosePointTimesInterval(L.W, x.data(), 1 + n, product.data());
  for (int i = 0; i < w; ++i) z[i] = product[i] + Interval(L.b[i]);
  for (int k = 0; k < w * n; ++k) dz[k] = product[w + k];
}

void AffineLayer(const DenseLayer& L, int n, const IntervalJet* h, const IntervalJet* t,
                 IntervalJet* z, IntervalJet* dz) {
  const int w = static_cast<int>(L.W.rows()), in = static_cast<int>(L.W.cols());
  // The jets' derivative count: that of the inputs (a constant jet has none).
  int dims = 0;
  for (int k = 0; k < in; ++k) dims = std::max(dims, h[k].n);
  for (int k = 0; k < in * n; ++k) dims = std::max(dims, t[k].n);
  const int parts = 1 + dims;  // value, then each derivative
  const int jets = 1 + n;      // h, then t_1 ... t_n
  thread_local std::vector<Interval> x, product;
  x.resize(static_cast<size_t>(in) * jets * parts);
  product.resize(static_cast<size_t>(w) * jets * parts);
  auto gather = [&](const IntervalJet* column, int jet) {
    for (int q = 0; q < parts; ++q)
      for (int k = 0; k < in; ++k)
        x[k + (jet * parts + q) * in] = q == 0 ? column[k].v : column[k].Derivative(q - 1);
  };
  gather(h, 0);
  for (int j = 0; j < n; ++j) gather(t + j * in, 1 + j);
  EnclosePointTimesInterval(L.W, x.data(), jets * parts, product.data());
  auto scatter = [&](IntervalJet* column, int jet) {
    for (int i = 0; i < w; ++i) {
      IntervalJet& r = column[i];
      r = IntervalJet(product[i + jet * parts * w]);
      r.n = dims;
      for (int q = 1; q < parts; ++q) r.d[q - 1] = product[i + (jet * parts + q) * w];
    }
  };
  scatter(z, 0);
  for (int i = 0; i < w; ++i) z[i].v = z[i].v + Interval(L.b[i]);
  for (int j = 0; j < n; ++j) scatter(dz + j * w, 1 + j);
}

}  // namespace lyap
