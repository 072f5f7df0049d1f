// lyap plot: the figures of a trained model.
#include <iostream>

#include "cli/commands/commands.h"
#include "core/base/error.h"
#include "core/io/model_io.h"

namespace lyap::cli {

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

void AddPlot(CLI::App& app, PlotArgs& args) {
  CLI::App* pl = app.add_subcommand("plot", "Write the figures of a trained model (figure_*.png)");
  pl->add_option("dir", args.dir, "A training output directory (or its model.json)")
      ->required()
      ->check(CLI::ExistingPath);
  pl->add_option("--certificate", args.certificate,
                 "certificate.json (default: the one beside the model)")
      ->check(CLI::ExistingFile);
  pl->add_option("--out", args.out, "Directory for the figures (default: beside the model)");
  AddFigureOptions(pl, args.figures, true);
}

}  // namespace lyap::cli
