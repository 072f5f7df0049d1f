#include "verify/search/internal/closed_loop_nlp.h"

#include <cmath>

namespace lyap::internal {

using Ipopt::Index;
using Ipopt::Number;

ClosedLoopNlp::ClosedLoopNlp(const ClosedLoop& loop, NlpObjective objective, Vec lo, Vec hi,
                             Vec start, double exclusion_radius, double rho, EulerStep step)
    : loop_(loop),
      objective_(objective),
      lo_(std::move(lo)),
      hi_(std::move(hi)),
      start_(std::move(start)),
      r0_(exclusion_radius),
      rho_(rho),
      step_(step),
      solution_(start_) {}

double ClosedLoopNlp::Objective(const double* x, double* gradient) const {
  switch (objective_) {
    case NlpObjective::kMaxVdot:
      return loop_.VdotWithGradient(x, gradient);
    case NlpObjective::kMinV:
    case NlpObjective::kLowestViolation:
      return loop_.VWithGradient(x, gradient);
    case NlpObjective::kMaxStepChange:
      return loop_.EulerStepChangeWithGradient(x, step_.dt, step_.rate, gradient);
  }
  return 0.0;
}

double ClosedLoopNlp::SecondConstraint(const double* x, double* gradient) const {
  if (objective_ == NlpObjective::kLowestViolation) return loop_.VdotWithGradient(x, gradient);
  const double V = loop_.VWithGradient(x, gradient);
  for (Index j = 0; j < static_cast<Index>(lo_.size()); ++j) gradient[j] /= rho_;
  return V / rho_;
}

bool ClosedLoopNlp::get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                                 IndexStyleEnum& index_style) {
  n = static_cast<Index>(lo_.size());
  m = constraint_count();
  nnz_jac_g = n * m;
  nnz_h_lag = 0;  // limited-memory Hessian
  index_style = TNLP::C_STYLE;
  return true;
}

bool ClosedLoopNlp::get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                                    Number* g_u) {
  for (Index i = 0; i < n; ++i) x_l[i] = lo_[i], x_u[i] = hi_[i];
  g_l[0] = r0_ > 0.0 ? 1.0 : -2e19;  // ||s - s*||^2 / r0^2 >= 1 (scaled: r0^2 is tiny)
  g_u[0] = 2e19;                     // Ipopt's "infinity"
  if (m > 1 && objective_ == NlpObjective::kLowestViolation)
    g_l[1] = kViolationMargin, g_u[1] = 2e19;  // V'(s) >= 0 after Ipopt's tolerance
  else if (m > 1)
    g_l[1] = -2e19, g_u[1] = 1.0;  // V(s) / rho <= 1 (scaled like the first)
  return true;
}

bool ClosedLoopNlp::get_starting_point(Index n, bool, Number* x, bool, Number*, Number*, Index,
                                       bool, Number*) {
  for (Index i = 0; i < n; ++i) x[i] = start_[i];
  return true;
}

bool ClosedLoopNlp::eval_f(Index n, const Number* x, bool, Number& obj_value) {
  Vec grad(n);
  ++evaluations_;
  const double value = Objective(x, grad.data());
  obj_value = minimised() ? value : -value;  // Ipopt minimises
  return std::isfinite(obj_value);
}

bool ClosedLoopNlp::eval_grad_f(Index n, const Number* x, bool, Number* grad_f) {
  ++evaluations_;
  Objective(x, grad_f);
  if (!minimised())
    for (Index i = 0; i < n; ++i) grad_f[i] = -grad_f[i];
  return true;
}

bool ClosedLoopNlp::eval_g(Index n, const Number* x, bool, Index m, Number* g) {
  g[0] = 0.0;
  for (Index i = 0; i < n; ++i)
    g[0] += (x[i] - loop_.problem().s_star[i]) * (x[i] - loop_.problem().s_star[i]);
  g[0] *= inv_r0_squared();
  if (m > 1) {
    Vec grad(n);
    g[1] = SecondConstraint(x, grad.data());
  }
  return true;
}

bool ClosedLoopNlp::eval_jac_g(Index n, const Number* x, bool, Index m, Index, Index* iRow,
                               Index* jCol, Number* values) {
  if (values == nullptr) {
    for (Index r = 0; r < m; ++r)
      for (Index j = 0; j < n; ++j) iRow[r * n + j] = r, jCol[r * n + j] = j;
    return true;
  }
  for (Index j = 0; j < n; ++j)
    values[j] = 2.0 * (x[j] - loop_.problem().s_star[j]) * inv_r0_squared();
  if (m > 1) SecondConstraint(x, values + n);
  return true;
}

void ClosedLoopNlp::finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*,
                                      const Number*, Index m, const Number* g, const Number*,
                                      Number, const Ipopt::IpoptData*,
                                      Ipopt::IpoptCalculatedQuantities*) {
  // Ipopt relaxes bounds by ~1e-8 (bound_relax_factor): project back into the box, and
  // report the value at the projected point, which is the one checked. It meets V <= rho to
  // its tolerance too: a point just outside is moved into the set (a violation reported
  // "inside {V <= rho}" must be inside), and the value is the one there.
  solution_ = Eigen::Map<const Vec>(x, n).cwiseMax(lo_).cwiseMin(hi_);
  Vec grad(n);
  bool ok = true;
  if (objective_ == NlpObjective::kLowestViolation) {
    ok = loop_.VdotWithGradient(solution_.data(), grad.data()) >= 0.0;  // exactly
  } else if (m > 1) {
    ok = MoveIntoSublevelSet(solution_);
  }
  const double r2 = (solution_ - loop_.problem().s_star).squaredNorm();
  ok = ok && r2 >= r0_ * r0_ * (1.0 - 1e-3);  // Ipopt's constraint tolerance, relative
  value_ = Objective(solution_.data(), grad.data());
  (void)g;
  feasible_ = ok;
}

bool ClosedLoopNlp::MoveIntoSublevelSet(Vec& s) const {
  // Newton steps on V(s) = target along grad V, clamped to the box, aiming a little below
  // rho so that rounding leaves the point inside.
  const double target = rho_ * (1.0 - 1e-9);
  Vec grad(s.size());
  for (int step = 0; step < 8; ++step) {
    const double V = loop_.VWithGradient(s.data(), grad.data());
    if (V <= rho_) return true;
    if (step == 0 && !(V <= rho_ * (1.0 + 1e-4))) return false;  // Ipopt's tolerance, relative
    const double g2 = grad.squaredNorm();
    if (!std::isfinite(V) || !(g2 > 0.0)) return false;
    s = (s - ((V - target) / g2) * grad).cwiseMax(lo_).cwiseMin(hi_);
  }
  return loop_.VWithGradient(s.data(), grad.data()) <= rho_;
}

}  // namespace lyap::internal
