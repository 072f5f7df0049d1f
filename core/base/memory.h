#pragma once
// Memory budgets, checked before a large allocation rather than discovered by std::bad_alloc
// (or the kernel's OOM killer) after minutes of work: every grid, random set, box list and
// kept simulation estimates its bytes and asks RequireMemory first.
#include <cstdint>
#include <string>

namespace lyap {

// Bytes this process may still allocate: the least of the kernel's MemAvailable, the
// cgroup's memory.max less its memory.current (containers), RLIMIT_AS less the process's
// current virtual size (`ulimit -v`), and the environment variable LYAP_MEMORY_LIMIT (bytes;
// for tests and for sharing a machine). The sources that cannot be read are left out.
int64_t AvailableMemoryBytes();

// "1.5 GB", "320 MB", "12 kB" (powers of 1000, three significant digits).
std::string FormatBytes(double bytes);

// Throws InputError "<what> needs about X, more than the Y available; <fix>" when `bytes`
// exceeds AvailableMemoryBytes().
void RequireMemory(double bytes, const std::string& what, const std::string& fix);

}  // namespace lyap
