#include "core/base/memory.h"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/base/error.h"

namespace lyap {

namespace {

constexpr int64_t kUnknown = std::numeric_limits<int64_t>::max();

// The value of `key` (e.g. "MemAvailable:") in a /proc file of "key value kB" lines, in bytes.
int64_t ProcKilobytes(const char* path, const std::string& key) {
  std::ifstream in(path);
  std::string name;
  int64_t kb = 0;
  std::string rest;
  while (in >> name) {
    if (name == key && (in >> kb)) return kb * 1024;
    std::getline(in, rest);
  }
  return kUnknown;
}

// A cgroup v2 file holding one number ("max" for none).
int64_t CgroupNumber(const char* path) {
  std::ifstream in(path);
  std::string text;
  if (!(in >> text) || text == "max") return kUnknown;
  char* end = nullptr;
  const long long value = std::strtoll(text.c_str(), &end, 10);
  return end != text.c_str() && *end == '\0' && value >= 0 ? value : kUnknown;
}

}  // namespace

int64_t AvailableMemoryBytes() {
  int64_t available = ProcKilobytes("/proc/meminfo", "MemAvailable:");
  const int64_t cgroup_max = CgroupNumber("/sys/fs/cgroup/memory.max");
  const int64_t cgroup_used = CgroupNumber("/sys/fs/cgroup/memory.current");
  if (cgroup_max != kUnknown && cgroup_used != kUnknown)
    available = std::min(available, std::max<int64_t>(0, cgroup_max - cgroup_used));
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    const int64_t used = ProcKilobytes("/proc/self/status", "VmSize:");
    const int64_t cap =
        static_cast<int64_t>(std::min<rlim_t>(limit.rlim_cur, static_cast<rlim_t>(kUnknown)));
    if (used != kUnknown) available = std::min(available, std::max<int64_t>(0, cap - used));
  }
  if (const char* env = std::getenv("LYAP_MEMORY_LIMIT")) {
    char* end = nullptr;
    const double value = std::strtod(env, &end);
    if (end == env || *end != '\0' || !(value >= 0) || !std::isfinite(value))
      throw InputError(StrCat("LYAP_MEMORY_LIMIT = '", env,
                              "' is not a number of bytes (e.g. 2e9); unset it for no limit"));
    available = std::min(available, static_cast<int64_t>(std::min(value, 9e18)));
  }
  return available;
}

std::string FormatBytes(double bytes) {
  static const char* const kUnits[] = {"bytes", "kB", "MB", "GB", "TB", "PB", "EB"};
  int unit = 0;
  while (bytes >= 1000.0 && unit < 6) {
    bytes /= 1000.0;
    ++unit;
  }
  char text[32];
  std::snprintf(text, sizeof text, unit == 0 ? "%.0f %s" : "%.3g %s", bytes, kUnits[unit]);
  return text;
}

void RequireMemory(double bytes, const std::string& what, const std::string& fix) {
  const int64_t available = AvailableMemoryBytes();
  if (available == kUnknown || bytes <= static_cast<double>(available)) return;
  throw InputError(StrCat(what, " needs about ", FormatBytes(bytes), ", more than the ",
                          FormatBytes(static_cast<double>(available)), " of memory available; ",
                          fix));
}

}  // namespace lyap
