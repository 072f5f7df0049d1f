#pragma once
// The dense-grid verifier of the paper (docs/verification.md): V and V' at every point of a regular
// grid over Omega except s*, then the largest sublevel level rho whose set fits Omega and holds no
// violating grid point. Without a grid (spacing = 0) the same check runs on random points only:
// the sampled check, for dimensions where no grid is dense (n > 2).
//
// What "verified" means here: at every checked point s != s* (grid points, `random_points`
// uniform points in Omega, `focus_points` uniform points around {V <= rho}) inside
// {V <= rho}, V(s) > 0 and V'(s) < 0, for the controller exactly as implemented, in double
// precision; "domain_verified" asks the same of all of Omega. It proves NOTHING between those
// points and nothing about the limit s -> s*: a violation narrower than the spacing can be
// missed (docs/verification.md). The sound verifier closes that gap; this one is the paper's
// comparable check.
#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/control/closed_loop.h"
#include "verify/grid/grid.h"

namespace lyap {

struct GridVerifierOptions {
  // Grid spacing in every dimension (the grid includes both faces; the actual spacing,
  // reported, may be a little smaller so that it divides the box). Paper: 0.002 IP,
  // 0.001 PF. 0: no grid, the sampled check (random_points and boundary_points must then be
  // positive).
  double spacing = 0.002;
  // Points evaluated together per thread: large enough for efficient GEMMs, small enough
  // to stay in cache (128 was fastest on this machine: docs/timings.md).
  int block_size = 128;
  // At most this many counterexamples are returned (an even subsample when there are more);
  // the count is always exact.
  int64_t max_counterexamples = 100000;
  // When there are more: keep those of smallest V instead of an even subsample, i.e. the
  // violations that set rho (a loop that grows a certified set learns from them).
  bool lowest_v_counterexamples = false;
  // rho is taken this fraction below the smallest V on the boundary or at a violating
  // point, so that those points lie strictly outside {V <= rho}.
  double rho_relative_margin = 1e-6;
  // The certified levels (rho, rho_outside_ball) are at most this: a level proven elsewhere
  // (the sound verifier's), so that the area reported is the proven region's.
  double max_rho = std::numeric_limits<double>::infinity();
  // Grid points within this distance (max norm) of s* are the equilibrium and skipped.
  double equilibrium_tolerance = 1e-12;
  // Extra check points drawn uniformly in Omega (reproducibly, from random_seed), treated
  // like grid points for violations, the worst values and rho, but not counted in the area:
  // evidence between the grid points at a few per cent of the grid's cost.
  int64_t random_points = 250000;
  uint64_t random_seed = 0;
  // Uniform points on the faces of Omega, for the smallest V on the boundary (rho's cap)
  // where the grid's faces are missing or coarse.
  int64_t boundary_points = 0;
  // Sampled check only: from each face's smallest sampled V, a local search on that face
  // (NLopt's SLSQP, verify/grid/boundary_minimum.h) lowers the boundary minimum, rho's cap,
  // where uniform points miss it. The search can only lower rho.
  bool boundary_searches = true;
  // Uniform points in the estimated bounding box of {V <= rho} (SublevelBoundingBox, after
  // the first pass), where the claim lives when the set is a small part of Omega; a violation
  // among them lowers rho like any other. Not counted in the volume.
  int64_t focus_points = 0;
  // Given points (n x k), checked like the random points (and returned among the
  // counterexamples when they violate), not counted in the volume: a training loop's known
  // counterexamples, so that a coarse check does not pass while they still violate.
  Mat extra_points;
  // Uniform starts in Omega (reproducibly, from random_seed) projected by Gauss-Newton onto the
  // switching set c = g^T grad V = 0 (core/control/switching_points.h); the points reached
  // are checked like extra_points. There V' = a whatever the input, and a violation there
  // sits in a set of codimension m that uniform points do not hit (docs/verification.md).
  // 0: none.
  int64_t switching_starts = 0;
  // The overlooked ball of NLC, ULC and LSNNC-style certificates: violations at points with
  // |s - s*| < overlooked_radius (Euclidean) are not held against the *_outside_ball claim,
  // which is what those methods certify; the plain verdict (verified, rho, ...) always checks
  // the whole domain, ball included. 0: no ball (lyap's own method).
  double overlooked_radius = 0.0;
  // NLC's and ULC's own criterion (their code's check): on the points with
  // overlooked_radius <= |s - s*| <= disc_outer_radius (Euclidean), V >= 0 and V' <= 0 (V
  // itself, not V - V(s*); not strict). Stated beside lyap's verdicts (disc_*), which it does
  // not change. 0: not checked.
  double disc_outer_radius = 0.0;
  // LSNNC's own criterion (discrete time): with step_dt > 0, at every checked point outside
  // the overlooked ball, V > V(s*) and the explicit Euler step s+ = s + step_dt s' decreases V
  // by the rate: V(s+) - V(s) < -step_rate (V(s) - V(s*)). Stated beside lyap's verdicts
  // (step_*), which it does not change; it costs a second evaluation of V per point.
  // 0: not checked.
  double step_dt = 0.0;
  double step_rate = 0.0;
  // Refuse grids larger than this (memory: 8 bytes a point for the area count).
  int64_t max_points = int64_t(1) << 28;
  // Refuse more random, boundary and focus points than this in all (memory: 8 bytes each).
  int64_t max_random_points = int64_t(1) << 28;
  // OpenMP threads; 0 = all.
  int threads = 0;
  // When non-null and raised, Verify stops within a block per thread and throws
  // lyap::Cancelled.
  const std::atomic<bool>* cancel = nullptr;
  // When set, called from one thread about every progress_interval seconds while the points
  // are checked (never for a check shorter than that): points checked, points in all, seconds.
  std::function<void(int64_t checked, int64_t total, double seconds)> progress;
  double progress_interval = 2.0;

  void Validate() const;  // throws InputError naming the bad field
};

// The sampled check (no grid) on `points` uniform points of Omega, with a tenth as many on its
// faces and in the focus box and a hundredth as many switching-set starts, from the stream
// `seed`: what lyap uses beyond 2 states.
void UseSampledCheck(GridVerifierOptions& options, int64_t points, uint64_t seed);

struct GridVerificationSummary {
  std::string verifier = "grid";  // "grid", or "sampled" without a grid
  Vec spacing;                    // actual spacing per dimension (empty: no grid)
  Eigen::VectorXi points_per_dim;
  int64_t points_checked = 0;               // grid points other than s*
  int64_t random_points_checked = 0;        // uniform points in Omega (see GridVerifierOptions)
  int64_t boundary_points_checked = 0;      // uniform points on the faces of Omega
  int64_t boundary_search_evaluations = 0;  // of V by the faces' local searches (sampled)
  int64_t focus_points_checked = 0;         // uniform points in focus_box
  int64_t extra_points_checked = 0;         // GridVerifierOptions::extra_points
  int64_t switching_starts = 0;             // GridVerifierOptions::switching_starts
  int64_t switching_points_checked = 0;     // the points they reached on the switching set
  Box focus_box;                            // estimated bounding box of {V <= first-pass rho}
  bool equilibrium_on_grid = false;         // s* was a grid point (and skipped)

  int64_t violations = 0;  // points with V' >= 0 or V <= 0 (or non-finite)
  int64_t vdot_violations = 0;
  int64_t v_violations = 0;
  double max_vdot = -1e300;  // over points other than s*
  Vec argmax_vdot;
  double min_v = 1e300;  // over points other than s*
  Vec argmin_v;
  double min_v_boundary = 1e300;  // over the grid points on the faces of Omega
  Vec argmin_v_boundary;
  double min_v_violation = 1e300;  // smallest V at a violating point
  Mat counterexamples;  // n x k, k <= max_counterexamples (ball and extra_points included)
  double overlooked_radius = 0.0;  // GridVerifierOptions::overlooked_radius
  int64_t ball_violations = 0;
  // V(s*): the conditions are V > V(s*) and V' < 0 (V - V(s*) is the Lyapunov function), and
  // rho > V(s*). 0 for the SOS and quadratic CLFs.
  double v_star = 0.0;  // violating points inside the overlooked ball

  double rho = 0.0;        // certified level (0 when none)
  int64_t roa_points = 0;  // grid points with V <= rho
  // roa_points x cell volume (area in 2-D); without a grid, roa_volume_sampled.
  double roa_area = 0.0;
  double roa_area_contour = -1.0;  // 2-D only: marching squares + shoelace; -1 otherwise
  // From the random points (any dimension): share with V <= rho times vol(Omega), with a
  // 95 % Wilson confidence interval; -1 when there are no random points.
  double roa_volume_sampled = -1.0;
  double roa_volume_ci_lo = -1.0, roa_volume_ci_hi = -1.0;
  double roa_fraction = 0.0;  // of Omega's volume
  // The ROA claim: rho > 0, {V <= rho} holds grid points besides s*, and no checked point
  // inside it violates (true by construction of rho), whatever happens outside it.
  bool verified = false;
  // verified, and no violation at any checked point of Omega: the paper's success criterion.
  bool domain_verified = false;
  // The same claims with the overlooked ball left unchecked, as NLC-style methods state
  // them; equal to the plain ones when there is no ball. verified_outside_ball && !verified:
  // the certificate holds only because of its hole.
  double rho_outside_ball = 0.0;
  double roa_area_outside_ball = 0.0;
  bool verified_outside_ball = false;
  bool domain_verified_outside_ball = false;
  // The disc criterion (GridVerifierOptions::disc_outer_radius > 0): the checked points in the
  // annulus, those that violate it, the verdict (points checked, none violating) and up to
  // max_counterexamples of the violations (an even subsample), for a loop that trains on it.
  double disc_outer_radius = 0.0;
  int64_t disc_points = 0, disc_violations = 0;
  bool disc_verified = false;
  Mat disc_counterexamples;
  // The discrete-time criterion (GridVerifierOptions::step_dt > 0): its violations outside
  // the ball, the largest V(s+) - V(s) + rate (V(s) - V(s*)) over the checked points, the
  // verdict on the whole domain (LSNNC's: no violating point), the largest sublevel level in
  // Omega without a violating point and its size (as roa_area), and the violations.
  double step_dt = 0.0, step_rate = 0.0;
  int64_t step_violations = 0;
  double max_step_change = -1e300;
  bool step_domain_verified = false;
  double step_rho = 0.0, step_roa_area = 0.0;
  bool step_verified = false;  // step_rho > V(s*) and {V <= step_rho} holds checked points
  Mat step_counterexamples;

  double seconds = 0.0;
  int threads = 0;

  std::string BriefReport() const;
};

// A verdict in the method's own terms: the criterion its options asked for, NLC's disc
// (disc_outer_radius > 0), LSNNC's Euler step (step_dt > 0), else lyap's whole domain outside
// the overlooked ball. The one rule behind the baselines' stop rule, their progress counts and
// the benchmark's success.
struct OwnCriterionVerdict {
  const char* name;  // "disc", "step" or "domain"
  bool met;
  int64_t violations;
  double rho, area;  // the level and size it certifies (for the disc: the claim's outside the ball)
  const Mat& counterexamples;
};
OwnCriterionVerdict OwnCriterion(const GridVerificationSummary& s);

// What a verdict's levels are computed from, kept by Verify on request so that the verdict
// can be restated at a lower level without evaluating the points again (the trainer caps
// it at the level the sound verifier proved): V at every grid point and random point.
struct GridLevelData {
  std::optional<Grid> grid;
  std::vector<double> V_grid;              // grid points, in grid order
  std::vector<double> random_V;            // the random points
  double min_v_violation_outside = 1e300;  // outside the overlooked ball
  double min_v_step_violation = 1e300;     // the discrete-time criterion's, outside the ball
  double volume = 0.0;                     // of Omega
  int state_dim = 0;
};

class GridVerifier {
 public:
  explicit GridVerifier(GridVerifierOptions options);
  // With `kept`, also what LowerLevel needs (8 bytes a point).
  GridVerificationSummary Verify(const ClosedLoop& loop, GridLevelData* kept = nullptr) const;
  // Throws InputError when a check of `domain` would need more memory than this process has
  // available (core/base/memory.h), as Verify does before it starts: for a caller about to
  // spend minutes before its first check.
  void RequireMemory(const Box& domain) const;
  // Restates `summary` (from Verify with `data`) with its certified levels at most max_rho:
  // rho, the areas, the volumes and the claims, as Verify with options().max_rho = max_rho
  // would have; the violations and worst values are unchanged.
  void LowerLevel(const GridLevelData& data, double max_rho,
                  GridVerificationSummary& summary) const;
  const GridVerifierOptions& options() const { return options_; }

 private:
  // Sets the level-dependent fields of `out` from `data` and out's point statistics.
  void StateLevels(const GridLevelData& data, double max_rho, GridVerificationSummary& out) const;

  GridVerifierOptions options_;
};

}  // namespace lyap
