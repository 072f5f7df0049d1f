#pragma once
// The implemented closed loop s' = f(s) + g(s) u(s) of a CLF, a controller and a problem,
// and V' = grad V . (f + g u) on blocks of points: the one piece of code the verifiers,
// the trainer and (later) the simulator share, so they all check the controller exactly as
// it is implemented.
#include <memory>

#include "core/clf.h"
#include "core/controller.h"
#include "core/problem.h"

namespace lyap {

// Everything about one point once V and grad V are known.
struct PointTerms {
  StateBuffer f_tilde;  // f + g u*
  InputMatrixBuffer g;  // n x m
  double a = 0.0;       // grad V . f_tilde
  InputBuffer c;        // g^T grad V
  InputBuffer u_tilde;  // u - u*
  double V_dot = 0.0;   // a + c . u_tilde
};

class ClosedLoop {
 public:
  // Keeps references: problem, clf and controller must outlive it. Throws InputError if the
  // dimensions disagree.
  ClosedLoop(const Problem& problem, const Clf& clf, const Controller& controller);

  const Problem& problem() const { return problem_; }
  const Clf& clf() const { return clf_; }
  const Controller& controller() const { return controller_; }

  // f_tilde, g, a, c, u_tilde and V' at s given grad V; partials of u_tilde when non-null.
  void EvaluatePoint(const double* s, const double* grad_V, PointTerms& out,
                     ControlPartials* partials = nullptr) const;

  // V'(s) and its exact gradient d V'/ds (n entries), by forward-mode automatic
  // differentiation through V's Hessian, f, g and the controller (whose clip and
  // saturation kinks take the branch of the value). For the solver verifier.
  double VdotWithGradient(const double* s, double* gradient) const;
  // V(s) and grad V(s).
  double VWithGradient(const double* s, double* gradient) const;

  struct Workspace {
    std::unique_ptr<ClfWorkspace> clf;
    Vec V;
    Mat grad_V;
    PointTerms point;
  };
  Workspace CreateWorkspace(int max_block) const;
  // V and V' at the columns of S (n x B); grad V stays in ws.grad_V.
  void EvaluateBlock(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Vec> V_dot,
                     Workspace& ws) const;

 private:
  const Problem& problem_;
  const Clf& clf_;
  const Controller& controller_;
};

}  // namespace lyap
