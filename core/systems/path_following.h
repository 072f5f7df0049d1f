#pragma once
// Unicycle path following (docs/systems.md): s = (d_e, theta_e),
//   d_e' = v sin(theta_e),  theta_e' = -v cos(theta_e) / (1 - d_e kappa) + u,
// Omega = [-0.8, 0.8]^2, |u| <= 5, s* = 0, u* = v (so f(s*) != 0: the PF trap of docs/training.md).
#include "core/systems/system.h"
#include "core/systems/system_registry.h"

namespace lyap {

class PathFollowing final : public ControlAffineSystemT<PathFollowing> {
 public:
  explicit PathFollowing(const ParameterValues& p) : kappa_(p.at("kappa")), v_(p.at("v")) {}
  static SystemEntry Entry();

  std::string name() const override { return "path_following"; }
  int state_dim() const override { return 2; }
  int input_dim() const override { return 1; }
  std::vector<std::string> state_names() const override { return {"d_e", "theta_e"}; }
  ParameterValues parameters() const override { return {{"kappa", kappa_}, {"v", v_}}; }
  Vec equilibrium_state() const override { return Vec::Zero(2); }
  Vec equilibrium_input() const override { return Vec::Constant(1, v_); }
  Box default_domain() const override { return {Vec::Constant(2, -0.8), Vec::Constant(2, 0.8)}; }
  Box default_input_bounds() const override {
    return {Vec::Constant(1, -5.0), Vec::Constant(1, 5.0)};
  }

  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    using std::cos;
    using std::sin;
    f[0] = v_ * sin(s[1]);
    // The model is singular on d_e = 1/kappa; Problem validation keeps Omega away from it.
    f[1] = -v_ * cos(s[1]) / (1.0 - kappa_ * s[0]);
    g[0] = T(0.0);
    g[1] = T(1.0);
  }

  std::string DomainProblem(const Box& domain) const override;

 private:
  double kappa_, v_;
};

}  // namespace lyap
