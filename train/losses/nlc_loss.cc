#include "train/losses/nlc_loss.h"

#include <algorithm>
#include <cmath>

#include "core/control/closed_loop.h"

namespace lyap {

NlcLoss::NlcLoss(NlcLossOptions options, const Problem& problem)
    : options_(options), problem_(problem) {}

NlcLossTerms NlcLoss::Evaluate(const NetworkClf& clf, const GainController& controller,
                               const Mat& points, Vec* gradient) const {
  constexpr int kBlock = 256;
  const int n = problem_.n(), m = problem_.m();
  const int P = clf.num_parameters();
  const Mat& K = controller.K();
  const NlcLossOptions& o = options_;
  NlcLossTerms terms;
  if (gradient) gradient->setZero(P + m * n);
  auto ws = clf.CreateWorkspace(kBlock);
  Vec V(kBlock), V_bar(kBlock);
  Mat grad_V(n, kBlock), grad_V_bar(n, kBlock), K_bar = Mat::Zero(m, n);
  const ClosedLoop loop(problem_, clf, controller);  // V' exactly as verified
  PointTerms pt;
  StateBuffer ds(n), F(n);
  InputBuffer slope(m);
  ClosedLoop::DynamicsWorkspace dyn = loop.CreateDynamicsWorkspace(kBlock);
  const double N = static_cast<double>(points.cols());
  // The samples' gradient norm G first: each point's adjoint of grad V needs it.
  double G = 0.0;
  if (o.w_grad_samples > 0.0) {
    for (long first = 0; first < points.cols(); first += kBlock) {
      const int B = static_cast<int>(std::min<long>(kBlock, points.cols() - first));
      clf.Evaluate(points.middleCols(first, B), V.head(B), grad_V.leftCols(B), *ws);
      G += grad_V.leftCols(B).squaredNorm();
    }
    G = std::sqrt(G);
    terms.grad_samples = o.w_grad_samples * G;
  }
  int64_t active = 0;
  for (long first = 0; first < points.cols(); first += kBlock) {
    const int B = static_cast<int>(std::min<long>(kBlock, points.cols() - first));
    const auto S = points.middleCols(first, B);
    clf.Evaluate(S, V.head(B), grad_V.leftCols(B), *ws);
    loop.EvaluateDynamicsBlock(S, dyn);
    for (int j = 0; j < B; ++j) {
      loop.EvaluatePointWithDynamics(S.col(j).data(), dyn.F.col(j).data(), dyn.G.col(j).data(),
                                     grad_V.col(j).data(), pt);
      ds = S.col(j) - problem_.s_star;
      F = pt.f_tilde + pt.g * pt.u_tilde;  // f + g u
      const double v = V[j], v_dot = pt.V_dot, r = ds.norm();
      const double excess = v_dot + o.vdot_margin;
      const double misfit = r - o.tune_alpha * v;
      terms.risk += o.w_positive * std::max(-v, 0.0) + o.w_vdot * std::max(excess, 0.0);
      terms.tune += o.w_tune * misfit * misfit;
      active += excess > 0.0;
      if (!gradient) continue;
      V_bar[j] = ((v < 0.0 ? -o.w_positive : 0.0) - 2.0 * o.w_tune * o.tune_alpha * misfit) / N;
      const double w = excess > 0.0 ? o.w_vdot / N : 0.0;
      grad_V_bar.col(j) = w * F;
      if (G > 0.0) grad_V_bar.col(j) += (o.w_grad_samples / G) * grad_V.col(j);
      // d loss / d u_tilde = w c, through the law's slope at z = (K ds)_k.
      for (int k = 0; k < m; ++k) {
        double u_k;
        controller.Shape(k, K.row(k).dot(ds), u_k, slope[k]);
        K_bar.row(k) += w * pt.c[k] * slope[k] * ds.transpose();
      }
    }
    if (gradient) clf.Backward(V_bar.head(B), grad_V_bar.leftCols(B), *ws, gradient->head(P));
  }
  terms.risk /= N;
  terms.tune /= N;
  terms.fraction_vdot_active = active / N;

  // The equilibrium: V(s*) = 0 and a flat minimum there.
  const Mat star = problem_.s_star;
  clf.Evaluate(star, V.head(1), grad_V.leftCols(1), *ws);
  const double g_norm = grad_V.col(0).norm();
  terms.origin = o.w_origin * V[0] * V[0] + o.w_grad_origin * g_norm;
  if (gradient) {
    V_bar[0] = 2.0 * o.w_origin * V[0];
    grad_V_bar.col(0) = g_norm > 0.0 ? Vec(o.w_grad_origin * grad_V.col(0) / g_norm) : Vec::Zero(n);
    clf.Backward(V_bar.head(1), grad_V_bar.leftCols(1), *ws, gradient->head(P));
    gradient->tail(m * n) = Eigen::Map<const Vec>(K_bar.data(), m * n);
  }
  terms.total = terms.risk + terms.tune + terms.origin + terms.grad_samples;
  return terms;
}

}  // namespace lyap
