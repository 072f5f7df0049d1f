#include "core/control/closed_loop.h"

#include <algorithm>
#include <limits>

#include "core/base/error.h"

namespace lyap {

ClosedLoop::ClosedLoop(const Problem& problem, const Clf& clf, const Controller& controller)
    : problem_(problem), clf_(clf), controller_(controller) {
  if (clf.state_dim() != problem.n())
    throw InputError(
        StrCat("the CLF takes ", clf.state_dim(), " states but the system has ", problem.n()));
  if (controller.input_dim() != problem.m())
    throw InputError(StrCat("the controller gives ", controller.input_dim(),
                            " inputs but the system has ", problem.m()));
}

void ClosedLoop::EvaluatePoint(const double* s, const double* grad_V, PointTerms& out,
                               ControlPartials* partials, int side) const {
  double f[kMaxStateDim], g[kMaxStateDim * kMaxInputDim];
  problem_.system->Evaluate(s, f, g);
  EvaluatePointWithDynamics(s, f, g, grad_V, out, partials, side);
}

void ClosedLoop::EvaluatePointWithDynamics(const double* s, const double* f, const double* g,
                                           const double* grad_V, PointTerms& out,
                                           ControlPartials* partials, int side) const {
  const int n = problem_.n(), m = problem_.m();
  out.c.resize(m);
  out.u_tilde.resize(m);
  out.g = Eigen::Map<const Mat>(g, n, m);
  out.f_tilde = Eigen::Map<const Vec>(f, n);
  out.f_tilde.noalias() += out.g * problem_.u_star;
  const Eigen::Map<const Vec> gV(grad_V, n);
  out.a = gV.dot(out.f_tilde);
  out.c.noalias() = out.g.transpose() * gV;
  StateBuffer ds = Eigen::Map<const Vec>(s, n) - problem_.s_star;
  if (side == 0)
    controller_.Compute(ds.data(), out.a, out.c.data(), out.u_tilde.data(), partials);
  else
    controller_.ComputeOnSide(ds.data(), out.a, out.c.data(), side, out.u_tilde.data());
  out.V_dot = out.a + out.c.dot(out.u_tilde);
}

struct ClosedLoop::ADTerms {
  ADScalar f[kMaxStateDim];  // f_tilde
  ADScalar g[kMaxStateDim * kMaxInputDim];
  ADScalar u[kMaxInputDim];  // u_tilde
  ADScalar a, c[kMaxInputDim], V, grad_V[kMaxStateDim];
  ADScalar V_dot;
};

void ClosedLoop::EvaluateAD(const double* s, ADTerms& out, int side) const {
  const int n = problem_.n(), m = problem_.m();
  ADScalar x[kMaxStateDim], ds[kMaxStateDim];
  for (int j = 0; j < n; ++j) {
    x[j] = Independent(s[j], n, j);
    ds[j] = x[j] - problem_.s_star[j];
  }
  ADScalar* grad_V = out.grad_V;
  ADScalar* c = out.c;
  clf_.EvaluatePointAD(x, out.V, grad_V);
  problem_.system->EvaluateAD(x, out.f, out.g);
  ADScalar& a = out.a;
  a = ConstantLike(x[0], 0.0);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < m; ++k) out.f[i] += out.g[i + k * n] * problem_.u_star[k];
    a += grad_V[i] * out.f[i];
  }
  for (int k = 0; k < m; ++k) {
    c[k] = ConstantLike(x[0], 0.0);
    for (int i = 0; i < n; ++i) c[k] += out.g[i + k * n] * grad_V[i];
  }
  if (side == 0)
    controller_.ComputeAD(ds, a, c, out.u);
  else
    controller_.ComputeOnSideAD(ds, a, c, side, out.u);
  out.V_dot = a;
  for (int k = 0; k < m; ++k) out.V_dot += c[k] * out.u[k];
}

double ClosedLoop::EulerStepChangeWithGradient(const double* s, double dt, double rate,
                                               double* gradient) const {
  const int n = problem_.n(), m = problem_.m();
  ADTerms t;
  EvaluateAD(s, t);
  double s_next[kMaxStateDim], J[kMaxStateDim * kMaxStateDim], grad_next[kMaxStateDim];
  for (int i = 0; i < n; ++i) {
    ADScalar s_dot = t.f[i];
    for (int k = 0; k < m; ++k) s_dot += t.g[i + k * n] * t.u[k];
    s_next[i] = s[i] + dt * s_dot.value();
    for (int j = 0; j < n; ++j) J[i + j * n] = Derivative(s_dot, j);
  }
  const double V_next = VWithGradient(s_next, grad_next);
  // d/ds_j [V(s + dt s'(s)) - (1 - rate) V(s)] = grad V(s+) . (e_j + dt ds'/ds_j) - (1 - rate)
  // dV/ds_j.
  for (int j = 0; j < n; ++j) {
    double d = grad_next[j];
    for (int i = 0; i < n; ++i) d += dt * grad_next[i] * J[i + j * n];
    gradient[j] = d - (1.0 - rate) * Derivative(t.V, j);
  }
  const double V = t.V.value();
  return V_next - V + rate * (V - VAtEquilibrium());
}

double ClosedLoop::VdotWithGradient(const double* s, double* gradient) const {
  ADTerms t;
  EvaluateAD(s, t);
  for (int j = 0; j < problem_.n(); ++j) gradient[j] = Derivative(t.V_dot, j);
  return t.V_dot.value();
}

void ClosedLoop::VectorFieldJacobian(const double* s, double* jacobian, int side) const {
  const int n = problem_.n(), m = problem_.m();
  ADTerms t;
  EvaluateAD(s, t, side);
  for (int i = 0; i < n; ++i) {
    ADScalar s_dot = t.f[i];
    for (int k = 0; k < m; ++k) s_dot += t.g[i + k * n] * t.u[k];
    for (int j = 0; j < n; ++j) jacobian[i + j * n] = Derivative(s_dot, j);
  }
}

void ClosedLoop::EvaluateSwitching(const double* s, SwitchingTerms& out) const {
  const int n = problem_.n(), m = problem_.m();
  ADTerms t;
  EvaluateAD(s, t);
  out.a = t.a.value();
  out.V = t.V.value();
  out.c.resize(m);
  out.grad_V.resize(n);
  out.f_tilde.resize(n);
  out.g.resize(n, m);
  out.dc_ds.resize(m, n);
  for (int j = 0; j < n; ++j) {
    out.grad_V[j] = t.grad_V[j].value();
    out.f_tilde[j] = t.f[j].value();
    for (int k = 0; k < m; ++k) out.g(j, k) = t.g[j + k * n].value();
  }
  for (int k = 0; k < m; ++k) {
    out.c[k] = t.c[k].value();
    for (int j = 0; j < n; ++j) out.dc_ds(k, j) = Derivative(t.c[k], j);
  }
}

void ClosedLoop::EvaluateSurface(const double* s, SurfaceTerms& out) const {
  if (problem_.m() != 1) throw InputError("switching surfaces are handled for one input only");
  SwitchingTerms t;
  EvaluateSwitching(s, t);
  out.c = t.c[0];
  out.a = t.a;
  out.V = t.V;
  out.grad_c = t.dc_ds.row(0).transpose();
  out.grad_V = t.grad_V;
  const StateBuffer ds = Eigen::Map<const Vec>(s, problem_.n()) - problem_.s_star;
  double u_plus = 0.0, u_minus = 0.0;
  controller_.ComputeOnSide(ds.data(), out.a, &out.c, +1, &u_plus);
  controller_.ComputeOnSide(ds.data(), out.a, &out.c, -1, &u_minus);
  out.field_plus = t.f_tilde + t.g.col(0) * u_plus;
  out.field_minus = t.f_tilde + t.g.col(0) * u_minus;
  out.u_plus.setConstant(1, problem_.u_star[0] + u_plus);
  out.u_minus.setConstant(1, problem_.u_star[0] + u_minus);
}

namespace {

// f_tilde = f + g u*, a = grad V . f_tilde and c = g^T grad V, in Interval or either jet.
template <typename T>
void DriftTerms(const Problem& p, const T* grad_V, T* f_tilde, const T* g, T& a, T* c) {
  const int n = p.n(), m = p.m();
  a = T(0.0);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < m; ++k) f_tilde[i] += g[i + k * n] * p.u_star[k];
    a += grad_V[i] * f_tilde[i];
  }
  for (int k = 0; k < m; ++k) {
    c[k] = T(0.0);
    for (int i = 0; i < n; ++i) c[k] += g[i + k * n] * grad_V[i];
  }
}

// V's jets of either order (false where V has none) and the system's.
bool ClfJets(const Clf& clf, const IntervalJet* x, IntervalJet& V, IntervalJet* grad_V) {
  return clf.EvaluateBoxJet(x, V, grad_V);
}
bool ClfJets(const Clf& clf, const IntervalHessianJet* x, IntervalHessianJet& V,
             IntervalHessianJet* grad_V) {
  return clf.EvaluateBoxHessianJet(x, V, grad_V);
}
void SystemJets(const ControlAffineSystem& s, const IntervalJet* x, IntervalJet* f,
                IntervalJet* g) {
  s.EvaluateIntervalJet(x, f, g);
}
void SystemJets(const ControlAffineSystem& s, const IntervalHessianJet* x, IntervalHessianJet* f,
                IntervalHessianJet* g) {
  s.EvaluateIntervalHessianJet(x, f, g);
}

// V, grad V, a and c as jets of type J over the box (n <= kJetMaxDim); false where V has no
// such jets.
template <typename J>
bool DriftJets(const Problem& p, const Clf& clf, const Interval* box, J& V, J* grad_V, J& a, J* c) {
  const int n = p.n();
  J x[kJetMaxDim], f[kJetMaxDim], g[kJetMaxDim * kMaxInputDim];
  for (int j = 0; j < n; ++j) x[j] = J::Variable(box[j], n, j);
  if (!ClfJets(clf, x, V, grad_V)) return false;
  SystemJets(*p.system, x, f, g);
  DriftTerms(p, grad_V, f, g, a, c);
  return true;
}

// The point about which the box forms expand: the rounded midpoint, kept inside the box.
double Midpoint(const Interval& x) { return std::clamp(x.mid(), x.lo, x.hi); }

// q(m) + sum_j [d q / d s_j](box) (box_j - m_j), intersected with the natural q(box).
Interval MeanValue(const Interval& natural, const Interval& at_centre, const IntervalJet& q,
                   const Interval* offset) {
  Interval r = at_centre;
  for (int j = 0; j < q.n; ++j) r += q.d[j] * offset[j];
  return Intersect(natural, r);
}

}  // namespace

void ClosedLoop::EncloseBox(const Interval* box, BoxTerms& out, BoxForm form) const {
  const int n = problem_.n(), m = problem_.m();
  bool mean_value = form != BoxForm::kNatural;
  IntervalJet x[kMaxStateDim], ds[kMaxStateDim], V, grad_V[kMaxStateDim], f[kMaxStateDim],
      g[kMaxStateDim * kMaxInputDim], a, c[kMaxInputDim], u[kMaxInputDim], vdot;
  const double inf = std::numeric_limits<double>::infinity();
  if (mean_value && n <= kJetMaxDim) {
    for (int j = 0; j < n; ++j) x[j] = IntervalJet::Variable(box[j], n, j);
    mean_value = clf_.EvaluateBoxJet(x, V, grad_V);
  }
  if (!mean_value || n > kJetMaxDim) {
    clf_.EvaluateBox(box, out.V, out.grad_V);
    problem_.system->EvaluateInterval(box, out.f_tilde, out.g);
    DriftTerms(problem_, out.grad_V, out.f_tilde, out.g, out.a, out.c);
    // The controller over the box: jets without derivatives are plain intervals.
    for (int j = 0; j < n; ++j) ds[j] = IntervalJet(box[j] - problem_.s_star[j]);
    out.vdot = Interval(-inf, inf);
    if (controller_.ComputeBox(ds, u)) {
      out.vdot = out.a;
      for (int k = 0; k < m; ++k) out.vdot += out.c[k] * u[k].v;
    }
    return;
  }
  problem_.system->EvaluateIntervalJet(x, f, g);
  DriftTerms(problem_, grad_V, f, g, a, c);
  for (int j = 0; j < n; ++j) ds[j] = x[j] - problem_.s_star[j];
  const bool generic = controller_.ComputeBox(ds, u);
  if (generic) {
    vdot = a;
    for (int k = 0; k < m; ++k) vdot += c[k] * u[k];
  }
  // The same quantities at the centre (a point, enclosed), and box - centre.
  Interval centre[kMaxStateDim], offset[kMaxStateDim];
  for (int j = 0; j < n; ++j) {
    const double mid = Midpoint(box[j]);
    centre[j] = Interval(mid);
    offset[j] = box[j] - mid;
  }
  BoxTerms at;
  EncloseBox(centre, at, BoxForm::kNatural);
  out.V = MeanValue(V.v, at.V, V, offset);
  for (int i = 0; i < n; ++i) {
    out.grad_V[i] = MeanValue(grad_V[i].v, at.grad_V[i], grad_V[i], offset);
    out.f_tilde[i] = MeanValue(f[i].v, at.f_tilde[i], f[i], offset);
  }
  for (int k = 0; k < n * m; ++k) out.g[k] = MeanValue(g[k].v, at.g[k], g[k], offset);
  out.a = MeanValue(a.v, at.a, a, offset);
  for (int k = 0; k < m; ++k) out.c[k] = MeanValue(c[k].v, at.c[k], c[k], offset);
  out.has_slopes = true;
  out.a_centre = at.a;
  for (int k = 0; k < m; ++k) out.c_centre[k] = at.c[k];
  for (int j = 0; j < n; ++j) {
    out.offset[j] = offset[j];
    out.a_slope[j] = a.Derivative(j);
    out.vdot_slope[j] = generic ? vdot.Derivative(j) : Interval(-inf, inf);
    for (int k = 0; k < m; ++k) out.c_slope[k][j] = c[k].Derivative(j);
  }
  out.vdot = generic ? MeanValue(vdot.v, at.vdot, vdot, offset) : Interval(-inf, inf);
}

bool ClosedLoop::NarrowBySecondOrder(const Interval* box, BoxTerms& out) const {
  const int n = problem_.n(), m = problem_.m();
  if (!out.has_slopes || n > kJetMaxDim) return false;
  Interval centre[kJetMaxDim];
  for (int j = 0; j < n; ++j) centre[j] = Interval(Midpoint(box[j]));  // as EncloseBox's
  // Over the box: the Hessians of V, a and c (V's third derivatives, the system's second).
  IntervalHessianJet V, grad_V[kJetMaxDim], a, c[kMaxInputDim];
  if (!DriftJets(problem_, clf_, box, V, grad_V, a, c)) return false;
  // At the centre: the values and gradients of V, a and c (first-order jets over a point).
  IntervalJet V_m, grad_V_m[kJetMaxDim], a_m, c_m[kMaxInputDim];
  if (!DriftJets(problem_, clf_, centre, V_m, grad_V_m, a_m, c_m)) return false;
  // V's Hessian over the box is the derivative of grad V (already in the second-order jets).
  Interval V_gradient[kJetMaxDim], V_hessian[kHessianEntries];
  for (int i = 0, k = 0; i < n; ++i) {
    V_gradient[i] = V_m.Derivative(i);
    for (int j = 0; j <= i; ++j, ++k) V_hessian[k] = V.Hessian(i, j);
  }
  out.V = Intersect(out.V, TaylorForm(V_m.v, V_gradient, V_hessian, out.offset, n));
  for (int j = 0; j < n; ++j) out.a_gradient_centre[j] = a_m.Derivative(j);
  for (int k = 0; k < HessianEntries(n); ++k) out.a_hessian[k] = a.h[k];
  out.a = Intersect(out.a, TaylorForm(a_m.v, out.a_gradient_centre, out.a_hessian, out.offset, n));
  for (int l = 0; l < m; ++l) {
    for (int j = 0; j < n; ++j) out.c_gradient_centre[l][j] = c_m[l].Derivative(j);
    for (int k = 0; k < HessianEntries(n); ++k) out.c_hessian[l][k] = c[l].h[k];
    out.c[l] = Intersect(
        out.c[l], TaylorForm(c_m[l].v, out.c_gradient_centre[l], out.c_hessian[l], out.offset, n));
  }
  out.has_hessians = true;
  return true;
}

double ClosedLoop::VAtEquilibrium() const {
  StateBuffer gradient(problem_.n());
  return VWithGradient(problem_.s_star.data(), gradient.data());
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
  ws.S_dot.resize(problem_.n(), max_block);
  ws.U_tilde.resize(problem_.m(), max_block);
  ws.dynamics = CreateDynamicsWorkspace(max_block);
  ws.step.clf = clf_.CreateWorkspace(max_block);
  ws.step.S_next.resize(problem_.n(), max_block);
  ws.step.grad_V_next.resize(problem_.n(), max_block);
  return ws;
}

ClosedLoop::DynamicsWorkspace ClosedLoop::CreateDynamicsWorkspace(int max_block) const {
  DynamicsWorkspace ws;
  ws.system = problem_.system->CreateBlockWorkspace(max_block);
  ws.F.resize(problem_.n(), max_block);
  ws.G.resize(problem_.n() * problem_.m(), max_block);
  return ws;
}

void ClosedLoop::EvaluateDynamicsBlock(const Eigen::Ref<const Mat>& S,
                                       DynamicsWorkspace& ws) const {
  LYAP_DEMAND(S.cols() <= ws.F.cols());
  problem_.system->EvaluateBlock(S, ws.F.leftCols(S.cols()), ws.G.leftCols(S.cols()),
                                 ws.system.get());
}

void ClosedLoop::EvaluateBlock(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V,
                               Eigen::Ref<Vec> V_dot, Workspace& ws) const {
  const long B = S.cols();
  auto grad_V = ws.grad_V.leftCols(B);
  clf_.Evaluate(S, V, grad_V, *ws.clf);
  EvaluateDynamicsBlock(S, ws.dynamics);
  for (long c = 0; c < B; ++c) {
    EvaluatePointWithDynamics(S.col(c).data(), ws.dynamics.F.col(c).data(),
                              ws.dynamics.G.col(c).data(), grad_V.col(c).data(), ws.point);
    V_dot[c] = ws.point.V_dot;
    ws.S_dot.col(c).noalias() = ws.point.f_tilde + ws.point.g * ws.point.u_tilde;
    ws.U_tilde.col(c) = ws.point.u_tilde;
  }
}

void ClosedLoop::EvaluateEulerStep(const Eigen::Ref<const Mat>& S, double dt,
                                   Eigen::Ref<Vec> V_next, Workspace& ws) const {
  const long B = S.cols();
  auto S_next = ws.step.S_next.leftCols(B);
  S_next = S + dt * ws.S_dot.leftCols(B);
  clf_.Evaluate(S_next, V_next, ws.step.grad_V_next.leftCols(B), *ws.step.clf);
}

void ClosedLoop::VectorField(const double* s, double* s_dot, double* u, Workspace& ws,
                             int side) const {
  const int n = problem_.n(), m = problem_.m();
  const Eigen::Map<const Mat> S(s, n, 1);
  clf_.Evaluate(S, ws.V.head(1), ws.grad_V.leftCols(1), *ws.clf);
  PointTerms& p = ws.point;
  EvaluatePoint(s, ws.grad_V.col(0).data(), p, nullptr, side);
  Eigen::Map<Vec>(s_dot, n).noalias() = p.f_tilde + p.g * p.u_tilde;
  Eigen::Map<Vec>(u, m) = problem_.u_star + p.u_tilde;
}

}  // namespace lyap
