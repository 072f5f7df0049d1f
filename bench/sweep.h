#pragma once
// Runs a list of cases into a results file (bench/results_file.h): the cases already there are
// skipped, each finished case is appended at once, and a progress line is printed per case.
// Serially in this process, or with MPI across the ranks of `mpirun -n N` (rank 0 hands the
// cases out one at a time as ranks 1..N-1 ask, since cases differ 10x in cost, and alone
// writes the file).
#include <atomic>
#include <filesystem>
#include <vector>

#include "bench/run_case.h"
#include "bench/suite.h"

namespace lyap::bench {

struct SweepOptions {
  std::filesystem::path results;
  RunCaseOptions run;  // threads per case (per rank under MPI) and the sound check
  bool quiet = false;  // no progress lines
};

struct SweepSummary {
  int64_t cases = 0;    // in the list
  int64_t skipped = 0;  // already in the results file
  int64_t ran = 0;      // run and appended by this sweep
  int64_t errors = 0;   // of those, recorded as errors
  bool interrupted = false;
};

// Throws InputError for a results file that cannot be read or written, or a list that holds
// the same case twice.
SweepSummary RunSweep(const SystemRegistry& registry, const std::vector<BenchCase>& cases,
                      const SweepOptions& options, const std::atomic<bool>* cancel = nullptr);

// True when this process was started by mpirun (and lyap_bench was built with MPI); the
// sweep then runs across the ranks. InitMpi / FinalizeMpi bracket main.
bool MpiAvailable();
void InitMpi(int* argc, char*** argv);
void FinalizeMpi();
// Ends every rank (after an error on one of them, which the others would wait for).
[[noreturn]] void AbortMpi(int status);
int MpiRank();
int MpiSize();

}  // namespace lyap::bench
