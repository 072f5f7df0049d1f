#pragma once
// Error tiers (Drake style): LYAP_DEMAND for invariants that must hold in release builds;
// lyap::InputError for bad user input. Library code never exits; main turns errors into codes.
#include <charconv>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace lyap {

// Bad user input: unknown names, malformed files, values out of range. The message names the
// offending field, its value and the rule it broke.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

// Shortest text that reads back to the same double ("0.1", not "0.10000000000000001").
inline std::string FormatNumber(double x) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

// Six significant digits, for terminal summaries and figure titles (files keep full precision).
inline std::string FormatShort(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

namespace internal {
template <typename T>
void AppendText(std::ostringstream& out, const T& x) {
  if constexpr (std::is_floating_point_v<T>)
    out << FormatNumber(static_cast<double>(x));
  else
    out << x;
}
}  // namespace internal

// A long computation stopped because its cancel flag was raised (Ctrl-C in the CLI).
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

template <typename... Args>
std::string StrCat(const Args&... args) {
  std::ostringstream out;
  (internal::AppendText(out, args), ...);
  return out.str();
}

// The whole of `text` as a finite number; otherwise InputError "<what> = '<text>' is not a
// number" (or "... is not finite").
double ParseFiniteNumber(const std::string& what, const std::string& text);

}  // namespace lyap

#define LYAP_DEMAND(condition)                                                                  \
  do {                                                                                          \
    if (!(condition))                                                                           \
      throw std::logic_error(std::string("internal error: ") + #condition + " at " + __FILE__ + \
                             ":" + std::to_string(__LINE__));                                   \
  } while (0)
