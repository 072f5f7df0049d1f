#include "cli/lyap_cli.h"

#include <iostream>
#include <new>

#include <CLI/CLI.hpp>

#include "cli/commands/commands.h"
#include "core/base/error.h"
#include "core/base/version.h"

namespace lyap {

using namespace lyap::cli;  // the subcommands (cli/commands/commands.h)

int RunLyapCli(const SystemRegistry& registry, int argc, char** argv) {
  CLI::App app{"lyap: learn and certify neural control Lyapunov functions"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(LyapVersion()) + " (" + LyapGitRevision() + ")");

  AddSystems(app);
  TrainArgs train;
  AddTrain(app, train);
  VerifyArgs verify;
  AddVerify(app, verify);
  SimulateArgs simulate;
  AddSimulate(app, simulate);
  PlotArgs plot;
  AddPlot(app, plot);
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
  } catch (const std::bad_alloc&) {
    std::cerr << "lyap: error: out of memory; use fewer points (a coarser --spacing, fewer "
                 "--points, --n or random_points) or fewer threads\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "lyap: failed: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitUsage;
}

}  // namespace lyap
