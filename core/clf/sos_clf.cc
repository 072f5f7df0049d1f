#include "core/clf/sos_clf.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/base/error.h"

namespace lyap {

SosClf::SosClf(Mlp phi, double k, Vec s_star, Mat prior)
    : phi_(std::move(phi)), k_(k), s_star_(std::move(s_star)) {
  if (!std::isfinite(k_) || k_ < 0.0)
    throw InputError(StrCat("SOS CLF: k = ", k_, " must be finite and >= 0"));
  if (phi_.input_dim() != s_star_.size())
    throw InputError(StrCat("SOS CLF: the network takes ", phi_.input_dim(),
                            " inputs but the state has ", s_star_.size(), " entries"));
  if (prior.size() > 0) {
    try {
      prior_.emplace(std::move(prior), s_star_);  // size, finiteness, symmetry
    } catch (const InputError& e) {
      throw InputError(StrCat("SOS CLF's quadratic prior: ", e.what()));
    }
    // Positive semidefinite too, so that V >= 0 = V(s*) still holds by construction.
    const Mat& P = prior_->P();
    const double smallest = Eigen::SelfAdjointEigenSolver<Mat>(P).eigenvalues().minCoeff();
    if (smallest < -1e-12 * P.cwiseAbs().maxCoeff())
      throw InputError(
          StrCat("SOS CLF: the quadratic prior must be positive semidefinite (its "
                 "smallest eigenvalue is ",
                 smallest, ")"));
  }
  set_parameters(phi_.parameters());
}

void SosClf::SetPriorPowers(PowerTerms powers) {
  if (!prior_) throw InputError("SOS CLF: power terms need a quadratic prior");
  if (prior_trainable_) throw InputError("SOS CLF: a trainable prior cannot take power terms");
  if (powers.forms().front().s_star() != s_star_)
    throw InputError("SOS CLF: the power terms' forms are centred elsewhere than s*");
  powers_.emplace(std::move(powers));
}

const Mat& SosClf::prior() const {
  static const Mat kNone;
  return prior_ ? prior_->P() : kNone;
}

void SosClf::ScaleOutputLayer(double factor) {
  // The output layer's W and b are the network's last parameters (Mlp's flat order).
  const DenseLayer& last = phi_.layers().back();
  Vec theta = parameters();
  theta.segment(phi_.num_parameters() - last.W.size() - last.b.size(),
                last.W.size() + last.b.size()) *= factor;
  set_parameters(theta);
}

namespace {
int TriangleSize(int n) { return n * (n + 1) / 2; }
}  // namespace

void SosClf::MakePriorTrainable() {
  if (!prior_) throw InputError("SOS CLF: a trainable prior needs a prior (prior_weight > 0)");
  if (powers_) throw InputError("SOS CLF: a prior with power terms cannot be trained");
  Eigen::LLT<Mat> llt(prior_->P());
  if (llt.info() != Eigen::Success)
    throw InputError("SOS CLF: a trainable prior must start positive definite");
  prior_factor_ = llt.matrixL();
  prior_trainable_ = true;
}

int SosClf::num_parameters() const {
  return phi_.num_parameters() + (prior_trainable_ ? TriangleSize(state_dim()) : 0);
}

Vec SosClf::parameters() const {
  Vec theta(num_parameters());
  theta.head(phi_.num_parameters()) = phi_.parameters();
  if (prior_trainable_)
    for (int i = 0, k = phi_.num_parameters(); i < state_dim(); ++i)
      for (int j = 0; j <= i; ++j) theta[k++] = prior_factor_(i, j);
  return theta;
}

SosClf SosClf::Random(const SosClfOptions& options, const Vec& s_star, uint64_t seed) {
  return SosClf(Mlp::Random(static_cast<int>(s_star.size()), options.hidden, options.output_dim,
                            options.hidden_activation, options.output_activation, seed),
                options.k, s_star);
}

void SosClf::set_parameters(const Vec& theta) {
  if (!theta.allFinite()) throw InputError("SOS CLF: non-finite network parameters");
  LYAP_DEMAND(theta.size() == num_parameters());
  phi_.set_parameters(theta.head(phi_.num_parameters()));
  network_constant_ = (phi_.layers().back().W.array() == 0.0).all();
  if (prior_trainable_) {
    const int n = state_dim();
    for (int i = 0, k = phi_.num_parameters(); i < n; ++i)
      for (int j = 0; j <= i; ++j) prior_factor_(i, j) = theta[k++];
    // L L^T summed in the same order for (i, j) and (j, i): exactly symmetric.
    Mat P(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        double sum = 0.0;
        for (int c = 0; c <= std::min(i, j); ++c) sum += prior_factor_(i, c) * prior_factor_(j, c);
        P(i, j) = sum;
      }
    prior_.emplace(std::move(P), s_star_);
  }
  Mlp::Workspace ws = phi_.CreateWorkspace(1);
  phi_.Forward(s_star_, ws);
  phi_star_ = phi_.output(ws).col(0);
  // phi(s*) enclosed once, for the box enclosures.
  const int n = state_dim(), l = phi_.output_dim();
  std::vector<Interval> star(s_star_.data(), s_star_.data() + n), J(l * n);
  phi_star_box_.resize(l);
  phi_.PointForward(star.data(), phi_star_box_.data(), J.data());
}

std::unique_ptr<ClfWorkspace> SosClf::CreateWorkspace(int max_block,
                                                      BlockPrecision precision) const {
  auto ws = std::make_unique<Workspace>();
  ws->precision = precision;
  const int stack = (state_dim() + 1) * max_block;
  if (precision == BlockPrecision::kFloat) {
    ws->net_f = phi_.CreateWorkspace<float>(max_block);
    ws->out_f.resize(phi_.output_dim(), stack);
    ws->A_bar_f.resize(phi_.output_dim(), stack);
  } else {
    ws->net = phi_.CreateWorkspace(max_block);
  }
  ws->d.resize(phi_.output_dim(), max_block);
  ws->sigma.resize(max_block);
  if (prior_) {
    ws->prior_V.resize(max_block);
    ws->prior_grad_V.resize(state_dim(), max_block);
  }
  if (powers_) ws->powers = powers_->CreateWorkspace(state_dim(), max_block);
  if (prior_trainable_) ws->ds.resize(state_dim(), max_block);
  ws->A_bar.resize(phi_.output_dim(), stack);
  return ws;
}

Eigen::Ref<const Mat> SosClf::NetworkOutput(Workspace& ws) const {
  if (ws.precision == BlockPrecision::kDouble) return phi_.output(ws.net);
  const auto out = phi_.output(ws.net_f);
  ws.out_f.leftCols(out.cols()) = out.cast<double>();
  return ws.out_f.leftCols(out.cols());
}

void SosClf::Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                      ClfWorkspace& ws_base) const {
  auto& ws = WorkspaceAs<Workspace>(ws_base);
  const int n = state_dim(), B = static_cast<int>(S.cols());
  if (ws.precision == BlockPrecision::kFloat)
    phi_.Forward(S, ws.net_f);
  else
    phi_.Forward(S, ws.net);
  const Eigen::Ref<const Mat> out = NetworkOutput(ws);
  auto d = ws.d.leftCols(B);
  d = out.leftCols(B).colwise() - phi_star_;
  V = d.colwise().squaredNorm().transpose();
  for (int j = 0; j < n; ++j)
    grad_V.row(j) = 2.0 * (d.array() * out.middleCols((j + 1) * B, B).array()).colwise().sum();
  if (k_ > 0.0) {
    auto sigma = ws.sigma.head(B);
    sigma = (S.colwise() - s_star_).colwise().sum().transpose();
    V.array() += k_ * sigma.array().square().log1p();
    sigma.array() = 2.0 * k_ * sigma.array() / (1.0 + sigma.array().square());  // the slope
    grad_V.array().rowwise() += sigma.transpose().array();
  }
  if (prior_) {
    prior_->Evaluate(S, ws.prior_V.head(B), ws.prior_grad_V.leftCols(B), ws.prior_ws);
    V += ws.prior_V.head(B);
    grad_V += ws.prior_grad_V.leftCols(B);
  }
  if (powers_) powers_->Add(S, V, grad_V, ws.powers);
  if (prior_trainable_) ws.ds.leftCols(B) = S.colwise() - s_star_;
}

// V and grad V in any scalar of the per-point and box code: ADScalar (phi* as doubles),
// Interval, IntervalJet and IntervalHessianJet (phi* enclosed: the exact network value at s*).
template <typename T, typename Star>
void SosClf::EvaluateAt(const T* s, const Star* phi_star, T& V, T* grad_V) const {
  const int n = state_dim(), l = phi_.output_dim();
  struct Phi;
  struct Jacobian;
  std::vector<T>& phi = ThreadScratch<T, Phi>();
  std::vector<T>& J = ThreadScratch<T, Jacobian>();
  V = ConstantLike(s[0], 0.0);
  for (int j = 0; j < n; ++j) grad_V[j] = ConstantLike(s[0], 0.0);
  if (!network_constant_) {  // a constant phi adds exactly 0 to V and grad V
    phi.resize(l);
    J.resize(l * n);
    phi_.PointForward(s, phi.data(), J.data());
    for (int o = 0; o < l; ++o) {
      const T d = phi[o] - phi_star[o];
      V += Square(d);
      for (int j = 0; j < n; ++j) grad_V[j] += 2.0 * d * J[o + j * l];
    }
  }
  if (k_ > 0.0) {
    T sigma = ConstantLike(s[0], 0.0);
    for (int j = 0; j < n; ++j) sigma += s[j] - s_star_[j];
    const T sigma2 = Square(sigma);
    V += k_ * log1p(sigma2);
    T slope = 2.0 * k_ * sigma / (1.0 + sigma2);
    NarrowTo(slope, -k_, k_);  // the range of 2 k sigma / (1 + sigma^2)
    for (int j = 0; j < n; ++j) grad_V[j] += slope;
  }
  if (prior_) {
    T prior_V;
    std::array<T, kMaxStateDim> prior_grad;
    prior_->EvaluateIn(s, prior_V, prior_grad.data());
    V += prior_V;
    for (int j = 0; j < n; ++j) grad_V[j] += prior_grad[j];
  }
  if (powers_) powers_->AddAt(s, V, grad_V);
}

void SosClf::EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const {
  EvaluateAt(s, phi_star_.data(), V, grad_V);
}

void SosClf::EvaluateBox(const Interval* s, Interval& V, Interval* grad_V) const {
  EvaluateAt(s, phi_star_box_.data(), V, grad_V);
}

bool SosClf::EvaluateBoxJet(const IntervalJet* s, IntervalJet& V, IntervalJet* grad_V) const {
  // Twice differentiable unless phi has a ReLU (its jets then carry unbounded slopes where a
  // kink is crossed, which is still sound, but the mean-value form gains nothing).
  EvaluateAt(s, phi_star_box_.data(), V, grad_V);
  return true;
}

bool SosClf::EvaluateBoxHessianJet(const IntervalHessianJet* s, IntervalHessianJet& V,
                                   IntervalHessianJet* grad_V) const {
  EvaluateAt(s, phi_star_box_.data(), V, grad_V);
  return true;
}

void SosClf::Backward(const Eigen::Ref<const Vec>& V_bar, const Eigen::Ref<const Mat>& grad_V_bar,
                      ClfWorkspace& ws_base, Eigen::Ref<Vec> grad,
                      Eigen::Ref<Vec> phi_star_bar) const {
  auto& ws = WorkspaceAs<Workspace>(ws_base);
  const bool in_float = ws.precision == BlockPrecision::kFloat;
  const int n = state_dim(), B = in_float ? ws.net_f.block : ws.net.block;
  // Evaluate left the double output stack in ws.out_f (float) or the network's workspace.
  const Eigen::Ref<const Mat> out =
      in_float ? Eigen::Ref<const Mat>(ws.out_f.leftCols((n + 1) * B)) : phi_.output(ws.net);
  const auto d = ws.d.leftCols(B);
  auto A_bar = ws.A_bar.leftCols((n + 1) * B);
  // V = d.d  -> d_bar = 2 V_bar d;  grad_V_j = 2 J_j . d -> J_j_bar = 2 g_bar_j d,
  // d_bar += 2 g_bar_j J_j.
  auto d_bar = A_bar.leftCols(B);
  d_bar = 2.0 * (d.array().rowwise() * V_bar.transpose().array()).matrix();
  for (int j = 0; j < n; ++j) {
    const auto gj = grad_V_bar.row(j).array();
    d_bar.array() += 2.0 * (out.middleCols((j + 1) * B, B).array().rowwise() * gj);
    A_bar.middleCols((j + 1) * B, B) = 2.0 * (d.array().rowwise() * gj).matrix();
  }
  phi_star_bar -= d_bar.rowwise().sum();
  auto phi_grad = grad.head(phi_.num_parameters());
  if (in_float) {
    auto A_bar_f = ws.A_bar_f.leftCols((n + 1) * B);
    A_bar_f = A_bar.cast<float>();
    phi_.Backward<float>(A_bar_f, ws.net_f, phi_grad);
  } else {
    phi_.Backward<double>(A_bar, ws.net, phi_grad);
  }
  if (!prior_trainable_) return;
  // V = ds^T P ds, grad V = 2 P ds: P_bar = sum V_bar ds ds^T + 2 g_bar ds^T; P = L L^T:
  // L_bar = (P_bar + P_bar^T) L, of which the lower triangle are parameters.
  const auto ds = ws.ds.leftCols(B);
  const Mat P_bar = (ds.array().rowwise() * V_bar.transpose().array()).matrix() * ds.transpose() +
                    2.0 * grad_V_bar * ds.transpose();
  const Mat L_bar = (P_bar + P_bar.transpose()) * prior_factor_;
  for (int i = 0, k = phi_.num_parameters(); i < n; ++i)
    for (int j = 0; j <= i; ++j) grad[k++] += L_bar(i, j);
}

void SosClf::BackwardThroughPhiStar(const Eigen::Ref<const Vec>& phi_star_bar,
                                    Eigen::Ref<Vec> grad) const {
  const int n = state_dim();
  Mlp::Workspace ws = phi_.CreateWorkspace(1);
  phi_.Forward(s_star_, ws);
  Mat A_bar = Mat::Zero(phi_.output_dim(), n + 1);
  A_bar.col(0) = phi_star_bar;
  phi_.Backward<double>(A_bar, ws, grad.head(phi_.num_parameters()));
}

}  // namespace lyap
