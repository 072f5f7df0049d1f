// AffineLayer for intervals and interval jets of both orders (core/nn/mlp.h): every value and
// derivative enclosure of h and t is a column of one interval matrix, so one enclosed product
// (core/math/interval_product.h) gives z and dz, jets and all.
#include <algorithm>
#include <vector>

#include "core/math/interval_hessian_jet.h"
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

namespace {

// The enclosures a jet is made of, in one order: its value, then its derivatives (and the
// Hessian's entries, core/math/interval_hessian_jet.h), for a jet of `dims` variables.
int PartCount(const IntervalJet*, int dims) { return 1 + dims; }
int PartCount(const IntervalHessianJet*, int dims) { return 1 + dims + HessianEntries(dims); }
Interval PartOf(const IntervalJet& x, int q, int /*dims*/) {
  return q == 0 ? x.v : x.Derivative(q - 1);
}
Interval PartOf(const IntervalHessianJet& x, int q, int dims) {
  return q == 0 ? x.v : q <= dims ? x.d[q - 1] : x.h[q - 1 - dims];
}
Interval& PartRef(IntervalJet& x, int q, int /*dims*/) { return q == 0 ? x.v : x.d[q - 1]; }
Interval& PartRef(IntervalHessianJet& x, int q, int dims) {
  return q == 0 ? x.v : q <= dims ? x.d[q - 1] : x.h[q - 1 - dims];
}

// Every part of h and t is a column of one interval matrix: one enclosed product gives z and
// dz, jets and all.
template <typename J>
void AffineLayerOfJets(const DenseLayer& L, int n, const J* h, const J* t, J* z, J* dz) {
  const int w = static_cast<int>(L.W.rows()), in = static_cast<int>(L.W.cols());
  // The jets' derivative count: that of the inputs (a constant jet has none).
  int dims = 0;
  for (int k = 0; k < in; ++k) dims = std::max(dims, h[k].n);
  for (int k = 0; k < in * n; ++k) dims = std::max(dims, t[k].n);
  const int parts = PartCount(h, dims);
  const int jets = 1 + n;  // h, then t_1 ... t_n
  thread_local std::vector<Interval> x, product;
  x.resize(static_cast<size_t>(in) * jets * parts);
  product.resize(static_cast<size_t>(w) * jets * parts);
  auto gather = [&](const J* column, int jet) {
    for (int q = 0; q < parts; ++q)
      for (int k = 0; k < in; ++k) x[k + (jet * parts + q) * in] = PartOf(column[k], q, dims);
  };
  gather(h, 0);
  for (int j = 0; j < n; ++j) gather(t + j * in, 1 + j);
  EnclosePointTimesInterval(L.W, x.data(), jets * parts, product.data());
  auto scatter = [&](J* column, int jet) {
    for (int i = 0; i < w; ++i) {
      J& r = column[i];
      r = J(product[i + jet * parts * w]);
      r.n = dims;
      for (int q = 1; q < parts; ++q) PartRef(r, q, dims) = product[i + (jet * parts + q) * w];
    }
  };
  scatter(z, 0);
  for (int i = 0; i < w; ++i) z[i].v = z[i].v + Interval(L.b[i]);
  for (int j = 0; j < n; ++j) scatter(dz + j * w, 1 + j);
}

}  // namespace

void AffineLayer(const DenseLayer& L, int n, const IntervalJet* h, const IntervalJet* t,
                 IntervalJet* z, IntervalJet* dz) {
  AffineLayerOfJets(L, n, h, t, z, dz);
}
void AffineLayer(const DenseLayer& L, int n, const IntervalHessianJet* h,
                 const IntervalHessianJet* t, IntervalHessianJet* z, IntervalHessianJet* dz) {
  AffineLayerOfJets(L, n, h, t, z, dz);
}

}  // namespace lyap
