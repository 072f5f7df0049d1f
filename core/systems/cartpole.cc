#include "core/systems/cartpole.h"

namespace lyap {

SystemEntry CartPole::Entry() {
  SystemEntry e;
  e.name = "cartpole";
  e.description =
      "cart-pole (Barto et al. 1983, Florian 2007), s = (x, theta, x', theta'), |theta| <= 0.5, "
      "the rest <= 1, |u| <= 10";
  e.parameters = {
      {"M", 1.0, 1e-6, 1e6, "cart mass [kg]", {}},
      {"m_p", 0.1, 1e-6, 1e6, "pole mass [kg]", {}},
      {"l", 0.5, 1e-6, 1e6, "pole half-length [m]", {}},
      {"g", 9.8, 0.0, 1e6, "gravity [m/s^2]", {}},
  };
  // The problem-shape defaults beyond two states (train/methods/problem_defaults.h), with
  // q1 = 1 inside |u| <= 10 and k = 0, so that V is the prior alone: the quadratic designed
  // for the volume the clipped CLF law decreases on (`clf_volume`): 10.13 % of Omega, proven,
  // against 7.12 % with the tilted Riccati ellipsoid (docs/systems.md). Phase 1 does not meet the
  // whole-domain criterion here (not in 300 epochs; 3.2 million of 10^7 sampled points still
  // violate) and its models never beat the prior alone, so 20 epochs stand for it.
  e.training_defaults = {{"q1", "1.0"}, {"k", "0"}, {"max_epochs", "20"}};
  e.make = [](const ParameterValues& p) { return std::make_unique<CartPole>(p); };
  return e;
}

}  // namespace lyap
