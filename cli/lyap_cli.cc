#include "cli/lyap_cli.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "cli/certificate.h"
#include "cli/config_file.h"
#include "cli/figures.h"
#include "cli/simulation_files.h"
#include "cli/sound_files.h"
#include "core/base/error.h"
#include "core/base/version.h"
#include "core/io/atomic_file.h"
#include "core/io/model_io.h"
#include "train/loop/trainer.h"
#include "train/methods/methods.h"
#include "verify/grid/grid_verifier.h"
#include "verify/grid/initial_states.h"
#include "verify/search/ipopt_verifier.h"
#include "verify/search/level_set.h"
#include "verify/simulate/simulator.h"
#include "verify/sound/sound_certificate.h"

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

// ---- shared by train, simulate and plot ----------------------------------------------

// --slice X,Y (state names or indices), --at s1,...,sn, --size WxH, --resolution N.
struct FigureArgs {
  std::string slice, at, size;
  int resolution = 301;
  int trajectories = 20;
};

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

// certificate.json: the given path, else the one beside the model (none: nullopt). It must
// be about the model's system.
std::optional<nlohmann::json> LoadCertificate(const std::string& explicit_path,
                                              const std::filesystem::path& model_path,
                                              const Model& model) {
  std::filesystem::path path = explicit_path;
  if (path.empty()) {
    path = model_path.parent_path() / "certificate.json";
    if (!std::filesystem::exists(path)) return std::nullopt;
  }
  std::ifstream f(path);
  if (!f) throw InputError("cannot read the certificate '" + path.string() + "'");
  nlohmann::json c;
  try {
    c = nlohmann::json::parse(f);
    const auto& system = c.at("system");
    if (system.at("name").get<std::string>() != model.problem.system->name() ||
        system.at("parameters") != nlohmann::json(model.problem.system->parameters()))
      throw InputError("the certificate '" + path.string() +
                       "' is about another system or other parameters than the model");
  } catch (const nlohmann::json::exception& e) {
    throw InputError("certificate '" + path.string() + "': " + e.what());
  }
  return c;
}

// Trajectories for the figures: from the certified ROA, or the whole box when there is none.
std::vector<Trajectory> FigureTrajectories(const Model& model, const CertifiedRegion& region,
                                           int count) {
  const Problem& p = model.problem;
  const Mat starts = region.verified && region.rho > 0
                         ? SampleSublevelSet(*model.clf, p.domain, region.rho, count, 1)
                         : SampleBox(p.domain, count, 1);
  return Simulator().SimulateMany(model.closed_loop(), starts);
}

void PrintFigures(const std::vector<std::filesystem::path>& paths) {
  std::cout << "figures:";
  for (const auto& f : paths) std::cout << " " << f.string();
  std::cout << "\n";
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
    std::cout << "  " << info.name << " = " << info.get(defaults) << "  " << info.description
              << "\n";
  return 0;
}

// ---- lyap train ---------------------------------------------------------------------

struct TrainArgs {
  std::string system, config, out, shaping, method = "ours";
  std::vector<std::string> params, sets;
  int64_t seed = -1;
  bool quiet = false;
  bool plot = false;
  bool sound = true;
  FigureArgs figures;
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

  // Precedence: built-in defaults < the system's paper settings < the method < config < flags.
  const MethodEntry& method = FindMethod(args.method);
  TrainerOptions options = MethodTrainerOptions(entry, method);
  for (const auto& [k, v] : config.train) SetTrainerOption(options, k, v);
  for (const auto& text : args.sets) {
    const auto [k, v] = SplitAssignment(text, "--set");
    SetTrainerOption(options, k, v);
  }
  if (args.seed >= 0) options.seed = static_cast<uint64_t>(args.seed);
  if (!args.shaping.empty()) SetTrainerOption(options, "shaping", args.shaping);
  options.quiet = args.quiet;
  options.Validate();  // bad options fail here, before the output directory is touched
  const FigureOptions figure_options =
      args.plot ? ParseFigureArgs(args.figures, problem) : FigureOptions{};

  AtomicDirectory out(args.out, "model.json");  // checked before the long run, committed after it

  auto progress = [&](const EpochRecord& e) {
    if (options.quiet || !e.checked) return;
    if (!e.stepped) {
      std::fprintf(
          stderr,
          "[%7.1fs] epoch %4d %-4s final check: %lld violations, rho %.4g, area %.4g | best %.4g\n",
          e.elapsed, e.epoch, e.phase.c_str(), static_cast<long long>(e.check_violations),
          e.check_rho, e.check_area, e.best_area);
      return;
    }
    std::fprintf(stderr,
                 "[%7.1fs] epoch %4d %-4s loss %.4g (lya %.3g clip %.3g shape %.3g) points %lld | "
                 "check: %lld violations, rho %.4g, area %.4g | best %.4g\n",
                 e.elapsed, e.epoch, e.phase.c_str(), e.loss.total, e.loss.lyapunov, e.loss.clip,
                 e.loss.shape, static_cast<long long>(e.train_points),
                 static_cast<long long>(e.check_violations), e.check_rho, e.check_area,
                 e.best_area);
  };
  if (!options.quiet)
    std::fprintf(stderr, "lyap train: %s, method %s, seed %llu, shaping %s, %lld threads\n",
                 name.c_str(), method.name.c_str(), static_cast<unsigned long long>(options.seed),
                 options.loss.shaping ? "on" : "off", static_cast<long long>(options.threads));
  g_cancel.store(false);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  TrainResult result;
  try {
    result = RunMethod(problem, method, options, progress, &g_cancel);
  } catch (const Cancelled&) {
    std::cerr << "lyap: interrupted; " << args.out << " left as it was\n";
    return kExitInterrupted;
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  CertificateContext ctx;
  ctx.method = method.name;
  ctx.verifier_options.spacing = options.verify_spacing;
  ctx.verifier_options.random_points = options.random_points;
  ctx.seed = options.seed;
  for (const auto& info : TrainerOptionTable()) ctx.settings[info.name] = info.get(options);
  if (method.runner == MethodEntry::Runner::kNone)
    ctx.settings = {{"lqr_Q", "identity"},
                    {"lqr_R", "identity"},
                    {"verify_spacing", options.verify_spacing},
                    {"random_points", options.random_points},
                    {"overlooked_radius", options.overlooked_radius}};
  ctx.train_seconds = result.train_seconds;
  ctx.training = &result;
  SaveModel(result.model, out.staging() / "model.json");
  const nlohmann::json cert = CertificateJson(result.model, result.certificate, ctx);
  WriteFileAtomically(out.staging() / "certificate.json", cert.dump(2) + "\n");
  WriteHistory(result, out.staging() / "history.csv");
  // The grid's claim proven soundly (docs/verification.md): a bounded effort here (a failing
  // proof stops at 5e5 boxes and 2 level rounds); `lyap verify --verifier sound` goes further.
  std::string sound_line;
  if (args.sound && result.certified) {
    try {
      SoundCertificateOptions so;
      so.rho = result.certificate.rho;
      so.boxes.max_boxes = 500'000;
      so.level_rounds = 2;
      so.boxes.threads = static_cast<int>(options.threads);
      const SoundCertificate sc = CertifySound(result.model.closed_loop(), so);
      WriteFileAtomically(out.staging() / "sound_certificate.json",
                          SoundCertificateJson(result.model, sc, so).dump(2) + "\n");
      sound_line =
          StrCat("  sound verifier: ", sc.verdict, " on {V <= ", FormatShort(sc.rho), "}",
                 sc.decrease.box_limit_reached ? " (box limit of this quick check reached)" : "",
                 ", ", FormatShort(sc.seconds), " s; sound_certificate.json\n");
    } catch (const InputError& e) {
      sound_line = StrCat("  sound verifier: not applicable (", e.what(), ")\n");
    }
  }
  std::vector<std::filesystem::path> figures;
  if (args.plot) {
    const CertifiedRegion region = CertifiedRegionFromJson(cert);
    for (const auto& f :
         WriteFigures(result.model, region,
                      FigureTrajectories(result.model, region, args.figures.trajectories),
                      figure_options, out.staging()))
      figures.push_back(std::filesystem::path(args.out) / f.filename());
  }
  out.Commit();

  std::cout << CertificateText(result.model, result.certificate, result.train_seconds)
            << "  training: " << result.epochs << " epochs, " << result.stop_reason
            << (result.certified ? StrCat(", certified model from epoch ", result.certified_epoch)
                                 : "")
            << "\n"
            << sound_line << "wrote " << args.out << "/model.json, certificate.json, history.csv"
            << (sound_line.find("json") != std::string::npos ? ", sound_certificate.json" : "")
            << "\n";
  if (!figures.empty()) PrintFigures(figures);
  // Exit 0 only for what is really shown: the whole domain, overlooked ball included.
  return result.certificate.verified ? 0 : kExitNotCertified;
}

// ---- lyap verify --------------------------------------------------------------------

struct VerifyArgs {
  std::string model, out, verifier = "grid", boxes, replay;
  double rho = 0.0;
  SoundCertificateOptions sound;
  double spacing = 0.0;
  double overlooked_radius = -1.0;  // < 0: the model's own
  int64_t random_points = 250000;
  int starts = 64;
  int threads = 0;
  bool ipopt_print = false;
};

// lyap verify --verifier sound: the complete sound certificate, or the replay of a box list.
int RunSoundVerify(const Model& model, const VerifyArgs& args) {
  const ClosedLoop loop = model.closed_loop();
  SoundCertificateOptions options = args.sound;
  options.rho = args.rho;
  // Without --rho, the claim of the certificate beside the model (the grid's level) is the
  // level wanted; without one, as high as the boundary allows.
  if (!(options.rho > 0.0) && args.replay.empty()) {
    const auto certificate = LoadCertificate("", args.model, model);
    if (certificate) {
      const CertifiedRegion region = CertifiedRegionFromJson(*certificate);
      if (region.verified && region.rho > 0.0) {
        options.rho = region.rho;
        std::cout << "wanted level: rho = " << FormatShort(region.rho)
                  << " from the certificate beside the model (" << region.description << ")\n";
      }
    }
  }
  options.boxes.threads = args.threads;
  if (!args.replay.empty()) {
    ProofBoxesHeader header;
    const std::vector<ProofLeaf> leaves = ReadProofBoxes(args.replay, header);
    if (header.model_hash != ModelHash(model))
      throw InputError(StrCat(args.replay, " was written for another model (hash ",
                              header.model_hash, ", this model's is ", ModelHash(model), ")"));
    header.options.threads = args.threads;
    const CertificateReplay r =
        ReplayCertificate(loop, header.rho, header.options, leaves, options);
    std::cout << "replay of " << args.replay << ": " << r.boxes.leaves << " leaves, "
              << r.boxes.rechecked << " re-checked, "
              << (r.boxes.valid ? "every verdict holds and the leaves tile Omega"
                                : "INVALID: " + r.boxes.problem)
              << "\n"
              << "  V > rho = " << FormatShort(header.rho)
              << " on the boundary: " << (r.boundary_holds ? "proven again" : "NOT proven")
              << " (lower bound " << FormatShort(r.boundary.lower_bound)
              << ")\n  the cube |s - s*|_inf <= " << FormatShort(header.options.ball_radius)
              << " left to the local certificate: "
              << (r.cube_covered
                      ? StrCat("proven again (up to ", FormatShort(r.local.radius), ")")
                      : StrCat("NOT proven (",
                               r.local.proven ? StrCat("only up to ", FormatShort(r.local.radius))
                                              : r.local.reason,
                               ")"))
              << "\n  verdict: " << r.verdict << "; " << FormatShort(r.seconds) << " s\n";
    return r.verdict == "asymptotic stability" ? 0 : kExitNotCertified;
  }
  const SoundCertificate cert = CertifySound(loop, options);
  const SoundVerificationSummary& d = cert.decrease;
  std::cout << "lyap verify (sound): " << model.problem.system->name() << ", " << model.clf->kind()
            << " CLF, " << model.controller->kind() << " controller\n  verdict: " << cert.verdict
            << " (rho = " << FormatShort(cert.rho) << ", " << FormatShort(cert.seconds) << " s)\n  "
            << cert.statement << "\n  boxes: " << d.boxes << " evaluated, " << d.proven_leaves
            << " proven, " << d.outside_leaves << " outside, " << d.failed.size() << " failed ("
            << d.counterexamples << " true counterexamples); boundary " << cert.boundary.boxes
            << " boxes; local: "
            << (cert.local.proven ? StrCat("cube half-width ", FormatShort(cert.local.radius))
                                  : cert.local.reason)
            << "\n";
  for (size_t i = 0; i < d.failed.size() && i < 5; ++i)
    std::cout << "  failed box centre (" << d.failed[i].centre.transpose()
              << "): V' = " << d.failed[i].vdot_centre
              << (d.failed[i].counterexample ? "  COUNTEREXAMPLE" : "  (looseness)") << "\n";
  nlohmann::json json = SoundCertificateJson(model, cert, options);
  if (!args.boxes.empty() && !d.leaves.empty()) {
    ProofBoxesHeader header{ModelHash(model), model.problem.system->name(), cert.rho,
                            options.boxes};
    header.options.ball_radius = d.ball_radius;
    WriteProofBoxes(args.boxes, header, d.leaves);
    json["boxes_file"] = args.boxes;
    std::cout << "wrote " << args.boxes << " (" << d.leaves.size()
              << " leaves; replay with lyap verify " << args.model << " --replay " << args.boxes
              << ")\n";
  }
  if (!args.out.empty()) {
    WriteFileAtomically(args.out, json.dump(2) + "\n");
    std::cout << "wrote " << args.out << "\n";
  }
  return cert.proven ? 0 : kExitNotCertified;
}

int RunVerify(const SystemRegistry& registry, const VerifyArgs& args) {
  const Model model = LoadModel(args.model, registry);
  if (args.verifier == "sound" || !args.replay.empty()) return RunSoundVerify(model, args);
  const ClosedLoop loop = model.closed_loop();
  const bool use_grid = args.verifier != "ipopt", use_ipopt = args.verifier != "grid";
  CertificateContext ctx;
  ctx.method = model.method;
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
    options.overlooked_radius =
        args.overlooked_radius >= 0 ? args.overlooked_radius : model.overlooked_radius;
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
    std::cout << "ipopt (" << (rho > 0 ? "inside {V <= rho}" : "whole domain")
              << "): " << solver.BriefReport() << "\n  max dV/dt at ("
              << solver.argmax_vdot.transpose() << "), min V at (" << solver.argmin_v.transpose()
              << ")\n";
    if (!use_grid) {
      const bool ok = ls.violation_free && !solver.violation_found;
      cert = {{"lyap_version", LyapVersion()},
              {"verifier", "ipopt"},
              {"rho", JsonNumber(ls.rho)},
              {"rho_upper", JsonNumber(ls.rho_upper)},
              {"min_v_boundary", JsonNumber(ls.boundary_min_v)},
              {"level_set_rounds", ls.rounds},
              {"rho_tolerance", level.rho_tolerance},
              {"verified", ok},
              {"domain_verified", nullptr},
              {"statement",
               "rho: below the minimum of V on the domain's boundary (NLopt, every face) "
               "and the highest level at which the Ipopt multistart search found no "
               "violation (bisection). Local searches can miss violations: not a proof."},
              {"system",
               {{"name", model.problem.system->name()},
                {"parameters", model.problem.system->parameters()}}},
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
      for (const Vec& p : cmp.missed_by_grid)
        std::cout << "  missed by the grid: (" << p.transpose() << ")\n";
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

// ---- lyap simulate -------------------------------------------------------------------

struct SimulateArgs {
  std::string model, out, from = "roa", certificate;
  int count = 100;
  int64_t seed = 1;
  double rho = 0.0;
  SimulatorOptions options;
  bool plot = false;
  FigureArgs figures;
};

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

// ---- lyap plot -----------------------------------------------------------------------

struct PlotArgs {
  std::string dir, out, certificate;
  FigureArgs figures;
};

int RunPlot(const SystemRegistry& registry, const PlotArgs& args) {
  const std::filesystem::path dir = args.dir;
  const std::filesystem::path model_path =
      std::filesystem::is_directory(dir) ? dir / "model.json" : dir;
  if (!std::filesystem::exists(model_path))
    throw InputError("no model.json in '" + dir.string() + "'");
  const Model model = LoadModel(model_path, registry);
  const FigureOptions options = ParseFigureArgs(args.figures, model.problem);
  CertifiedRegion region;
  const auto certificate = LoadCertificate(args.certificate, model_path, model);
  if (certificate) region = CertifiedRegionFromJson(*certificate);
  const std::filesystem::path out =
      args.out.empty() ? model_path.parent_path() : std::filesystem::path(args.out);
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  PrintFigures(WriteFigures(model, region,
                            FigureTrajectories(model, region, args.figures.trajectories), options,
                            out.empty() ? "." : out));
  return 0;
}

}  // namespace

int RunLyapCli(const SystemRegistry& registry, int argc, char** argv) {
  CLI::App app{"lyap: learn and certify neural control Lyapunov functions"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(LyapVersion()) + " (" + LyapGitRevision() + ")");

  app.add_subcommand("systems", "List the built-in systems, their parameters and settings");

  TrainArgs train;
  CLI::App* t = app.add_subcommand("train", "Train and certify a neural CLF and its controller");
  t->add_option("--system", train.system, "System name (see `lyap systems`)");
  t->add_option("--param", train.params, "System parameter NAME=VALUE (repeatable)");
  t->add_option("--method", train.method,
                "ours (default), ours-t, ours-l, lqr, nlc, ulc, lsnnc; docs/methods.md");
  t->add_option("--seed", train.seed, "Random seed (default 10)")->check(CLI::NonNegativeNumber);
  t->add_option("--shaping", train.shaping, "Geometric shaping term on|off (default on)")
      ->check(CLI::IsMember({"on", "off", "true", "false"}));
  t->add_option("--config", train.config, "TOML config file ([system], [train])")
      ->check(CLI::ExistingFile);
  t->add_option("--set", train.sets, "Training option NAME=VALUE (repeatable; see `lyap systems`)");
  t->add_option("--out", train.out, "Output directory (model.json, certificate.json, history.csv)");
  t->add_flag("--quiet,-q", train.quiet, "No progress on stderr");
  t->add_flag("--plot", train.plot, "Also write the figures (figure_*.png) into DIR");
  t->add_flag(
      "--sound,!--no-sound", train.sound,
      "Prove the certified level with the sound verifier too (sound_certificate.json; default on)");
  AddFigureOptions(t, train.figures, true);

  VerifyArgs verify;
  CLI::App* v = app.add_subcommand("verify", "Re-verify a saved model on a dense grid");
  v->add_option("model", verify.model, "model.json")->required()->check(CLI::ExistingFile);
  v->add_option("--spacing", verify.spacing, "Grid spacing (default: the system's dense spacing)")
      ->check(CLI::PositiveNumber);
  v->add_option("--out", verify.out, "Write the certificate JSON here");
  v->add_option("--random-points", verify.random_points,
                "Uniform random points checked besides the grid (default 250000)")
      ->check(CLI::NonNegativeNumber);
  v->add_option("--threads", verify.threads, "OpenMP threads (0 = all)")
      ->check(CLI::NonNegativeNumber);
  v->add_option("--verifier", verify.verifier,
                "grid (default), ipopt, both (with a comparison), or sound (interval proof, "
                "docs/verification.md)")
      ->check(CLI::IsMember({"grid", "ipopt", "both", "sound"}));
  v->add_option("--rho", verify.rho,
                "sound: the level to prove (default: as high as V on the boundary allows)")
      ->check(CLI::PositiveNumber);
  v->add_option("--boxes", verify.boxes, "sound: write the proof's box list here (for --replay)");
  v->add_option("--replay", verify.replay,
                "Re-check a box list written by --boxes against this model")
      ->check(CLI::ExistingFile);
  v->add_option(
       "--ball-radius", verify.sound.boxes.ball_radius,
       "sound: the cube around s* left out when the local certificate fails (default 1e-4)")
      ->check(CLI::PositiveNumber);
  v->add_option("--min-half-width", verify.sound.boxes.min_half_width,
                "sound: smallest box half-width (default 1e-7)")
      ->check(CLI::PositiveNumber);
  v->add_option("--max-boxes", verify.sound.boxes.max_boxes,
                "sound: boxes evaluated at most (default 2e6)")
      ->check(CLI::PositiveNumber);
  v->add_option("--starts", verify.starts,
                "Ipopt starts per search (half from the grid, half Halton; default 64)")
      ->check(CLI::PositiveNumber);
  v->add_flag("--ipopt-print", verify.ipopt_print, "Show Ipopt's own output (silenced by default)");
  v->add_option(
       "--overlooked-radius", verify.overlooked_radius,
       "Also state the verdict with the ball |s - s*| < R unchecked, as NLC-style methods do "
       "(default: the model's own, 0 for lyap's method)")
      ->check(CLI::NonNegativeNumber);

  SimulateArgs simulate;
  CLI::App* sim =
      app.add_subcommand("simulate", "Simulate the closed loop of a saved model with CVODE");
  sim->add_option("model", simulate.model, "model.json")->required()->check(CLI::ExistingFile);
  sim->add_option("--n", simulate.count, "Number of initial states sampled (default 100)")
      ->check(CLI::Range(1, 10000000));
  sim->add_option("--from", simulate.from,
                  "roa (uniform in the certified ROA, default), box (uniform in the domain), or a "
                  "file of states");
  sim->add_option("--seed", simulate.seed, "Seed of the sampled initial states (default 1)")
      ->check(CLI::NonNegativeNumber);
  sim->add_option("--certificate", simulate.certificate,
                  "certificate.json with the ROA (default: the one beside the model)")
      ->check(CLI::ExistingFile);
  sim->add_option("--rho", simulate.rho,
                  "Use {V <= RHO} as the region instead of the certificate's")
      ->check(CLI::PositiveNumber);
  sim->add_option("--time-limit", simulate.options.time_limit,
                  "Seconds simulated at most (default 30)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--radius", simulate.options.convergence_radius,
                  "Converged when |s - s*| < RADIUS (default 1e-3)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--rtol", simulate.options.relative_tolerance,
                  "CVODE relative tolerance (default 1e-8)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--atol", simulate.options.absolute_tolerance,
                  "CVODE absolute tolerance (default 1e-10)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--output-interval", simulate.options.output_interval,
                  "Seconds between samples (default 0.01)")
      ->check(CLI::PositiveNumber);
  sim->add_option("--threads", simulate.options.threads, "OpenMP threads (0 = all)")
      ->check(CLI::NonNegativeNumber);
  sim->add_option("--out", simulate.out, "Output directory (trajectories.csv, simulation.json)");
  sim->add_flag("--plot", simulate.plot,
                "Also write the figures (figure_*.png) into DIR, with these trajectories");
  AddFigureOptions(sim, simulate.figures, false);

  PlotArgs plot;
  CLI::App* pl = app.add_subcommand("plot", "Write the figures of a trained model (figure_*.png)");
  pl->add_option("dir", plot.dir, "A training output directory (or its model.json)")
      ->required()
      ->check(CLI::ExistingPath);
  pl->add_option("--certificate", plot.certificate,
                 "certificate.json (default: the one beside the model)")
      ->check(CLI::ExistingFile);
  pl->add_option("--out", plot.out, "Directory for the figures (default: beside the model)");
  AddFigureOptions(pl, plot.figures, true);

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
    if (app.got_subcommand("simulate")) return RunSimulate(registry, simulate);
    if (app.got_subcommand("plot")) return RunPlot(registry, plot);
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
