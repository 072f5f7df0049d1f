#pragma once
// The controllers a trainer starts from, by the `controller` training option: one entry per
// name (what it is, whether it is an LQR-type gain law, how it is built), so the option's
// check, the SOS trainer and the NLC/ULC trainer all read one list.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/control/controller.h"
#include "core/systems/problem.h"

namespace lyap {

struct TrainerOptions;

struct InitialControllerKind {
  std::string name;  // the option's value, and the controller's kind()
  std::string description;
  // Builds an LQR-type law (Q = I, R = I) whose gain K the NLC/ULC trainers learn; empty for
  // a law that is not one.
  std::function<std::unique_ptr<GainController>(const Problem&)> make_gain;
  // Builds the controller; for a gain law, make_gain's.
  std::function<std::unique_ptr<Controller>(const Problem&, const TrainerOptions&)> make;
};

// clf_bounded (the paper's), tanh_lqr (ours-t, ulc), lqr (ours-l, nlc).
const std::vector<InitialControllerKind>& InitialControllerKinds();
// Throws InputError naming the valid names.
const InitialControllerKind& FindInitialControllerKind(const std::string& name);
// "clf_bounded, tanh_lqr, lqr": the names, for messages and help (gain laws only: the ones
// NLC/ULC can learn).
std::string InitialControllerNames(bool gain_laws_only = false);

}  // namespace lyap
