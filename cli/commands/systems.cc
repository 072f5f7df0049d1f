// lyap systems: the registered systems, their parameters and training defaults.
#include <iostream>

#include "cli/commands/commands.h"
#include "core/base/error.h"
#include "train/loop/trainer_options.h"
#include "train/methods/methods.h"
#include "train/methods/problem_defaults.h"

namespace lyap::cli {

void AddSystems(CLI::App& app) {
  app.add_subcommand("systems", "List the built-in systems, their parameters and settings");
}

int RunSystems(const SystemRegistry& registry) {
  for (const SystemEntry& e : registry.entries()) {
    const Problem p = e.DefaultProblem();
    std::cout << e.name << ": " << e.description << "\n  parameters:\n";
    for (const auto& ps : e.parameters) {
      std::cout << "    " << ps.name << " = " << ps.default_value << "  (" << ps.description
                << "; allowed [" << ps.min_value << ", " << ps.max_value << "]";
      if (!ps.paper_cases.empty()) std::cout << "; paper's cases: " << Join(ps.paper_cases);
      std::cout << ")\n";
    }
    std::cout << "  domain: [" << p.domain.lo.transpose() << "] to [" << p.domain.hi.transpose()
              << "], input bounds: [" << p.input_bounds.lo.transpose() << "] to ["
              << p.input_bounds.hi.transpose() << "]\n  s* = (" << p.s_star.transpose()
              << "), u* = (" << p.u_star.transpose() << ") at the defaults\n";
    // Those of its shape (train/methods/problem_defaults.h) that its own do not replace.
    std::string from_shape;
    for (const auto& [k, v] : ProblemTrainingDefaults(p)) {
      bool own = false;
      for (const auto& entry_setting : e.training_defaults) own = own || entry_setting.first == k;
      if (!own) from_shape += " " + k + "=" + v;
    }
    if (!from_shape.empty())
      std::cout << "  training defaults from its shape:" << from_shape << "\n";
    std::cout << "  its own training defaults:";
    if (e.training_defaults.empty()) std::cout << " none";
    for (const auto& [k, v] : e.training_defaults) std::cout << " " << k << "=" << v;
    std::cout << "\n";
    // What a method sets on top of them for this system (docs/methods.md).
    for (const MethodEntry& m : Methods())
      for (const auto& [name, settings] : m.system_options) {
        if (name != e.name) continue;
        std::cout << "  " << m.name << " here also:";
        // A later setting of the same name wins, as in MethodTrainerOptions: print that one.
        for (size_t i = 0; i < settings.size(); ++i) {
          bool overridden = false;
          for (size_t j = i + 1; j < settings.size(); ++j)
            overridden = overridden || settings[j].first == settings[i].first;
          if (!overridden) std::cout << " " << settings[i].first << "=" << settings[i].second;
        }
        std::cout << "\n";
      }
    std::cout << "\n";
  }
  std::cout << "Training options (lyap train --set NAME=VALUE, or [train] in a config file):\n";
  TrainerOptions defaults;
  for (const auto& info : TrainerOptionTable())
    std::cout << "  " << info.name << " = " << info.get(defaults) << "  " << info.description
              << "\n";
  return 0;
}

}  // namespace lyap::cli
