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
  const Mlp& psi = controller.psi();
  LsnncLossTerms terms;
  if (gradient) gradient->setZero(P + Q);
  auto ws = clf.CreateWorkspace(kBlock);
  auto psi_ws = psi.CreateWorkspace(kBlock);
  Vec V(kBlock), V_bar(kBlock);
  Mat grad_V(n, kBlock), grad_V_bar(n, kBlock);
  Mat psi_bar = Mat::Zero(m, (n + 1) * kBlock);  // adjoint of psi's output stack (values only)
  Vec psi_star_bar = Vec::Zero(m);
  double V_bar_sum = 0.0;
  const ClosedLoop loop(problem_, clf, controller);  // V' exactly as verified
  PointTerms pt;
  StateBuffer ds(n), F(n);
  InputBuffer unclipped(m);
  ClosedLoop::DynamicsWorkspace dyn = loop.CreateDynamicsWorkspace(kBlock);
  bool inside[kMaxInputDim];
  const double N = static_cast<double>(points.cols());
  int64_t active = 0;
  for (long first = 0; first < points.cols(); first += kBlock) {
    const int B = static_cast<int>(std::min<long>(kBlock, points.cols() - first));
    const auto S = points.middleCols(first, B);
    clf.Evaluate(S, V.head(B), grad_V.leftCols(B), *ws);
    loop.EvaluateDynamicsBlock(S, dyn);
    psi_bar.leftCols((n + 1) * B).setZero();
    for (int j = 0; j < B; ++j) {
      loop.EvaluatePointWithDynamics(S.col(j).data(), dyn.F.col(j).data(), dyn.G.col(j).data(),
                                     grad_V.col(j).data(), pt);
      ds = S.col(j) - problem_.s_star;
      F = pt.f_tilde + pt.g * pt.u_tilde;  // f + g u
      const double v = V[j], v_dot = pt.V_dot;
      const double dec = v_dot + options_.decay * v, pos = options_.positivity * ds.lpNorm<1>() - v;
      terms.decrease += std::max(dec, 0.0);
      terms.positive += std::max(pos, 0.0);
      active += dec > 0.0;
      if (!gradient) continue;
      const double w = dec > 0.0 ? 1.0 / N : 0.0;
      V_bar[j] = w * options_.decay - (pos > 0.0 ? 1.0 / N : 0.0);
      grad_V_bar.col(j) = w * F;
      controller.Unclipped(ds.data(), unclipped.data(), inside);
      for (int k = 0; k < m; ++k) {
        // d loss / d psi_k(s) through the unclipped input: w (g^T grad V)_k.
        const double bar = inside[k] ? w * pt.c[k] : 0.0;
        psi_bar(k, j) = bar;
        psi_star_bar[k] -= bar;
      }
    }
    if (gradient) {
      clf.Backward(V_bar.head(B), grad_V_bar.leftCols(B), *ws, gradient->head(P));
      V_bar_sum += V_bar.head(B).sum();
      psi.Forward(S, psi_ws);
      psi.Backward(psi_bar.leftCols((n + 1) * B), psi_ws, gradient->tail(Q));
    }
  }
  if (gradient) {
    clf.BackwardThroughEquilibrium(V_bar_sum, gradient->head(P));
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
