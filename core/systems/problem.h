#pragma once
// What is to be stabilised: a system with its domain Omega, input box, s* and u*.
#include <memory>

#include "core/math/box.h"
#include "core/systems/system.h"

namespace lyap {

struct Problem {
  std::shared_ptr<const ControlAffineSystem> system;
  Box domain;        // Omega, the region checked and the box the ROA must fit in
  Box input_bounds;  // [u_min, u_max]
  Vec s_star;
  Vec u_star;

  // The system with its own default domain, bounds and equilibrium; validated.
  static Problem Default(std::shared_ptr<const ControlAffineSystem> system);

  int n() const { return system->state_dim(); }
  int m() const { return system->input_dim(); }

  // Throws InputError when: a box has the wrong size, is empty or not finite; s* is not
  // strictly inside Omega; u* is not strictly inside the input box; s* is not an
  // equilibrium (|f(s*) + g(s*) u*| > 1e-9 (1 + |f(s*)|)); or f, g are not finite on a
  // sample grid of Omega (e.g. Omega crosses a singularity of the model).
  void Validate() const;
};

}  // namespace lyap
