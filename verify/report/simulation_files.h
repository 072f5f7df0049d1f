#pragma once
// The files of `lyap simulate`: initial states read from a file, the trajectories as CSV and
// simulation.json (options, per-trajectory verdicts, summary; docs/cli.md lists the fields).
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/systems/problem.h"
#include "verify/simulate/simulator.h"

namespace lyap {

// Initial states, one per line: n numbers separated by commas or blanks; blank lines, lines
// starting with '#' and a non-numeric header line are skipped. Throws InputError naming the
// line on a wrong count or a non-finite number, or when the file holds no state.
Mat ReadStatesFile(const std::filesystem::path& path, int n);

// trajectories.csv, written as a simulation goes: one row per sample (trajectory, t, the states
// by name, the inputs u0.., V, V_dot), each trajectory appended as it is done, into a temporary
// file renamed to `path` by Commit (a writer destroyed before that removes it, so a failed run
// leaves no half file).
class TrajectoriesCsvWriter {
 public:
  TrajectoriesCsvWriter(std::filesystem::path path, const Problem& problem);  // InputError
  ~TrajectoriesCsvWriter();
  TrajectoriesCsvWriter(const TrajectoriesCsvWriter&) = delete;
  TrajectoriesCsvWriter& operator=(const TrajectoriesCsvWriter&) = delete;
  // The samples of trajectory number `index`; InputError when the file cannot be written.
  void Append(int64_t index, const Trajectory& trajectory);
  void Commit();

 private:
  std::filesystem::path path_, temp_;
  std::FILE* file_ = nullptr;
  std::string buffer_;
};

// What the simulation established. rho > 0: the certified level the starts are compared
// with (inside: V(s0) <= rho); a trajectory that starts inside and leaves Omega, or along
// which V rises, contradicts the certificate; one that only fails to converge is inconclusive.
struct SimulationReport {
  int total = 0;
  int converged = 0;
  int started_in_roa = 0;
  int converged_in_roa = 0;
  int v_decreasing = 0;
  int unfinished = 0;               // stopped by SimulatorOptions::max_wall_seconds
  std::vector<int> contradictions;  // indices of trajectories that contradict the certificate
  // Started inside, did not converge, contradict nothing: the time limit, an integrator
  // failure or the wall clock stopped them.
  std::vector<int> inconclusive;
  double median_time_to_converge = -1.0;
  double max_time_to_converge = -1.0;
  double max_abs_u = 0.0;
  double seconds = 0.0;
};
SimulationReport Summarise(const std::vector<Trajectory>& trajectories, const Vec& start_V,
                           double rho, double seconds);

nlohmann::json SimulationJson(const std::vector<Trajectory>& trajectories, const Vec& start_V,
                              const SimulationReport& report, const SimulatorOptions& options,
                              const nlohmann::json& context);

}  // namespace lyap
