#pragma once
// Cart-pole with the pole up at theta = 0 (docs/systems.md): the frictionless model of
// Barto, Sutton and Anderson (1983) in the corrected form of Florian (2007), pole of
// half-length l, force u on the cart. s = (x, theta, x', theta'), M_t = M + m_p,
//   D = l (4/3 - m_p cos^2(theta) / M_t),
//   theta'' = (g sin(theta) - cos(theta) (u + m_p l theta'^2 sin(theta)) / M_t) / D,
//   x''     = (u + m_p l (theta'^2 sin(theta) - theta'' cos(theta))) / M_t,
// both affine in u. Omega: |x|, |x'|, |theta'| <= 1, |theta| <= 0.5; |u| <= 10 (Barto's force).
#include "core/systems/system.h"
#include "core/systems/system_registry.h"

namespace lyap {

class CartPole final : public ControlAffineSystemT<CartPole> {
 public:
  explicit CartPole(const ParameterValues& p)
      : M_(p.at("M")), mp_(p.at("m_p")), l_(p.at("l")), g_(p.at("g")) {}
  static SystemEntry Entry();

  std::string name() const override { return "cartpole"; }
  int state_dim() const override { return 4; }
  int input_dim() const override { return 1; }
  std::vector<std::string> state_names() const override {
    return {"x", "theta", "x_dot", "theta_dot"};
  }
  ParameterValues parameters() const override {
    return {{"M", M_}, {"m_p", mp_}, {"l", l_}, {"g", g_}};
  }
  Vec equilibrium_state() const override { return Vec::Zero(4); }
  Vec equilibrium_input() const override { return Vec::Zero(1); }
  Box default_domain() const override {
    Vec hi(4);
    hi << 1.0, 0.5, 1.0, 1.0;
    return {-hi, hi};
  }
  Box default_input_bounds() const override {
    return {Vec::Constant(1, -10.0), Vec::Constant(1, 10.0)};
  }

  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    using std::cos;
    using std::sin;
    const double total = M_ + mp_;
    const T sin_t = sin(s[1]), cos_t = cos(s[1]);
    const T D = l_ * (4.0 / 3.0 - mp_ * cos_t * cos_t / total);
    const T spin = mp_ * l_ * s[3] * s[3] * sin_t;  // m_p l theta'^2 sin(theta)
    // theta'' = a_theta + b_theta u and x'' = a_x + b_x u.
    const T a_theta = (g_ * sin_t - cos_t * spin / total) / D;
    const T b_theta = -cos_t / (total * D);
    f[0] = s[2];
    f[1] = s[3];
    f[2] = (spin - mp_ * l_ * cos_t * a_theta) / total;
    f[3] = a_theta;
    g[0] = T(0.0);
    g[1] = T(0.0);
    g[2] = (1.0 - mp_ * l_ * cos_t * b_theta) / total;
    g[3] = b_theta;
  }

 private:
  double M_, mp_, l_, g_;
};

}  // namespace lyap
