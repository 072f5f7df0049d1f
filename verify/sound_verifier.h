#pragma once
// The box prover of the sound verifier (issue 6; ../shared/docs/soundness.md §2), first
// slice: V' < 0 on {V <= rho} ∩ Omega outside the ball B_R around s*, proven with
// outward-rounded interval enclosures (ClosedLoop::EncloseBox, natural extension) and the
// exact structured supremum of the CLF controller's V' (verify/structured_sup.h).
//
// Adaptive bisection from a grid of cells: a box is dropped when V > rho on all of it or it
// lies inside B_R, proven when the supremum of V' over it is < 0, and split into 2^n children
// otherwise, down to min_half_width; a box still undecided there is reported as failed with
// V' at its centre, so a true counterexample (V'(centre) >= 0) is told from looseness.
//
// Not yet: rho proven on the boundary, the local (sector) certificate inside B_R, the
// mean-value form; until then this proves only the part it states.
#include <cstdint>
#include <vector>

#include "core/closed_loop.h"

namespace lyap {

struct SoundVerifierOptions {
  double ball_radius = 1e-4;       // R: boxes inside B_R are left to the local certificate
  double min_half_width = 1e-7;    // boxes are not split below this half-width
  int initial_cells = 16;          // per dimension
  int64_t max_boxes = 20'000'000;  // evaluated boxes; beyond it the run stops, unproven
  int threads = 0;                 // OpenMP threads, 0 = all
  void Validate() const;           // throws InputError
};

struct FailedBox {
  Vec lo, hi;
  Vec centre;
  double vdot_centre;  // V' of the implemented loop at the centre: >= 0 is a counterexample
};

struct SoundVerificationSummary {
  bool proven = false;          // every box of {V <= rho} outside B_R proven, within max_boxes
  double rho = 0.0;
  double ball_radius = 0.0;
  int64_t boxes = 0;            // evaluated
  int64_t proven_leaves = 0, outside_leaves = 0, ball_leaves = 0;
  double delta = 0.0;           // V' <= -delta on the proven part (the largest upper bound, negated)
  std::vector<FailedBox> failed;
  int64_t counterexamples = 0;  // failed boxes whose centre has V' >= 0
  bool box_limit_reached = false;
  double seconds = 0.0;
};

// Throws InputError unless the controller is the CLF-based one with one input, or rho is not
// positive and finite.
SoundVerificationSummary ProveDecrease(const ClosedLoop& loop, double rho, const SoundVerifierOptions& options);

}  // namespace lyap
