#include "core/clf/network_clf.h"

#include <cmath>

#include "core/base/error.h"

namespace lyap {

namespace {

double Sign(double x) { return x > 0.0 ? 1.0 : x < 0.0 ? -1.0 : 0.0; }  // a subgradient at 0

}  // namespace

NetworkClf::NetworkClf(Mlp phi, bool subtract_at_equilibrium, double l1_weight, Vec s_star,
                       Mat l1_matrix)
    : phi_(std::move(phi)),
      subtract_(subtract_at_equilibrium),
      lambda_(l1_weight),
      s_star_(std::move(s_star)),
      R_(std::move(l1_matrix)) {
  if (phi_.layers().empty() || phi_.output_dim() != 1)
    throw InputError(StrCat("a network CLF needs one output, this network has ",
                            phi_.layers().empty() ? 0 : phi_.output_dim()));
  if (!std::isfinite(lambda_) || lambda_ < 0.0)
    throw InputError(StrCat("network CLF: l1 weight ", lambda_, " must be >= 0"));
  if ((subtract_ || lambda_ > 0.0) && s_star_.size() != phi_.input_dim())
    throw InputError("network CLF: phi(s*) and the l1 term need s* of the network's input size");
  if (R_.size() > 0 && (R_.cols() != phi_.input_dim() || !R_.allFinite()))
    throw InputError(StrCat("network CLF: the l1 term's matrix R must be finite with ",
                            phi_.input_dim(), " columns, is ", R_.rows(), " x ", R_.cols()));
  set_parameters(parameters());
}

Vec NetworkClf::parameters() const {
  Vec theta(num_parameters());
  theta << phi_.parameters(), R_.reshaped();
  return theta;
}

void NetworkClf::set_parameters(const Vec& theta) {
  LYAP_DEMAND(theta.size() == num_parameters());
  phi_.set_parameters(theta.head(phi_.num_parameters()));
  R_.reshaped() = theta.tail(R_.size());
  if (subtract_) {
    double J[kMaxStateDim];
    phi_.PointForward(s_star_.data(), &phi_star_, J);
  }
}

std::unique_ptr<ClfWorkspace> NetworkClf::CreateWorkspace(int max_block) const {
  auto ws = std::make_unique<Workspace>();
  ws->net = phi_.CreateWorkspace(max_block);
  ws->A_bar.resize(1, (state_dim() + 1) * max_block);
  ws->ds.resize(R_.size() > 0 ? state_dim() : 0, max_block);
  ws->sign.resize(l1_rows(), max_block);
  return ws;
}

void NetworkClf::Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                          ClfWorkspace& ws_base) const {
  auto& ws = WorkspaceAs<Workspace>(ws_base);
  const int n = state_dim(), B = static_cast<int>(S.cols());
  phi_.Forward(S, ws.net);
  const auto out = phi_.output(ws.net);
  V = out.leftCols(B).transpose();
  for (int j = 0; j < n; ++j) grad_V.row(j) = out.middleCols((j + 1) * B, B);
  if (subtract_) V.array() -= phi_star_;
  if (lambda_ == 0.0) return;
  const bool learned = R_.size() > 0;
  for (int c = 0; c < B; ++c) {
    double d[kMaxStateDim];
    for (int j = 0; j < n; ++j) d[j] = S(j, c) - s_star_[j];
    if (learned) ws.ds.col(c) = Eigen::Map<const Vec>(d, n);  // for R's gradient
    double* sign = ws.sign.col(c).data();
    V[c] += lambda_ * L1Norm(d, sign);
    // grad |R ds|_1 = R^T sign(R ds) (sign(ds) for R = I).
    for (int j = 0; j < n; ++j) {
      double g = 0.0;
      if (!learned) g = sign[j];
      for (int i = 0; learned && i < R_.rows(); ++i) g += R_(i, j) * sign[i];
      grad_V(j, c) += lambda_ * g;
    }
  }
}

double NetworkClf::L1Norm(const double* ds, double* sign) const {
  const int n = state_dim();
  double norm = 0.0;
  for (int i = 0; i < l1_rows(); ++i) {
    double r = 0.0;
    if (R_.size() == 0) r = ds[i];
    for (int j = 0; R_.size() > 0 && j < n; ++j) r += R_(i, j) * ds[j];
    norm += std::abs(r);
    sign[i] = Sign(r);
  }
  return norm;
}

void NetworkClf::EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const {
  phi_.PointForward(s, &V, grad_V);  // J is 1 x n: the gradient
  if (subtract_) V -= phi_star_;
  if (lambda_ == 0.0) return;
  const int n = state_dim();
  if (R_.size() == 0) {
    for (int j = 0; j < n; ++j) {
      const ADScalar d = s[j] - s_star_[j];
      const double sign = Sign(d.value());
      V += lambda_ * sign * d;
      grad_V[j] += ConstantLike(s[0], lambda_ * sign);
    }
    return;
  }
  for (int i = 0; i < R_.rows(); ++i) {
    ADScalar r = ConstantLike(s[0], 0.0);
    for (int j = 0; j < n; ++j) r += R_(i, j) * (s[j] - s_star_[j]);
    const double sign = Sign(r.value());
    V += lambda_ * sign * r;
    for (int j = 0; j < n; ++j) grad_V[j] += ConstantLike(s[0], lambda_ * sign * R_(i, j));
  }
}

void NetworkClf::EvaluateBox(const Interval* s, Interval& V, Interval* grad_V) const {
  const int n = state_dim();
  phi_.PointForward(s, &V, grad_V);
  if (subtract_) {
    std::vector<Interval> star(s_star_.data(), s_star_.data() + n), J(n);
    Interval phi_star;
    phi_.PointForward(star.data(), &phi_star, J.data());
    V -= phi_star;
  }
  if (lambda_ == 0.0) return;
  auto sign = [](const Interval& x) {
    return x.lo > 0.0 ? Interval(1.0) : x.hi < 0.0 ? Interval(-1.0) : Interval(-1.0, 1.0);
  };
  if (R_.size() == 0) {
    for (int j = 0; j < n; ++j) {
      const Interval d = s[j] - s_star_[j];
      V += lambda_ * abs(d);
      grad_V[j] += lambda_ * sign(d);
    }
    return;
  }
  for (int i = 0; i < R_.rows(); ++i) {
    Interval r(0.0);
    for (int j = 0; j < n; ++j) r += R_(i, j) * (s[j] - s_star_[j]);
    V += lambda_ * abs(r);
    const Interval sr = lambda_ * sign(r);
    for (int j = 0; j < n; ++j) grad_V[j] += R_(i, j) * sr;
  }
}

void NetworkClf::Backward(const Eigen::Ref<const Vec>& V_bar,
                          const Eigen::Ref<const Mat>& grad_V_bar, ClfWorkspace& ws_base,
                          Eigen::Ref<Vec> grad) const {
  auto& ws = WorkspaceAs<Workspace>(ws_base);
  const int n = state_dim(), B = ws.net.block;
  auto A_bar = ws.A_bar.leftCols((n + 1) * B);
  A_bar.leftCols(B) = V_bar.transpose();
  for (int j = 0; j < n; ++j) A_bar.middleCols((j + 1) * B, B) = grad_V_bar.row(j);
  const int P = phi_.num_parameters();
  phi_.Backward(A_bar, ws.net, grad.head(P));
  if (R_.size() == 0 || lambda_ == 0.0) return;
  // V = ... + lambda sum_i |(R ds)_i| and grad V = ... + lambda R^T sign(R ds):
  // d/dR_ij = lambda sign_i (V_bar ds_j + grad_V_bar_j).
  auto dR = grad.tail(R_.size()).reshaped(R_.rows(), R_.cols());
  for (int c = 0; c < B; ++c)
    for (int j = 0; j < n; ++j) {
      const double w = lambda_ * (V_bar[c] * ws.ds(j, c) + grad_V_bar(j, c));
      if (w != 0.0) dR.col(j) += w * ws.sign.col(c);
    }
}

void NetworkClf::BackwardThroughEquilibrium(double V_bar_sum, Eigen::Ref<Vec> grad) const {
  if (!subtract_ || V_bar_sum == 0.0) return;
  // d(-phi(s*))/d theta, weighted by the summed adjoint of V.
  const int n = state_dim();
  auto ws = phi_.CreateWorkspace(1);
  phi_.Forward(s_star_, ws);
  Mat A_bar = Mat::Zero(1, n + 1);
  A_bar(0, 0) = -V_bar_sum;
  phi_.Backward(A_bar, ws, grad.head(phi_.num_parameters()));
}

}  // namespace lyap
