#include "core/clf/power_terms.h"

#include <Eigen/Eigenvalues>
#include <array>
#include <cmath>

#include "core/base/error.h"

namespace lyap {

PowerTerms::PowerTerms(std::vector<Mat> forms, int power, double weight, const Vec& s_star)
    : power_(power), weight_(weight) {
  if (forms.empty()) throw InputError("power terms: at least one form is needed");
  if (power < 2 || power > 16)
    throw InputError(StrCat("power terms: the power ", power, " must be an integer in [2, 16]"));
  if (!std::isfinite(weight) || !(weight > 0.0))
    throw InputError(StrCat("power terms: the weight ", weight, " must be finite and > 0"));
  forms_.reserve(forms.size());
  for (size_t k = 0; k < forms.size(); ++k) {
    try {
      forms_.emplace_back(std::move(forms[k]), s_star);  // size, finiteness, symmetry
    } catch (const InputError& e) {
      throw InputError(StrCat("power terms: form ", k, ": ", e.what()));
    }
    const Mat& P = forms_.back().P();
    const double smallest = Eigen::SelfAdjointEigenSolver<Mat>(P).eigenvalues().minCoeff();
    if (smallest < -1e-12 * P.cwiseAbs().maxCoeff())
      throw InputError(StrCat("power terms: form ", k,
                              " must be positive semidefinite (its smallest eigenvalue is ",
                              smallest, ")"));
  }
}

PowerTerms::Workspace PowerTerms::CreateWorkspace(int n, int max_block) const {
  Workspace ws;
  ws.q.resize(max_block);
  ws.grad_q.resize(n, max_block);
  return ws;
}

void PowerTerms::Add(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                     Workspace& ws) const {
  const long B = S.cols();
  auto q = ws.q.head(B);
  auto grad_q = ws.grad_q.leftCols(B);
  for (const QuadraticClf& form : forms_) {
    form.Evaluate(S, q, grad_q, ws.form_ws);
    for (long c = 0; c < B; ++c) {
      const double lower = IntegerPower(q[c], power_ - 1);  // q^(p-1)
      V[c] += weight_ * lower * q[c];
      grad_V.col(c) += (weight_ * power_ * lower) * grad_q.col(c);
    }
  }
}

double PowerTerms::ValueAt(const double* s) const {
  const QuadraticClf& first = forms_.front();
  const int n = first.state_dim();
  std::array<double, kMaxStateDim> ds;
  for (int j = 0; j < n; ++j) ds[j] = s[j] - first.s_star()[j];
  double W = 0.0;
  for (const QuadraticClf& form : forms_) {
    double q = 0.0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) q += ds[i] * form.P()(i, j) * ds[j];
    W += weight_ * IntegerPower(q, power_);
  }
  return W;
}

template <typename T>
void PowerTerms::AddAt(const T* s, T& V, T* grad_V) const {
  const int n = forms_.front().state_dim();
  std::array<T, kMaxStateDim> grad_q;
  for (const QuadraticClf& form : forms_) {
    T q;
    form.EvaluateIn(s, q, grad_q.data());
    const T lower = IntegerPower(q, power_ - 1);
    V += weight_ * IntegerPower(q, power_);
    const T slope = (weight_ * power_) * lower;
    for (int j = 0; j < n; ++j) grad_V[j] += slope * grad_q[j];
  }
}

template void PowerTerms::AddAt(const ADScalar*, ADScalar&, ADScalar*) const;
template void PowerTerms::AddAt(const Interval*, Interval&, Interval*) const;
template void PowerTerms::AddAt(const IntervalJet*, IntervalJet&, IntervalJet*) const;
template void PowerTerms::AddAt(const IntervalHessianJet*, IntervalHessianJet&,
                                IntervalHessianJet*) const;

}  // namespace lyap
