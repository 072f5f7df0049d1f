#include "core/systems/system_registry.h"

#include <cmath>

#include "core/base/error.h"
#include "core/systems/cartpole.h"
#include "core/systems/hcw.h"
#include "core/systems/path_following.h"
#include "core/systems/pendulum.h"
#include "core/systems/quadrotor2d.h"

namespace lyap {

double SystemEntry::TrainingDefault(const std::string& key, double fallback) const {
  for (const auto& [k, v] : training_defaults)
    if (k == key) return std::stod(v);  // the registry's own text, a number by construction
  return fallback;
}

ParameterValues SystemEntry::DefaultParameters() const {
  ParameterValues defaults;
  for (const auto& p : parameters) defaults[p.name] = p.default_value;
  return defaults;
}

Problem SystemEntry::DefaultProblem() const {
  if (!make) throw InputError(StrCat("system '", name, "' has no factory"));
  return Problem::Default(make(DefaultParameters()));
}

SystemRegistry SystemRegistry::WithBuiltins() {
  SystemRegistry registry;
  registry.Add(InvertedPendulum::Entry());
  registry.Add(PathFollowing::Entry());
  registry.Add(Hcw::Entry());
  registry.Add(Quadrotor2d::Entry());
  registry.Add(CartPole::Entry());
  return registry;
}

void SystemRegistry::Add(SystemEntry entry) {
  if (entry.name.empty() || !entry.make)
    throw InputError("a system entry needs a name and a factory");
  for (const auto& e : entries_)
    if (e.name == entry.name)
      throw InputError(StrCat("system '", entry.name, "' is registered twice"));
  entries_.push_back(std::move(entry));
}

const SystemEntry& SystemRegistry::Find(const std::string& name) const {
  for (const auto& e : entries_)
    if (e.name == name) return e;
  std::string known;
  for (const auto& e : entries_) known += (known.empty() ? "" : ", ") + e.name;
  throw InputError(StrCat("unknown system '", name, "'; known systems: ", known));
}

std::unique_ptr<ControlAffineSystem> SystemRegistry::Create(
    const std::string& name, const ParameterValues& overrides) const {
  const SystemEntry& entry = Find(name);
  ParameterValues values = entry.DefaultParameters();
  for (const auto& [key, value] : overrides) {
    auto it = values.find(key);
    if (it == values.end()) {
      std::string known;
      for (const auto& p : entry.parameters) known += (known.empty() ? "" : ", ") + p.name;
      throw InputError(StrCat("unknown parameter '", key, "' for system '", name,
                              "'; its parameters are: ", known));
    }
    it->second = value;
  }
  for (const auto& p : entry.parameters) {
    const double v = values[p.name];
    if (!std::isfinite(v))
      throw InputError(StrCat("parameter ", name, ".", p.name, " = ", v, " is not finite"));
    if (v < p.min_value || v > p.max_value)
      throw InputError(StrCat("parameter ", name, ".", p.name, " = ", v, " is outside [",
                              p.min_value, ", ", p.max_value, "]"));
  }
  return entry.make(values);
}

}  // namespace lyap
