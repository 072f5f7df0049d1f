#pragma once
// The `lyap` subcommands: each has its arguments, an Add<Name> that declares its options on
// the CLI11 app and a Run<Name> that runs it (cli/commands/<name>.cc), calling the library's
// pipelines (train/train_and_certify.h, verify/, verify/report/). cli/lyap_cli.cc dispatches.
// Run<Name> throws InputError on bad input; the exit codes are below.
#include <atomic>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/figures.h"
#include "core/systems/system_registry.h"
#include "verify/report/certified_region.h"
#include "verify/simulate/simulator.h"
#include "verify/sound/sound_certificate.h"

namespace lyap::cli {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr int kExitNotCertified = 3;
constexpr int kExitInconclusive = 4;  // simulate: nothing contradicted, not everything converged
constexpr int kExitInterrupted = 130;

// Set by SIGINT/SIGTERM during `lyap train`: the trainer stops at the next epoch and the
// staged output is discarded, so DIR keeps its previous contents.
extern std::atomic<bool> g_cancel;
extern "C" void OnSignal(int);

// ---- shared by several commands (cli/commands/common.cc) ------------------------------

// "name=value" split at the first '='; InputError naming `flag` otherwise.
std::pair<std::string, std::string> SplitAssignment(const std::string& text, const char* flag);
std::string Join(const std::vector<double>& v);
// A progress line on stderr: "[  12.0s] <what> 12.3 M / 268 M points | about 40 s left".
void PrintPointProgress(const char* what, int64_t done, int64_t total, double seconds);
std::vector<std::string> SplitList(const std::string& text);
// Option checks that name the rule and refuse NaN, infinities and hex (CLI11's
// PositiveNumber prints the whole range of a double and lets NaN through).
CLI::Validator Positive();     // a finite number > 0
CLI::Validator NonNegative();  // a finite number >= 0
// A whole number in [lo, hi] (seeds: [0, 2^53], exact in a double and in the certificate).
CLI::Validator WholeIn(int64_t lo, int64_t hi);

// --slice X,Y (state names or indices), --at s1,...,sn, --size WxH, --resolution N.
struct FigureArgs {
  std::string slice, at, size;
  int resolution = 301;
  int trajectories = 20;
};
void AddFigureOptions(CLI::App* app, FigureArgs& args, bool with_trajectories);
FigureOptions ParseFigureArgs(const FigureArgs& args, const Problem& problem);
// Trajectories for the figures: from the certified ROA, or the whole box when there is none.
std::vector<Trajectory> FigureTrajectories(const Model& model, const CertifiedRegion& region,
                                           int count);
void PrintFigures(const std::vector<std::filesystem::path>& paths);
// --dynamics model|true for a command that reads a model: a model trained on learned dynamics
// (model.json's system.learned_dynamics) is used as saved, or with the system it was learned
// from. SelectDynamics applies the choice (a model of the true system is unchanged).
void AddModelDynamicsOption(CLI::App* app, std::string& which);
Model SelectDynamics(Model model, const std::string& which);

// ---- lyap systems ---------------------------------------------------------------------
void AddSystems(CLI::App& app);
int RunSystems(const SystemRegistry& registry);

// ---- lyap train -----------------------------------------------------------------------
struct TrainArgs {
  std::string system, config, out, shaping, dynamics, method = "ours";
  std::vector<std::string> params, sets;
  int64_t seed = -1;
  bool quiet = false;
  bool plot = false;
  bool sound = true;
  double sound_max_seconds = 180.0;  // wall-clock limit of the sound check inside train
  int simulations = 100;             // beyond 2 states: simulations that try to refute the result
  int coverage = 100;                // and those from uniform starts in Omega (0: none)
  int starts = 0;                    // and the Ipopt starts per search (0: the refutation's own)
  FigureArgs figures;
};
void AddTrain(CLI::App& app, TrainArgs& args);
int RunTrain(const SystemRegistry& registry, const TrainArgs& args);

// ---- lyap verify ----------------------------------------------------------------------
struct VerifyArgs {
  std::string model, out, verifier = "grid", boxes, replay, dynamics = "model";
  std::string open_boxes;  // sound: where the boxes still open at a stop are written (CSV)
  double rho = 0.0;
  // sound: the boundary bound's relative gap; 0: the library's 1e-7 up to two states, beyond
  // them kHighDimensionalBoundaryGap (verify/sound/boundary_level.h), as lyap train's.
  double boundary_gap = 0.0;
  // sound: the box limit; 0: SoundVerifierOptions' 2e6 up to two states, beyond them
  // kHighDimensionalMaxBoxes (verify/sound/sound_verifier.h), as lyap train's quick check.
  int64_t max_boxes = 0;
  SoundCertificateOptions sound = [] {
    SoundCertificateOptions o;
    o.boxes.max_seconds = 600.0;  // the CLI's default limit (the library's is none)
    return o;
  }();
  double spacing = 0.0;
  double overlooked_radius = -1.0;  // < 0: the model's own
  int64_t random_points = 250000;
  int64_t points = 10'000'000;  // the sampled check's, beyond 2 states
  int simulations = 100;        // and the simulations that try to refute it
  int coverage = 100;           // and those from uniform starts in Omega (0: none)
  int starts = 0;               // 0: each search's default (cli/commands/verify.cc)
  int threads = 0;
  bool ipopt_print = false;
  bool quiet = false;  // no progress lines
};
void AddVerify(CLI::App& app, VerifyArgs& args);
int RunVerify(const SystemRegistry& registry, const VerifyArgs& args);

// ---- lyap simulate --------------------------------------------------------------------
struct SimulateArgs {
  std::string model, out, from = "roa", certificate, dynamics = "model";
  int count = 100;
  int64_t seed = 1;
  double rho = 0.0;
  SimulatorOptions options;
  // --time-limit and --output-interval; 0: chosen from the loop (verify/simulate/horizon.h).
  double time_limit = 0.0, output_interval = 0.0;
  bool plot = false, quiet = false;
  FigureArgs figures;
};
void AddSimulate(CLI::App& app, SimulateArgs& args);
int RunSimulate(const SystemRegistry& registry, const SimulateArgs& args);

// ---- lyap plot ------------------------------------------------------------------------
struct PlotArgs {
  std::string dir, out, certificate;
  FigureArgs figures;
};
void AddPlot(CLI::App& app, PlotArgs& args);
int RunPlot(const SystemRegistry& registry, const PlotArgs& args);

}  // namespace lyap::cli
