// lyap simulate: CVODE trajectories of a saved model's closed loop.
#include <csignal>
#include <cstdio>
#include <iostream>

#include "cli/commands/commands.h"
#include "cli/figures.h"
#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "core/io/model_io.h"
#include "verify/simulate/horizon.h"
#include "verify/simulate_model.h"

namespace lyap::cli {

// Trajectories drawn in the figures, and so kept in memory with all their samples.
constexpr long kFigureTrajectories = 1000;

int RunSimulate(const SystemRegistry& registry, const SimulateArgs& args) {
  if (args.out.empty()) throw InputError("lyap simulate needs --out DIR");
  // From the start: a Ctrl-C while the starts are sampled is seen at the first trajectory.
  g_cancel.store(false);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const Model saved = LoadModel(args.model, registry);
  const Model model = SelectDynamics(saved, args.dynamics);
  SimulatorOptions options = args.options;
  if (args.output_interval > 0.0) options.output_interval = args.output_interval;
  [[maybe_unused]] const Simulator validated(options);  // bad options fail first
  const FigureOptions figure_options =
      args.plot ? ParseFigureArgs(args.figures, model.problem) : FigureOptions{};

  // The region the starts are compared with: --rho, else the certificate's certified level.
  CertifiedRegion region;
  const auto certificate = LoadCertificate(args.certificate, args.model, saved);
  if (certificate) region = CertifiedRegionFromJson(*certificate);
  if (args.rho > 0) {
    region.verified = true;
    region.rho = args.rho;
    region.description = "level given by --rho, not from a certificate";
  }
  if (args.from == "roa" && !certificate && !(args.rho > 0))
    throw InputError(
        "no certificate.json beside the model; give --certificate FILE or --rho, or use --from "
        "box");
  const Mat starts =
      SimulationStarts(model, args.from, args.count, static_cast<uint64_t>(args.seed), region);
  // The samples' spacing follows the horizon, given or chosen, unless given itself.
  const SimulationHorizon chosen =
      args.time_limit > 0.0
          ? GivenSimulationHorizon(args.time_limit)
          : ChooseSimulationHorizon(model.closed_loop(), starts, options.convergence_radius);
  chosen.ApplyTo(options);
  if (args.output_interval > 0.0) options.output_interval = args.output_interval;
  const std::string& horizon = chosen.reason;
  if (!(args.time_limit > 0.0)) std::cout << "horizon: " << horizon << "\n";
  std::vector<std::string> outputs = kSimulationOutputNames;
  outputs.push_back(kFigureNames);
  AtomicDirectory out(args.out, "simulation.json", outputs);

  const std::string description = args.from == "roa"   ? "uniform in the certified ROA"
                                  : args.from == "box" ? "uniform in the domain"
                                                       : args.from;
  SimulationStream stream;
  // Every sample goes to trajectories.csv as a chunk ends; only the figures need samples kept
  // in memory (a trajectory of 3001 samples holds about 0.7 MB).
  stream.keep_samples = args.plot ? kFigureTrajectories : 0;
  stream.chunk_size = 256;
  if (!args.quiet)
    stream.progress = [](int64_t done, int64_t total, double seconds) {
      std::fprintf(stderr, "[%7.1fs] simulated %lld / %lld trajectories | about %.0f s left\n",
                   seconds, static_cast<long long>(done), static_cast<long long>(total),
                   seconds / static_cast<double>(done) * static_cast<double>(total - done));
    };
  options.cancel = &g_cancel;
  ModelSimulation simulation;
  try {
    simulation = SimulateModelInto(
        model, starts, options, region, description,
        {{"model", args.model}, {"from", args.from}, {"seed", args.seed}, {"horizon", horizon}},
        out.staging(), stream);
  } catch (const Cancelled&) {
    std::cerr << "lyap: interrupted; " << args.out << " left as it was\n";
    return kExitInterrupted;
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  std::vector<std::filesystem::path> figures;
  if (args.plot) {
    // The first kFigureTrajectories, whose samples were kept (all of them are in the CSV).
    const std::vector<Trajectory> drawn(
        simulation.trajectories.begin(),
        simulation.trajectories.begin() +
            std::min<long>(kFigureTrajectories, static_cast<long>(simulation.trajectories.size())));
    for (const auto& f : WriteFigures(model, region, drawn, figure_options, out.staging()))
      figures.push_back(std::filesystem::path(args.out) / f.filename());
  }
  out.Commit();

  std::cout << simulation.text << "wrote " << args.out << "/trajectories.csv, simulation.json\n";
  if (!figures.empty()) PrintFigures(figures);
  for (const std::string& line : simulation.contradictions) std::cerr << "lyap: " << line << "\n";
  if (!simulation.inconclusive.empty()) std::cerr << "lyap: " << simulation.inconclusive << "\n";
  if (!simulation.contradictions.empty()) return kExitNotCertified;
  return simulation.inconclusive.empty() ? 0 : kExitInconclusive;
}

void AddSimulate(CLI::App& app, SimulateArgs& args) {
  CLI::App* sim =
      app.add_subcommand("simulate", "Simulate the closed loop of a saved model with CVODE");
  sim->add_option("model", args.model, "model.json")->required()->check(CLI::ExistingFile);
  sim->add_option("--n", args.count, "Number of initial states sampled (default 100)")
      ->check(CLI::Range(1, 10000000));
  sim->add_option("--from", args.from,
                  "roa (uniform in the certified ROA, default), box (uniform in the domain), or a "
                  "file of states");
  sim->add_flag("--quiet,-q", args.quiet, "No progress lines (one every 2 s otherwise)");
  sim->add_option("--max-seconds", args.options.max_run_seconds,
                  "Wall-clock limit of the whole run, seconds (default 600; the starts not "
                  "simulated by then are reported, exit 4)")
      ->check(Positive());
  sim->add_option("--seed", args.seed, "Seed of the sampled initial states (default 1)")
      ->check(WholeIn(0, int64_t(1) << 53));
  sim->add_option("--certificate", args.certificate,
                  "certificate.json with the ROA (default: the one beside the model)")
      ->check(CLI::ExistingFile);
  AddModelDynamicsOption(sim, args.dynamics);
  sim->add_option("--rho", args.rho, "Use {V <= RHO} as the region instead of the certificate's")
      ->check(Positive());
  sim->add_option("--time-limit", args.time_limit,
                  "Seconds simulated at most (default: 3 times what the slowest linear mode at "
                  "s* takes from the farthest start to the radius, within [30, 3000])")
      ->check(Positive());
  sim->add_option("--radius", args.options.convergence_radius,
                  "Converged when |s - s*| < RADIUS (default 1e-3)")
      ->check(Positive());
  sim->add_option("--rtol", args.options.relative_tolerance,
                  "CVODE relative tolerance (default 1e-8)")
      ->check(Positive());
  sim->add_option("--atol", args.options.absolute_tolerance,
                  "CVODE absolute tolerance (default 1e-10)")
      ->check(Positive());
  sim->add_option("--output-interval", args.output_interval,
                  "Seconds between samples (default: the horizon, given or chosen, / 3000, at "
                  "least 0.01)")
      ->check(Positive());
  sim->add_option("--threads", args.options.threads, "OpenMP threads (0 = all)")
      ->check(NonNegative());
  sim->add_option("--out", args.out, "Output directory (trajectories.csv, simulation.json)");
  sim->add_flag("--plot", args.plot,
                "Also write the figures (figure_*.png) into DIR, with these trajectories");
  AddFigureOptions(sim, args.figures, false);
}

}  // namespace lyap::cli
