#pragma once
// A control-affine system  s' = f(s) + g(s) u  with bounded input (docs/systems.md).
//
// Users add a system by deriving from ControlAffineSystemT<Derived> and writing one templated
// member, Dynamics<T>(s, f, g); exact Jacobians then come from forward-mode automatic
// differentiation of that same code (docs/adding-a-system.md).
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/base/types.h"
#include "core/math/autodiff.h"
#include "core/math/box.h"
#include "core/math/interval_hessian_jet.h"
#include "core/math/interval_jet.h"

namespace lyap {

using ParameterValues = std::map<std::string, double>;

// Scratch of a system's batched evaluation (ControlAffineSystem::EvaluateBlock), one per
// thread; systems whose Dynamics are cheap per point need none.
struct SystemBlockWorkspace {
  virtual ~SystemBlockWorkspace() = default;
};

class ControlAffineSystem {
 public:
  virtual ~ControlAffineSystem() = default;

  virtual std::string name() const = 0;
  virtual int state_dim() const = 0;
  virtual int input_dim() const = 0;
  virtual std::vector<std::string> state_names() const = 0;
  // The parameter values this instance was built with (all of them, defaults included).
  virtual ParameterValues parameters() const = 0;

  // The equilibrium s* and its input u*, with f(s*) + g(s*) u* = 0.
  virtual Vec equilibrium_state() const = 0;
  virtual Vec equilibrium_input() const = 0;
  // Omega and the input box of the paper's experiments; a Problem may override both.
  virtual Box default_domain() const = 0;
  virtual Box default_input_bounds() const = 0;

  // f (n) and g (n x m, column-major) at s. Caller-owned buffers; must not allocate.
  virtual void Evaluate(const double* s, double* f, double* g) const = 0;
  // Df (n x n, column-major, Df(i,j) = d f_i / d s_j) and Dg (m blocks of n x n: block k is
  // the Jacobian of column k of g). Exact (automatic differentiation); may allocate.
  virtual void EvaluateJacobians(const double* s, double* Df, double* Dg) const = 0;
  // f and g in automatic-differentiation scalars (for exact gradients of V' in s).
  virtual void EvaluateAD(const ADScalar* s, ADScalar* f, ADScalar* g) const = 0;
  // Enclosures of f and g over the box s (natural interval extension of Dynamics, outward
  // rounded; core/math/interval.h), for the sound verifier.
  virtual void EvaluateInterval(const Interval* s, Interval* f, Interval* g) const = 0;
  // The same over jets: their derivatives enclose Df and Dg over the box (mean-value form).
  virtual void EvaluateIntervalJet(const IntervalJet* s, IntervalJet* f, IntervalJet* g) const = 0;
  // The same over second-order jets: their Hessians enclose those of f and g over the box
  // (the second-order form).
  virtual void EvaluateIntervalHessianJet(const IntervalHessianJet* s, IntervalHessianJet* f,
                                          IntervalHessianJet* g) const = 0;

  // f and g at the columns of S (n x B): F is n x B, G is n*m x B (column c holds the g of
  // point c, column-major). The default evaluates point by point; a model that batches well
  // (the learned dynamics: two network passes per block) overrides it. `ws` comes from
  // CreateBlockWorkspace(B or more) and may be null where that returns null.
  virtual std::unique_ptr<SystemBlockWorkspace> CreateBlockWorkspace(int /*max_block*/) const {
    return nullptr;
  }
  virtual void EvaluateBlock(const Eigen::Ref<const Mat>& S, Eigen::Ref<Mat> F, Eigen::Ref<Mat> G,
                             SystemBlockWorkspace* /*ws*/) const {
    for (long c = 0; c < S.cols(); ++c) Evaluate(S.col(c).data(), F.col(c).data(), G.col(c).data());
  }

  // Encloses f(s) + g(s) u over the box s, for a fixed input u (m entries): the drift the
  // closed loop has where the controller gives u*. The default sums the enclosures of f and g;
  // a model written about its equilibrium overrides it so that the sum is [0, 0] at s*
  // (core/systems/learned_system.h), which the sound verifier's equilibrium test asks for.
  virtual void EncloseDriftWithInput(const Interval* s, const double* u, Interval* out) const {
    const int n = state_dim(), m = input_dim();
    Interval g[kMaxStateDim * kMaxInputDim];
    EvaluateInterval(s, out, g);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < m; ++k) out[i] += g[i + k * n] * u[k];
  }

  // Empty when the model is well defined on all of `domain`; otherwise why it is not (e.g. a
  // singularity inside). Problem::Validate calls it; override when the model has one.
  virtual std::string DomainProblem(const Box& /*domain*/) const { return ""; }
};

// CRTP base: Derived provides
//   template <typename T> void Dynamics(const T* s, T* f, T* g) const;
// writing f (n entries) and g (n*m entries, column-major). Math functions must be called
// unqualified after `using std::sin;` etc., so that automatic differentiation finds them.
template <typename Derived>
class ControlAffineSystemT : public ControlAffineSystem {
 public:
  void Evaluate(const double* s, double* f, double* g) const final {
    derived().template Dynamics<double>(s, f, g);
  }

  void EvaluateAD(const ADScalar* s, ADScalar* f, ADScalar* g) const final {
    derived().template Dynamics<ADScalar>(s, f, g);
  }

  void EvaluateInterval(const Interval* s, Interval* f, Interval* g) const final {
    derived().template Dynamics<Interval>(s, f, g);
  }
  void EvaluateIntervalJet(const IntervalJet* s, IntervalJet* f, IntervalJet* g) const final {
    derived().template Dynamics<IntervalJet>(s, f, g);
  }
  void EvaluateIntervalHessianJet(const IntervalHessianJet* s, IntervalHessianJet* f,
                                  IntervalHessianJet* g) const final {
    derived().template Dynamics<IntervalHessianJet>(s, f, g);
  }

  void EvaluateJacobians(const double* s, double* Df, double* Dg) const final {
    const int n = this->state_dim(), m = this->input_dim();
    ADScalar s_ad[kMaxStateDim], f_ad[kMaxStateDim], g_ad[kMaxStateDim * kMaxInputDim];
    for (int j = 0; j < n; ++j) s_ad[j] = Independent(s[j], n, j);
    EvaluateAD(s_ad, f_ad, g_ad);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) Df[i + j * n] = Derivative(f_ad[i], j);
    for (int k = 0; k < m; ++k)
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) Dg[k * n * n + i + j * n] = Derivative(g_ad[i + k * n], j);
  }

 private:
  const Derived& derived() const { return static_cast<const Derived&>(*this); }
};

}  // namespace lyap
