#include "core/clf/quadratic_clf.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <type_traits>

#include "core/base/error.h"
#include "core/math/definite_form.h"
#include "core/math/interval_jet.h"

namespace lyap {

QuadraticClf::QuadraticClf(Mat P, Vec s_star) : P_(std::move(P)), s_star_(std::move(s_star)) {
  const long n = s_star_.size();
  if (P_.rows() != n || P_.cols() != n)
    throw InputError(
        StrCat("quadratic CLF: P must be ", n, " x ", n, ", got ", P_.rows(), " x ", P_.cols()));
  if (!P_.allFinite()) throw InputError("quadratic CLF: P has non-finite entries");
  if ((P_ - P_.transpose()).norm() > 1e-9 * (1.0 + P_.norm()))
    throw InputError("quadratic CLF: P must be symmetric");
  if (n > kMaxStateDim) return;
  convex_ = ProveConvex(P_);
  IntervalMatrix form;
  for (long i = 0; i < n; ++i)
    for (long j = 0; j < n; ++j) form.e[i][j] = Interval(P_(i, j));
  if (!FormIsDefinite(form, static_cast<int>(n), +1)) return;
  const Mat duals = (0.5 * (P_ + P_.transpose())).ldlt().solve(Mat::Identity(n, n));
  if (!duals.allFinite()) return;
  images_.resize(n * n);
  dual_norms_.resize(n);
  for (long d = 0; d < n; ++d) {
    Interval z_P_z(0.0);
    for (long i = 0; i < n; ++i) {
      Interval r(0.0);
      for (long j = 0; j < n; ++j)
        r += Interval(0.5) * (Interval(P_(i, j)) + Interval(P_(j, i))) * Interval(duals(j, d));
      images_[d * n + i] = r;
      z_P_z += Interval(duals(i, d)) * r;
    }
    // A direction whose z^T P z is not shown positive gives only V >= 0.
    dual_norms_[d] = z_P_z.lo > 0.0 ? z_P_z.hi : std::numeric_limits<double>::infinity();
  }
}

double QuadraticClf::LowerBoundAlong(const Interval* s, int direction) const {
  if (images_.empty()) return -std::numeric_limits<double>::infinity();
  const int n = state_dim();
  if (!std::isfinite(dual_norms_[direction])) return 0.0;  // V >= 0 is all it shows
  const Interval* r = &images_[direction * n];
  Interval r_dot_ds(0.0);
  for (int i = 0; i < n; ++i) r_dot_ds += r[i] * (s[i] - Interval(s_star_[i]));
  // The smallest |r . ds| over the box (0 when the interval holds 0).
  const Interval m(r_dot_ds.contains(0.0) ? 0.0
                                          : std::min(std::abs(r_dot_ds.lo), std::abs(r_dot_ds.hi)));
  return (m * m / Interval(dual_norms_[direction])).lo;
}

void QuadraticClf::Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V,
                            Eigen::Ref<Mat> grad_V, ClfWorkspace&) const {
  for (long c = 0; c < S.cols(); ++c) {
    const StateBuffer d = S.col(c) - s_star_;
    // Into the column itself, then scaled: "2.0 * P_ * d" would build a temporary per point.
    grad_V.col(c).noalias() = P_ * d;
    V[c] = d.dot(grad_V.col(c));
    grad_V.col(c) *= 2.0;
  }
}

template <typename T>
void QuadraticClf::EvaluateAt(const T* s, T& V, T* grad_V) const {
  const int n = state_dim();
  T ds[kMaxStateDim];
  for (int j = 0; j < n; ++j) ds[j] = s[j] - s_star_[j];
  V = ConstantLike(s[0], 0.0);
  for (int i = 0; i < n; ++i) {
    // Diagonal terms as squares, each pair once: over a box tighter than ds_i (P ds)_i.
    V += P_(i, i) * Square(ds[i]);
    for (int j = 0; j < i; ++j) V += (P_(i, j) + P_(j, i)) * (ds[i] * ds[j]);
    T grad = ConstantLike(s[0], 0.0);
    for (int j = 0; j < n; ++j)
      grad += (P_(i, j) + P_(j, i)) * ds[j];  // the exact gradient, symmetric or not
    grad_V[i] = grad;
  }
  // Not for second-order jets: their value enters only the power terms' Hessians through q,
  // and the range's cost there outweighed what it gave (docs/verification.md, "Second-order
  // forms").
  if constexpr (std::is_same_v<T, Interval> || std::is_same_v<T, IntervalJet>) {
    if (convex_) {
      Interval box[kMaxStateDim];
      bool point = true;  // at a point (a box's centre) the sum is as tight as the range
      for (int j = 0; j < n; ++j) {
        box[j] = IntervalValue(s[j]);
        point = point && box[j].lo == box[j].hi;
      }
      if (!point) {
        const Interval range = QuadraticFormRange(P_, s_star_, *convex_, box);
        NarrowTo(V, range.lo, range.hi);
      }
    }
  }
}

void QuadraticClf::EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const {
  EvaluateAt(s, V, grad_V);
}
void QuadraticClf::EvaluateBox(const Interval* s, Interval& V, Interval* grad_V) const {
  EvaluateAt(s, V, grad_V);
}
bool QuadraticClf::EvaluateBoxJet(const IntervalJet* s, IntervalJet& V, IntervalJet* grad_V) const {
  EvaluateAt(s, V, grad_V);
  return true;
}
bool QuadraticClf::EvaluateBoxHessianJet(const IntervalHessianJet* s, IntervalHessianJet& V,
                                         IntervalHessianJet* grad_V) const {
  EvaluateAt(s, V, grad_V);
  return true;
}

}  // namespace lyap
