#include "verify/grid/grid_verifier.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include "core/base/error.h"
#include "core/base/memory.h"
#include "core/base/threads.h"
#include "core/control/switching_points.h"
#include "core/math/random_points.h"
#include "core/math/wilson_interval.h"
#include "verify/grid/boundary_minimum.h"
#include "verify/grid/contour_area.h"
#include "verify/grid/initial_states.h"

namespace lyap {

void GridVerifierOptions::Validate() const {
  if (!std::isfinite(progress_interval) || !(progress_interval > 0.0))
    throw InputError(
        StrCat("grid verifier: progress_interval = ", progress_interval, " must be positive"));
  if (!std::isfinite(spacing) || !(spacing >= 0.0))
    throw InputError(
        StrCat("grid verifier: spacing = ", spacing, " must be positive (or 0: no grid)"));
  if (!std::isfinite(overlooked_radius) || overlooked_radius < 0.0)
    throw InputError(
        StrCat("grid verifier: overlooked_radius = ", overlooked_radius, " must be >= 0"));
  if (switching_starts < 0)
    throw InputError(
        StrCat("grid verifier: switching_starts = ", switching_starts, " must be >= 0"));
  if (!std::isfinite(step_dt) || step_dt < 0.0 || !std::isfinite(step_rate) || step_rate < 0.0 ||
      step_rate >= 1.0)
    throw InputError(StrCat("grid verifier: step_dt = ", step_dt,
                            " must be >= 0 and step_rate = ", step_rate, " in [0, 1)"));
  if (!std::isfinite(disc_outer_radius) || disc_outer_radius < 0.0 ||
      (disc_outer_radius > 0.0 && disc_outer_radius < overlooked_radius))
    throw InputError(StrCat(
        "grid verifier: disc_outer_radius = ", disc_outer_radius,
        " must be 0 (no disc criterion) or at least overlooked_radius = ", overlooked_radius));
  if (block_size < 1 || block_size > 1 << 16)
    throw InputError(StrCat("grid verifier: block_size = ", block_size, " must be in [1, 65536]"));
  if (max_counterexamples < 0) throw InputError("grid verifier: max_counterexamples must be >= 0");
  if (!(rho_relative_margin >= 0.0 && rho_relative_margin < 1.0))
    throw InputError("grid verifier: rho_relative_margin must be in [0, 1)");
  if (!(max_rho > 0.0)) throw InputError("grid verifier: max_rho must be > 0");
  if (!(equilibrium_tolerance >= 0.0))
    throw InputError("grid verifier: equilibrium_tolerance must be >= 0");
  ValidateThreads(threads, "grid verifier");
  if (random_points < 0 || boundary_points < 0 || focus_points < 0)
    throw InputError("grid verifier: random_points, boundary_points, focus_points must be >= 0");
  if (random_points > max_random_points - boundary_points - focus_points)
    throw InputError(StrCat("grid verifier: ", random_points, " + ", boundary_points, " + ",
                            focus_points, " random, boundary and focus points exceed the limit of ",
                            max_random_points));
  if (spacing == 0.0 && (random_points == 0 || boundary_points == 0))
    throw InputError(
        "grid verifier: without a grid (spacing = 0) random_points and boundary_points must be "
        "positive");
}

void UseSampledCheck(GridVerifierOptions& options, int64_t points, uint64_t seed) {
  options.spacing = 0.0;
  options.random_points = points;
  options.boundary_points = std::max<int64_t>(points / 10, 1);
  options.focus_points = std::max<int64_t>(points / 10, 1);
  options.switching_starts = points / 100;
  options.random_seed = seed;
}

GridVerifier::GridVerifier(GridVerifierOptions options) : options_(std::move(options)) {
  options_.Validate();
}

namespace {

struct PassContext;

// Per-block partial results.
struct BlockStats {
  int64_t vdot_violations = 0, v_violations = 0, violations = 0;
  std::vector<double> random_V;  // V at this block's random points (for the sampled volume)
  double max_vdot = -1e300, min_v = 1e300, min_v_boundary = 1e300, min_v_violation = 1e300;
  int64_t ball_violations = 0;
  int64_t disc_points = 0;
  std::vector<int64_t> disc_violating;  // the disc criterion's violations
  std::vector<int64_t> step_violating;  // the discrete-time criterion's
  double max_step_change = -1e300, min_v_step_violation = 1e300;
  double min_v_violation_outside = 1e300;  // at violating points outside the overlooked ball
  int64_t argmax_vdot = -1, argmin_v = -1, argmin_v_boundary = -1;
  // The smallest V among the sampled boundary points of each face, and where (2 n entries
  // once a block has such points; FaceOf's numbering).
  std::vector<double> min_v_face;
  std::vector<int64_t> argmin_face;
  std::vector<int64_t> violating;
  std::vector<double> violating_V;  // V at each of `violating` (lowest_v_counterexamples only)
  bool equilibrium = false;

  // Counts point `idx` (not s*) with its boundary flag (CheckPoints::Fill), V, V', V at its
  // Euler step (when the discrete-time criterion is asked) and |s - s*|^2 (0 when neither the
  // ball nor the disc is asked): NaN counts as the worst value, V' = +inf, V = -inf.
  void Tally(const PassContext& ctx, int64_t idx, uint8_t boundary, double V_raw, double V_dot_raw,
             double V_next_raw, double r2);
};

// The check set, point by point: grid points first, then the uniform points in Omega, on its
// faces and in the focus box, each drawn from its own index (splitmix64), so any thread can
// produce any point reproducibly.
class CheckPoints {
 public:
  CheckPoints(const Grid* grid, const Box& domain, const GridVerifierOptions& o)
      : grid_(grid),
        domain_(domain),
        grid_size_(grid ? grid->size() : 0),
        random_end_(grid_size_ + o.random_points),
        boundary_end_(random_end_ + o.boundary_points),
        extra_end_(boundary_end_ + o.extra_points.cols()),
        size_(extra_end_ + o.focus_points),
        seed_(o.random_seed),
        extra_(o.extra_points) {}
  int64_t grid_size() const { return grid_size_; }
  int64_t first_pass_size() const { return extra_end_; }  // all but the focus points
  int64_t size() const { return size_; }
  bool is_grid(int64_t index) const { return index < grid_size_; }
  bool is_random(int64_t index) const { return index >= grid_size_ && index < random_end_; }
  void set_focus_box(const Box& box) { focus_ = box; }
  // Points first .. first+count-1 into S's columns, and whether each lies on a face: 0 not,
  // 1 a grid point on a face, 2 + face for a sampled boundary point (FaceOf's numbering).
  void Fill(int64_t first, int count, Mat& S, uint8_t* on_boundary) const {
    const int grid_count = static_cast<int>(std::clamp<int64_t>(grid_size_ - first, 0, count));
    if (grid_count > 0) grid_->Points(first, grid_count, S.data(), on_boundary);
    for (int c = grid_count; c < count; ++c) {
      Point(first + c, S.col(c).data());
      const bool sampled_face = first + c >= random_end_ && first + c < boundary_end_;
      on_boundary[c] =
          sampled_face ? static_cast<uint8_t>(2 + FaceOf(domain_, S.col(c).data())) : 0;
    }
  }
  void Point(int64_t index, double* s) const {
    if (is_grid(index)) return grid_->Point(index, s);
    if (index < random_end_) return UniformPointInBox(domain_, seed_, index, s);
    if (index < boundary_end_) return UniformPointOnBoxBoundary(domain_, seed_, index, s);
    if (index < extra_end_) {
      const auto given = extra_.col(index - boundary_end_);
      std::copy(given.data(), given.data() + given.size(), s);
      return;
    }
    UniformPointInBox(focus_, seed_ ^ 0x5f0c05ull, index, s);
  }

 private:
  const Grid* grid_;
  const Box& domain_;
  int64_t grid_size_, random_end_, boundary_end_, extra_end_, size_;
  uint64_t seed_;
  const Mat& extra_;
  Box focus_;
};

// The check of points first .. end-1 of the set, one BlockStats per block, and V at the grid
// points into V_grid.
struct PassContext {
  const ClosedLoop& loop;
  const CheckPoints& points;
  const GridVerifierOptions& options;
  int threads;
  double v_star, ball2;
  double disc2;                                 // disc_outer_radius^2, 0: no disc criterion
  std::chrono::steady_clock::time_point start;  // of Verify, for the progress lines
};

void BlockStats::Tally(const PassContext& ctx, int64_t idx, uint8_t boundary, double V_raw,
                       double V_dot_raw, double V_next_raw, double r2) {
  const bool on_boundary = boundary != 0;
  const double inf = std::numeric_limits<double>::infinity();
  const double vd = std::isnan(V_dot_raw) ? inf : V_dot_raw;
  const double v = std::isnan(V_raw) ? -inf : V_raw;
  if (ctx.options.step_dt > 0.0) {
    const double change = V_next_raw - v + ctx.options.step_rate * (v - ctx.v_star);
    const double ch = std::isnan(change) ? inf : change;
    max_step_change = std::max(max_step_change, ch);
    if ((!(ch < 0.0) || !(v > ctx.v_star)) && !(ctx.ball2 > 0.0 && r2 < ctx.ball2)) {
      step_violating.push_back(idx);
      min_v_step_violation = std::min(min_v_step_violation, v);
    }
  }
  if (ctx.disc2 > 0.0 && r2 >= ctx.ball2 && r2 <= ctx.disc2) {
    ++disc_points;
    if (!(v >= 0.0) || !(vd <= 0.0)) disc_violating.push_back(idx);
  }
  if (argmax_vdot < 0 || vd > max_vdot) max_vdot = vd, argmax_vdot = idx;
  if (argmin_v < 0 || v < min_v) min_v = v, argmin_v = idx;
  if (on_boundary && (argmin_v_boundary < 0 || v < min_v_boundary))
    min_v_boundary = v, argmin_v_boundary = idx;
  if (boundary >= 2) {
    const int face = boundary - 2;
    if (min_v_face.empty()) {
      min_v_face.assign(2 * ctx.loop.problem().n(), 1e300);
      argmin_face.assign(2 * ctx.loop.problem().n(), -1);
    }
    if (argmin_face[face] < 0 || v < min_v_face[face])
      min_v_face[face] = v, argmin_face[face] = idx;
  }
  const bool bad_vdot = !(vd < 0.0);
  const bool bad_v = !(v > ctx.v_star);
  if (!bad_vdot && !bad_v) return;
  ++violations;
  vdot_violations += bad_vdot;
  v_violations += bad_v;
  min_v_violation = std::min(min_v_violation, v);
  violating.push_back(idx);
  if (ctx.options.lowest_v_counterexamples) violating_V.push_back(v);
  if (ctx.ball2 > 0.0 && r2 < ctx.ball2)
    ++ball_violations;
  else
    min_v_violation_outside = std::min(min_v_violation_outside, v);
}

// The `keep` violating points of smallest V (all when there are fewer), by V.
template <typename PointOf>
Mat LowestVViolations(const std::vector<BlockStats>& stats, int64_t keep, int n,
                      const PointOf& point) {
  std::vector<std::pair<double, int64_t>> found;
  for (const BlockStats& st : stats)
    for (size_t i = 0; i < st.violating.size(); ++i)
      found.emplace_back(st.violating_V[i], st.violating[i]);
  keep = std::min<int64_t>(keep, static_cast<int64_t>(found.size()));
  std::partial_sort(found.begin(), found.begin() + keep, found.end());
  Mat out(n, keep);
  for (int64_t i = 0; i < keep; ++i) out.col(i) = point(found[i].second);
  return out;
}

// Seconds since `start`.
double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::vector<BlockStats> CheckRange(const PassContext& ctx, int64_t begin, int64_t end,
                                   std::vector<double>& V_grid) {
  const Problem& problem = ctx.loop.problem();
  const int n = problem.n();
  const int B = ctx.options.block_size;
  const int64_t num_blocks = (end - begin + B - 1) / B;
  std::vector<BlockStats> stats(num_blocks);
  const CheckPoints& points = ctx.points;
  std::atomic<int64_t> checked{begin};
  double last_report = SecondsSince(ctx.start);
#pragma omp parallel num_threads(ctx.threads)
  {
    ClosedLoop::Workspace ws = ctx.loop.CreateWorkspace(B);
    Mat S(n, B);
    Vec V(B), V_dot(B), V_next = Vec::Zero(B);
    std::vector<uint8_t> boundary_flags(B);
    uint8_t* on_boundary = boundary_flags.data();
#pragma omp for schedule(dynamic, 16)
    for (int64_t blk = 0; blk < num_blocks; ++blk) {
      if (ctx.options.cancel && ctx.options.cancel->load(std::memory_order_relaxed)) continue;
      const int64_t first = begin + blk * B;
      const int count = static_cast<int>(std::min<int64_t>(B, end - first));
      if (ctx.options.progress) {
        const int64_t done = checked.fetch_add(count, std::memory_order_relaxed);
        // One thread reports, so the callback needs no lock.
        if (omp_get_thread_num() == 0 &&
            SecondsSince(ctx.start) - last_report >= ctx.options.progress_interval) {
          last_report = SecondsSince(ctx.start);
          ctx.options.progress(done, points.size(), last_report);
        }
      }
      points.Fill(first, count, S, on_boundary);
      ctx.loop.EvaluateBlock(S.leftCols(count), V.head(count), V_dot.head(count), ws);
      if (ctx.options.step_dt > 0.0)
        ctx.loop.EvaluateEulerStep(S.leftCols(count), ctx.options.step_dt, V_next.head(count), ws);
      BlockStats& st = stats[blk];
      for (int c = 0; c < count; ++c) {
        const int64_t idx = first + c;
        const bool on_grid = points.is_grid(idx);
        if (on_grid)
          V_grid[idx] = V[c];
        else if (points.is_random(idx))
          st.random_V.push_back(V[c]);
        if ((S.col(c) - problem.s_star).cwiseAbs().maxCoeff() <=
            ctx.options.equilibrium_tolerance) {
          st.equilibrium |= on_grid;
          if (on_grid) V_grid[idx] = 0.0;  // V(s*) = 0 by construction; s* is not checked
          continue;
        }
        // |s - s*|^2 for the ball and the disc, computed once (only when either is asked).
        const double r2 =
            ctx.ball2 > 0.0 || ctx.disc2 > 0.0 ? (S.col(c) - problem.s_star).squaredNorm() : 0.0;
        st.Tally(ctx, idx, on_boundary[c], V[c], V_dot[c], V_next[c], r2);
      }
    }
  }
  if (ctx.options.cancel && ctx.options.cancel->load()) throw Cancelled();
  return stats;
}

// The blocks' results joined in block order (so the summary does not depend on the number
// of threads), with the indices of the extreme points.
struct Totals {
  GridVerificationSummary out;
  int64_t argmax = -1, argmin = -1, argmin_b = -1;
  std::vector<double> min_v_face;  // per face, over the sampled boundary points
  std::vector<int64_t> argmin_face;
  double min_v_violation_outside = 1e300;
  double min_v_step_violation = 1e300;
};

Totals Merge(const std::vector<BlockStats>& stats) {
  Totals t;
  GridVerificationSummary& out = t.out;
  for (const BlockStats& st : stats) {
    out.equilibrium_on_grid |= st.equilibrium;
    out.violations += st.violations;
    out.vdot_violations += st.vdot_violations;
    out.v_violations += st.v_violations;
    if (st.argmax_vdot >= 0 && (t.argmax < 0 || st.max_vdot > out.max_vdot))
      out.max_vdot = st.max_vdot, t.argmax = st.argmax_vdot;
    if (st.argmin_v >= 0 && (t.argmin < 0 || st.min_v < out.min_v))
      out.min_v = st.min_v, t.argmin = st.argmin_v;
    if (st.argmin_v_boundary >= 0 && (t.argmin_b < 0 || st.min_v_boundary < out.min_v_boundary))
      out.min_v_boundary = st.min_v_boundary, t.argmin_b = st.argmin_v_boundary;
    if (t.argmin_face.empty()) t.min_v_face = st.min_v_face, t.argmin_face = st.argmin_face;
    for (size_t f = 0; f < st.min_v_face.size(); ++f)
      if (st.argmin_face[f] >= 0 && (t.argmin_face[f] < 0 || st.min_v_face[f] < t.min_v_face[f]))
        t.min_v_face[f] = st.min_v_face[f], t.argmin_face[f] = st.argmin_face[f];
    out.min_v_violation = std::fmin(out.min_v_violation, st.min_v_violation);
    out.ball_violations += st.ball_violations;
    out.disc_points += st.disc_points;
    out.disc_violations += static_cast<int64_t>(st.disc_violating.size());
    out.step_violations += static_cast<int64_t>(st.step_violating.size());
    out.max_step_change = std::fmax(out.max_step_change, st.max_step_change);
    t.min_v_step_violation = std::fmin(t.min_v_step_violation, st.min_v_step_violation);
    t.min_v_violation_outside = std::fmin(t.min_v_violation_outside, st.min_v_violation_outside);
  }
  return t;
}

// rho below `cap` (the smallest V on the faces or at a violating point) by the relative
// margin, so those points lie strictly outside {V <= rho}; 0 when no level above V(s*) fits
// ({V <= rho} must hold s*).
double LevelBelow(double cap, double v_star, double margin) {
  if (!std::isfinite(cap) || !(cap > v_star)) return 0.0;
  return std::max(v_star, cap - std::abs(cap) * margin);
}

// The share p of n_total uniform points inside, as a volume of Omega with its 95 % Wilson score
// interval.
void SampledVolume(int64_t inside, int64_t n_total, double volume, GridVerificationSummary& out) {
  const ProportionInterval share = WilsonInterval95(inside, n_total);
  out.roa_volume_sampled = static_cast<double>(inside) / static_cast<double>(n_total) * volume;
  out.roa_volume_ci_lo = share.lo * volume;
  out.roa_volume_ci_hi = share.hi * volume;
}

// The sampled check's boundary minimum, lowered by a local search on each face from the
// face's smallest sampled value: in six dimensions uniform face points miss the minimum by
// per cents (quadrotor2d: 0.2677 sampled, 0.2502 after the search), and a level above it would
// leave Omega.
template <typename PointOf>
void PolishBoundaryMinimum(const ClosedLoop& loop, const Totals& totals, const PointOf& point,
                           GridVerificationSummary& out) {
  Vec gradient(loop.problem().n());
  for (size_t face = 0; face < totals.argmin_face.size(); ++face) {
    if (totals.argmin_face[face] < 0) continue;
    const Vec s = LocalMinimumOnFace(loop, static_cast<int>(face), point(totals.argmin_face[face]),
                                     {}, out.boundary_search_evaluations);
    const double V = loop.VWithGradient(s.data(), gradient.data());
    if (V < out.min_v_boundary) out.min_v_boundary = V, out.argmin_v_boundary = s;
  }
}

}  // namespace

void GridVerifier::RequireMemory(const Box& domain) const {
  const int64_t grid_points =
      options_.spacing == 0.0 ? 0 : Grid(domain, options_.spacing, options_.max_points).size();
  const int64_t points =
      grid_points + options_.random_points + options_.boundary_points + options_.focus_points;
  // What is held for the whole check: V at every grid point (the area), V at the random points
  // (the volume) and one partial result per block; the violation lists come on top.
  const double blocks = static_cast<double>(points) / options_.block_size + 1.0;
  lyap::RequireMemory(8.0 * static_cast<double>(grid_points + options_.random_points) +
                          static_cast<double>(sizeof(BlockStats)) * blocks,
                      StrCat("the check of ", points, " points"),
                      "choose a larger grid spacing or fewer random points");
}

GridVerificationSummary GridVerifier::Verify(const ClosedLoop& loop, GridLevelData* kept) const {
  const auto start = std::chrono::steady_clock::now();
  const Problem& problem = loop.problem();
  const int n = problem.n();
  if (options_.switching_starts > 0) {
    // The switching set's points join the extra points, and the check runs on them all.
    if (options_.switching_starts > options_.max_random_points)
      throw InputError(StrCat("grid verifier: ", options_.switching_starts,
                              " switching-set starts exceed the limit of ",
                              options_.max_random_points));
    Mat starts(n, options_.switching_starts);
    for (int64_t j = 0; j < options_.switching_starts; ++j)
      UniformPointInBox(problem.domain, options_.random_seed ^ 0x5317c41e5ULL, j,
                        starts.col(j).data());
    SwitchingPointsOptions projection;
    projection.threads = options_.threads;
    const Mat on_set = SwitchingSurfacePoints(loop, starts, problem.domain, projection);
    GridVerifierOptions with_set = options_;
    with_set.switching_starts = 0;
    with_set.extra_points.resize(n, options_.extra_points.cols() + on_set.cols());
    with_set.extra_points << options_.extra_points, on_set;
    GridVerificationSummary out = GridVerifier(std::move(with_set)).Verify(loop, kept);
    out.extra_points_checked = options_.extra_points.cols();
    out.switching_starts = options_.switching_starts;
    out.switching_points_checked = on_set.cols();
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
  }
  const bool sampled = options_.spacing == 0.0;
  if (options_.extra_points.cols() > 0 && options_.extra_points.rows() != n)
    throw InputError(StrCat("grid verifier: extra_points have ", options_.extra_points.rows(),
                            " rows, the system ", n, " states"));
  std::optional<Grid> grid;
  if (!sampled) grid.emplace(problem.domain, options_.spacing, options_.max_points);
  CheckPoints points(grid ? &*grid : nullptr, problem.domain, options_);
  RequireMemory(problem.domain);
  std::vector<double> V_grid(points.grid_size());  // for the area: grid points only
  const double v_star = loop.VAtEquilibrium();
  const double margin = options_.rho_relative_margin;
  const PassContext ctx{loop,
                        points,
                        options_,
                        ResolveThreads(options_.threads),
                        v_star,
                        options_.overlooked_radius * options_.overlooked_radius,
                        options_.disc_outer_radius * options_.disc_outer_radius,
                        start};

  std::vector<BlockStats> stats = CheckRange(ctx, 0, points.first_pass_size(), V_grid);
  Box focus_box;
  if (options_.focus_points > 0) {
    // Where the first pass puts {V <= rho}, look again, more densely.
    const Totals first = Merge(stats);
    const double rho =
        LevelBelow(std::fmin(first.out.min_v_boundary, first.out.min_v_violation), v_star, margin);
    focus_box = rho > 0.0 ? SublevelBoundingBox(loop.clf(), problem.domain, rho, problem.s_star,
                                                options_.random_seed)
                          : problem.domain;
    points.set_focus_box(focus_box);
    std::vector<BlockStats> focus =
        CheckRange(ctx, points.first_pass_size(), points.size(), V_grid);
    stats.insert(stats.end(), std::make_move_iterator(focus.begin()),
                 std::make_move_iterator(focus.end()));
  }

  const Totals totals = Merge(stats);
  GridVerificationSummary out = totals.out;
  out.focus_box = focus_box;
  out.focus_points_checked = options_.focus_points;
  out.verifier = sampled ? "sampled" : "grid";
  if (grid) {
    out.spacing = grid->spacing();
    out.points_per_dim = grid->points_per_dim();
  }
  out.threads = ctx.threads;
  out.overlooked_radius = options_.overlooked_radius;
  out.v_star = v_star;
  out.points_checked = points.grid_size() - (out.equilibrium_on_grid ? 1 : 0);
  out.random_points_checked = options_.random_points;
  out.boundary_points_checked = options_.boundary_points;
  out.extra_points_checked = options_.extra_points.cols();
  auto point = [&](int64_t idx) {
    Vec s(n);
    if (idx >= 0) points.Point(idx, s.data());
    return s;
  };
  out.argmax_vdot = point(totals.argmax);
  out.argmin_v = point(totals.argmin);
  out.argmin_v_boundary = point(totals.argmin_b);
  if (sampled && options_.boundary_searches) PolishBoundaryMinimum(loop, totals, point, out);

  // Counterexamples: all, or an even subsample, in check-set order.
  auto subsample = [&](const auto& indices_of) {
    int64_t total = 0;
    for (const BlockStats& st : stats) total += static_cast<int64_t>(indices_of(st).size());
    const int64_t keep = std::min(total, options_.max_counterexamples);
    Mat out_points(n, keep);
    int64_t seen = 0, kept = 0;
    for (const BlockStats& st : stats)
      for (int64_t idx : indices_of(st)) {
        // Keep violation number `seen` if it is the next of `keep` evenly spaced ones.
        if (kept < keep && seen * keep / total >= kept) {
          points.Point(idx, out_points.col(kept).data());
          ++kept;
        }
        ++seen;
      }
    return out_points;
  };
  out.counterexamples =
      options_.lowest_v_counterexamples
          ? LowestVViolations(stats, options_.max_counterexamples, n, point)
          : subsample([](const BlockStats& st) -> const auto& { return st.violating; });
  out.disc_outer_radius = options_.disc_outer_radius;
  out.disc_verified =
      options_.disc_outer_radius > 0.0 && out.disc_points > 0 && out.disc_violations == 0;
  out.disc_counterexamples =
      subsample([](const BlockStats& st) -> const auto& { return st.disc_violating; });
  out.step_dt = options_.step_dt;
  out.step_rate = options_.step_rate;
  out.step_counterexamples =
      subsample([](const BlockStats& st) -> const auto& { return st.step_violating; });

  GridLevelData local;
  GridLevelData& data = kept ? *kept : local;
  data.grid = std::move(grid);
  data.V_grid = std::move(V_grid);
  data.random_V.clear();
  for (const BlockStats& st : stats)
    data.random_V.insert(data.random_V.end(), st.random_V.begin(), st.random_V.end());
  data.min_v_violation_outside = totals.min_v_violation_outside;
  data.min_v_step_violation = totals.min_v_step_violation;
  data.volume = problem.domain.Volume();
  data.state_dim = n;
  StateLevels(data, options_.max_rho, out);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

void GridVerifier::StateLevels(const GridLevelData& data, double max_rho,
                               GridVerificationSummary& out) const {
  const int threads = ResolveThreads(options_.threads);
  const std::optional<Grid>& grid = data.grid;
  const std::vector<double>& V_grid = data.V_grid;
  const int64_t grid_size = static_cast<int64_t>(V_grid.size());
  const double v_star = out.v_star, margin = options_.rho_relative_margin;
  // What a level certifies, from one count of the points inside {V <= rho}: its size (grid
  // points times the cell volume, or without a grid the share of the uniform points) and
  // whether it holds more than s* (a grid point besides it, or a uniform point).
  struct Level {
    int64_t grid_inside = 0, random_inside = 0;
    bool holds = false;
    double size = 0.0;
  };
  auto level_at = [&](double rho) {
    Level l;
    if (rho > 0.0) {
      int64_t inside = 0;
#pragma omp parallel for reduction(+ : inside) num_threads(threads)
      for (int64_t i = 0; i < grid_size; ++i) inside += V_grid[i] <= rho;
      l.grid_inside = inside;
      for (double v : data.random_V) l.random_inside += v <= rho;
    }
    const int64_t trivial = out.equilibrium_on_grid ? 1 : 0;
    l.holds = rho > v_star && (grid ? l.grid_inside > trivial : l.random_inside > 0);
    l.size = grid ? l.grid_inside * grid->cell_volume()
                  : static_cast<double>(l.random_inside) / options_.random_points * data.volume;
    return l;
  };

  // The level below the boundary's and the violations' smallest V, at most max_rho.
  auto certified_level = [&](double min_v_violation) {
    return std::fmin(LevelBelow(std::fmin(out.min_v_boundary, min_v_violation), v_star, margin),
                     max_rho);
  };
  out.rho = certified_level(out.min_v_violation);
  const Level whole = level_at(out.rho);
  out.roa_points = whole.grid_inside;
  out.roa_area = whole.size;
  out.verified = whole.holds;
  if (out.ball_violations == 0) {
    out.rho_outside_ball = out.rho;
    out.roa_area_outside_ball = out.roa_area;
    out.verified_outside_ball = out.verified;
  } else {
    out.rho_outside_ball = certified_level(data.min_v_violation_outside);
    const Level outside = level_at(out.rho_outside_ball);
    out.roa_area_outside_ball = outside.size;
    out.verified_outside_ball = outside.holds;
  }
  out.domain_verified_outside_ball =
      out.verified_outside_ball && out.violations == out.ball_violations;
  if (options_.random_points > 0)
    SampledVolume(whole.random_inside, options_.random_points, data.volume, out);
  if (grid && data.state_dim == 2)
    out.roa_area_contour = out.rho > 0.0 ? SublevelAreaByContour(*grid, V_grid, out.rho) : 0.0;
  out.roa_fraction = out.roa_area / data.volume;
  out.domain_verified = out.verified && out.violations == 0;
  if (options_.step_dt > 0.0) {
    out.step_rho = certified_level(data.min_v_step_violation);
    const Level step = level_at(out.step_rho);
    out.step_roa_area = step.size;
    out.step_verified = step.holds;
    out.step_domain_verified = step.holds && out.step_violations == 0;
  }
}

void GridVerifier::LowerLevel(const GridLevelData& data, double max_rho,
                              GridVerificationSummary& summary) const {
  if (!(max_rho > 0.0)) throw InputError("grid verifier: a lowered level must be > 0");
  StateLevels(data, std::fmin(max_rho, options_.max_rho), summary);
}

OwnCriterionVerdict OwnCriterion(const GridVerificationSummary& s) {
  if (s.disc_outer_radius > 0.0)
    return {"disc",
            s.disc_verified,
            s.disc_violations,
            s.rho_outside_ball,
            s.roa_area_outside_ball,
            s.disc_counterexamples};
  if (s.step_dt > 0.0)
    return {"step",     s.step_domain_verified, s.step_violations,
            s.step_rho, s.step_roa_area,        s.step_counterexamples};
  return {"domain",           s.domain_verified_outside_ball, s.violations - s.ball_violations,
          s.rho_outside_ball, s.roa_area_outside_ball,        s.counterexamples};
}

std::string GridVerificationSummary::BriefReport() const {
  const bool sampled = verifier == "sampled";
  // A sampled check finds no violation; it does not verify (docs/verification.md).
  const char* verdict = !verified         ? "NOT verified"
                        : sampled         ? (domain_verified ? "no violation at the sampled points"
                                                             : "no violation at the sampled points "
                                                               "inside the ROA")
                        : domain_verified ? "VERIFIED on the grid (ROA and domain)"
                                          : "ROA VERIFIED on the grid";
  return StrCat(verdict, ": ", points_checked, " grid points + ", random_points_checked,
                " random + ", boundary_points_checked, " boundary + ", focus_points_checked,
                " focus + ", switching_points_checked, " switching-set points, ", violations,
                " violations, max V' = ", max_vdot, ", min V = ", min_v, ", rho = ", rho,
                sampled || spacing.size() != 2 ? ", ROA volume = " : ", ROA area = ", roa_area,
                " (", 100.0 * roa_fraction, "% of the domain), ", seconds, " s");
}

}  // namespace lyap
