// lyap train: TrainAndCertify (train/train_and_certify.h) into an output directory.
#include <csignal>
#include <cstdio>
#include <iostream>

#include "cli/commands/commands.h"
#include "cli/config_file.h"
#include "cli/figures.h"
#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "train/train_and_certify.h"

namespace lyap::cli {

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

  // Precedence: built-in defaults < the problem's shape < the system's settings < the method <
  // config < flags.
  const MethodEntry& method = FindMethod(args.method);
  TrainerOptions options = MethodTrainerOptions(entry, method, problem);
  for (const auto& [k, v] : config.train) SetTrainerOption(options, k, v);
  for (const auto& text : args.sets) {
    const auto [k, v] = SplitAssignment(text, "--set");
    SetTrainerOption(options, k, v);
  }
  if (args.seed >= 0) options.seed = static_cast<uint64_t>(args.seed);
  if (!args.shaping.empty()) SetTrainerOption(options, "shaping", args.shaping);
  if (!args.dynamics.empty()) SetTrainerOption(options, "dynamics", args.dynamics);
  options.quiet = args.quiet;
  if (!args.quiet)
    options.dense_check_progress = [](int64_t done, int64_t total, double seconds) {
      PrintPointProgress("dense check:", done, total, seconds);
    };
  options.Validate();  // bad options fail here, before the output directory is touched
  const FigureOptions figure_options =
      args.plot ? ParseFigureArgs(args.figures, problem) : FigureOptions{};

  // Checked before the long run, committed after it.
  std::vector<std::string> outputs = kTrainingOutputNames;
  outputs.push_back(kFigureNames);
  AtomicDirectory out(args.out, "model.json", outputs);

  int last_attempt = 0;
  auto progress = [&](const EpochRecord& e) {
    if (options.quiet || !e.checked) return;
    if (e.attempt != last_attempt) {
      last_attempt = e.attempt;
      std::fprintf(stderr, "attempt %d of %d, seed %llu\n", e.attempt + 1, options.attempts,
                   static_cast<unsigned long long>(AttemptSeed(options.seed, e.attempt)));
    }
    if (!e.stepped) {
      std::fprintf(
          stderr,
          "[%7.1fs] epoch %4d %-4s final check: %lld violations, rho %.4g, area %.4g | best %.4g\n",
          e.elapsed, e.epoch, TrainingPhaseName(e.phase),
          static_cast<long long>(e.check_violations), e.check_rho, e.check_area, e.best_area);
      return;
    }
    std::fprintf(
        stderr,
        "[%7.1fs] epoch %4d %-4s loss %.4g (lya %.3g clip %.3g shape %.3g roa %.3g) points %lld | "
        "check: %lld violations, rho %.4g, area %.4g | best %.4g\n",
        e.elapsed, e.epoch, TrainingPhaseName(e.phase), e.loss.total, e.loss.lyapunov, e.loss.clip,
        e.loss.shape, e.loss.roa, static_cast<long long>(e.train_points),
        static_cast<long long>(e.check_violations), e.check_rho, e.check_area, e.best_area);
  };
  if (!options.quiet)
    std::fprintf(stderr,
                 "lyap train: %s, method %s, seed %llu, shaping %s, dynamics %s, %lld threads\n",
                 name.c_str(), method.name.c_str(), static_cast<unsigned long long>(options.seed),
                 options.shaping ? "on" : "off", options.dynamics.c_str(),
                 static_cast<long long>(options.threads));
  g_cancel.store(false);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  TrainAndCertifyOptions certify;
  certify.sound = args.sound;
  certify.sound_max_seconds = args.sound_max_seconds;
  certify.refute.simulations = args.simulations;
  certify.refute.coverage_starts = args.coverage;
  certify.gate_simulations = std::min(certify.gate_simulations, args.simulations);
  if (args.starts > 0) {  // as lyap verify's --starts: half seeded, half Halton
    certify.refute.solver.grid_starts = (args.starts + 1) / 2;
    certify.refute.solver.random_starts = args.starts / 2;
  }
  TrainAndCertifyResult result;
  std::vector<std::filesystem::path> figures;
  try {
    result = TrainAndCertify(problem, method, options, certify, progress, &g_cancel);
    // Ctrl-C stays caught until the commit, so the staging directory is removed and the
    // target left as it was; a failure to write keeps the finished result somewhere else.
    try {
      WriteTrainingOutputs(result, out.staging());
      if (args.plot) {
        const CertifiedRegion region = CertifiedRegionFromJson(result.certificate);
        for (const auto& f : WriteFigures(
                 result.training.model, region,
                 FigureTrajectories(result.training.model, region, args.figures.trajectories),
                 figure_options, out.staging()))
          figures.push_back(std::filesystem::path(args.out) / f.filename());
      }
      if (g_cancel.load()) throw Cancelled();
      out.Commit();
    } catch (const Cancelled&) {
      throw;
    } catch (const std::exception& e) {
      if (g_cancel.load()) throw Cancelled();  // e.g. gnuplot killed by the same Ctrl-C
      const std::filesystem::path kept = WriteRescueCopy(TrainingOutputFiles(result));
      throw std::runtime_error(
          kept.empty() ? StrCat(e.what(), "; the trained model could not be kept anywhere else")
                       : StrCat(e.what(),
                                "; the trained model, its certificate and history are "
                                "kept in ",
                                kept.string(), " (copy them from there)"));
    }
  } catch (const Cancelled&) {
    std::cerr << "lyap: interrupted; " << args.out << " left as it was\n";
    return kExitInterrupted;
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  std::cout << TrainingReportText(result) << "wrote " << args.out
            << "/model.json, certificate.json, history.csv"
            << (result.sound ? ", sound_certificate.json" : "") << "\n";
  if (!figures.empty()) PrintFigures(figures);
  // Exit 0 only for what is really shown: the whole domain, overlooked ball included.
  return result.verified ? 0 : kExitNotCertified;
}

void AddTrain(CLI::App& app, TrainArgs& args) {
  CLI::App* t = app.add_subcommand("train", "Train and certify a neural CLF and its controller");
  t->add_option("--system", args.system, "System name (see `lyap systems`)");
  t->add_option("--param", args.params, "System parameter NAME=VALUE (repeatable)");
  t->add_option("--method", args.method,
                "ours (default), ours-t, ours-l, lqr, nlc, ulc, lsnnc, lsnnc-ct; docs/methods.md");
  t->add_option("--seed", args.seed, "Random seed (default 10)")
      ->check(WholeIn(0, int64_t(1) << 53));
  t->add_option("--shaping", args.shaping, "Geometric shaping term on|off (default on)")
      ->check(CLI::IsMember({"on", "off", "true", "false"}));
  t->add_option("--dynamics", args.dynamics,
                "Train on the system ('true') or on MLPs fitted to samples of it ('learned'; "
                "the true system's verdict is reported beside); default: the method's")
      ->check(CLI::IsMember({"true", "learned"}));
  t->add_option("--config", args.config, "TOML config file ([system], [train])")
      ->check(CLI::ExistingFile);
  t->add_option("--set", args.sets, "Training option NAME=VALUE (repeatable; see `lyap systems`)");
  t->add_option("--out", args.out, "Output directory (model.json, certificate.json, history.csv)");
  t->add_flag("--quiet,-q", args.quiet, "No progress on stderr");
  t->add_flag("--plot", args.plot, "Also write the figures (figure_*.png) into DIR");
  t->add_flag(
      "--sound,!--no-sound", args.sound,
      "Prove the certified level with the sound verifier too (sound_certificate.json; default on)");
  t->add_option("--sound-max-seconds", args.sound_max_seconds,
                "Wall-clock limit of that sound check, seconds (default 180; then not proven)")
      ->check(Positive());
  t->add_option("--simulations", args.simulations,
                "Beyond 2 states: simulations from inside the certified set that try to refute "
                "it (default 100; the trainer's gate runs at most 20)")
      ->check(CLI::Range(1, 100000));
  t->add_option("--coverage", args.coverage,
                "Beyond 2 states: simulations from uniform starts in the domain, the share that "
                "converge inside and outside the certified set (default 100; 0 = none)")
      ->check(CLI::Range(0, 100000));
  t->add_option("--starts", args.starts,
                "Beyond 2 states: Ipopt starts per search of the final refutation (half seeded, "
                "half Halton; default 256; a level the sound verifier proved gets the training "
                "gate's 24 as a cross-check)")
      ->check(CLI::Range(1, 100000));
  AddFigureOptions(t, args.figures, true);
}

}  // namespace lyap::cli
