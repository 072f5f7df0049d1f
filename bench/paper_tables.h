#pragma once
// The seed paper's Tables II and III as data, for the report's comparison columns
// (docs/benchmarks.md restates them). Success rates and areas over its 150 pendulum and 90
// path-following cases; areas mean ± std over the successes; seconds per case on its
// hardware (successful cases / all cases).
#include <optional>
#include <string>

namespace lyap::bench {

struct PaperFigures {
  std::optional<double> success_percent;  // none where the paper gives no rate
  std::optional<double> area_mean, area_std;
  bool failed = false;  // the paper's "failed": no successful case
  std::optional<double> seconds_success, seconds_all;
};

// The paper's figures for (system, method, shaping), or none where it has none (e.g. lsnnc
// with shaping, an unknown system).
std::optional<PaperFigures> PaperFiguresFor(const std::string& system, const std::string& method,
                                            bool shaping);

}  // namespace lyap::bench
