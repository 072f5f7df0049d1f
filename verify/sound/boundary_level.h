#pragma once
// rho proven, not taken from a grid: a rigorous lower bound of min V over
// the boundary of Omega by branch and bound on its faces (each an (n-1)-dimensional box),
// with the same outward-rounded enclosures of V as the box prover (natural intersected with
// the mean-value form), raised where V lies above a known quadratic (Clf::QuadraticMinorant:
// QuadraticClf::LowerBoundAlong the face's normal). Then V > rho on the boundary for every rho
// below that bound, so
// {V <= rho} ∩ Omega cannot be left through the boundary. Boxes of smallest bound are refined
// first, in batches evaluated on all threads; the result does not depend on the thread count.
#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>

#include "core/control/closed_loop.h"

namespace lyap {

// The relative gap lyap uses beyond two states (lyap train's quick check, lyap verify's
// default there): in five-dimensional faces the last digits of min V cost minutes, and the
// SOS CLF's prior bounds V within this gap (quadrotor2d: 0.25 from the prior against a
// boundary minimum of 0.2502). Looser costs level: at 0.02 hcw's proof fell 2 % short of its
// sampled level.
inline constexpr double kHighDimensionalBoundaryGap = 1e-3;

struct BoundaryLevelOptions {
  // Stop refining a face box once its lower bound is within this relative gap of the best
  // point value found (or above the wanted level): the bound is then min V (1 - gap) or better.
  double relative_gap = 1e-7;
  int64_t max_boxes = 2'000'000;
  // Per face dimension, fewer where 2n faces of initial_cells^(n-1) cells would exceed a
  // quarter of max_boxes (n > 3).
  int initial_cells = 16;
  int threads = 0;  // OpenMP threads, 0 = all
  // Wall-clock limit, seconds: beyond it the refinement stops and the bound is the smallest
  // over the boxes still open (rigorous, only lower).
  double max_seconds = std::numeric_limits<double>::infinity();
  // Called after every batch (boxes evaluated so far, the lower bound so far, seconds).
  std::function<void(int64_t boxes, double lower_bound, double seconds)> progress;
  // When non-null and raised, the refinement stops after the batch and throws lyap::Cancelled.
  const std::atomic<bool>* cancel = nullptr;
};

struct BoundaryLevel {
  double lower_bound = 0.0;  // V >= lower_bound on the whole boundary (rigorous)
  double upper_bound = 0.0;  // V at a boundary point found (the minimum is in between)
  Vec argmin;                // that point
  double rho = 0.0;          // the level proven: the largest double below lower_bound and <= wanted
  int64_t boxes = 0;
  bool box_limit_reached = false;
  bool time_limit_reached = false;
};

// rho_wanted <= 0: no cap (the whole gap to min V is closed). Throws InputError on a bad option.
BoundaryLevel ProveBoundaryLevel(const ClosedLoop& loop, double rho_wanted,
                                 const BoundaryLevelOptions& options = {});

}  // namespace lyap
