#include "verify/sound/boundary_level.h"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <queue>

#include "core/base/error.h"
#include "core/base/threads.h"
#include "core/clf/quadratic_clf.h"

namespace lyap {

namespace {

struct FaceBox {
  StateBuffer lo, hi;
  int fixed;  // the face's fixed coordinate
  double v_lo;
  double v_centre;                                                  // V at the centre, in double
  bool operator<(const FaceBox& o) const { return v_lo > o.v_lo; }  // smallest bound first
};

}  // namespace

namespace {

// The first cut: every face of `domain` in per_side^(n-1) cells, per_side at most
// initial_cells and small enough that the cut takes at most a quarter of the box budget
// (16^(n-1) cells a face would be 10^6 in 6-D, before any refinement).
std::vector<FaceBox> FirstCut(const Box& domain, int initial_cells, int64_t max_boxes) {
  const int n = domain.dim();
  int per_side = initial_cells;
  while (per_side > 1 &&
         2.0 * n * std::pow(per_side, n - 1) > 0.25 * static_cast<double>(max_boxes))
    --per_side;
  std::vector<FaceBox> cut;
  for (int face = 0; face < 2 * n; ++face) {
    const int fixed = face / 2;
    const int64_t cells = static_cast<int64_t>(std::pow(per_side, n - 1));
    for (int64_t index = 0; index < cells; ++index) {
      FaceBox b{StateBuffer(n), StateBuffer(n), fixed, 0.0, 0.0};
      domain.Cell(per_side, index, b.lo.data(), b.hi.data(), fixed);
      b.lo[fixed] = b.hi[fixed] = face % 2 == 0 ? domain.lo[fixed] : domain.hi[fixed];
      cut.push_back(std::move(b));
    }
  }
  return cut;
}

// The dimension of b's widest side (the first of equals).
int WidestSide(const FaceBox& b, int n) {
  int widest = 0;
  for (int j = 1; j < n; ++j)
    if (b.hi[j] - b.lo[j] > b.hi[widest] - b.lo[widest]) widest = j;
  return widest;
}

}  // namespace

BoundaryLevel ProveBoundaryLevel(const ClosedLoop& loop, double rho_wanted,
                                 const BoundaryLevelOptions& o) {
  if (!(o.relative_gap > 0.0) || o.max_boxes < 1 || o.initial_cells < 1 || o.initial_cells > 4096 ||
      !(o.max_seconds > 0.0))
    throw InputError(
        "boundary level: relative_gap > 0, max_boxes >= 1, initial_cells in [1, 4096], "
        "max_seconds > 0");
  ValidateThreads(o.threads, "boundary level");
  const auto start = std::chrono::steady_clock::now();
  const Problem& p = loop.problem();
  const int n = p.n();
  const double inf = std::numeric_limits<double>::infinity();
  const double cap = rho_wanted > 0.0 ? rho_wanted : inf;
  const int threads = ResolveThreads(o.threads);
  BoundaryLevel out;
  out.upper_bound = inf;
  std::vector<ClosedLoop::Workspace> ws;
  for (int t = 0; t < threads; ++t) ws.push_back(loop.CreateWorkspace(1));
  // A quadratic below V (the SOS CLF's prior, the quadratic CLF itself) bounds V on a face
  // box along the face's normal, often far better than the enclosure.
  const QuadraticClf* minorant = loop.clf().QuadraticMinorant();
  // Encloses V on a box and V at its centre (a candidate minimum).
  auto evaluate = [&](FaceBox& b, ClosedLoop::Workspace& w) {
    Interval box[kMaxStateDim];
    for (int j = 0; j < n; ++j) box[j] = Interval(b.lo[j], b.hi[j]);
    ClosedLoop::BoxTerms t;
    loop.EncloseBox(box, t);
    b.v_lo = t.V.lo;
    if (minorant) b.v_lo = std::max(b.v_lo, minorant->LowerBoundAlong(box, b.fixed));
    const StateBuffer centre = 0.5 * (b.lo + b.hi);
    StateBuffer s_dot(n);
    InputBuffer u(p.m());
    loop.VectorField(centre.data(), s_dot.data(), u.data(), w);
    b.v_centre = w.V[0];
  };
  // Evaluates a batch on all threads, then takes the candidates in order (so the result
  // does not depend on the thread count) and queues the boxes.
  std::priority_queue<FaceBox> open;
  auto evaluate_all = [&](std::vector<FaceBox>& batch) {
#pragma omp parallel for schedule(dynamic, 8) num_threads(threads)
    for (size_t i = 0; i < batch.size(); ++i) evaluate(batch[i], ws[omp_get_thread_num()]);
    for (FaceBox& b : batch) {
      if (b.v_centre < out.upper_bound) {
        out.upper_bound = b.v_centre;
        out.argmin = 0.5 * (b.lo + b.hi);
      }
      open.push(std::move(b));
    }
    out.boxes += static_cast<int64_t>(batch.size());
    batch.clear();
  };
  double settled = inf;  // the smallest bound of the boxes no longer refined
  std::vector<FaceBox> batch = FirstCut(p.domain, o.initial_cells, o.max_boxes);
  evaluate_all(batch);
  // Refine the boxes of smallest bound, kBatch at a time (two children each).
  constexpr size_t kBatch = 128;
  bool stopped = false;
  while (!open.empty() && !stopped) {
    while (!open.empty() && batch.size() < 2 * kBatch) {
      const FaceBox& b = open.top();
      const double target = std::min(cap, out.upper_bound);
      // Settled: its bound is above the wanted level, or within the gap of the best value.
      if (b.v_lo > cap || b.v_lo >= target - o.relative_gap * std::abs(target)) {
        settled = std::min(settled, b.v_lo);
        open.pop();
        continue;
      }
      if (out.boxes + static_cast<int64_t>(batch.size()) + 2 > o.max_boxes) {
        out.box_limit_reached = stopped = true;
        break;
      }
      const int widest = WidestSide(b, n);
      const double mid = 0.5 * (b.lo[widest] + b.hi[widest]);
      if (!(mid > b.lo[widest] && mid < b.hi[widest])) {  // cannot be split further
        settled = std::min(settled, b.v_lo);
        open.pop();
        continue;
      }
      FaceBox left = b, right = b;
      left.hi[widest] = mid;
      right.lo[widest] = mid;
      open.pop();
      batch.push_back(std::move(left));
      batch.push_back(std::move(right));
    }
    if (batch.empty()) break;
    evaluate_all(batch);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (o.cancel && o.cancel->load()) throw Cancelled();
    if (o.progress) o.progress(out.boxes, std::min(settled, open.top().v_lo), seconds);
    if (seconds > o.max_seconds) out.time_limit_reached = stopped = true;
  }
  // The boxes left open bound V from below too: stopping early lowers the level, never the
  // rigour.
  while (!open.empty()) {
    settled = std::min(settled, open.top().v_lo);
    open.pop();
  }
  out.lower_bound = settled;
  // V > rho needs rho strictly below the bound.
  out.rho = std::min(cap, std::nextafter(settled, -inf));
  return out;
}

}  // namespace lyap
