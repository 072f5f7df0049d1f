#pragma once
// The systems a front end knows by name. No global state: a front end builds its registry
// (WithBuiltins() plus its own entries) and hands it to RunLyapCli.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/systems/problem.h"
#include "core/systems/system.h"

namespace lyap {

struct ParameterSpec {
  std::string name;
  double default_value = 0.0;
  double min_value = -1e300;  // inclusive bounds a value must lie in
  double max_value = 1e300;
  std::string description;
  std::vector<double> paper_cases;  // values of the paper's case grid, empty if none
};

struct SystemEntry {
  std::string name;
  std::string description;
  std::vector<ParameterSpec> parameters;
  // Per-system training defaults (the paper's Table of settings), keyed by the trainer's
  // option names (train/loop/trainer_options.h), as the text `--set NAME=VALUE` takes;
  // applied before a config file and flags.
  std::vector<std::pair<std::string, std::string>> training_defaults;
  // The training default `name` as a number, or `fallback` when the system sets none.
  double TrainingDefault(const std::string& name, double fallback) const;
  // Builds the system from a complete, validated set of parameters.
  std::function<std::unique_ptr<ControlAffineSystem>(const ParameterValues&)> make;
  // Every parameter at its default value.
  ParameterValues DefaultParameters() const;
  // The system at its default parameters, with its own domain and bounds; InputError without
  // a factory.
  Problem DefaultProblem() const;
};

class SystemRegistry {
 public:
  // The systems lyap ships (docs/systems.md): pendulum, path_following, hcw, quadrotor2d and
  // cartpole.
  static SystemRegistry WithBuiltins();

  // Throws InputError if the name is taken or the entry is incomplete.
  void Add(SystemEntry entry);
  const std::vector<SystemEntry>& entries() const { return entries_; }
  // Throws InputError naming the known systems if `name` is unknown.
  const SystemEntry& Find(const std::string& name) const;

  // Builds `name` with defaults overridden by `overrides`. Throws InputError for an unknown
  // parameter, a non-finite value, or a value outside its range.
  std::unique_ptr<ControlAffineSystem> Create(const std::string& name,
                                              const ParameterValues& overrides) const;

 private:
  std::vector<SystemEntry> entries_;
};

}  // namespace lyap
