#pragma once
// `lyap_bench timings`: timings of the default cases (not tests: timings belong in bench/).
// Times train + certify for the built-in systems over several seeds, the dense-grid verdict
// (median of repeats, points per second), the solver verifier, simulation, the sound proof and
// every method on the same seeds, and writes a Markdown report with the machine, the build and
// the configuration.
#include <string>
#include <vector>

namespace lyap::bench {

struct TimingsOptions {
  std::vector<std::string> seeds = {"10", "11", "12", "13", "14"};
  std::vector<std::string> systems = {"pendulum", "path_following"};
  int grid_repeats = 5;  // repeats of each timed verification
  std::vector<std::string> method_seeds = {"10", "11", "12"};
  std::vector<std::string> methods = {"ours-t", "ours-l", "lqr", "nlc", "ulc", "lsnnc"};
  std::string out = "docs/timings.md";
};

// Returns the exit status (1 when the report cannot be written).
int RunTimings(const TimingsOptions& options);

}  // namespace lyap::bench
