#pragma once
// The largest sublevel level rho (docs/verification.md): {V <= rho} inside Omega, i.e. rho below
// the minimum of V on the boundary of Omega (found with NLopt on every face), and no violation
// inside {V <= rho} according to the solver verifier (Ipopt), by bisection on rho: a level
// whose search finds a violation is too high, one whose search finds none is kept, until the
// bracket is within rho_tolerance (relative). As good as the solver's searches: not a proof.
#include <string>

#include "core/control/closed_loop.h"
#include "verify/grid/boundary_minimum.h"
#include "verify/search/ipopt_verifier.h"

namespace lyap {

struct LevelSetOptions {
  // NLopt local solves (LD_SLSQP, bounded to the face) per face of Omega, started from the
  // face's grid points of smallest V (grid of `face_points` per side).
  int starts_per_face = 4;
  int face_points = 201;
  FaceSearchOptions face_search;  // each local solve's tolerance and evaluation cap
  // rho is taken this fraction below the limiting V (boundary minimum or a violation).
  double relative_margin = 1e-6;
  // Bisection: stop when (hi - lo) <= rho_tolerance * hi, or after max_rounds searches.
  double rho_tolerance = 1e-4;
  int max_rounds = 30;
  IpoptVerifierOptions solver;

  void Validate() const;
};

struct LevelSetSummary {
  double boundary_min_v = 0.0;  // min of V on the boundary of Omega (NLopt)
  Vec argmin_boundary;
  double rho = 0.0;             // the highest level whose search found no violation
  double rho_upper = 0.0;       // the lowest level whose search found one (or the cap)
  int rounds = 0;               // solver searches run
  bool violation_free = false;  // the search at rho found no violation inside {V <= rho}
  int64_t evaluations = 0;      // NLopt evaluations of V
  double seconds = 0.0;
  std::string BriefReport() const;
};

// The minimum of V over the boundary of the box Omega (every face), by NLopt; also where.
double MinimumOfVOnBoundary(const ClosedLoop& loop, const LevelSetOptions& options, Vec* argmin,
                            int64_t* evaluations = nullptr);

// rho as described above, below `rho_cap` if positive (e.g. the grid's rho) and below the
// boundary minimum.
LevelSetSummary FindLevelSet(const ClosedLoop& loop, const LevelSetOptions& options,
                             double rho_cap = 0.0);

}  // namespace lyap
