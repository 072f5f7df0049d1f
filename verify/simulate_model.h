#pragma once
// A saved model's closed loop simulated as `lyap simulate` does it, as library functions:
// the initial states (uniform in the certified ROA, in the domain, or given), the CVODE
// trajectories, their summary against the certified level (a start inside that does not
// converge, or along which V rises, contradicts the certificate), the files and the lines
// the command prints.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/model/model.h"
#include "verify/report/certified_region.h"
#include "verify/report/simulation_files.h"
#include "verify/simulate/simulator.h"

namespace lyap {

// `from`: "roa" (uniform in {V <= region.rho}; InputError when the region certifies nothing),
// "box" (uniform in the domain) or the path of a file of states (ReadStatesFile).
Mat SimulationStarts(const Model& model, const std::string& from, int count, uint64_t seed,
                     const CertifiedRegion& region);

struct ModelSimulation {
  std::vector<Trajectory> trajectories;
  Vec start_V;
  SimulationReport report;
  nlohmann::json json;  // simulation.json
  std::string text;     // the summary lines
  // One line per trajectory that contradicts the certificate (empty: none).
  std::vector<std::string> contradictions;
  // What stopped the inconclusive trajectories, and the run's time limit if it left starts
  // unsimulated; empty when neither.
  std::string inconclusive;
  int64_t not_simulated = 0;  // starts left when the run's time limit was reached
};

// How a large run goes: in chunks of chunk_size trajectories (in parallel within a chunk),
// each handed to `chunk_done` in order as it finishes (trajectories.csv is written from
// there); past the first keep_samples trajectories only a trajectory's first and last sample
// stay in memory. `progress` is called about every progress_interval seconds (never for a run
// shorter than that), after a trajectory ends. The run stops at SimulatorOptions::
// max_run_seconds, and the memory it needs is checked first (InputError).
struct SimulationStream {
  int64_t chunk_size = 1024;
  int64_t keep_samples = 1000;
  std::function<void(int64_t first, const std::vector<Trajectory>& chunk)> chunk_done;
  std::function<void(int64_t done, int64_t total, double seconds)> progress;
  double progress_interval = 2.0;
};

// `context` goes into simulation.json's "context" beside the region's level and source.
ModelSimulation SimulateModel(const Model& model, const Mat& starts,
                              const SimulatorOptions& options, const CertifiedRegion& region,
                              const std::string& starts_description, nlohmann::json context = {},
                              const SimulationStream& stream = {});

// Simulates as above into `dir`: trajectories.csv streamed chunk by chunk (a temporary file
// renamed at the end) and simulation.json written atomically.
ModelSimulation SimulateModelInto(const Model& model, const Mat& starts,
                                  const SimulatorOptions& options, const CertifiedRegion& region,
                                  const std::string& starts_description, nlohmann::json context,
                                  const std::filesystem::path& dir, SimulationStream stream = {});
inline const std::vector<std::string> kSimulationOutputNames = {"trajectories.csv",
                                                                "simulation.json"};

}  // namespace lyap
