// lyap simulate: CVODE trajectories of a saved model's closed loop.
#include <chrono>
#include <cstdio>
#include <iostream>

#include "cli/commands/commands.h"
#include "core/base/error.h"
#include "core/base/version.h"
#include "core/io/atomic_file.h"
#include "core/io/model_io.h"
#include "verify/grid/initial_states.h"
#include "verify/report/certificate_json.h"
#include "verify/report/simulation_files.h"

namespace lyap::cli {

int RunSimulate(const SystemRegistry& registry, const SimulateArgs& args) {
  if (args.out.empty()) throw InputError("lyap simulate needs --out DIR");
  const Model model = LoadModel(args.model, registry);
  const Problem& p = model.problem;
  const Simulator simulator(args.options);
  const FigureOptions figure_options =
      args.plot ? ParseFigureArgs(args.figures, p) : FigureOptions{};

  // The region the starts are compared with: --rho, else the certificate's certified level.
  CertifiedRegion region;
  const auto certificate = LoadCertificate(args.certificate, args.model, model);
  if (certificate) region = CertifiedRegionFromJson(*certificate);
  if (args.rho > 0) {
    region.verified = true;
    region.rho = args.rho;
    region.description = "level given by --rho, not from a certificate";
  }
  const bool certified = region.verified && region.rho > 0;
  Mat starts;
  if (args.from == "roa") {
    if (!certified)
      throw InputError(certificate
                           ? "the certificate certifies no region (verified: false or rho = 0); "
                             "use --from box, a file, or --rho"
                           : "no certificate.json beside the model; give --certificate FILE or "
                             "--rho, or use --from box");
    starts = SampleSublevelSet(*model.clf, p.domain, region.rho, args.count,
                               static_cast<uint64_t>(args.seed));
  } else if (args.from == "box") {
    starts = SampleBox(p.domain, args.count, static_cast<uint64_t>(args.seed));
  } else {
    starts = ReadStatesFile(args.from, p.n());
  }
  AtomicDirectory out(args.out, "simulation.json");

  const auto clock = std::chrono::steady_clock::now();
  const std::vector<Trajectory> trajectories = simulator.SimulateMany(model.closed_loop(), starts);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - clock).count();
  Vec start_V(static_cast<long>(trajectories.size()));
  for (size_t j = 0; j < trajectories.size(); ++j)
    start_V[static_cast<long>(j)] = trajectories[j].samples.front().V;
  const SimulationReport report =
      Summarise(trajectories, start_V, certified ? region.rho : 0.0, seconds);

  nlohmann::json context = {
      {"lyap_version", LyapVersion()},
      {"model", args.model},
      {"from", args.from},
      {"seed", args.seed},
      {"rho", certified ? JsonNumber(region.rho) : nlohmann::json(nullptr)},
      {"rho_source", region.description},
      {"system", {{"name", p.system->name()}, {"parameters", p.system->parameters()}}}};
  WriteFileAtomically(out.staging() / "trajectories.csv", TrajectoriesCsv(p, trajectories));
  WriteFileAtomically(
      out.staging() / "simulation.json",
      SimulationJson(trajectories, start_V, report, simulator.options(), context).dump(2) + "\n");
  std::vector<std::filesystem::path> figures;
  if (args.plot)
    for (const auto& f : WriteFigures(model, region, trajectories, figure_options, out.staging()))
      figures.push_back(std::filesystem::path(args.out) / f.filename());
  out.Commit();

  std::printf(
      "%d trajectories (%s): %d converged (%.1f %%) to |s - s*| < %g within %g s; V decreasing "
      "along %d\n",
      report.total,
      args.from == "roa"   ? "uniform in the certified ROA"
      : args.from == "box" ? "uniform in the domain"
                           : args.from.c_str(),
      report.converged, 100.0 * report.converged / std::max(report.total, 1),
      args.options.convergence_radius, args.options.time_limit, report.v_decreasing);
  if (certified)
    std::printf("  %d started inside {V <= %g}, %d of them converged\n", report.started_in_roa,
                region.rho, report.converged_in_roa);
  if (report.median_time_to_converge >= 0)
    std::printf("  time to converge: median %.3g s, max %.3g s; max |u| %.4g; %.3f s in all\n",
                report.median_time_to_converge, report.max_time_to_converge, report.max_abs_u,
                seconds);
  std::cout << "wrote " << args.out << "/trajectories.csv, simulation.json\n";
  if (!figures.empty()) PrintFigures(figures);
  for (int j : report.contradictions) {
    const Trajectory& t = trajectories[j];
    std::cerr << "lyap: CONTRADICTION: trajectory " << j
              << " starts inside the certified ROA (V = " << start_V[j] << " <= " << region.rho
              << ") and "
              << (t.converged()
                      ? StrCat("V rose by ", t.max_v_increase, " along it")
                      : StrCat("did not converge (", ToString(t.outcome), " at t = ", t.end_time,
                               ", |s - s*| = ", t.final_distance, ")"))
              << ": the certificate (" << region.description << ") is contradicted\n";
  }
  return report.contradictions.empty() ? 0 : kExitNotCertified;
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
  sim->add_option("--seed", args.seed, "Seed of the sampled initial states (default 1)")
      ->check(CLI::NonNegativeNumber);
  sim->add_option("--certificate", args.certificate,
                  "certificate.json with the ROA (default: the one beside the model)")
      ->check(CLI::ExistingFile);
  sim->add_option("--rho", args.rho,
                  "Use {V <= RHO} as the region instead of the certificate's")
      ->check(CLI::PositiveNumber);
  sim->add_option("--time-limit", args.options.time_limit,
                  "Seconds simulated at most (default 30)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--radius", args.options.convergence_radius,
                  "Converged when |s - s*| < RADIUS (default 1e-3)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--rtol", args.options.relative_tolerance,
                  "CVODE relative tolerance (default 1e-8)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--atol", args.options.absolute_tolerance,
                  "CVODE absolute tolerance (default 1e-10)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--output-interval", args.options.output_interval,
                  "Seconds between samples (default 0.01)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--threads", args.options.threads, "OpenMP threads (0 = all)")
      ->check(CLI::NonNegativeNumber);
  sim->add_option("--out", args.out, "Output directory (trajectories.csv, simulation.json)");
  sim->add_flag("--plot", args.plot,
                "Also write the figures (figure_*.png) into DIR, with these trajectories");
  AddFigureOptions(sim, args.figures, false);
}

}  // namespace lyap::cli
