#pragma once
// Spacecraft rendezvous, Hill-Clohessy-Wiltshire equations as the seed paper prints them
// (docs/systems.md): s = (x, y, v_x, v_y),
//   x' = v_x,  y' = v_y,  v_x' = 3 n^2 x + 2 n v_y + u_1,  v_y' = -2 n v_y + u_2,
// Omega = [-1, 1]^4, |u_i| <= 1, s* = 0, u* = 0. `textbook = 1` uses the textbook coupling
// v_y' = -2 n v_x + u_2 instead.
#include "core/systems/system.h"
#include "core/systems/system_registry.h"

namespace lyap {

class Hcw final : public ControlAffineSystemT<Hcw> {
 public:
  explicit Hcw(const ParameterValues& p) : n_(p.at("n")), textbook_(p.at("textbook")) {}
  static SystemEntry Entry();

  std::string name() const override { return "hcw"; }
  int state_dim() const override { return 4; }
  int input_dim() const override { return 2; }
  std::vector<std::string> state_names() const override { return {"x", "y", "v_x", "v_y"}; }
  ParameterValues parameters() const override { return {{"n", n_}, {"textbook", textbook_}}; }
  Vec equilibrium_state() const override { return Vec::Zero(4); }
  Vec equilibrium_input() const override { return Vec::Zero(2); }
  Box default_domain() const override { return {Vec::Constant(4, -1.0), Vec::Constant(4, 1.0)}; }
  Box default_input_bounds() const override {
    return {Vec::Constant(2, -1.0), Vec::Constant(2, 1.0)};
  }

  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    f[0] = s[2];
    f[1] = s[3];
    f[2] = 3.0 * n_ * n_ * s[0] + 2.0 * n_ * s[3];
    f[3] = textbook_ != 0.0 ? T(-2.0 * n_ * s[2]) : T(-2.0 * n_ * s[3]);
    for (int k = 0; k < 8; ++k) g[k] = T(0.0);
    g[2] = T(1.0);      // column 0: u_1 drives v_x
    g[4 + 3] = T(1.0);  // column 1: u_2 drives v_y
  }

 private:
  double n_, textbook_;
};

}  // namespace lyap
