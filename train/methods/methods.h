#pragma once
// The methods `lyap train --method` runs (docs/methods.md): lyap's own (the paper's SOS CLF
// with the CLF controller), its ablations with LQR-type controllers, and the baselines of the
// paper's comparison. Each is a set of training-option overrides applied after the system's
// defaults, plus the overlooked ball of the methods that leave one unchecked.
#include <atomic>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/systems/system_registry.h"
#include "train/loop/trainer.h"

namespace lyap {

// A method's loop: trains (or computes) a model and gives its dense-grid verdict.
using MethodRunner = std::function<TrainResult(const Problem&, const TrainerOptions&,
                                               const std::function<void(const EpochRecord&)>&,
                                               const std::atomic<bool>*)>;

struct MethodEntry {
  std::string name;
  std::string description;
  // Training options set by the method (before a config file and --set).
  std::vector<std::pair<std::string, std::string>> options;
  // Its loop: the SOS-CLF trainer (train/loop/trainer.h), the NLC/ULC or LSNNC learners in
  // the baseline loop (train/loop/baseline_loop.h), or the LQR computation.
  MethodRunner run;
  // False for a method that learns nothing (lqr: computed and certified; no seed matters).
  bool trains = true;
  // Whether its loss has a geometric shaping term (`shaping` on/off changes anything): the
  // SOS-CLF methods do, nlc and ulc have their circle-tuning term (TrainerOptions::shaping);
  // lsnnc's loss has none, and lqr trains nothing.
  bool has_shaping_term = true;
  // And per system, after `options`: the settings of the method's original code for that
  // system where it has one (docs/methods.md gives the source of every number), and lyap's
  // own per-system choices for its methods (train/methods/methods.cc says why).
  std::vector<std::pair<std::string, std::vector<std::pair<std::string, std::string>>>>
      system_options = {};
  // The b of the decrease its loss asks for (V' < -b), which is what must absorb a learned
  // model's error (TrainerOptions::dynamics); empty: the SOS loss's margin_b.
  std::function<double(const TrainerOptions&)> decrease_margin = nullptr;
};
// MethodEntry::decrease_margin resolved.
double DecreaseMargin(const MethodEntry& method, const TrainerOptions& options);

const std::vector<MethodEntry>& Methods();
// Throws InputError naming the known methods.
const MethodEntry& FindMethod(const std::string& name);

// lyap's defaults, then those of the problem's shape (train/methods/problem_defaults.h), then
// the system's training defaults: what every method starts from.
TrainerOptions SystemTrainerOptions(const SystemEntry& system, const Problem& problem);
// Those, then the method's options and its options for that system (a config file and flags
// come after, in the front end).
TrainerOptions MethodTrainerOptions(const SystemEntry& system, const MethodEntry& method,
                                    const Problem& problem);
// The same for the system at its default parameters, domain and input bounds.
TrainerOptions MethodTrainerOptions(const SystemEntry& system, const MethodEntry& method);

// Runs the method's loop; the returned model records the method and its ball.
TrainResult RunMethod(const Problem& problem, const MethodEntry& method,
                      const TrainerOptions& options,
                      const std::function<void(const EpochRecord&)>& progress = nullptr,
                      const std::atomic<bool>* cancel = nullptr);

}  // namespace lyap
