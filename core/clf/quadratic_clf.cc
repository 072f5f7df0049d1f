#include "core/clf/quadratic_clf.h"

#include "core/base/error.h"

namespace lyap {

QuadraticClf::QuadraticClf(Mat P, Vec s_star) : P_(std::move(P)), s_star_(std::move(s_star)) {
  const long n = s_star_.size();
  if (P_.rows() != n || P_.cols() != n)
    throw InputError(
        StrCat("quadratic CLF: P must be ", n, " x ", n, ", got ", P_.rows(), " x ", P_.cols()));
  if (!P_.allFinite()) throw InputError("quadratic CLF: P has non-finite entries");
  if ((P_ - P_.transpose()).norm() > 1e-9 * (1.0 + P_.norm()))
    throw InputError("quadratic CLF: P must be symmetric");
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

}  // namespace lyap
