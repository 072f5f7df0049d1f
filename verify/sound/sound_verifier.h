#pragma once
// The box prover of the sound verifier (docs/verification.md, sound verification): V' < 0 on
// {V <= rho} ∩ Omega outside the cube C_R = {|s - s*|_inf <= R} around s*, proven with
// outward-rounded interval enclosures (ClosedLoop::EncloseBox: natural extension intersected
// with the mean-value form) and, for the CLF controller, the exact structured supremum of its
// V' over the box's [a] x [c], then over slices of [c] (verify/sound/structured_sup.h); other
// controllers use the enclosure of V' itself.
//
// Adaptive bisection from a grid of cells: a box is dropped when V > rho on all of it or it
// lies inside C_R, proven when the supremum of V' over it is < 0, and halved otherwise in the
// one dimension where its width times the slope of V' (and of V, where V straddles rho) is
// largest, down to min_half_width: two children per split in any dimension, not 2^n. A box
// still undecided there is reported as failed with V' at its centre, so a true counterexample
// (V'(centre) >= 0 inside {V <= rho}) is told from looseness. An undecided box whose centre
// is already such a counterexample fails at once.
//
// Every leaf is recorded by its cell and its path of halvings, so the proof can be replayed
// (ReplayProof): each leaf's verdict recomputed, and the leaves checked to tile Omega.
// rho on the boundary and the part inside C_R are proven elsewhere (verify/sound/boundary_level.h,
// verify/sound/local_certificate.h); verify/sound/sound_certificate.h puts the three together.
#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/control/closed_loop.h"

namespace lyap {

struct SoundProgress {
  // The decrease proof's box levels, or the boundary level's refinement (boxes and
  // boundary_bound only).
  enum class Phase { kDecrease, kBoundary } phase = Phase::kDecrease;
  double boundary_bound = 0.0;  // kBoundary: the lower bound of V on the boundary so far
  int depth = 0;                // bisection depth of the level just evaluated
  int64_t level_boxes = 0;      // boxes in it
  int64_t boxes = 0;            // evaluated so far
  int64_t failed = 0;           // failed leaves so far
  double seconds = 0.0;         // since the proof started
};

// The box limit lyap uses beyond two states (lyap train's quick check, lyap verify's
// default there): the default cart-pole model and the quadrotor's quadratic prior take 2.6
// and 3.2 million boxes, cart-pole variants 4.4 to 5.0 million (docs/systems.md), the cart-pole
// ones in under half a minute on 2 cores. Failing 6-D proofs of the quadrotor's block-power
// models: the p = 12 one reached verify's 600 s limit after 9.79 million boxes (621 MB), the
// p = 4 one this limit after 7.05 million boxes in 136 s (docs/verification.md).
inline constexpr int64_t kHighDimensionalMaxBoxes = 10'000'000;

struct SoundVerifierOptions {
  double ball_radius = 1e-4;     // R: boxes inside the cube C_R are left to the local certificate
  double min_half_width = 1e-7;  // boxes are not split below this half-width
  // Initial cells per dimension; 0: the largest k <= 16 with k^n <= 256 (16 in 2-D, 4 in 4-D,
  // 2 in 6-D), since the halving rule refines only where it must.
  int initial_cells = 0;
  // Evaluated boxes; beyond it the run stops, unproven. 2e6 bounds a failing 2-D run to a
  // minute or two on 2 cores and ~0.6 GB (the 2-D certificates take ~1e4).
  int64_t max_boxes = 2'000'000;
  bool mean_value = true;  // intersect with the mean-value form (false: natural only)
  // Where the mean-value forms leave a box undecided, narrow V, a and c (and the slices'
  // a - lambda . c) by their second-order forms too (ClosedLoop::NarrowBySecondOrder; needs
  // mean_value, n <= 6 and a V with third derivatives: the SOS and quadratic CLFs). Off by
  // default: on the cart-pole's seed-12 model it took 2.6 times fewer boxes and 9 % more time
  // (docs/verification.md), each undecided box costing 3 to 5 mean-value enclosures.
  bool second_order = false;
  // CLF controller: bound V' on slices of the box's [c] as well as on its rectangle
  // (ClfVdotUpperBoundOnBox, verify/sound/structured_sup.h; needs mean_value). On the cart-pole's
  // quadratic prior it cut a proof from 41 million boxes to 0.7 million (docs/verification.md).
  bool slices = true;
  // Keep every leaf (cell, path, verdict) in the summary, for `--boxes` and a replay; a
  // check that only needs the verdict saves the memory (about 100 bytes a leaf).
  bool record_leaves = true;
  // When a limit stops the proof: keep up to this many of the boxes still open, evenly spread
  // over them, with V and V' at their centres (SoundVerificationSummary::open): where a proof
  // that does not finish is stuck. 0: none.
  int64_t open_boxes = 0;
  int threads = 0;  // OpenMP threads, 0 = all
  // Wall-clock limit of one proof, seconds: beyond it the run stops within 64 boxes per
  // thread, unproven (time_limit_reached). CertifySound shares it among its level rounds.
  double max_seconds = std::numeric_limits<double>::infinity();
  // Called after each level of boxes (a level holds every box of one bisection depth).
  std::function<void(const SoundProgress&)> progress;
  // When it becomes true the proof stops before its next level of boxes and throws
  // lyap::Cancelled (SIGINT during `lyap train`'s quick check).
  const std::atomic<bool>* cancel = nullptr;
  void Validate() const;  // throws InputError
};

struct FailedBox {
  Vec lo, hi;
  Vec centre;
  double vdot_centre;   // V' of the implemented loop at the centre
  double v_lo;          // the lower bound of V on the box
  bool counterexample;  // V'(centre) >= 0 with the centre inside {V <= rho}: a true counterexample
};

// A box still undecided when a limit stopped the proof.
struct OpenBox {
  Vec lo, hi;
  double v_centre;     // V at the centre
  double vdot_centre;  // V' of the implemented loop at the centre
};

// A leaf of the bisection: initial cell, halvings taken (one byte each: 2 j for the lower
// half of dimension j, 2 j + 1 for the upper), what was shown on it, and the bound that
// showed it.
struct ProofLeaf {
  enum class Verdict : uint8_t { kProven, kOutside, kBall, kFailed };
  int64_t cell = 0;
  std::string path;
  Verdict verdict = Verdict::kFailed;
  double bound = 0.0;  // proven: sup V' < bound < 0; outside: V >= bound > rho
};

struct SoundVerificationSummary {
  bool proven = false;  // every box of {V <= rho} outside C_R proven, within max_boxes
  double rho = 0.0;
  double ball_radius = 0.0;
  std::string vdot_bound;  // "structured (CLF controller)" or "interval enclosure of V'"
  int64_t boxes = 0;       // evaluated
  int64_t proven_leaves = 0, outside_leaves = 0, ball_leaves = 0;
  double delta = 0.0;  // V' <= -delta on the proven part (the largest upper bound, negated)
  double smallest_half_width = 0.0;  // of a proven leaf
  std::vector<FailedBox> failed;
  int64_t counterexamples = 0;  // failed boxes that are true counterexamples
  bool box_limit_reached = false;
  bool time_limit_reached = false;  // max_seconds ran out first
  // The next level of boxes would not fit in the memory left (AvailableMemoryBytes,
  // core/base/memory.h; about 105 bytes a stored box, measured: docs/verification.md).
  bool memory_limit_reached = false;
  std::vector<ProofLeaf> leaves;  // empty unless SoundVerifierOptions::record_leaves
  // A sample of the boxes open at a stop by a limit (SoundVerifierOptions::open_boxes).
  std::vector<OpenBox> open;
  // Boxes of each depth whose evaluation completed, from depth 0: how fast the undecided
  // part grows tells whether a larger budget could finish the proof.
  std::vector<int64_t> level_boxes;
  int initial_cells = 0;  // per dimension, as resolved from the options
  double seconds = 0.0;
};

// For a proof stopped at its box, time or memory limit: "boxes per depth at the stop: A at
// depth d, then B (xr)" from the last two completed depths; "" for a proof that ran to its
// end or completed fewer depths. A proof ends only once this ratio falls well below 1; near
// 2 the undecided boxes are all split again.
std::string LevelGrowthText(const SoundVerificationSummary& summary);

// The initial cells per dimension the options give in n dimensions.
int InitialCells(const SoundVerifierOptions& options, int n);

// Throws InputError when rho is not positive and finite, the state has more than 8
// dimensions, or the controller has neither the structured bound (the CLF controller, one
// input) nor Controller::ComputeBox.
SoundVerificationSummary ProveDecrease(const ClosedLoop& loop, double rho,
                                       const SoundVerifierOptions& options);

struct ReplaySummary {
  bool valid = false;
  int64_t leaves = 0, rechecked = 0;
  std::string problem;  // the first reason it is not valid
};
// Re-checks a recorded proof: every leaf's verdict recomputed with the same enclosures (a
// proven leaf's sup V' < 0, an outside leaf's V > rho, a ball leaf inside C_R; no failed
// leaves), and the leaves tile Omega exactly (a complete, prefix-free set of paths per cell).
ReplaySummary ReplayProof(const ClosedLoop& loop, double rho, const SoundVerifierOptions& options,
                          const std::vector<ProofLeaf>& leaves);

}  // namespace lyap
