// lyap systems: the registered systems, their parameters and training defaults.
#include <iostream>

#include "cli/commands/commands.h"
#include "core/base/error.h"
#include "train/loop/trainer_options.h"
#include "train/methods/methods.h"

namespace lyap::cli {

void AddSystems(CLI::App& app) {
  app.add_subcommand("systems", "List the built-in systems, their parameters and settings");
}

int RunSystems(const SystemRegistry& registry) {
  for (const SystemEntry& e : registry.entries()) {
    auto system = registry.Create(e.name, {});
    const Problem p = Problem::Default(std::move(system));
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
              << "), u* = (" << p.u_star.transpose() << ") at the defaults\n  training defaults:";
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
