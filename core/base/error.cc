#include "core/base/error.h"

#include <cctype>
#include <cmath>

namespace lyap {

double ParseFiniteNumber(const std::string& what, const std::string& text) {
  // Decimal only: strtod also reads hex ("0x10" = 16), which no lyap input means.
  std::string lower;
  for (char c : text) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const size_t digits = lower.find_first_not_of("+-");
  const std::string unsigned_part = digits == std::string::npos ? "" : lower.substr(digits);
  if (unsigned_part.rfind("nan", 0) == 0 || unsigned_part.rfind("inf", 0) == 0)
    throw InputError(what + " = " + text + " is not finite");
  if (lower.find('x') != std::string::npos)
    throw InputError(what + " = '" + text +
                     "' is not a number lyap reads: hexadecimal is refused, write it in decimal");
  if (text.empty() || text.find_first_not_of("0123456789+-.eE") != std::string::npos)
    throw InputError(what + " = '" + text + "' is not a number");
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::out_of_range&) {
    throw InputError(what + " = '" + text +
                     "' is outside the range of a double (its magnitude must lie between about "
                     "2.2e-308 and 1.8e308, or be 0)");
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size())
    throw InputError(what + " = '" + text + "' is not a number");
  if (!std::isfinite(v)) throw InputError(what + " = " + text + " is not finite");
  return v;
}

}  // namespace lyap
