#pragma once
// A control-affine model learned from samples of another system (docs/learned-dynamics.md):
//   f_hat(s) = A(s) (s - s*) - g_hat(s) u*,   g_hat(s) = G(s),
// with A (n x n, column-major) and G (n x m, column-major) two tanh MLPs of s. The seed paper
// fits two MLPs f_phi1 and g_phi2; writing the first as A(s)(s - s*) - g_hat(s) u* keeps s*
// an equilibrium with u* exactly (any smooth f with f(s*) + g(s*) u* = 0 has this form), which
// the certificate needs and no fit would give to the last bit. Names, parameters, s*, u*,
// Omega and the input box are the base system's, so a model trained on it reads like one
// trained on the base.
#include <memory>

#include "core/nn/mlp.h"
#include "core/systems/system.h"

namespace lyap {

class LearnedSystem : public ControlAffineSystemT<LearnedSystem> {
 public:
  // Throws InputError when the networks' sizes do not fit the base system (A: n -> n*n,
  // G: n -> n*m) or s*, u* have the wrong size.
  LearnedSystem(std::shared_ptr<const ControlAffineSystem> base, Mlp drift_matrix, Mlp input_matrix,
                Vec s_star, Vec u_star);

  std::string name() const override { return base_->name(); }
  int state_dim() const override { return base_->state_dim(); }
  int input_dim() const override { return base_->input_dim(); }
  std::vector<std::string> state_names() const override { return base_->state_names(); }
  ParameterValues parameters() const override { return base_->parameters(); }
  Vec equilibrium_state() const override { return s_star_; }
  Vec equilibrium_input() const override { return u_star_; }
  Box default_domain() const override { return base_->default_domain(); }
  Box default_input_bounds() const override { return base_->default_input_bounds(); }
  // Two network passes (GEMMs) per block instead of two scalar passes per point.
  std::unique_ptr<SystemBlockWorkspace> CreateBlockWorkspace(int max_block) const override;
  void EvaluateBlock(const Eigen::Ref<const Mat>& S, Eigen::Ref<Mat> F, Eigen::Ref<Mat> G,
                     SystemBlockWorkspace* ws) const override;
  // f_hat + g_hat u* = A(s)(s - s*): enclosed as that product, so it is [0, 0] at s*.
  void EncloseDriftWithInput(const Interval* s, const double* u, Interval* out) const override;

  std::shared_ptr<const ControlAffineSystem> base() const { return base_; }
  const Mlp& drift_matrix() const { return A_; }
  const Mlp& input_matrix() const { return G_; }

  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    T A[kMaxStateDim * kMaxStateDim];
    A_.PointValue(s, A);
    G_.PointValue(s, g);
    DriftFrom(s, A, g, f);
  }

 private:
  // f = A (s - s*) - g u* from the networks' outputs A (n x n) and g (n x m), column-major:
  // the one formula of Dynamics and EvaluateBlock (no temporaries, so no allocation).
  template <typename T>
  void DriftFrom(const T* s, const T* A, const T* g, T* f) const {
    const int n = state_dim(), m = input_dim();
    for (int i = 0; i < n; ++i) {
      T fi = ConstantLike(s[0], 0.0);
      for (int j = 0; j < n; ++j) fi = fi + A[i + j * n] * (s[j] - ConstantLike(s[0], s_star_[j]));
      for (int k = 0; k < m; ++k) fi = fi - g[i + k * n] * ConstantLike(s[0], u_star_[k]);
      f[i] = fi;
    }
  }

  std::shared_ptr<const ControlAffineSystem> base_;
  Mlp A_, G_;
  Vec s_star_, u_star_;
};

// The system a model was learned from when `system` is a LearnedSystem, else `system`.
std::shared_ptr<const ControlAffineSystem> TrueSystem(
    const std::shared_ptr<const ControlAffineSystem>& system);

}  // namespace lyap
