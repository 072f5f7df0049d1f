#pragma once
// Inverted pendulum (docs/systems.md): s = (theta, omega),
//   theta' = omega,  omega' = (m g l sin(theta) - D omega + u) / (m l^2),
// Omega = [-4, 4]^2, |u| <= 20, s* = 0, u* = 0.
#include "core/systems/system.h"
#include "core/systems/system_registry.h"

namespace lyap {

class InvertedPendulum final : public ControlAffineSystemT<InvertedPendulum> {
 public:
  explicit InvertedPendulum(const ParameterValues& p)
      : m_(p.at("m")), l_(p.at("l")), g_(p.at("g")), D_(p.at("D")) {}
  static SystemEntry Entry();

  std::string name() const override { return "pendulum"; }
  int state_dim() const override { return 2; }
  int input_dim() const override { return 1; }
  std::vector<std::string> state_names() const override { return {"theta", "omega"}; }
  ParameterValues parameters() const override {
    return {{"m", m_}, {"l", l_}, {"g", g_}, {"D", D_}};
  }
  Vec equilibrium_state() const override { return Vec::Zero(2); }
  Vec equilibrium_input() const override { return Vec::Zero(1); }
  Box default_domain() const override { return {Vec::Constant(2, -4.0), Vec::Constant(2, 4.0)}; }
  Box default_input_bounds() const override {
    return {Vec::Constant(1, -20.0), Vec::Constant(1, 20.0)};
  }

  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    using std::sin;
    const double inertia = m_ * l_ * l_;
    f[0] = s[1];
    f[1] = (m_ * g_ * l_ * sin(s[0]) - D_ * s[1]) / inertia;
    g[0] = T(0.0);
    g[1] = T(1.0 / inertia);
  }

 private:
  double m_, l_, g_, D_;
};

}  // namespace lyap
