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
  // |u_i| <= 1: q1 must leave room for the clipped cancellation inside the bounds
  // (docs/systems.md). V starts from the quadratic designed for the volume the CLF law
  // decreases on (shape_target clf_volume as the prior; docs/training.md): the prior alone is
  // proven on 31 % of Omega. The Riccati quadratic of the largest level set in Omega
  // (lqr_volume, the default until 2026-12-23) holds violations at its level, and the proven
  // model then had to come from training: on seed 10 it came (26.2 %) only while the random
  // points were correlated (docs/verification.md). The rest as for the paper's systems.
  e.training_defaults = {{"q1", "0.5"},          {"margin_b", "0.02"},
                         {"lr", "0.01"},         {"find_shaping_epochs", "300"},
                         {"grow_lr", "0.001"},   {"k", "0.1"},
                         {"batch_size", "4096"}, {"shape_target", "clf_volume"},
                         {"prior_weight", "1"}};
  e.make = [](const ParameterValues& p) { return std::make_unique<Hcw>(p); };
  return e;
}

}  // namespace lyap
