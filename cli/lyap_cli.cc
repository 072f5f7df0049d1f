#include "cli/lyap_cli.h"

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "cli/certificate.h"
#include "cli/config_file.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/model_io.h"
#include "train/trainer.h"
#include "verify/grid_verifier.h"
#include "verify/ipopt_verifier.h"
#include "verify/level_set.h"

namespace lyap {

namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr int kExitNotCertified = 3;
constexpr int kExitInterrupted = 130;

// Set by SIGINT/SIGTERM during `lyap train`: the trainer stops at the next epoch and the
// staged output is discarded, so DIR keeps its previous contents.
std::atomic<bool> g_cancel{false};
extern "C" void OnSignal(int) { g_cancel.store(true); }

std::pair<std::string, std::string> SplitAssignment(const std::string& text, const char* flag) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(StrCat(flag, " '", text, "' must have the form name=value"));
  return {text.substr(0, eq), text.substr(eq + 1)};
}

std::string Join(const std::vector<double>& v) {
  std::string s;
  for (double x : v) s += (s.empty() ? "" : ", ") + StrCat(x);
  return s;
}

// ---- lyap systems -------------------------------------------------------------------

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
    std::cout << "\n\n";
  }
  std::cout << "Training options (lyap train --set NAME=VALUE, or [train] in a config file):\n";
  TrainerOptions defaults;
  for (const auto& info : TrainerOptionTable())
    std::cout << "  " << info.name << " = " << info.get(defaults) << "  " << info.description << "\n";
  return 0;
}

// ---- lyap train ---------------------------------------------------------------------

struct TrainArgs {
  std::string system, config, out, shaping;
  std::vector<std::string> params, sets;
  int64_t seed = -1;
  bool quiet = false;
};

void WriteHistory(const TrainResult& r, const std::filesystem::path& path) {
  std::string csv =
      "epoch,phase,loss,loss_lyapunov,loss_clip,loss_shape,fraction_above_margin,train_points,"
      "checked,check_violations,check_rho,check_area,best_area,elapsed_s\n";
  for (const EpochRecord& e : r.history)
    csv += StrCat(e.epoch, ",", e.phase, ",", e.loss.total, ",", e.loss.lyapunov, ",", e.loss.clip,
                  ",", e.loss.shape, ",", e.loss.fraction_above_margin, ",", e.train_points, ",",
                  e.checked ? 1 : 0, ",", e.check_violations, ",", e.check_rho, ",", e.check_area,
                  ",", e.best_area, ",", e.elapsed, "\n");
  WriteFileAtomically(path, csv);
}

int RunTrain(const SystemRegistry& registry, const TrainArgs& args) {
  if (args.out.empty()) throw InputError("lyap train needs --out DIR");
  RunConfig config;
  if (!args.config.empty()) config = LoadRunConfig(args.config);
  const std::string name = !args.system.empty() ? args.system : config.system.value_or("");
  if (name.empty()) throw InputError("lyap train needs --system NAME (or system.name in --config)");
  const SystemEntry& entry = registry.Find(name);

  ParameterValues params = config.parameters;
  for (const auto& text : args.params) {
    const auto [k, v] = SplitAssignment(text, "--param");
    params[k] = ParseFiniteNumber("parameter " + k, v);
  }
  Problem problem = Problem::Default(registry.Create(name, params));
  if (config.domain) problem.domain = *config.domain;
  if (config.input_bounds) problem.input_bounds = *config.input_bounds;
  problem.Validate();

  // Precedence: built-in defaults < the system's paper settings < config < flags.
  TrainerOptions options;
  for (const auto& [k, v] : entry.training_defaults) SetTrainerOption(options, k, StrCat(v));
  for (const auto& [k, v] : config.train) SetTrainerOption(options, k, v);
  for (const auto& text : args.sets) {
    const auto [k, v] = SplitAssignment(text, "--set");
    SetTrainerOption(options, k, v);
  }
  if (args.seed >= 0) options.seed = static_cast<uint64_t>(args.seed);
  if (!args.shaping.empty()) SetTrainerOption(options, "shaping", args.shaping);
  options.quiet = args.quiet;
  const Trainer trainer(options);

  AtomicDirectory out(args.out);  // checked before the long run, committed after it

  auto progress = [&](const EpochRecord& e) {
    if (options.quiet || !e.checked) return;
    if (!e.stepped) {
      std::fprintf(stderr, "[%7.1fs] epoch %4d %-4s final check: %lld violations, rho %.4g, area %.4g | best %.4g\n",
                   e.elapsed, e.epoch, e.phase.c_str(), static_cast<long long>(e.check_violations),
                   e.check_rho, e.check_area, e.best_area);
      return;
    }
    std::fprintf(stderr,
                 "[%7.1fs] epoch %4d %-4s loss %.4g (lya %.3g clip %.3g shape %.3g) points %lld | "
                 "check: %lld violations, rho %.4g, area %.4g | best %.4g\n",
                 e.elapsed, e.epoch, e.phase.c_str(), e.loss.total, e.loss.lyapunov, e.loss.clip,
                 e.loss.shape, static_cast<long long>(e.train_points),
                 static_cast<long long>(e.check_violations), e.check_rho, e.check_area, e.best_area);
  };
  if (!options.quiet)
    std::fprintf(stderr, "lyap train: %s, seed %llu, shaping %s, %lld threads\n", name.c_str(),
                 static_cast<unsigned long long>(options.seed), options.loss.shaping ? "on" : "off",
                 static_cast<long long>(options.threads));
  g_cancel.store(false);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  TrainResult result;
  try {
    result = trainer.Train(problem, progress, &g_cancel);
  } catch (const Cancelled&) {
    std::cerr << "lyap: interrupted; " << args.out << " left as it was\n";
    return kExitInterrupted;
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  CertificateContext ctx;
  ctx.verifier_options.spacing = options.verify_spacing;
  ctx.verifier_options.random_points = options.random_points;
  ctx.seed = options.seed;
  for (const auto& info : TrainerOptionTable()) ctx.settings[info.name] = info.get(options);
  ctx.train_seconds = result.train_seconds;
  ctx.training = &result;
  SaveModel(result.model, out.staging() / "model.json");
  WriteFileAtomically(out.staging() / "certificate.json",
                      CertificateJson(result.model, result.certificate, ctx).dump(2) + "\n");
  WriteHistory(result, out.staging() / "history.csv");
  out.Commit();

  std::cout << CertificateText(result.model, result.certificate, result.train_seconds)
            << "  training: " << result.epochs << " epochs, " << result.stop_reason
            << (result.certified ? StrCat(", certified model from epoch ", result.certified_epoch) : "")
            << "\nwrote " << args.out << "/model.json, certificate.json, history.csv\n";
  return result.certified ? 0 : kExitNotCertified;
}

// ---- lyap verify --------------------------------------------------------------------

struct VerifyArgs {
  std::string model, out, verifier = "grid";
  double spacing = 0.0;
  int64_t random_points = 250000;
  int starts = 64;
  int threads = 0;
  bool ipopt_print = false;
};

int RunVerify(const SystemRegistry& registry, const VerifyArgs& args) {
  const Model model = LoadModel(args.model, registry);
  const ClosedLoop loop = model.closed_loop();
  const bool use_grid = args.verifier != "ipopt", use_ipopt = args.verifier != "grid";
  CertificateContext ctx;
  ctx.settings = {{"model", args.model}, {"verifier", args.verifier}};
  nlohmann::json cert;
  bool verified = true;

  GridVerificationSummary grid;
  if (use_grid) {
    GridVerifierOptions& options = ctx.verifier_options;
    if (args.spacing > 0) {
      options.spacing = args.spacing;
    } else {
      // The system's dense spacing when it has one (its paper setting), else the default.
      for (const auto& [k, v] : registry.Find(model.problem.system->name()).training_defaults)
        if (k == "verify_spacing") options.spacing = v;
    }
    options.threads = args.threads;
    options.random_points = args.random_points;
    grid = GridVerifier(options).Verify(loop);
    cert = CertificateJson(model, grid, ctx);
    std::cout << CertificateText(model, grid, 0.0);
    verified = grid.verified;
  }
  if (use_ipopt) {
    IpoptVerifierOptions options;
    options.grid_starts = (args.starts + 1) / 2;
    options.random_starts = args.starts / 2;
    options.print = args.ipopt_print;
    LevelSetOptions level;
    level.solver = options;
    // Both: search the grid's ROA (the claim). Alone: rho by NLopt (min V on the boundary)
    // and bisection with the solver's searches, then the search at that rho is reported.
    double rho = use_grid && grid.verified ? grid.rho : 0.0;
    LevelSetSummary ls;
    if (!use_grid) {
      ls = FindLevelSet(loop, level);
      rho = ls.rho;
      std::cout << "level set (NLopt + Ipopt bisection): " << ls.BriefReport() << "\n";
    }
    const IpoptVerificationSummary solver = IpoptVerifier(options).Verify(loop, rho);
    std::cout << "ipopt (" << (rho > 0 ? "inside {V <= rho}" : "whole domain") << "): "
              << solver.BriefReport() << "\n  max dV/dt at (" << solver.argmax_vdot.transpose()
              << "), min V at (" << solver.argmin_v.transpose() << ")\n";
    if (!use_grid) {
      const bool ok = ls.violation_free && !solver.violation_found;
      cert = {{"lyap_version", LYAP_VERSION}, {"verifier", "ipopt"}, {"rho", JsonNumber(ls.rho)},
              {"rho_upper", JsonNumber(ls.rho_upper)}, {"min_v_boundary", JsonNumber(ls.boundary_min_v)},
              {"level_set_rounds", ls.rounds}, {"rho_tolerance", level.rho_tolerance},
              {"verified", ok}, {"domain_verified", nullptr},
              {"statement", "rho: below the minimum of V on the domain's boundary (NLopt, every face) "
                            "and the highest level at which the Ipopt multistart search found no "
                            "violation (bisection). Local searches can miss violations: not a proof."},
              {"system", {{"name", model.problem.system->name()}, {"parameters", model.problem.system->parameters()}}},
              {"settings", ctx.settings}};
      verified = ok;
    } else {
      Vec where;
      const double boundary = MinimumOfVOnBoundary(loop, level, &where);
      cert["nlopt_min_v_boundary"] = JsonNumber(boundary);
      cert["nlopt_argmin_v_boundary"] = ToJson(where);
      std::cout << "NLopt: min V on the boundary = " << boundary << " at (" << where.transpose()
                << "); the grid's boundary minimum is " << grid.min_v_boundary << "\n";
    }
    cert["ipopt"] = IpoptSectionJson(solver, options);
    if (use_grid) {
      const VerifierComparison cmp = CompareVerifiers(model, grid, solver);
      cert["comparison"] = ComparisonJson(cmp, grid, solver);
      std::cout << "comparison: grid max dV/dt " << grid.max_vdot << " (" << grid.points_checked
                << " points, " << grid.seconds << " s) vs ipopt " << solver.max_vdot << " ("
                << solver.evaluations << " evaluations, " << solver.seconds << " s)\n  "
                << cmp.missed_by_grid.size() << " solver violations missed by the grid, "
                << cmp.missed_by_solver << " grid counterexamples missed by the solver, "
                << cmp.inside_roa.size() << " solver violations inside the grid's ROA\n";
      for (const Vec& p : cmp.missed_by_grid) std::cout << "  missed by the grid: (" << p.transpose() << ")\n";
      if (!cmp.inside_roa.empty()) {
        std::cout << "  the solver refutes the grid's ROA: it is NOT verified\n";
        cert["verified"] = false;
        cert["domain_verified"] = false;
        verified = false;
      }
      if (solver.violation_found) cert["domain_verified"] = false;
    }
  }
  if (!args.out.empty()) {
    WriteFileAtomically(args.out, cert.dump(2) + "\n");
    std::cout << "wrote " << args.out << "\n";
  }
  return verified ? 0 : kExitNotCertified;
}

}  // namespace

int RunLyapCli(const SystemRegistry& registry, int argc, char** argv) {
  CLI::App app{"lyap: learn and certify neural control Lyapunov functions"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(LYAP_VERSION) + " (" + LYAP_GIT_REVISION + ")");

  app.add_subcommand("systems", "List the built-in systems, their parameters and settings");

  TrainArgs train;
  CLI::App* t = app.add_subcommand("train", "Train and certify a neural CLF and its controller");
  t->add_option("--system", train.system, "System name (see `lyap systems`)");
  t->add_option("--param", train.params, "System parameter NAME=VALUE (repeatable)");
  t->add_option("--seed", train.seed, "Random seed (default 10)")->check(CLI::NonNegativeNumber);
  t->add_option("--shaping", train.shaping, "Geometric shaping term on|off (default on)")
      ->check(CLI::IsMember({"on", "off", "true", "false"}));
  t->add_option("--config", train.config, "TOML config file ([system], [train])")
      ->check(CLI::ExistingFile);
  t->add_option("--set", train.sets, "Training option NAME=VALUE (repeatable; see `lyap systems`)");
  t->add_option("--out", train.out, "Output directory (model.json, certificate.json, history.csv)");
  t->add_flag("--quiet,-q", train.quiet, "No progress on stderr");

  VerifyArgs verify;
  CLI::App* v = app.add_subcommand("verify", "Re-verify a saved model on a dense grid");
  v->add_option("model", verify.model, "model.json")->required()->check(CLI::ExistingFile);
  v->add_option("--spacing", verify.spacing, "Grid spacing (default: the system's dense spacing)")
      ->check(CLI::PositiveNumber);
  v->add_option("--out", verify.out, "Write the certificate JSON here");
  v->add_option("--random-points", verify.random_points,
                 "Uniform random points checked besides the grid (default 250000)")
      ->check(CLI::NonNegativeNumber);
  v->add_option("--threads", verify.threads, "OpenMP threads (0 = all)")->check(CLI::NonNegativeNumber);
  v->add_option("--verifier", verify.verifier, "grid (default), ipopt, or both (with a comparison)")
      ->check(CLI::IsMember({"grid", "ipopt", "both"}));
  v->add_option("--starts", verify.starts, "Ipopt starts per search (half from the grid, half Halton; default 64)")
      ->check(CLI::PositiveNumber);
  v->add_flag("--ipopt-print", verify.ipopt_print, "Show Ipopt's own output (silenced by default)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  }
  try {
    if (app.got_subcommand("systems")) return RunSystems(registry);
    if (app.got_subcommand("train")) return RunTrain(registry, train);
    if (app.got_subcommand("verify")) return RunVerify(registry, verify);
  } catch (const InputError& e) {
    std::cerr << "lyap: error: " << e.what() << "\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "lyap: failed: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitUsage;
}

}  // namespace lyap
