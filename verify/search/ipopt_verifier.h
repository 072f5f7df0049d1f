#pragma once
// The solver verifier (docs/verification.md): many local Ipopt solves that
// maximise V' and minimise V over the region, seeded from the grid cells with the largest V'
// (smallest V) plus quasi-random starts. Each solve uses exact first derivatives of V' and V
// in s (forward-mode AD through V's Hessian, f, g and the controller) and Ipopt's
// limited-memory Hessian approximation.
//
// What it establishes: the local optima it reports, with their values. A maximum of V' >= 0
// (or a minimum of V <= 0) is a true violation at that point, found between grid points if
// need be. Finding none is NOT a proof: local solves can miss the global maximum. Nothing is
// claimed inside ||s - s*|| < exclusion_radius, where V' -> 0 (V'(s*) = 0 is the maximum of a
// valid CLF). The controller's clip and saturation are non-smooth: the gradient takes the
// branch of the current value, so a solve can stall on a kink; that shows in its status.
#include <cstdint>
#include <string>
#include <vector>

#include "core/control/closed_loop.h"

namespace lyap {

struct IpoptVerifierOptions {
  // Starts from the seed grid for the V' search: half the `grid_starts` points with the
  // largest V' (the grid's worst), half with the largest V'/V (scale-free: next to s*, V'
  // vanishes for any CLF, and raw values alone would start every solve there); for the V
  // search, the `grid_starts` points with the smallest V/|s - s*|^2.
  int grid_starts = 32;
  // Quasi-random (Halton) starts added to each search.
  int random_starts = 32;
  // Spacing of the seed grid; 0 = 1/100 of the region's largest side.
  double seed_spacing = 0.0;
  // When that grid would hold more than seed_points points (n > 2 at the default spacing),
  // the seeds are seed_points uniform points instead: of Omega, or with rho > 0 of the
  // estimated bounding box of {V <= rho} (SublevelBoundingBox), with the neighbourhood's "cell"
  // that box's side over seed_points^(1/n).
  int64_t seed_points = int64_t(1) << 17;
  // Bound each solve to its start's neighbourhood (start +- neighbourhood_cells seed cells,
  // within the region) rather than the whole region.
  bool local_boxes = true;
  int neighbourhood_cells = 2;
  // Solves stay outside this ball around s*.
  double exclusion_radius = 1e-3;
  // With step_dt > 0 a third search, for LSNNC's discrete-time criterion: maxima of
  // V(s + step_dt s') - V(s) + step_rate (V(s) - V(s*)), seeded from the grid's largest values
  // (grid_starts of them) and the random starts, over all of Omega whatever rho (the criterion
  // is the whole domain's). A maximum >= 0 violates it.
  double step_dt = 0.0;
  double step_rate = 0.0;
  double tolerance = 1e-8;   // Ipopt's tol
  int max_iterations = 100;  // Ipopt's max_iter per solve
  bool print = false;        // Ipopt's own output

  void Validate() const;  // throws InputError naming the bad field
};

struct LocalOptimum {
  std::string objective;  // "max_vdot", "min_v" or "max_step_change"
  Vec start;
  Vec location;
  double value = 0.0;  // the objective at location
  std::string status;  // Ipopt's return status
  int iterations = 0;
  double seconds = 0.0;
  bool feasible = false;  // location satisfies the region and exclusion constraints
  // feasible and V' >= 0 (max_vdot), V <= V(s*) (min_v) or the step change >= 0
  bool violates = false;
};

struct IpoptVerificationSummary {
  std::string verifier = "ipopt";
  double rho = 0.0;  // > 0: the region was {V <= rho} within Omega; else all of Omega
  std::vector<LocalOptimum> optima;
  double max_vdot = -1e300;  // best feasible maximum of V'
  Vec argmax_vdot;
  double min_v = 1e300;  // best feasible minimum of V
  Vec argmin_v;
  // The discrete-time search (IpoptVerifierOptions::step_dt > 0): the largest step change
  // found and whether it violates; violation_found stays lyap's continuous-time verdict.
  double max_step_change = -1e300;
  Vec argmax_step_change;
  bool step_violation_found = false;
  int solves = 0;
  int failed_solves = 0;    // Ipopt ended with an error status or an infeasible point
  int64_t evaluations = 0;  // V' / V evaluations (with gradients) by all solves
  int64_t seed_points = 0;  // grid points evaluated to choose starts
  bool violation_found = false;
  double seconds = 0.0;

  std::string BriefReport() const;
};

class IpoptVerifier {
 public:
  explicit IpoptVerifier(IpoptVerifierOptions options);
  // rho > 0 restricts the search to {V <= rho} (a constraint of every solve).
  IpoptVerificationSummary Verify(const ClosedLoop& loop, double rho = 0.0) const;

 private:
  IpoptVerifierOptions options_;
};

// The smallest of: V at the columns of `violations` (states that violate the decrease or lie
// where it fails; their V counts whatever their V'), and V at the local minima of V subject to
// V' >= 0 (exactly, at the point returned) that Ipopt finds from each of them over all of
// Omega outside the exclusion ball. That is the bottom of the violating regions they lie in,
// as far as local search finds it; infinity when there are no columns. For lowering a refuted
// level below its counterexamples (train/train_and_certify.cc).
double LowestViolatingV(const ClosedLoop& loop, const Mat& violations,
                        const IpoptVerifierOptions& options);

}  // namespace lyap
