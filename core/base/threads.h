#pragma once
// OpenMP thread counts, one rule for every component: 0 means all cores, and more than
// kThreadsPerCore threads per core is refused before any work starts (tens of thousands of
// OpenMP threads crash libgomp or exhaust memory; more threads than cores never helps here).
#include <cstdint>
#include <string>

namespace lyap {

inline constexpr int kThreadsPerCore = 4;

// kThreadsPerCore x the cores this process may use (at least kThreadsPerCore).
int MaxThreads();
// Throws InputError naming `what` unless 0 <= threads <= MaxThreads().
void ValidateThreads(int64_t threads, const std::string& what);
// The count to run with: `threads`, or omp_get_max_threads() for 0.
int ResolveThreads(int threads);

}  // namespace lyap
