#include "core/base/error.h"

#include <cmath>

namespace lyap {

double ParseFiniteNumber(const std::string& what, const std::string& text) {
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size())
    throw InputError(what + " = '" + text + "' is not a number");
  if (!std::isfinite(v)) throw InputError(what + " = " + text + " is not finite");
  return v;
}

}  // namespace lyap
