#include "core/systems/pendulum.h"

namespace lyap {

SystemEntry InvertedPendulum::Entry() {
  SystemEntry e;
  e.name = "pendulum";
  e.description = "inverted pendulum, s = (theta, omega), Omega = [-4,4]^2, |u| <= 20";
  e.parameters = {
      {"m", 1.0, 1e-6, 1e6, "mass [kg]", {0.5, 0.8, 1.0, 1.2, 1.5}},
      {"l", 1.0, 1e-6, 1e6, "length [m]", {0.8, 1.0, 1.2}},
      {"g", 9.81, 0.0, 1e6, "gravity [m/s^2]", {}},
      {"D", 0.1, 0.0, 1e6, "damping [N m s]", {}},
  };
  // The paper's IP settings except the training and check grids, four times as coarse as its
  // delta_learn = 0.02 (as well certified, a fraction of the time: docs/training.md); the
  // growth-phase values are ours.
  e.training_defaults = {{"learn_spacing", "0.08"},
                         {"verify_spacing", "0.002"},
                         {"check_spacing", "0.04"},
                         {"k", "6"},
                         {"q1", "2"},
                         {"q2", "1000"},
                         {"lambda1", "1"},
                         {"lambda2", "1"},
                         {"margin_b", "0.1"},
                         {"eta1", "1"},
                         {"eta2", "1"},
                         {"lr", "0.01"},
                         {"verify_every", "1"}};
  e.make = [](const ParameterValues& p) { return std::make_unique<InvertedPendulum>(p); };
  return e;
}

}  // namespace lyap
