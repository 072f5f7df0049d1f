#include "verify/grid/grid_verifier.h"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "core/base/error.h"
#include "core/base/threads.h"
#include "core/math/random_points.h"
#include "verify/grid/contour_area.h"

namespace lyap {

void GridVerifierOptions::Validate() const {
  if (!std::isfinite(spacing) || !(spacing > 0.0))
    throw InputError(StrCat("grid verifier: spacing = ", spacing, " must be positive"));
  if (!std::isfinite(overlooked_radius) || overlooked_radius < 0.0)
    throw InputError(
        StrCat("grid verifier: overlooked_radius = ", overlooked_radius, " must be >= 0"));
  if (block_size < 1 || block_size > 1 << 16)
    throw InputError(StrCat("grid verifier: block_size = ", block_size, " must be in [1, 65536]"));
  if (max_counterexamples < 0) throw InputError("grid verifier: max_counterexamples must be >= 0");
  if (!(rho_relative_margin >= 0.0 && rho_relative_margin < 1.0))
    throw InputError("grid verifier: rho_relative_margin must be in [0, 1)");
  if (!(equilibrium_tolerance >= 0.0))
    throw InputError("grid verifier: equilibrium_tolerance must be >= 0");
  ValidateThreads(threads, "grid verifier");
  if (random_points < 0) throw InputError("grid verifier: random_points must be >= 0");
}

GridVerifier::GridVerifier(GridVerifierOptions options) : options_(std::move(options)) {
  options_.Validate();
}

namespace {

// Per-block partial results, merged in block order so the summary does not depend on the
// number of threads.
struct BlockStats {
  int64_t vdot_violations = 0, v_violations = 0, violations = 0;
  std::vector<double> random_V;  // V at this block's random points (for the sampled volume)
  double max_vdot = -1e300, min_v = 1e300, min_v_boundary = 1e300, min_v_violation = 1e300;
  int64_t ball_violations = 0;
  double min_v_violation_outside = 1e300;  // at violating points outside the overlooked ball
  int64_t argmax_vdot = -1, argmin_v = -1, argmin_v_boundary = -1;
  std::vector<int64_t> violating;
  bool equilibrium = false;
};

// Point `index` of the check set: grid points first, then the random points, each drawn
// from its own index (splitmix64), so any thread can produce any point reproducibly.
class CheckPoints {
 public:
  CheckPoints(const Grid& grid, int64_t random_points, uint64_t seed)
      : grid_(grid), random_(random_points), seed_(seed) {}
  int64_t size() const { return grid_.size() + random_; }
  bool is_grid(int64_t index) const { return index < grid_.size(); }
  // Points first .. first+count-1 into S's columns; on_boundary for grid points on a face.
  void Fill(int64_t first, int count, Mat& S, uint8_t* on_boundary) const {
    const int grid_count = static_cast<int>(std::clamp<int64_t>(grid_.size() - first, 0, count));
    if (grid_count > 0) grid_.Points(first, grid_count, S.data(), on_boundary);
    for (int c = grid_count; c < count; ++c) {
      Point(first + c, S.col(c).data());
      on_boundary[c] = false;
    }
  }
  void Point(int64_t index, double* s) const {
    if (is_grid(index)) return grid_.Point(index, s);
    UniformPointInBox(grid_.box(), seed_, index, s);
  }

 private:
  const Grid& grid_;
  int64_t random_;
  uint64_t seed_;
};

}  // namespace

GridVerificationSummary GridVerifier::Verify(const ClosedLoop& loop) const {
  const auto start = std::chrono::steady_clock::now();
  const Problem& problem = loop.problem();
  const Grid grid(problem.domain, options_.spacing, options_.max_points);
  const int n = grid.dim();
  const int B = options_.block_size;
  const CheckPoints points(grid, options_.random_points, options_.random_seed);
  const int64_t total = points.size();
  const int64_t num_blocks = (total + B - 1) / B;
  std::vector<double> V_all(grid.size());  // for the area: grid points only
  std::vector<BlockStats> stats(num_blocks);
  const int threads = ResolveThreads(options_.threads);
  const double ball2 = options_.overlooked_radius * options_.overlooked_radius;
  const double v_star = loop.VAtEquilibrium();

#pragma omp parallel num_threads(threads)
  {
    ClosedLoop::Workspace ws = loop.CreateWorkspace(B);
    Mat S(n, B);
    Vec V(B), V_dot(B);
    std::vector<uint8_t> boundary_flags(B);
    uint8_t* on_boundary = boundary_flags.data();
#pragma omp for schedule(dynamic, 16)
    for (int64_t blk = 0; blk < num_blocks; ++blk) {
      if (options_.cancel && options_.cancel->load(std::memory_order_relaxed)) continue;
      const int64_t first = blk * B;
      const int count = static_cast<int>(std::min<int64_t>(B, total - first));
      points.Fill(first, count, S, on_boundary);
      loop.EvaluateBlock(S.leftCols(count), V.head(count), V_dot.head(count), ws);
      BlockStats& st = stats[blk];
      for (int c = 0; c < count; ++c) {
        const int64_t idx = first + c;
        const bool on_grid = points.is_grid(idx);
        if (on_grid)
          V_all[idx] = V[c];
        else
          st.random_V.push_back(V[c]);
        if ((S.col(c) - problem.s_star).cwiseAbs().maxCoeff() <= options_.equilibrium_tolerance) {
          st.equilibrium |= on_grid;
          if (on_grid) V_all[idx] = 0.0;  // V(s*) = 0 by construction; s* is not checked
          continue;
        }
        // NaN counts as the worst value: V' = +inf, V = -inf.
        const double inf = std::numeric_limits<double>::infinity();
        const double vd = std::isnan(V_dot[c]) ? inf : V_dot[c];
        const double v = std::isnan(V[c]) ? -inf : V[c];
        const bool bad_vdot = !(vd < 0.0);
        const bool bad_v = !(v > v_star);
        if (st.argmax_vdot < 0 || vd > st.max_vdot) st.max_vdot = vd, st.argmax_vdot = idx;
        if (st.argmin_v < 0 || v < st.min_v) st.min_v = v, st.argmin_v = idx;
        if (on_boundary[c] && (st.argmin_v_boundary < 0 || v < st.min_v_boundary))
          st.min_v_boundary = v, st.argmin_v_boundary = idx;
        if (bad_vdot || bad_v) {
          ++st.violations;
          st.vdot_violations += bad_vdot;
          st.v_violations += bad_v;
          st.min_v_violation = std::min(st.min_v_violation, v);
          st.violating.push_back(idx);
          if (ball2 > 0.0 && (S.col(c) - problem.s_star).squaredNorm() < ball2)
            ++st.ball_violations;
          else
            st.min_v_violation_outside = std::min(st.min_v_violation_outside, v);
        }
      }
    }
  }

  if (options_.cancel && options_.cancel->load()) throw Cancelled();

  GridVerificationSummary out;
  out.spacing = grid.spacing();
  out.points_per_dim = grid.points_per_dim();
  out.threads = threads;
  int64_t argmax = -1, argmin = -1, argmin_b = -1, total_violations = 0;
  double min_v_violation_outside = 1e300;
  for (const BlockStats& st : stats) {
    out.equilibrium_on_grid |= st.equilibrium;
    out.violations += st.violations;
    out.vdot_violations += st.vdot_violations;
    out.v_violations += st.v_violations;
    if (st.argmax_vdot >= 0 && (argmax < 0 || st.max_vdot > out.max_vdot))
      out.max_vdot = st.max_vdot, argmax = st.argmax_vdot;
    if (st.argmin_v >= 0 && (argmin < 0 || st.min_v < out.min_v))
      out.min_v = st.min_v, argmin = st.argmin_v;
    if (st.argmin_v_boundary >= 0 && (argmin_b < 0 || st.min_v_boundary < out.min_v_boundary))
      out.min_v_boundary = st.min_v_boundary, argmin_b = st.argmin_v_boundary;
    out.min_v_violation = std::fmin(out.min_v_violation, st.min_v_violation);
    out.ball_violations += st.ball_violations;
    min_v_violation_outside = std::fmin(min_v_violation_outside, st.min_v_violation_outside);
  }
  out.overlooked_radius = options_.overlooked_radius;
  out.v_star = v_star;
  out.points_checked = grid.size() - (out.equilibrium_on_grid ? 1 : 0);
  out.random_points_checked = options_.random_points;
  auto point = [&](int64_t idx) {
    Vec s(n);
    if (idx >= 0) points.Point(idx, s.data());
    return s;
  };
  out.argmax_vdot = point(argmax);
  out.argmin_v = point(argmin);
  out.argmin_v_boundary = point(argmin_b);

  // Counterexamples: all, or an even subsample, in grid order.
  total_violations = out.violations;
  const int64_t keep = std::min(total_violations, options_.max_counterexamples);
  out.counterexamples.resize(n, keep);
  if (keep > 0) {
    int64_t seen = 0, kept = 0;
    for (const BlockStats& st : stats)
      for (int64_t idx : st.violating) {
        // Keep violation number `seen` if it is the next of `keep` evenly spaced ones.
        if (kept < keep && seen * keep / total_violations >= kept) {
          points.Point(idx, out.counterexamples.col(kept).data());
          ++kept;
        }
        ++seen;
      }
  }

  // rho: below the smallest V on the faces and at any violating point (outside the ball
  // only, for the overlooked-ball claim).
  // A level must exceed V(s*), or {V <= rho} does not even hold s*.
  auto level = [&](double cap) {
    if (!std::isfinite(cap) || !(cap > v_star)) return 0.0;
    return std::max(v_star, cap - std::abs(cap) * options_.rho_relative_margin);
  };
  auto count_inside = [&](double rho) {
    int64_t inside = 0;
    if (rho > 0.0) {
#pragma omp parallel for reduction(+ : inside) num_threads(threads)
      for (int64_t i = 0; i < grid.size(); ++i) inside += V_all[i] <= rho;
    }
    return inside;
  };
  out.rho = level(std::fmin(out.min_v_boundary, out.min_v_violation));
  out.roa_points = count_inside(out.rho);
  out.roa_area = out.roa_points * grid.cell_volume();
  const int64_t trivial = out.equilibrium_on_grid ? 1 : 0;  // {V <= rho} must hold more than s*
  if (out.ball_violations == 0) {
    out.rho_outside_ball = out.rho;
    out.roa_area_outside_ball = out.roa_area;
    out.verified_outside_ball = out.rho > v_star && out.roa_points > trivial;
  } else {
    out.rho_outside_ball = level(std::fmin(out.min_v_boundary, min_v_violation_outside));
    const int64_t inside = count_inside(out.rho_outside_ball);
    out.roa_area_outside_ball = inside * grid.cell_volume();
    out.verified_outside_ball = out.rho_outside_ball > v_star && inside > trivial;
  }
  out.domain_verified_outside_ball =
      out.verified_outside_ball && out.violations == out.ball_violations;
  if (options_.random_points > 0) {
    int64_t inside = 0;
    for (const BlockStats& st : stats)
      for (double v : st.random_V) inside += v <= out.rho && out.rho > 0.0;
    // Wilson score interval, z = 1.96.
    const double N = static_cast<double>(options_.random_points), p = inside / N, z = 1.96;
    const double center = (p + z * z / (2 * N)) / (1 + z * z / N);
    const double half = z * std::sqrt(p * (1 - p) / N + z * z / (4 * N * N)) / (1 + z * z / N);
    const double volume = problem.domain.Volume();
    out.roa_volume_sampled = p * volume;
    out.roa_volume_ci_lo = std::max(0.0, center - half) * volume;
    out.roa_volume_ci_hi = std::min(1.0, center + half) * volume;
  }
  if (n == 2)
    out.roa_area_contour = out.rho > 0.0 ? SublevelAreaByContour(grid, V_all, out.rho) : 0.0;
  out.roa_fraction = out.roa_area / problem.domain.Volume();
  out.verified = out.rho > v_star && out.roa_points > trivial;
  out.domain_verified = out.verified && out.violations == 0;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::string GridVerificationSummary::BriefReport() const {
  return StrCat(
      verified
          ? (domain_verified ? "VERIFIED on the grid (ROA and domain)" : "ROA VERIFIED on the grid")
          : "NOT verified",
      ": ", points_checked, " grid points + ", random_points_checked, " random points, ",
      violations, " violations, max V' = ", max_vdot, ", min V = ", min_v, ", rho = ", rho,
      ", ROA area = ", roa_area, " (", 100.0 * roa_fraction, "% of the domain), ", seconds, " s");
}

}  // namespace lyap
