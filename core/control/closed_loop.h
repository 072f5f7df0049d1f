#pragma once
// The implemented closed loop s' = f(s) + g(s) u(s) of a CLF, a controller and a problem,
// and V' = grad V . (f + g u) on blocks of points: the one piece of code the verifiers,
// the trainer and the simulator share, so they all check the controller exactly as
// it is implemented.
#include <memory>

#include "core/clf/clf.h"
#include "core/control/controller.h"
#include "core/systems/problem.h"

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
  // side = +-1: with the controller's side law (Controller::ComputeOnSide; no partials).
  void EvaluatePoint(const double* s, const double* grad_V, PointTerms& out,
                     ControlPartials* partials = nullptr, int side = 0) const;
  // The same with f and g given (f: n entries, g: n x m column-major), as
  // ControlAffineSystem::EvaluateBlock gives them for a block.
  void EvaluatePointWithDynamics(const double* s, const double* f, const double* g,
                                 const double* grad_V, PointTerms& out,
                                 ControlPartials* partials = nullptr, int side = 0) const;

  // V'(s) and its exact gradient d V'/ds (n entries), by forward-mode automatic
  // differentiation through V's Hessian, f, g and the controller (whose clip and
  // saturation kinks take the branch of the value). For the solver verifier.
  double VdotWithGradient(const double* s, double* gradient) const;
  // V(s) and grad V(s).
  double VWithGradient(const double* s, double* gradient) const;
  // The discrete-time decrease of LSNNC's criterion, V(s + dt s') - V(s) + rate (V(s) - V(s*)),
  // and its exact gradient in s (forward mode through s' and its Jacobian, V at both points).
  // For the solver verifier.
  double EulerStepChangeWithGradient(const double* s, double dt, double rate,
                                     double* gradient) const;
  // V(s*): 0 for the SOS and quadratic CLFs by construction, anything for a plain network
  // (NLC). The Lyapunov conditions are checked for V - V(s*), which has the same V'.
  double VAtEquilibrium() const;
  // The closed-loop field s' = f(s) + g(s) u(s) and its exact Jacobian d s'/ds (n x n,
  // column-major), by the same forward-mode pass as VdotWithGradient. For the simulator;
  // side as in EvaluatePoint.
  void VectorFieldJacobian(const double* s, double* jacobian, int side = 0) const;

  // At a point, what the switching surface or set c = g^T grad V = 0 is about: V, grad V,
  // f_tilde, g, a, c and its exact Jacobian dc/ds (m x n), by forward mode through V's Hessian
  // and g. Along the loop c' = dc/ds (f_tilde + g u_tilde). For the projection onto c = 0
  // (core/control/switching_points.h) and the simulator's sliding, with one input or several.
  struct SwitchingTerms {
    double a = 0.0, V = 0.0;
    InputBuffer c;
    StateBuffer grad_V, f_tilde;
    InputMatrixBuffer g;  // n x m
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxInputDim, kMaxStateDim> dc_ds;
  };
  void EvaluateSwitching(const double* s, SwitchingTerms& out) const;

  // At a point, for the simulator's sliding mode (one input, a controller with a switching
  // surface): EvaluateSwitching's c, its gradient, a, V and grad V, and the fields and inputs
  // of both side laws.
  struct SurfaceTerms {
    double c = 0.0, a = 0.0, V = 0.0;
    StateBuffer grad_c, grad_V;
    StateBuffer field_plus, field_minus;  // f + g u with the side laws +1 and -1
    InputBuffer u_plus, u_minus;          // u = u* + u_tilde of each side
  };
  void EvaluateSurface(const double* s, SurfaceTerms& out) const;

  // How EncloseBox encloses the smooth quantities over a box.
  enum class BoxForm {
    kNatural,    // the natural interval extension alone
    kMeanValue,  // intersected with the mean-value forms (first-order jets)
  };
  // Enclosures over a box (n intervals) of V, grad V, f_tilde = f + g u*, g, a = grad V .
  // f_tilde and c = g^T grad V: the smooth quantities the sound verifier bounds before it
  // applies the controller's structure. The natural interval extension, outward
  // rounded; with kMeanValue (and a twice-differentiable V, n <= kJetMaxDim) V, grad V, a
  // and c are intersected with their mean-value forms q(m) + [grad q](box) (box - m) about
  // the centre m, from jets (interval Hessian of V, interval Df): tighter by a factor that
  // grows as the box shrinks (docs/verification.md, sound verification).
  struct BoxTerms {
    Interval V;
    Interval grad_V[kMaxStateDim];
    Interval f_tilde[kMaxStateDim];
    Interval g[kMaxStateDim * kMaxInputDim];  // n x m, column-major
    Interval a;
    Interval c[kMaxInputDim];
    // V' = a + c . u_tilde for controllers with Controller::ComputeBox (mean-value form too);
    // the whole line for the CLF controller, whose V' the structured bound decides.
    Interval vdot;
    // With the mean-value form: enclosures of da/ds_j, dc_k/ds_j (and dV'/ds_j with
    // ComputeBox) over the box, which tell the sound verifier what dimension to split;
    // has_slopes is false without the mean-value form.
    bool has_slopes = false;
    Interval a_slope[kMaxStateDim];
    Interval c_slope[kMaxInputDim][kMaxStateDim];
    Interval vdot_slope[kMaxStateDim];
    // With the mean-value form: a and c at the box's centre (enclosed) and box - centre, so
    // that a combination such as a - lambda . c can be enclosed by its own mean-value form.
    Interval a_centre, c_centre[kMaxInputDim], offset[kMaxStateDim];
    // With the second-order form: the gradients of a and c at the centre (enclosed) and
    // their Hessians over the box (lower triangles, core/math/interval_hessian_jet.h), so
    // that a - lambda . c has its own second-order form too.
    bool has_hessians = false;
    Interval a_gradient_centre[kJetMaxDim], c_gradient_centre[kMaxInputDim][kJetMaxDim];
    Interval a_hessian[kHessianEntries], c_hessian[kMaxInputDim][kHessianEntries];
  };
  void EncloseBox(const Interval* box, BoxTerms& out, BoxForm form = BoxForm::kMeanValue) const;
  // For terms EncloseBox gave for the same box with kMeanValue: narrows V, a and c by their
  // second-order forms q(m) + grad q(m) . h + h^T [H q](box) h / 2 about the centre m (h =
  // box - m; a V with third derivatives, Clf::EvaluateBoxHessianJet) and sets the Hessian
  // fields. The excess width is the interval products of the Hessian's terms plus the
  // Hessian's spread times h^2, where the mean-value form's is the slopes' spread times h:
  // of the same order in the width, with a smaller constant. Costs several mean-value
  // enclosures (second-order jets), so the sound verifier calls it only for boxes the
  // mean-value forms leave undecided. Returns false, leaving `out` as it is, where there are
  // no slopes (kNatural, n > kJetMaxDim) or V has no second-order jets.
  bool NarrowBySecondOrder(const Interval* box, BoxTerms& out) const;

  // The system's batched evaluation of a block: f (n x B) and g (n*m x B).
  struct DynamicsWorkspace {
    std::unique_ptr<SystemBlockWorkspace> system;
    Mat F, G;
  };
  DynamicsWorkspace CreateDynamicsWorkspace(int max_block) const;
  // f and g at the columns of S into ws.F and ws.G (ControlAffineSystem::EvaluateBlock); then
  // EvaluatePointWithDynamics per column.
  void EvaluateDynamicsBlock(const Eigen::Ref<const Mat>& S, DynamicsWorkspace& ws) const;

  // The explicit Euler step s+ = s + dt s' of a block and V, grad V there.
  struct StepWorkspace {
    std::unique_ptr<ClfWorkspace> clf;
    Mat S_next, grad_V_next;
  };
  struct Workspace {
    std::unique_ptr<ClfWorkspace> clf;
    Vec V;
    Mat grad_V;
    Mat S_dot;    // s' = f + g u at the block's columns
    Mat U_tilde;  // u - u* there (m x B)
    PointTerms point;
    DynamicsWorkspace dynamics;
    StepWorkspace step;
  };
  Workspace CreateWorkspace(int max_block) const;
  // V and V' at the columns of S (n x B); grad V stays in ws.grad_V, s' in ws.S_dot and u - u*
  // in ws.U_tilde.
  void EvaluateBlock(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Vec> V_dot,
                     Workspace& ws) const;
  // After EvaluateBlock on the same S: V at the Euler steps s + dt s' (the discrete-time
  // decrease condition of LSNNC); s+ and grad V(s+) stay in ws.step.
  void EvaluateEulerStep(const Eigen::Ref<const Mat>& S, double dt, Eigen::Ref<Vec> V_next,
                         Workspace& ws) const;
  // s' (n entries) and u = u* + u_tilde (m entries) at one point; V and V' are returned in
  // ws.V[0] and ws.point.V_dot. Needs a workspace for blocks of at least 1. side as in
  // EvaluatePoint.
  void VectorField(const double* s, double* s_dot, double* u, Workspace& ws, int side = 0) const;

 private:
  struct ADTerms;
  // f_tilde, g, a, c, u_tilde and V' at s in AD scalars (derivatives w.r.t. s).
  void EvaluateAD(const double* s, ADTerms& out, int side = 0) const;

  const Problem& problem_;
  const Clf& clf_;
  const Controller& controller_;
};

}  // namespace lyap
