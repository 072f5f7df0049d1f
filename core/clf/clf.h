#pragma once
// A control Lyapunov function candidate V evaluated with its exact gradient on blocks of
// points (columns). Implementations: SosClf (the paper's neural SOS CLF), QuadraticClf.
#include <memory>
#include <string>

#include "core/base/error.h"
#include "core/base/types.h"
#include "core/math/autodiff.h"
#include "core/math/interval_hessian_jet.h"
#include "core/math/interval_jet.h"

namespace lyap {

// Per-thread scratch space of a CLF; create one per thread with CreateWorkspace.
class ClfWorkspace {
 public:
  virtual ~ClfWorkspace() = default;
};

// A CLF's own workspace type, checked (once per block, not per point): a workspace made by
// another CLF is an internal error, not undefined behaviour.
template <typename W>
W& WorkspaceAs(ClfWorkspace& ws) {
  W* typed = dynamic_cast<W*>(&ws);
  LYAP_DEMAND(typed != nullptr);  // the workspace comes from this CLF's CreateWorkspace
  return *typed;
}

class QuadraticClf;

class Clf {
 public:
  virtual ~Clf() = default;
  virtual std::string kind() const = 0;
  virtual int state_dim() const = 0;
  virtual std::unique_ptr<ClfWorkspace> CreateWorkspace(int max_block) const = 0;
  // V (B) and grad_V (n x B) at the columns of S (n x B, B <= max_block). Exact; no
  // allocation beyond what Eigen's GEMM does per block.
  virtual void Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                        ClfWorkspace& ws) const = 0;
  // V and grad V at one point in automatic-differentiation scalars: grad V is computed
  // analytically, so its derivatives are the exact Hessian of V (solver verifier).
  virtual void EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const = 0;
  // Enclosures of V and grad V over the box s (n intervals): the natural interval extension
  // of the exact function the weights define, outward rounded (core/math/interval.h).
  virtual void EvaluateBox(const Interval* s, Interval& V, Interval* grad_V) const = 0;
  // The same over jets (core/math/interval_jet.h): the derivatives of grad_V enclose the Hessian
  // of V over the box, for the mean-value form. Returns false when V is not twice
  // differentiable (then only EvaluateBox holds); the default.
  virtual bool EvaluateBoxJet(const IntervalJet* /*s*/, IntervalJet& /*V*/,
                              IntervalJet* /*grad_V*/) const {
    return false;
  }
  // The same over second-order jets: the Hessians of grad_V enclose V's third derivatives
  // over the box, for the second-order form. Returns false when V is not three times
  // differentiable or does not provide them; the default.
  virtual bool EvaluateBoxHessianJet(const IntervalHessianJet* /*s*/, IntervalHessianJet& /*V*/,
                                     IntervalHessianJet* /*grad_V*/) const {
    return false;
  }
  // True when grad V(s*) = 0 holds exactly by construction (V - V(s*) >= 0 and smooth, or a
  // quadratic form), which the sound verifier's local certificate needs; the default false.
  virtual bool GradientVanishesAtEquilibrium() const { return false; }
  // A quadratic CLF q with V(s) >= q(s) for every s, when V's form guarantees one (the
  // quadratic CLF itself; the SOS CLF's prior): the sound verifier's boundary level bounds V
  // on the faces of Omega from below with it. Null by default.
  virtual const QuadraticClf* QuadraticMinorant() const { return nullptr; }
  virtual std::unique_ptr<Clf> Clone() const = 0;
};

}  // namespace lyap
