#pragma once
// Local minimisation of V on one face of the box Omega (NLopt's SLSQP, bounded to the face),
// shared by the sampled check, which polishes its smallest sampled boundary values with it
// (verify/grid/grid_verifier.h), and the level-set bisection's boundary minimum
// (verify/search/level_set.h). A local search: its minimum is an upper bound of min V on the
// face, never a lower one.
#include <cstdint>

#include "core/control/closed_loop.h"

namespace lyap {

struct FaceSearchOptions {
  double xtol_rel = 1e-12;    // NLopt's stopping tolerance on s
  int max_evaluations = 500;  // of V and its gradient
};

// The face of `domain` that `s` lies on: 2 i for s_i = lo_i, 2 i + 1 for s_i = hi_i (the first
// such i); -1 if none.
int FaceOf(const Box& domain, const double* s);

// SLSQP on the face `face` (FaceOf's numbering) from `start` (on that face): the point it
// reached, clamped into the face; its evaluations are added to `evaluations`.
Vec LocalMinimumOnFace(const ClosedLoop& loop, int face, const Vec& start,
                       const FaceSearchOptions& options, int64_t& evaluations);

}  // namespace lyap
