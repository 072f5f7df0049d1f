#include "core/control/network_controller.h"

#include <algorithm>

#include "core/base/error.h"
#include "core/base/thread_scratch.h"

namespace lyap {

NetworkController::NetworkController(Mlp psi, const Box& input_bounds, const Vec& s_star,
                                     const Vec& u_star)
    : psi_(std::move(psi)),
      s_star_(s_star),
      lo_(input_bounds.lo - u_star),
      hi_(input_bounds.hi - u_star) {
  if (psi_.layers().empty() || psi_.input_dim() != s_star_.size() ||
      psi_.output_dim() != input_bounds.dim())
    throw InputError(StrCat("a network controller must map ", s_star_.size(), " states to ",
                            input_bounds.dim(), " inputs"));
  if (psi_.max_width() > kMaxWidth || psi_.input_dim() > kMaxStateDim)
    throw InputError(StrCat("network controller layers must be at most ", kMaxWidth, " wide"));
  set_parameters(psi_.parameters());
}

void NetworkController::set_parameters(const Vec& theta) {
  psi_.set_parameters(theta);
  psi_star_.resize(psi_.output_dim());
  PsiAt(s_star_.data(), psi_star_.data());
  const int n = psi_.input_dim(), m = psi_.output_dim();
  std::vector<Interval> star(s_star_.data(), s_star_.data() + n), J(m * n);
  psi_star_box_.resize(m);
  psi_.PointForward(star.data(), psi_star_box_.data(), J.data());
}

void NetworkController::PsiAt(const double* s, double* out) const {
  double a[kMaxWidth], b[kMaxWidth];
  const int n = psi_.input_dim();
  std::copy(s, s + n, a);
  int width = n;
  for (const DenseLayer& L : psi_.layers()) {
    const int w = static_cast<int>(L.W.rows());
    for (int i = 0; i < w; ++i) {
      double z = L.b[i];
      for (int k = 0; k < width; ++k) z += L.W(i, k) * a[k];
      double slope;
      ActivationAt(L.activation, z, b[i], slope);
    }
    std::copy(b, b + w, a);
    width = w;
  }
  std::copy(a, a + width, out);
}

void NetworkController::Unclipped(const double* ds, double* v, bool* inside) const {
  const int n = psi_.input_dim(), m = input_dim();
  double s[kMaxStateDim];
  for (int j = 0; j < n; ++j) s[j] = s_star_[j] + ds[j];
  PsiAt(s, v);
  for (int k = 0; k < m; ++k) {
    v[k] -= psi_star_[k];
    inside[k] = v[k] >= lo_[k] && v[k] <= hi_[k];
  }
}

void NetworkController::Compute(const double* ds, double, const double*, double* u_tilde,
                                ControlPartials* partials) const {
  const int m = input_dim();
  bool inside[kMaxInputDim];
  Unclipped(ds, u_tilde, inside);
  for (int k = 0; k < m; ++k) u_tilde[k] = std::clamp(u_tilde[k], lo_[k], hi_[k]);
  if (partials) {
    partials->du_da.setZero(m);
    partials->du_dc.setZero(m, m);
  }
}

void NetworkController::ComputeAD(const ADScalar* ds, const ADScalar&, const ADScalar*,
                                  ADScalar* u_tilde) const {
  const int n = psi_.input_dim(), m = input_dim();
  ADScalar s[kMaxStateDim], J[kMaxStateDim * kMaxInputDim];
  for (int j = 0; j < n; ++j) s[j] = ds[j] + s_star_[j];
  psi_.PointForward(s, u_tilde, J);
  for (int k = 0; k < m; ++k) {
    u_tilde[k] -= psi_star_[k];
    if (u_tilde[k].value() < lo_[k])
      u_tilde[k] = ConstantLike(ds[0], lo_[k]);
    else if (u_tilde[k].value() > hi_[k])
      u_tilde[k] = ConstantLike(ds[0], hi_[k]);
  }
}

bool NetworkController::ComputeBox(const IntervalJet* ds, IntervalJet* u_tilde) const {
  const int n = psi_.input_dim(), m = input_dim();
  struct State;
  struct Jacobian;
  std::vector<IntervalJet>& s = ThreadScratch<IntervalJet, State>();
  std::vector<IntervalJet>& J = ThreadScratch<IntervalJet, Jacobian>();
  s.resize(n);
  J.resize(m * n);
  for (int j = 0; j < n; ++j) s[j] = ds[j] + s_star_[j];
  psi_.PointForward(s.data(), u_tilde, J.data());
  for (int k = 0; k < m; ++k) u_tilde[k] = Clip(u_tilde[k] - psi_star_box_[k], lo_[k], hi_[k]);
  return true;
}

}  // namespace lyap
