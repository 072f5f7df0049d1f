// lyap verify: the grid, Ipopt and sound verifiers on a saved model.
#include <chrono>
#include <functional>
#include <iostream>
#include <memory>

#include "cli/commands/commands.h"
#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "core/io/model_io.h"
#include "verify/report/sound_files.h"
#include "verify/verify_model.h"

namespace lyap::cli {

namespace {

// `--open-boxes`: one row per box still open at the stop, full precision.
std::string OpenBoxesCsv(const Model& model, const std::vector<OpenBox>& boxes) {
  const std::vector<std::string> names = model.problem.system->state_names();
  std::string csv;
  for (const char* side : {"lo_", "hi_"})
    for (const std::string& name : names) csv += side + name + ",";
  csv += "V_centre,V_dot_centre\n";
  for (const OpenBox& b : boxes) {
    for (const Vec* v : {&b.lo, &b.hi})
      for (long i = 0; i < v->size(); ++i) csv += FormatNumber((*v)[i]) + ",";
    csv += FormatNumber(b.v_centre) + "," + FormatNumber(b.vdot_centre) + "\n";
  }
  return csv;
}

// Prints the proof's progress on stderr, at most every 2 s.
std::function<void(const SoundProgress&)> SoundProgressPrinter() {
  auto last_report =
      std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  return [last_report](const SoundProgress& p) {
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - *last_report).count() < 2.0) return;
    *last_report = now;
    if (p.phase == SoundProgress::Phase::kBoundary) {
      std::cerr << "sound verifier: boundary level, " << p.boxes
                << " face boxes, V >= " << FormatShort(p.boundary_bound) << " so far, "
                << FormatShort(p.seconds) << " s\n";
      return;
    }
    std::cerr << "sound verifier: depth " << p.depth << ", " << p.boxes << " boxes ("
              << p.level_boxes << " at this depth), " << p.failed << " failed, "
              << FormatShort(p.seconds) << " s\n";
  };
}

// The level of a verified certificate beside the model (and a line saying so), else 0.
double CertificateLevel(const Model& model, const VerifyArgs& args) {
  const auto certificate = LoadCertificate("", args.model, model);
  if (!certificate) return 0.0;
  const CertifiedRegion region = CertifiedRegionFromJson(*certificate);
  if (!region.verified || !(region.rho > 0.0)) return 0.0;
  std::cout << "wanted level: rho = " << FormatShort(region.rho)
            << " from the certificate beside the model (" << region.description << ")\n";
  return region.rho;
}

// lyap verify --replay: the box list re-checked against the model.
int RunReplay(const Model& model, const VerifyArgs& args, const SoundCertificateOptions& options) {
  const ClosedLoop loop = model.closed_loop();
  ProofBoxesHeader header;
  const std::vector<ProofLeaf> leaves = ReadProofBoxes(args.replay, header);
  if (header.model_hash != ModelHash(model))
    throw InputError(StrCat(args.replay, " was written for another model (hash ", header.model_hash,
                            ", this model's is ", ModelHash(model), ")"));
  header.options.threads = args.threads;
  const CertificateReplay r = ReplayCertificate(loop, header.rho, header.options, leaves, options);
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
            << "\n  verdict: " << SoundVerdictName(r.verdict) << "; " << FormatShort(r.seconds)
            << " s\n";
  return r.verdict == SoundVerdict::kAsymptoticStability ? 0 : kExitNotCertified;
}

}  // namespace

// lyap verify --verifier sound: the complete sound certificate, or the replay of a box list.
int RunSoundVerify(const Model& saved, const VerifyArgs& args) {
  const Model model = SelectDynamics(saved, args.dynamics);
  const ClosedLoop loop = model.closed_loop();
  SoundCertificateOptions options = args.sound;
  options.rho = args.rho;
  // Without --rho, the claim of the certificate beside the model (the grid's level) is the
  // level wanted; without one, as high as the boundary allows.
  if (!(options.rho > 0.0) && args.replay.empty()) options.rho = CertificateLevel(saved, args);
  if (args.boundary_gap > 0.0)
    options.boundary.relative_gap = args.boundary_gap;
  else if (model.problem.n() > 2)
    options.boundary.relative_gap = kHighDimensionalBoundaryGap;
  if (args.max_boxes > 0)
    options.boxes.max_boxes = args.max_boxes;
  else if (model.problem.n() > 2)
    options.boxes.max_boxes = kHighDimensionalMaxBoxes;
  options.boxes.threads = args.threads;
  options.boxes.record_leaves = !args.boxes.empty();  // only `--boxes` writes them
  if (!args.open_boxes.empty()) options.boxes.open_boxes = 100000;
  // Progress on stderr, at most every 2 s, so a long proof is never silent.
  if (!args.quiet) options.boxes.progress = SoundProgressPrinter();
  if (!args.replay.empty()) return RunReplay(model, args, options);
  const SoundCertificate cert = CertifySound(loop, options);
  const SoundVerificationSummary& d = cert.decrease;
  std::cout << "lyap verify (sound): " << model.problem.system->name() << ", " << model.clf->kind()
            << " CLF, " << model.controller->kind()
            << " controller\n  verdict: " << SoundVerdictName(cert.verdict)
            << " (rho = " << FormatShort(cert.rho) << ", " << FormatShort(cert.seconds) << " s)\n  "
            << cert.statement << "\n  boxes: " << d.boxes << " evaluated, " << d.proven_leaves
            << " proven, " << d.outside_leaves << " outside, " << d.failed.size() << " failed ("
            << d.counterexamples << " true counterexamples); boundary " << cert.boundary.boxes
            << " boxes; local: "
            << (cert.local.proven ? StrCat("cube half-width ", FormatShort(cert.local.radius))
                                  : cert.local.reason)
            << "\n";
  if (const std::string growth = LevelGrowthText(d); !growth.empty())
    std::cout << "  " << growth << "\n";
  for (size_t i = 0; i < d.failed.size() && i < 5; ++i)
    std::cout << "  failed box centre (" << d.failed[i].centre.transpose()
              << "): V' = " << d.failed[i].vdot_centre
              << (d.failed[i].counterexample ? "  COUNTEREXAMPLE" : "  (looseness)") << "\n";
  // A level below the one asked for is said, and fails an explicit --rho.
  const bool lowered = options.rho > 0.0 && cert.rho < options.rho;
  const bool explicit_level = args.rho > 0.0;
  if (lowered) {
    // Full digits when six cannot tell the two apart (a --rho copied from a 6-digit print is
    // often a hair above the boundary level).
    const auto format =
        FormatShort(cert.rho) == FormatShort(options.rho) ? FormatNumber : FormatShort;
    std::cout << "  " << (explicit_level ? "NOT proven at the requested level: " : "note: ")
              << "the level proven, rho = " << format(cert.rho)
              << ", is below the wanted rho = " << format(options.rho)
              << " (V on the boundary of Omega, or the failed boxes, lowered it)\n";
  }
  nlohmann::json json = SoundCertificateJson(model, cert, options);
  if (options.rho > 0.0) json["wanted_rho"] = options.rho;
  if (!args.boxes.empty() && !d.leaves.empty()) {
    ProofBoxesHeader header{ModelHash(model), model.problem.system->name(), cert.rho,
                            options.boxes};
    header.options.ball_radius = d.ball_radius;
    header.options.initial_cells = d.initial_cells;
    WriteProofBoxes(args.boxes, header, d.leaves);
    json["boxes_file"] = args.boxes;
    std::cout << "wrote " << args.boxes << " (" << d.leaves.size()
              << " leaves; replay with lyap verify " << args.model << " --replay " << args.boxes
              << ")\n";
  }
  if (!args.open_boxes.empty()) {
    WriteFileAtomically(args.open_boxes, OpenBoxesCsv(model, d.open));
    std::cout << "wrote " << args.open_boxes << " (" << d.open.size() << " boxes still open)\n";
  }
  if (!args.out.empty()) {
    WriteFileAtomically(args.out, json.dump(2) + "\n");
    std::cout << "wrote " << args.out << "\n";
  }
  return cert.proven && !(lowered && explicit_level) ? 0 : kExitNotCertified;
}

int RunVerify(const SystemRegistry& registry, const VerifyArgs& args) {
  // Outputs that cannot be written are refused before the work, not after it.
  if (!args.out.empty()) RequireWritableFilePath(args.out);
  if (!args.boxes.empty()) RequireWritableFilePath(args.boxes);
  if (!args.open_boxes.empty()) RequireWritableFilePath(args.open_boxes);
  const Model saved = LoadModel(args.model, registry);
  if (args.verifier == "sound" || !args.replay.empty()) return RunSoundVerify(saved, args);
  const Model model = SelectDynamics(saved, args.dynamics);
  VerifyModelOptions options;
  options.verifier = ParseGridOrSolver(args.verifier);
  options.settings = {{"model", args.model}};
  if (args.dynamics == "true")
    options.settings["dynamics"] = "true (the system the model was learned from)";
  GridVerifierOptions& grid = options.grid;
  grid.random_points = args.random_points;
  if (args.spacing > 0) {
    grid.spacing = args.spacing;
  } else if (model.problem.n() > 2) {
    // No grid is dense beyond 2 states: the sampled check (grid_verifier.h), then the
    // solver and simulations try to refute it.
    UseSampledCheck(grid, args.points, /*seed=*/1);
  } else {
    // The system's dense spacing when it has one (its paper setting), else the default.
    grid.spacing =
        registry.Find(model.problem.system->name()).TrainingDefault("verify_spacing", grid.spacing);
  }
  grid.threads = args.threads;
  if (!args.quiet)
    grid.progress = [](int64_t done, int64_t total, double seconds) {
      PrintPointProgress("grid check:", done, total, seconds);
    };
  options.refute.simulator.threads = args.threads;
  options.refute.simulations = args.simulations;
  options.refute.coverage_starts = args.coverage;
  grid.overlooked_radius =
      args.overlooked_radius >= 0 ? args.overlooked_radius : model.overlooked_radius;
  // The method's own disc criterion, stated beside lyap's verdicts (when the model has one and
  // it reaches beyond the ball checked).
  if (model.disc_outer_radius > 0.0 && model.disc_outer_radius >= grid.overlooked_radius)
    grid.disc_outer_radius = model.disc_outer_radius;
  // Likewise the method's discrete-time criterion (LSNNC's), on the grid and by the solver.
  grid.step_dt = model.step_dt;
  grid.step_rate = model.step_rate;
  options.ipopt.step_dt = model.step_dt;
  options.ipopt.step_rate = model.step_rate;
  // --starts 0 (the default): each search's own, 64 per search on a grid and 256 for the
  // refutation beyond 2 states (verify/refute_region.h).
  if (args.starts > 0) {
    options.ipopt.grid_starts = (args.starts + 1) / 2;
    options.ipopt.random_starts = args.starts / 2;
    options.refute.solver.grid_starts = options.ipopt.grid_starts;
    options.refute.solver.random_starts = options.ipopt.random_starts;
  }
  options.ipopt.print = args.ipopt_print;
  options.refute.solver.print = args.ipopt_print;
  const ModelVerification result = VerifyModel(model, options);
  std::cout << result.report;
  if (!args.out.empty()) {
    WriteFileAtomically(args.out, result.certificate.dump(2) + "\n");
    std::cout << "wrote " << args.out << "\n";
  }
  return result.verified ? 0 : kExitNotCertified;
}

void AddVerify(CLI::App& app, VerifyArgs& args) {
  CLI::App* v = app.add_subcommand("verify", "Re-verify a saved model on a dense grid");
  v->add_option("model", args.model, "model.json")->required()->check(CLI::ExistingFile);
  v->add_option("--spacing", args.spacing, "Grid spacing (default: the system's dense spacing)")
      ->check(Positive());
  v->add_option("--out", args.out, "Write the certificate JSON here");
  v->add_option("--random-points", args.random_points,
                "Uniform random points checked besides the grid (default 250000)")
      ->check(NonNegative());
  v->add_option("--points", args.points,
                "Beyond 2 states, without --spacing: uniform points of the sampled check "
                "(default 1e7; a tenth as many on the faces and around the set)")
      ->check(CLI::Range(int64_t(10), int64_t(1) << 27));
  v->add_option("--simulations", args.simulations,
                "Beyond 2 states: simulations from inside the sampled set that try to refute it "
                "(default 100)")
      ->check(CLI::Range(1, 100000));
  v->add_option("--coverage", args.coverage,
                "Beyond 2 states: simulations from uniform starts in the domain, the share that "
                "converge inside and outside the sampled set (default 100; 0 = none)")
      ->check(CLI::Range(0, 100000));
  AddModelDynamicsOption(v, args.dynamics);
  v->add_option("--threads", args.threads, "OpenMP threads (0 = all)")->check(NonNegative());
  v->add_flag("--quiet,-q", args.quiet, "No progress lines (one every 2 s otherwise)");
  v->add_option("--verifier", args.verifier,
                "grid (default), ipopt, both (with a comparison), or sound (interval proof, "
                "docs/verification.md)")
      ->check(CLI::IsMember({"grid", "ipopt", "both", "sound"}));
  v->add_option("--rho", args.rho,
                "sound: the level to prove (default: as high as V on the boundary allows)")
      ->check(Positive());
  v->add_option("--boxes", args.boxes, "sound: write the proof's box list here (for --replay)");
  v->add_option("--open-boxes", args.open_boxes,
                "sound: when a limit stops the proof, write up to 100000 of the boxes still open "
                "here (CSV: lo and hi of each state, V and V' at the centre): where it is stuck");
  v->add_option("--replay", args.replay,
                "Re-check a box list written by --boxes against this model")
      ->check(CLI::ExistingFile);
  v->add_option(
       "--ball-radius", args.sound.boxes.ball_radius,
       "sound: the cube around s* left out when the local certificate fails (default 1e-4)")
      ->check(Positive());
  v->add_option("--min-half-width", args.sound.boxes.min_half_width,
                "sound: smallest box half-width (default 1e-7)")
      ->check(Positive());
  v->add_option("--max-boxes", args.max_boxes,
                "sound: boxes evaluated at most (default 2e6 up to two states, beyond them 1e7 as "
                "lyap train's quick check)")
      ->check(Positive());
  v->add_flag("--second-order", args.sound.boxes.second_order,
              "sound: where the mean-value form leaves a box undecided, also try the second-order "
              "forms of V, a and c (fewer boxes, more time per box; docs/verification.md)");
  v->add_option("--boundary-gap", args.boundary_gap,
                "sound: relative gap to min V on the boundary at which the boundary bound stops "
                "refining (default 1e-7 up to two states; beyond them 1e-3, as lyap train's "
                "quick check: it saves minutes for a level at most that much lower)")
      ->check(CLI::Range(1e-12, 0.5));
  v->add_option("--max-seconds", args.sound.boxes.max_seconds,
                "sound: wall-clock limit of the proof, seconds (default 600; then not proven)")
      ->check(Positive());
  v->add_option("--starts", args.starts,
                "Ipopt starts per search (half from the grid, half Halton; default 64 on a "
                "grid, 256 for the refutation beyond 2 states)")
      ->check(Positive());
  v->add_flag("--ipopt-print", args.ipopt_print, "Show Ipopt's own output (silenced by default)");
  v->add_option(
       "--overlooked-radius", args.overlooked_radius,
       "Also state the verdict with the ball |s - s*| < R unchecked, as NLC-style methods do "
       "(default: the model's own, 0 for lyap's method)")
      ->check(NonNegative());
  // An option the chosen verifier would ignore is refused, not dropped.
  v->callback([v, &args] {
    const bool sound = args.verifier == "sound" || !args.replay.empty();
    for (const char* name :
         {"--rho", "--boxes", "--open-boxes", "--ball-radius", "--min-half-width", "--max-boxes",
          "--second-order", "--boundary-gap", "--max-seconds"})
      if (!sound && v->count(name) > 0)
        throw CLI::ValidationError(
            name, StrCat("applies only to --verifier sound, not to --verifier ", args.verifier));
    for (const char* name : {"--spacing", "--random-points", "--points", "--simulations",
                             "--coverage", "--starts", "--ipopt-print", "--overlooked-radius"})
      if (sound && v->count(name) > 0)
        throw CLI::ValidationError(name, "does not apply to --verifier sound or --replay");
    if (v->count("--out") > 0 && args.out.empty())
      throw CLI::ValidationError("--out", "needs a file name");
  });
}

}  // namespace lyap::cli
