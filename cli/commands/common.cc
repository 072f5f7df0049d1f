// Helpers shared by the `lyap` subcommands (cli/commands/commands.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>
#include <sstream>

#include "cli/commands/commands.h"

#include "core/base/error.h"
#include "core/systems/learned_system.h"
#include "verify/grid/initial_states.h"
#include "verify/simulate/horizon.h"

namespace lyap::cli {

std::atomic<bool> g_cancel{false};
extern "C" void OnSignal(int) { g_cancel.store(true); }

std::pair<std::string, std::string> SplitAssignment(const std::string& text, const char* flag) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(StrCat(flag, " '", text, "' must have the form name=value"));
  return {text.substr(0, eq), text.substr(eq + 1)};
}

namespace {

CLI::Validator NumberCheck(const std::string& rule, const std::function<bool(double)>& ok) {
  return CLI::Validator(
      [rule, ok](std::string& text) -> std::string {
        try {
          const double v = ParseFiniteNumber("value", text);
          if (!ok(v)) return StrCat("value ", text, " must be ", rule);
        } catch (const InputError& e) {
          return StrCat(e.what(), "; it must be ", rule);
        }
        return "";
      },
      rule);
}

}  // namespace

CLI::Validator Positive() {
  return NumberCheck("a finite number > 0", [](double v) { return v > 0.0; });
}
CLI::Validator NonNegative() {
  return NumberCheck("a finite number >= 0", [](double v) { return v >= 0.0; });
}
CLI::Validator WholeIn(int64_t lo, int64_t hi) {
  return NumberCheck(StrCat("a whole number in [", lo, ", ", hi, "]"), [lo, hi](double v) {
    return v == std::floor(v) && v >= static_cast<double>(lo) && v <= static_cast<double>(hi);
  });
}

void PrintPointProgress(const char* what, int64_t done, int64_t total, double seconds) {
  const double left =
      done > 0 ? seconds / static_cast<double>(done) * static_cast<double>(total - done) : 0.0;
  std::fprintf(stderr, "[%7.1fs] %s %.4g M / %.4g M points | about %.0f s left\n", seconds, what,
               static_cast<double>(done) * 1e-6, static_cast<double>(total) * 1e-6, left);
}

std::string Join(const std::vector<double>& v) {
  std::string s;
  for (double x : v) s += (s.empty() ? "" : ", ") + StrCat(x);
  return s;
}

void AddFigureOptions(CLI::App* app, FigureArgs& args, bool with_trajectories) {
  app->add_option("--slice", args.slice,
                  "The two states on the figures' axes, by name or index (default the first two)");
  app->add_option(
      "--at", args.at,
      "For n > 2: the state the slice passes through, n comma-separated values (default s*)");
  app->add_option("--size", args.size, "Figure size in pixels, WxH (default 900x720)");
  app->add_option("--resolution", args.resolution, "Map samples per axis (default 301)");
  if (with_trajectories)
    app->add_option("--trajectories", args.trajectories,
                    "Trajectories drawn, from the certified ROA (the box when none; default 20)")
        ->check(CLI::Range(1, 100000));
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(text);
  while (std::getline(in, item, ',')) out.push_back(item);
  return out;
}

FigureOptions ParseFigureArgs(const FigureArgs& args, const Problem& problem) {
  FigureOptions o;
  o.resolution = args.resolution;
  const auto names = problem.system->state_names();
  if (!args.slice.empty()) {
    const auto parts = SplitList(args.slice);
    if (parts.size() != 2)
      throw InputError("--slice '" + args.slice + "' must name two states, e.g. --slice 0,1");
    int* target[2] = {&o.slice_x, &o.slice_y};
    for (int k = 0; k < 2; ++k) {
      const auto it = std::find(names.begin(), names.end(), parts[k]);
      if (it != names.end()) {
        *target[k] = static_cast<int>(it - names.begin());
      } else {
        const double index =
            ParseFiniteNumber("--slice entry '" + parts[k] + "' (a state name or index)", parts[k]);
        if (index != std::floor(index))
          throw InputError("--slice entry '" + parts[k] + "' is not an index");
        *target[k] = static_cast<int>(index);
      }
    }
  }
  if (!args.at.empty()) {
    const auto parts = SplitList(args.at);
    o.slice_at.resize(static_cast<long>(parts.size()));
    for (size_t i = 0; i < parts.size(); ++i)
      o.slice_at[static_cast<long>(i)] = ParseFiniteNumber("--at entry", parts[i]);
  }
  if (!args.size.empty()) {
    const auto x = args.size.find('x');
    if (x == std::string::npos)
      throw InputError("--size '" + args.size + "' must be WxH, e.g. 900x720");
    o.width = static_cast<int>(ParseFiniteNumber("--size width", args.size.substr(0, x)));
    o.height = static_cast<int>(ParseFiniteNumber("--size height", args.size.substr(x + 1)));
  }
  o.Validate(problem.n());
  return o;
}

std::vector<Trajectory> FigureTrajectories(const Model& model, const CertifiedRegion& region,
                                           int count) {
  const Problem& p = model.problem;
  const Mat starts = region.verified && region.rho > 0
                         ? SampleSublevelSet(*model.clf, p.domain, p.s_star, region.rho, count, 1)
                         : SampleBox(p.domain, count, 1);
  // Illustrations, not evidence: a stiff or extreme model gets a minute, not ten.
  SimulatorOptions options;
  options.max_wall_seconds = 20.0;
  options.max_run_seconds = 60.0;
  ChooseSimulationHorizon(model.closed_loop(), starts, options.convergence_radius).ApplyTo(options);
  return Simulator(options).SimulateMany(model.closed_loop(), starts);
}

void AddModelDynamicsOption(CLI::App* app, std::string& which) {
  app->add_option("--dynamics", which,
                  "For a model trained on learned dynamics: 'model' (as saved, the default) or "
                  "'true' (the system it was learned from)")
      ->check(CLI::IsMember({"model", "true"}));
}

Model SelectDynamics(Model model, const std::string& which) {
  if (which == "true") model.problem.system = TrueSystem(model.problem.system);
  return model;
}

void PrintFigures(const std::vector<std::filesystem::path>& paths) {
  std::cout << "figures:";
  for (const auto& f : paths) std::cout << " " << f.string();
  std::cout << "\n";
}

}  // namespace lyap::cli
