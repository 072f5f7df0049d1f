#include "core/base/threads.h"

#include <omp.h>

#include <algorithm>
#include <thread>

#include "core/base/error.h"

namespace lyap {

int MaxThreads() {
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  return kThreadsPerCore * std::max(cores, omp_get_num_procs());
}

void ValidateThreads(int64_t threads, const std::string& what) {
  if (threads < 0 || threads > MaxThreads())
    throw InputError(StrCat(what, ": threads = ", threads, " must be in [0, ", MaxThreads(),
                            "] (0 = all cores; at most ", kThreadsPerCore, " per core)"));
}

int ResolveThreads(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

}  // namespace lyap
