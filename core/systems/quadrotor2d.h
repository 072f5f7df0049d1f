#pragma once
// Planar quadrotor of the seed paper (docs/systems.md): s = (x, y, theta, v_x, v_y, w),
//   x' = v_x, y' = v_y, theta' = w,
//   v_x' = -sin(theta) (u_1 + u_2) / m,  v_y' = cos(theta) (u_1 + u_2) / m - g,
//   w' = l (u_1 - u_2) / I,
// Omega: |x|, |y|, |v_x|, |v_y|, |w| <= 0.5, |theta| <= 0.3; 0 <= u_i <= m g (thrust-to-weight
// 2), s* = 0, u* = (m g / 2, m g / 2): hover, with the same authority up and down.
//
// The weight W = m g is rounded to a double once and gravity enters as W / m, so that u* = W / 2
// is an exact equilibrium of the model in real arithmetic (with g itself, fl(m g) / 2 is not:
// 2 u* / m - g is about 1e-16, and s* would not be an equilibrium at all). The interval drift
// at a given input groups the thrusts as (u_1 + u_2) cos theta - W, which is exactly 0 at
// (s*, u*), so the sound verifier can show the equilibrium (docs/systems.md).
#include "core/systems/system.h"
#include "core/systems/system_registry.h"

namespace lyap {

class Quadrotor2d final : public ControlAffineSystemT<Quadrotor2d> {
 public:
  explicit Quadrotor2d(const ParameterValues& p)
      : m_(p.at("m")), l_(p.at("l")), I_(p.at("I")), g_(p.at("g")), weight_(m_ * g_) {}
  static SystemEntry Entry();

  std::string name() const override { return "quadrotor2d"; }
  int state_dim() const override { return 6; }
  int input_dim() const override { return 2; }
  std::vector<std::string> state_names() const override {
    return {"x", "y", "theta", "v_x", "v_y", "w"};
  }
  ParameterValues parameters() const override {
    return {{"m", m_}, {"l", l_}, {"I", I_}, {"g", g_}};
  }
  Vec equilibrium_state() const override { return Vec::Zero(6); }
  Vec equilibrium_input() const override { return Vec::Constant(2, 0.5 * weight_); }
  Box default_domain() const override {
    Vec hi(6);
    hi << 0.5, 0.5, 0.3, 0.5, 0.5, 0.5;
    return {-hi, hi};
  }
  Box default_input_bounds() const override { return {Vec::Zero(2), Vec::Constant(2, weight_)}; }

  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    using std::cos;
    using std::sin;
    const T sin_theta = sin(s[2]), cos_theta = cos(s[2]);
    f[0] = s[3];
    f[1] = s[4];
    f[2] = s[5];
    f[3] = T(0.0);
    f[4] = T(-weight_) / m_;
    f[5] = T(0.0);
    for (int k = 0; k < 12; ++k) g[k] = T(0.0);
    for (int col = 0; col < 2; ++col) {
      g[6 * col + 3] = -sin_theta / m_;
      g[6 * col + 4] = cos_theta / m_;
      g[6 * col + 5] = T((col == 0 ? l_ : -l_) / I_);
    }
  }

  // f(s) + g(s) u with the thrusts summed before gravity is subtracted (see above).
  void EncloseDriftWithInput(const Interval* s, const double* u, Interval* out) const override;

 private:
  double m_, l_, I_, g_, weight_;
};

}  // namespace lyap
