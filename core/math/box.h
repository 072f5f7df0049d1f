#pragma once
// An axis-aligned box {x : lo <= x <= hi}: the domain Omega and the input bounds.
#include <cstdint>
#include <string>

#include "core/base/types.h"

namespace lyap {

struct Box {
  Vec lo;
  Vec hi;

  int dim() const { return static_cast<int>(lo.size()); }
  double Volume() const { return (hi - lo).prod(); }
  bool Contains(const Vec& x) const;
  // True when x lies strictly inside every side.
  bool ContainsInInterior(const Vec& x) const;
  // Throws InputError (naming `what`) unless lo and hi have dimension `dim`, are finite and
  // lo < hi componentwise.
  void Validate(const std::string& what, int dim) const;
  // Cell `index` (dimension 0 fastest) of the box cut into `cells` equal parts per dimension,
  // into lo, hi (dim entries); dimension skip_dim (if >= 0) is not cut and keeps the box's
  // sides. The last cell ends exactly on hi. For the sound verifier's box and face grids.
  void Cell(int cells, int64_t index, double* cell_lo, double* cell_hi, int skip_dim = -1) const;
};

}  // namespace lyap
