#include "train/losses/lsnnc_loss.h"

#include <algorithm>
#include <cmath>

#include "core/control/closed_loop.h"

namespace lyap {

LsnncLoss::LsnncLoss(LsnncOptions options, const Problem& problem)
    : options_(options), problem_(problem) {}

LsnncLossTerms LsnncLoss::Evaluate(const NetworkClf& clf, const NetworkController& controller,
                                   const Mat& points, Vec* gradient) const {
  constexpr int kBlock = 256;
  const int n = problem_.n(), m = problem_.m();
  const int P = clf.num_parameters(), Q = controller.num_parameters();
  const bool discrete = options_.dt > 0.0;
  const double dt = options_.dt, decay = options_.decay, eps = options_.positivity;
  const Mat& R = clf.l1_matrix();
  const int k_rows = clf.l1_rows();
  const Mlp& psi = controller.psi();
  LsnncLossTerms terms;
  if (gradient) gradient->setZero(P + Q);
  const ClosedLoop loop(problem_, clf, controller);  // s' and V' exactly as verified
  ClosedLoop::Workspace ws = loop.CreateWorkspace(kBlock);
  auto psi_ws = psi.CreateWorkspace(kBlock);
  Vec V(kBlock), V_dot(kBlock), V_next(kBlock), V_bar(kBlock), V_next_bar(kBlock);
  Mat grad_V_bar(n, kBlock), zero_bar = Mat::Zero(n, kBlock);
  Mat psi_bar = Mat::Zero(m, (n + 1) * kBlock);  // adjoint of psi's output stack (values only)
  Vec psi_star_bar = Vec::Zero(m);
  Mat R_bar = Mat::Zero(R.rows(), R.cols());  // the positivity term's explicit |R ds|_1
  std::vector<double> sign(k_rows);
  double V_bar_sum = 0.0;
  StateBuffer ds(n);
  InputBuffer unclipped(m);
  bool inside[kMaxInputDim];
  const double N = static_cast<double>(points.cols());
  int64_t active = 0;
  for (long first = 0; first < points.cols(); first += kBlock) {
    const int B = static_cast<int>(std::min<long>(kBlock, points.cols() - first));
    const auto S = points.middleCols(first, B);
    loop.EvaluateBlock(S, V.head(B), V_dot.head(B), ws);
    if (discrete) loop.EvaluateEulerStep(S, dt, V_next.head(B), ws);
    psi_bar.leftCols((n + 1) * B).setZero();
    for (int j = 0; j < B; ++j) {
      ds = S.col(j) - problem_.s_star;
      const double v = V[j];
      const double dec = discrete ? V_next[j] - v + decay * v : V_dot[j] + decay * v;
      const double l1 = clf.L1Norm(ds.data(), sign.data());
      const double pos = eps * l1 - v;
      terms.decrease += std::max(dec, 0.0);
      terms.positive += std::max(pos, 0.0);
      active += dec > 0.0;
      if (!gradient) continue;
      const double w = dec > 0.0 ? 1.0 / N : 0.0, w_pos = pos > 0.0 ? 1.0 / N : 0.0;
      // d dec / d u_tilde_k: (g^T grad V)_k, at s (continuous) or dt (g^T grad V(s+))_k.
      const double* g = ws.dynamics.G.col(j).data();
      const double* grad_at =
          discrete ? ws.step.grad_V_next.col(j).data() : ws.grad_V.col(j).data();
      if (discrete) {
        V_bar[j] = -w * (1.0 - decay) - w_pos;
        V_next_bar[j] = w;
        grad_V_bar.col(j).setZero();
      } else {
        V_bar[j] = w * decay - w_pos;
        grad_V_bar.col(j) = w * ws.S_dot.col(j);
      }
      if (w_pos > 0.0 && R.size() > 0)
        for (int i = 0; i < k_rows; ++i)
          for (int c = 0; c < n; ++c) R_bar(i, c) += w_pos * eps * sign[i] * ds[c];
      if (w == 0.0) continue;
      controller.Unclipped(ds.data(), unclipped.data(), inside);
      for (int k = 0; k < m; ++k) {
        if (!inside[k]) continue;
        double c = 0.0;
        for (int i = 0; i < n; ++i) c += g[i + k * n] * grad_at[i];
        const double bar = w * (discrete ? dt : 1.0) * c;
        psi_bar(k, j) = bar;
        psi_star_bar[k] -= bar;
      }
    }
    if (gradient) {
      clf.Backward(V_bar.head(B), grad_V_bar.leftCols(B), *ws.clf, gradient->head(P));
      V_bar_sum += V_bar.head(B).sum();
      if (discrete) {
        clf.Backward(V_next_bar.head(B), zero_bar.leftCols(B), *ws.step.clf, gradient->head(P));
        V_bar_sum += V_next_bar.head(B).sum();
      }
      psi.Forward(S, psi_ws);
      psi.Backward(psi_bar.leftCols((n + 1) * B), psi_ws, gradient->tail(Q));
    }
  }
  if (gradient) {
    clf.BackwardThroughEquilibrium(V_bar_sum, gradient->head(P));
    if (R.size() > 0) gradient->segment(P - R.size(), R.size()) += R_bar.reshaped();
    // -psi(s*) in u: its adjoint is minus the summed adjoints of psi(s).
    auto star_ws = psi.CreateWorkspace(1);
    psi.Forward(problem_.s_star, star_ws);
    Mat bar = Mat::Zero(m, n + 1);
    bar.col(0) = psi_star_bar;
    psi.Backward(bar, star_ws, gradient->tail(Q));
  }
  terms.decrease /= N;
  terms.positive /= N;
  terms.fraction_active = active / N;
  terms.total = terms.decrease + terms.positive;
  return terms;
}

}  // namespace lyap
