#pragma once
// One benchmark case, trained and certified the way `lyap train` does it (TrainAndCertify),
// summarised as the record the results file keeps (docs/benchmarks.md lists its fields).
#include <atomic>
#include <string>

#include <nlohmann/json.hpp>

#include "bench/suite.h"
#include "core/systems/system_registry.h"

namespace lyap::bench {

struct RunCaseOptions {
  int threads = 0;    // OpenMP threads for the case, 0 = all
  bool sound = true;  // the sound verifier as in `lyap train` (the benchmark's proven column)
  int rank = 0;       // recorded: the MPI rank that ran it (0 without MPI)
};

// The record of `c`: {"case", "status": "ok", "outcome", "seconds", "threads", ...}, or
// {"case", "status": "error", "error": message} when the case throws (a bad override, an
// invalid system). Throws lyap::Cancelled when `cancel` is set during the run.
nlohmann::json RunBenchCase(const SystemRegistry& registry, const BenchCase& c,
                            const RunCaseOptions& options,
                            const std::atomic<bool>* cancel = nullptr);

// The CPU's model name from /proc/cpuinfo, and the machine as a record field (CPU, cores,
// host name).
std::string CpuModel();
nlohmann::json MachineJson();

}  // namespace lyap::bench
