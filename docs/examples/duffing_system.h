#pragma once
// The worked example of docs/adding-a-system.md: a controlled Duffing oscillator
//   x' = y,   y' = alpha x - beta x^3 - delta y + u,
// whose origin is a saddle for alpha > 0 (unstable without control).
#include "core/systems/system.h"
#include "core/systems/system_registry.h"

namespace duffing {

class Duffing final : public lyap::ControlAffineSystemT<Duffing> {
 public:
  explicit Duffing(const lyap::ParameterValues& p)
      : alpha_(p.at("alpha")), beta_(p.at("beta")), delta_(p.at("delta")) {}

  std::string name() const override { return "duffing"; }
  int state_dim() const override { return 2; }
  int input_dim() const override { return 1; }
  std::vector<std::string> state_names() const override { return {"x", "y"}; }
  lyap::ParameterValues parameters() const override {
    return {{"alpha", alpha_}, {"beta", beta_}, {"delta", delta_}};
  }
  lyap::Vec equilibrium_state() const override { return lyap::Vec::Zero(2); }
  lyap::Vec equilibrium_input() const override { return lyap::Vec::Zero(1); }
  lyap::Box default_domain() const override {
    return {lyap::Vec::Constant(2, -1.5), lyap::Vec::Constant(2, 1.5)};
  }
  lyap::Box default_input_bounds() const override {
    return {lyap::Vec::Constant(1, -5.0), lyap::Vec::Constant(1, 5.0)};
  }

  // One templated function: lyap evaluates it with double and, for exact Jacobians, with
  // automatic-differentiation scalars.
  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    f[0] = s[1];
    f[1] = alpha_ * s[0] - beta_ * s[0] * s[0] * s[0] - delta_ * s[1];
    g[0] = T(0.0);
    g[1] = T(1.0);
  }

  static lyap::SystemEntry Entry() {
    lyap::SystemEntry e;
    e.name = "duffing";
    e.description = "controlled Duffing oscillator, s = (x, y), Omega = [-1.5,1.5]^2, |u| <= 5";
    e.parameters = {{"alpha", 1.0, 0.0, 100.0, "linear stiffness (destabilising)", {}},
                    {"beta", 1.0, 0.0, 100.0, "cubic stiffness", {}},
                    {"delta", 0.3, 0.0, 100.0, "damping", {}}};
    e.training_defaults = {
        {"learn_spacing", "0.01"}, {"check_spacing", "0.005"}, {"verify_spacing", "0.001"}};
    e.make = [](const lyap::ParameterValues& p) { return std::make_unique<Duffing>(p); };
    return e;
  }

 private:
  double alpha_, beta_, delta_;
};

}  // namespace duffing
