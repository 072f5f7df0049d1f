#include "core/systems/quadrotor2d.h"

namespace lyap {

// The control-affine sum, except the two rows whose terms cancel at hover only when grouped.
void Quadrotor2d::EncloseDriftWithInput(const Interval* s, const double* u, Interval* out) const {
  ControlAffineSystem::EncloseDriftWithInput(s, u, out);
  out[4] = (cos(s[2]) * (Interval(u[0]) + Interval(u[1])) - Interval(weight_)) / m_;
  out[5] = Interval(l_) * (Interval(u[0]) - Interval(u[1])) / I_;
}

SystemEntry Quadrotor2d::Entry() {
  SystemEntry e;
  e.name = "quadrotor2d";
  e.description =
      "planar quadrotor, s = (x, y, theta, v_x, v_y, w), |theta| <= 0.3, the rest <= 0.5, "
      "0 <= u_i <= m g, hover u* = m g / 2";
  e.parameters = {
      {"m", 0.486, 1e-6, 1e6, "mass [kg]", {}},
      {"l", 0.25, 1e-6, 1e6, "rotor arm [m]", {}},
      {"I", 0.00383, 1e-9, 1e6, "moment of inertia [kg m^2]", {}},
      {"g", 9.81, 0.0, 1e6, "gravity [m/s^2]", {}},
  };
  // |u_i - u*| <= m g / 2 = 2.38 at the defaults: q1 leaves room for the cancellation.
  // The problem-shape defaults beyond two states (train/methods/problem_defaults.h), but V
  // starts from the volume-weighted Riccati quadratic (docs/systems.md). k = 0:
  // the prior keeps V positive definite, and the log term's Hessian 2 k 1 1^T at s* breaks
  // the linearisation's CLF condition here (on {g^T grad V = 0} near s*, V' > 0 with k = 0.1).
  // prior_power 12, weight 100: the prior's two blocks (the horizontal and the vertical chain)
  // as block powers, each shaped by the design's sampled checks (at seed 10 both driven
  // ellipsoids: w and v_y as bounded inputs of the other states), whose level set fills
  // 23.7 % of Omega where the quadratic's fills 0.29 % (docs/training.md, "Block powers");
  // prior_power = 0 gives the quadratic prior back.
  e.training_defaults = {{"q1", "0.5"},
                         {"k", "0"},
                         {"shape_target", "lqr_volume"},
                         {"prior_power", "12"},
                         {"prior_power_weight", "100"}};
  e.make = [](const ParameterValues& p) { return std::make_unique<Quadrotor2d>(p); };
  return e;
}

}  // namespace lyap
