#pragma once
// An axis-aligned box {x : lo <= x <= hi}: the domain Omega and the input bounds.
#include <string>

#include "core/types.h"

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
};

}  // namespace lyap
