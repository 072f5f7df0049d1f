#include "core/systems/hcw.h"

namespace lyap {

SystemEntry Hcw::Entry() {
  SystemEntry e;
  e.name = "hcw";
  e.description =
      "spacecraft rendezvous (HCW, as printed in the paper), s = (x, y, v_x, v_y), "
      "Omega = [-1,1]^4, |u_i| <= 1";
  e.parameters = {
      {"n", 1.1127e-3, 0.0, 1.0, "orbital rate [rad/s] (the paper's low earth orbit)", {}},
      {"textbook", 0.0, 0.0, 1.0, "1: textbook coupling v_y' = -2 n v_x (paper: -2 n v_y)", {}},
  };
  // No settings of its own: the problem-shape defaults (train/methods/problem_defaults.h) were
  // chosen on hcw and give q1 = 0.5 inside |u_i| <= 1. V starts from the quadratic designed
  // for the volume the CLF law decreases on (shape_target clf_volume; docs/training.md): the
  // prior alone is proven on 31 % of Omega. The Riccati quadratic of the largest level set in
  // Omega (lqr_volume, hcw's until 2026-12-23) holds violations at its level (docs/systems.md).
  e.make = [](const ParameterValues& p) { return std::make_unique<Hcw>(p); };
  return e;
}

}  // namespace lyap
