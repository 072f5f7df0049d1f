#include "core/math/box.h"

#include "core/base/error.h"

namespace lyap {

bool Box::Contains(const Vec& x) const {
  return x.size() == lo.size() && (x.array() >= lo.array()).all() &&
         (x.array() <= hi.array()).all();
}

bool Box::ContainsInInterior(const Vec& x) const {
  return x.size() == lo.size() && (x.array() > lo.array()).all() && (x.array() < hi.array()).all();
}

void Box::Validate(const std::string& what, int dim) const {
  if (lo.size() != dim || hi.size() != dim)
    throw InputError(StrCat(what, ": expected ", dim, " lower and upper bounds, got ", lo.size(),
                            " and ", hi.size()));
  for (int i = 0; i < dim; ++i) {
    if (!std::isfinite(lo[i]) || !std::isfinite(hi[i]))
      throw InputError(StrCat(what, "[", i, "] = [", lo[i], ", ", hi[i], "] is not finite"));
    if (!(lo[i] < hi[i]))
      throw InputError(StrCat(what, "[", i, "] = [", lo[i], ", ", hi[i],
                              "] is empty: the lower bound must be below the upper bound"));
  }
}

void Box::Cell(int cells, int64_t index, double* cell_lo, double* cell_hi, int skip_dim) const {
  int64_t rest = index;
  for (int j = 0; j < dim(); ++j) {
    if (j == skip_dim) {
      cell_lo[j] = lo[j];
      cell_hi[j] = hi[j];
      continue;
    }
    const int k = static_cast<int>(rest % cells);
    rest /= cells;
    const double w = (hi[j] - lo[j]) / cells;
    cell_lo[j] = lo[j] + k * w;
    cell_hi[j] = k + 1 == cells ? hi[j] : lo[j] + (k + 1) * w;
  }
}

}  // namespace lyap
