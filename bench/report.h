#pragma once
// `lyap_bench report`: the results of a sweep as Markdown shaped like the paper's Tables II and
// III (with the paper's numbers beside lyap's, and lyap's own columns: the share soundly
// proven and the proven region's area), and Fig. 5 (area and success against eta1) as PNGs.
#include <filesystem>
#include <string>
#include <vector>

#include "bench/results_file.h"

namespace lyap::bench {

struct ReportOptions {
  // Where the Fig. 5 PNGs go (fig5_<system>.png); empty: no figures. Only records of the eta1
  // suite (an eta1 override) are plotted.
  std::filesystem::path figures_dir;
  std::vector<std::string> sources;  // the results files, named in the report
};

struct Report {
  std::string markdown;
  std::vector<std::filesystem::path> figures;  // written
};

// Throws InputError when gnuplot fails on the figures.
Report WriteReport(const std::vector<ResultRecord>& records, const ReportOptions& options);

}  // namespace lyap::bench
