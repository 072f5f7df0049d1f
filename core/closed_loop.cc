#include "core/closed_loop.h"

#include "core/error.h"

namespace lyap {

ClosedLoop::ClosedLoop(const Problem& problem, const Clf& clf, const Controller& controller)
    : problem_(problem), clf_(clf), controller_(controller) {
  if (clf.state_dim() != problem.n())
    throw InputError(StrCat("the CLF takes ", clf.state_dim(), " states but the system has ",
                            problem.n()));
  if (controller.input_dim() != problem.m())
    throw InputError(StrCat("the controller gives ", controller.input_dim(),
                            " inputs but the system has ", problem.m()));
}

void ClosedLoop::EvaluatePoint(const double* s, const double* grad_V, PointTerms& out,
                               ControlPartials* partials) const {
  const int n = problem_.n(), m = problem_.m();
  out.f_tilde.resize(n);
  out.g.resize(n, m);
  out.c.resize(m);
  out.u_tilde.resize(m);
  problem_.system->Evaluate(s, out.f_tilde.data(), out.g.data());
  out.f_tilde.noalias() += out.g * problem_.u_star;
  const Eigen::Map<const Vec> gV(grad_V, n);
  out.a = gV.dot(out.f_tilde);
  out.c.noalias() = out.g.transpose() * gV;
  StateBuffer ds = Eigen::Map<const Vec>(s, n) - problem_.s_star;
  controller_.Compute(ds.data(), out.a, out.c.data(), out.u_tilde.data(), partials);
  out.V_dot = out.a + out.c.dot(out.u_tilde);
}

double ClosedLoop::VdotWithGradient(const double* s, double* gradient) const {
  const int n = problem_.n(), m = problem_.m();
  ADScalar x[kMaxStateDim], ds[kMaxStateDim], grad_V[kMaxStateDim], f[kMaxStateDim];
  ADScalar g[kMaxStateDim * kMaxInputDim], c[kMaxInputDim], u[kMaxInputDim];
  for (int j = 0; j < n; ++j) {
    x[j] = Independent(s[j], n, j);
    ds[j] = x[j] - problem_.s_star[j];
  }
  ADScalar V;
  clf_.EvaluatePointAD(x, V, grad_V);
  problem_.system->EvaluateAD(x, f, g);
  ADScalar a = ConstantLike(x[0], 0.0);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < m; ++k) f[i] += g[i + k * n] * problem_.u_star[k];  // f_tilde
    a += grad_V[i] * f[i];
  }
  for (int k = 0; k < m; ++k) {
    c[k] = ConstantLike(x[0], 0.0);
    for (int i = 0; i < n; ++i) c[k] += g[i + k * n] * grad_V[i];
  }
  controller_.ComputeAD(ds, a, c, u);
  ADScalar V_dot = a;
  for (int k = 0; k < m; ++k) V_dot += c[k] * u[k];
  for (int j = 0; j < n; ++j) gradient[j] = Derivative(V_dot, j);
  return V_dot.value();
}

double ClosedLoop::VWithGradient(const double* s, double* gradient) const {
  const int n = problem_.n();
  ADScalar x[kMaxStateDim], grad_V[kMaxStateDim], V;
  for (int j = 0; j < n; ++j) x[j] = Independent(s[j], n, j);
  clf_.EvaluatePointAD(x, V, grad_V);
  for (int j = 0; j < n; ++j) gradient[j] = Derivative(V, j);
  return V.value();
}

ClosedLoop::Workspace ClosedLoop::CreateWorkspace(int max_block) const {
  Workspace ws;
  ws.clf = clf_.CreateWorkspace(max_block);
  ws.V.resize(max_block);
  ws.grad_V.resize(problem_.n(), max_block);
  return ws;
}

void ClosedLoop::EvaluateBlock(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V,
                               Eigen::Ref<Vec> V_dot, Workspace& ws) const {
  const long B = S.cols();
  auto grad_V = ws.grad_V.leftCols(B);
  clf_.Evaluate(S, V, grad_V, *ws.clf);
  for (long c = 0; c < B; ++c) {
    EvaluatePoint(S.col(c).data(), grad_V.col(c).data(), ws.point);
    V_dot[c] = ws.point.V_dot;
  }
}

}  // namespace lyap
