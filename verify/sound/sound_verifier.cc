#include "verify/sound/sound_verifier.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/base/error.h"
#include "core/base/memory.h"
#include "core/base/threads.h"
#include "verify/sound/structured_sup.h"

namespace lyap {

void SoundVerifierOptions::Validate() const {
  if (!std::isfinite(ball_radius) || ball_radius < 0.0)
    throw InputError(StrCat("sound verifier: ball_radius = ", ball_radius, " must be >= 0"));
  if (!std::isfinite(min_half_width) || !(min_half_width > 0.0))
    throw InputError(
        StrCat("sound verifier: min_half_width = ", min_half_width, " must be positive"));
  if (initial_cells < 0 || initial_cells > 4096 || max_boxes < 1 || open_boxes < 0)
    throw InputError("sound verifier: initial_cells in [0, 4096], max_boxes >= 1, open_boxes >= 0");
  if (!(max_seconds > 0.0))
    throw InputError(StrCat("sound verifier: max_seconds = ", max_seconds, " must be positive"));
  ValidateThreads(threads, "sound verifier");
}

int InitialCells(const SoundVerifierOptions& o, int n) {
  if (o.initial_cells > 0) return o.initial_cells;
  int k = 16;
  while (k > 1 && std::pow(k, n) > 256.0) --k;
  return k;
}

namespace {

constexpr int kMaxProverDim = 8;

// A box of the bisection as stored between levels: its initial cell and path of halvings
// (as in ProofLeaf). Its bounds are rebuilt from them when it is evaluated, which costs
// nothing next to its enclosure and keeps a box of a level to ~105 bytes (measured).
struct BoxId {
  int64_t cell = 0;
  std::string path;
};

// A box's bounds.
struct Cell {
  StateBuffer lo, hi;
};

void CheckProblem(const ClosedLoop& loop, double rho) {
  if (!std::isfinite(rho) || !(rho > 0.0))
    throw InputError(StrCat("sound verifier: rho = ", rho, " must be positive"));
  if (loop.problem().n() > kMaxProverDim)
    throw InputError(StrCat("the sound verifier handles at most ", kMaxProverDim, " states"));
  IntervalJet ds[kMaxStateDim], u[kMaxInputDim];
  for (int j = 0; j < loop.problem().n(); ++j) ds[j] = IntervalJet(0.0);
  if (!ClfLaw(loop.controller()) && !loop.controller().ComputeBox(ds, u))
    throw InputError(StrCat("the sound verifier has no bound of V' for the '",
                            loop.controller().kind(), "' controller with ", loop.problem().m(),
                            " inputs"));
}

// The half of `parent` on `side` (0 lower, 1 upper) of dimension `dim`: path byte 2 dim + side.
BoxId Child(const BoxId& parent, int dim, int side) {
  BoxId c = parent;
  c.path.push_back(static_cast<char>(2 * dim + side));
  return c;
}

// The dimension to split an undecided box in: the one whose width times the slope of V'
// (and, where V straddles rho, of V) is largest, each measure relative to its largest over
// the dimensions ("smear"). The CLF controller's V' = a + c . u_tilde weighs dc_k/ds_j by
// the reach of u_tilde_k (ClfSplitMeasure). Without slopes, the widest side relative to
// Omega's. A box that holds s*, where V' = 0 and no bound decides, is halved along its widest
// side until its parts fit the local cube: the measure alone can starve a side along which V'
// hardly changes (on the quadrotor, y, a pure integrator). Only sides wider than 2
// min_half_width qualify; -1 when none does.
int SplitDimension(const ClosedLoop& loop, const ClfBoundedController* structured,
                   const ClosedLoop::BoxTerms& t, const Cell& c, double rho,
                   double min_half_width) {
  const Problem& p = loop.problem();
  const int n = p.n();
  double widths[kMaxStateDim];
  bool holds_equilibrium = true;
  for (int j = 0; j < n; ++j) {
    widths[j] = c.hi[j] - c.lo[j];
    holds_equilibrium = holds_equilibrium && c.lo[j] <= p.s_star[j] && p.s_star[j] <= c.hi[j];
  }
  auto splittable = [&](int j) { return 0.5 * widths[j] > min_half_width; };
  if (holds_equilibrium) {
    int widest = -1;
    for (int j = 0; j < n; ++j)
      if (splittable(j) && (widest < 0 || widths[j] > widths[widest])) widest = j;
    return widest;
  }
  double vdot_smear[kMaxStateDim], v_smear[kMaxStateDim];
  double vdot_max = 0.0, v_max = 0.0;
  const bool straddles = t.V.hi > rho;
  if (structured && t.has_slopes) ClfSplitMeasure(t, n, *structured, widths, vdot_smear);
  for (int j = 0; j < n; ++j) {
    const double w = widths[j];
    if (!t.has_slopes)
      vdot_smear[j] = w / (p.domain.hi[j] - p.domain.lo[j]);
    else if (!structured)
      vdot_smear[j] = w * t.vdot_slope[j].mag();
    if (!std::isfinite(vdot_smear[j])) vdot_smear[j] = w;
    v_smear[j] = straddles && t.has_slopes ? w * t.grad_V[j].mag() : 0.0;
    vdot_max = std::max(vdot_max, vdot_smear[j]);
    v_max = std::max(v_max, v_smear[j]);
  }
  int best = -1;
  double best_score = -1.0;
  for (int j = 0; j < n; ++j) {
    if (!splittable(j)) continue;
    const double score = (vdot_max > 0.0 ? vdot_smear[j] / vdot_max : 0.0) +
                         (v_max > 0.0 ? v_smear[j] / v_max : 0.0);
    if (score > best_score) best = j, best_score = score;
  }
  return best;
}

// The implemented loop (in double) at the box's centre: V' there, and whether that is a true
// counterexample (V' >= 0 with the centre inside {V <= rho}).
struct CentreCheck {
  double v;
  double vdot;
  bool counterexample;
};
CentreCheck CheckCentre(const ClosedLoop& loop, const Cell& c, double rho,
                        ClosedLoop::Workspace& ws) {
  const StateBuffer centre = 0.5 * (c.lo + c.hi);
  StateBuffer s_dot(loop.problem().n());
  InputBuffer u(loop.problem().m());
  loop.VectorField(centre.data(), s_dot.data(), u.data(), ws);
  return {ws.V[0], ws.point.V_dot, ws.point.V_dot >= 0.0 && ws.V[0] <= rho};
}

// Per-thread workspaces for the centre checks (no allocation per box).
std::vector<ClosedLoop::Workspace> Workspaces(const ClosedLoop& loop, int threads) {
  std::vector<ClosedLoop::Workspace> ws;
  for (int t = 0; t < threads; ++t) ws.push_back(loop.CreateWorkspace(1));
  return ws;
}

struct Decision {
  ProofLeaf::Verdict verdict;
  double bound;
  int split_dim;  // undecided and still splittable: the dimension to halve; else -1
};

// What one box shows: the one decision the prover and the replay share.
Decision DecideBox(const ClosedLoop& loop, const ClfBoundedController* structured, const Cell& c,
                   double rho, const SoundVerifierOptions& o, ClosedLoop::Workspace& ws) {
  const Problem& p = loop.problem();
  const int n = p.n();
  Interval box[kMaxStateDim];
  bool in_ball = true;
  for (int j = 0; j < n; ++j) {
    box[j] = Interval(c.lo[j], c.hi[j]);
    // Inside C_R: both ends within R of s*, with the subtraction rounded outward.
    const Interval d = box[j] - p.s_star[j];
    in_ball = in_ball && d.lo >= -o.ball_radius && d.hi <= o.ball_radius;
  }
  if (in_ball) return {ProofLeaf::Verdict::kBall, 0.0, -1};
  ClosedLoop::BoxTerms t;
  loop.EncloseBox(box, t,
                  o.mean_value ? ClosedLoop::BoxForm::kMeanValue : ClosedLoop::BoxForm::kNatural);
  auto vdot_bound = [&] {
    return !structured ? t.vdot.hi
           : o.slices  ? ClfVdotUpperBoundOnBox(t, n, *structured)
                       : ClfVdotUpperBound(t.a, t.c, *structured);
  };
  if (t.V.lo > rho) return {ProofLeaf::Verdict::kOutside, t.V.lo, -1};
  double bound = vdot_bound();
  if (bound < 0.0) return {ProofLeaf::Verdict::kProven, bound, -1};
  // The second-order forms, only where the mean-value ones leave the box undecided: they
  // cost several times as much (ClosedLoop::NarrowBySecondOrder).
  if (o.second_order && loop.NarrowBySecondOrder(box, t)) {
    if (t.V.lo > rho) return {ProofLeaf::Verdict::kOutside, t.V.lo, -1};
    bound = std::min(bound, vdot_bound());
    if (bound < 0.0) return {ProofLeaf::Verdict::kProven, bound, -1};
  }
  // Undecided. A centre inside {V <= rho} with V' > 0 there is a true counterexample: no
  // splitting can prove the box, so it fails now.
  const int dim = SplitDimension(loop, structured, t, c, rho, o.min_half_width);
  const bool counterexample = dim >= 0 && CheckCentre(loop, c, rho, ws).counterexample;
  return {ProofLeaf::Verdict::kFailed, t.V.lo, counterexample ? -1 : dim};
}

}  // namespace

namespace {

// The box of an initial cell and a path, halved as the prover halved it (the same doubles).
Cell BoxOf(const Problem& p, int initial_cells, int64_t cell, const std::string& path) {
  Cell c{StateBuffer(p.n()), StateBuffer(p.n())};
  p.domain.Cell(initial_cells, cell, c.lo.data(), c.hi.data());
  for (char step : path) {
    const int byte = static_cast<unsigned char>(step);
    const int dim = byte / 2;
    const double mid = 0.5 * (c.lo[dim] + c.hi[dim]);
    (byte % 2 ? c.lo : c.hi)[dim] = mid;
  }
  return c;
}

// Heap bytes of a stored box's or leaf's path of `length` bytes beyond its struct, at most:
// none within std::string's inline buffer (15 bytes in libstdc++), else a capacity of up to
// twice the length (the string's growth) in a malloc chunk (8 bytes of header, 16-byte
// multiples).
size_t PathHeapBytes(size_t length) {
  return length > 15 ? (2 * length + 1 + 8 + 15) / 16 * 16 : 0;
}

}  // namespace

SoundVerificationSummary ProveDecrease(const ClosedLoop& loop, double rho,
                                       const SoundVerifierOptions& o) {
  o.Validate();
  CheckProblem(loop, rho);
  const auto start = std::chrono::steady_clock::now();
  const ClfBoundedController* structured = ClfLaw(loop.controller());
  const Problem& p = loop.problem();
  const int n = p.n();
  SoundVerificationSummary out;
  out.rho = rho;
  out.ball_radius = o.ball_radius;
  // The second-order step narrows V, a and c: for the CLF controller V' through a and c,
  // for another controller only the test against rho.
  const std::string second_order =
      !(o.second_order && o.mean_value) ? ""
      : structured ? "; second-order forms of V, a and c where the mean-value ones leave a box "
                     "undecided"
                   : "; second-order form of V where the mean-value one leaves a box undecided";
  out.vdot_bound =
      !structured
          ? StrCat("interval enclosure of V'", second_order)
          : StrCat(p.m() == 1 ? "structured supremum over [a] x [b] (CLF controller)"
                              : "structured upper bound over [a] x [c] (CLF controller, m inputs)",
                   !(o.slices && o.mean_value) ? ""
                   : p.m() == 1                ? ", also on slices of [c] along a - lambda . c"
                                : ", also from lower bounds of |c| and on slices of [c] along a - "
                                  "lambda . c",
                   second_order);
  out.smallest_half_width = std::numeric_limits<double>::infinity();

  std::vector<BoxId> level;
  const int per_side = InitialCells(o, n);
  out.initial_cells = per_side;
  const int64_t cells = static_cast<int64_t>(std::pow(per_side, n));
  for (int64_t index = 0; index < cells; ++index) level.push_back({index, {}});
  const int threads = ResolveThreads(o.threads);
  double max_bound = -std::numeric_limits<double>::infinity();
  std::vector<ClosedLoop::Workspace> ws = Workspaces(loop, threads);
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  std::atomic<bool> out_of_time{false};
  for (int depth = 0; !level.empty(); ++depth) {
    if (o.cancel && o.cancel->load(std::memory_order_relaxed)) throw Cancelled();
    if (out.boxes + static_cast<int64_t>(level.size()) > o.max_boxes) {
      out.box_limit_reached = true;
      break;
    }
    out.boxes += static_cast<int64_t>(level.size());
    std::vector<Decision> decision(level.size());
#pragma omp parallel for schedule(dynamic, 64) num_threads(threads)
    for (size_t i = 0; i < level.size(); ++i) {
      if (out_of_time.load(std::memory_order_relaxed)) continue;
      if (i % 64 == 0 && elapsed() > o.max_seconds) {
        out_of_time.store(true);
        continue;
      }
      decision[i] = DecideBox(loop, structured, BoxOf(p, per_side, level[i].cell, level[i].path),
                              rho, o, ws[omp_get_thread_num()]);
    }
    if (out_of_time.load()) {
      out.time_limit_reached = true;
      break;
    }
    out.level_boxes.push_back(static_cast<int64_t>(level.size()));
    // The next level, the new leaves and the next level's decisions must fit in the memory
    // left (with the leaves' possible reallocation); else the proof stops here, unproven.
    size_t splits = 0, new_leaves = 0;
    for (const Decision& d : decision) (d.split_dim >= 0 ? splits : new_leaves) += 1;
    // Every box of this level has a path of `depth` bytes, its children one more.
    double bytes = 2.0 * splits * (sizeof(BoxId) + PathHeapBytes(depth + 1) + sizeof(Decision));
    if (o.record_leaves)
      bytes += new_leaves * (sizeof(ProofLeaf) + PathHeapBytes(depth)) +
               out.leaves.capacity() * sizeof(ProofLeaf);
    if (bytes > static_cast<double>(AvailableMemoryBytes())) {
      out.memory_limit_reached = true;
      break;
    }
    std::vector<BoxId> next;
    next.reserve(2 * splits);
    for (size_t i = 0; i < level.size(); ++i) {
      const Decision& d = decision[i];
      if (d.split_dim >= 0) {
        next.push_back(Child(level[i], d.split_dim, 0));
        next.push_back(Child(level[i], d.split_dim, 1));
        continue;
      }
      if (o.record_leaves) out.leaves.push_back({level[i].cell, level[i].path, d.verdict, d.bound});
      switch (d.verdict) {
        case ProofLeaf::Verdict::kProven: {
          ++out.proven_leaves;
          max_bound = std::max(max_bound, d.bound);
          const Cell c = BoxOf(p, per_side, level[i].cell, level[i].path);
          for (int j = 0; j < n; ++j)
            out.smallest_half_width = std::min(out.smallest_half_width, 0.5 * (c.hi[j] - c.lo[j]));
          break;
        }
        case ProofLeaf::Verdict::kOutside:
          ++out.outside_leaves;
          break;
        case ProofLeaf::Verdict::kBall:
          ++out.ball_leaves;
          break;
        case ProofLeaf::Verdict::kFailed: {
          const Cell c = BoxOf(p, per_side, level[i].cell, level[i].path);
          const CentreCheck centre = CheckCentre(loop, c, rho, ws[0]);
          FailedBox f{c.lo, c.hi, 0.5 * (c.lo + c.hi), centre.vdot, d.bound, centre.counterexample};
          out.counterexamples += f.counterexample;
          out.failed.push_back(std::move(f));
          break;
        }
      }
    }
    if (o.progress)
      o.progress({.depth = depth,
                  .level_boxes = static_cast<int64_t>(level.size()),
                  .boxes = out.boxes,
                  .failed = static_cast<int64_t>(out.failed.size()),
                  .seconds = elapsed()});
    level.swap(next);
  }
  out.proven = !out.box_limit_reached && !out.time_limit_reached && !out.memory_limit_reached &&
               out.failed.empty();
  if (!level.empty() && o.open_boxes > 0) {
    const size_t stride = (level.size() + o.open_boxes - 1) / o.open_boxes;
    for (size_t i = 0; i < level.size(); i += stride) {
      const Cell c = BoxOf(p, per_side, level[i].cell, level[i].path);
      const CentreCheck centre = CheckCentre(loop, c, rho, ws[0]);
      out.open.push_back({c.lo, c.hi, centre.v, centre.vdot});
    }
  }
  out.delta = out.proven_leaves > 0 ? -max_bound : 0.0;
  if (out.proven_leaves == 0) out.smallest_half_width = 0.0;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::string LevelGrowthText(const SoundVerificationSummary& s) {
  const size_t depths = s.level_boxes.size();
  const bool stopped = s.box_limit_reached || s.time_limit_reached || s.memory_limit_reached;
  if (!stopped || depths < 2) return "";
  const int64_t before = s.level_boxes[depths - 2], last = s.level_boxes[depths - 1];
  return StrCat("boxes per depth at the stop: ", before, " at depth ", depths - 2, ", then ", last,
                " (x", FormatShort(std::round(100.0 * last / before) / 100.0), ")");
}

namespace {

// The paths of one cell's leaves, sorted, tile the cell iff they form a complete prefix-free
// binary code in which every node halves one dimension: checked recursively on the range
// [begin, end) sharing `depth` bytes, whose next bytes must all be 2 d and 2 d + 1 for one d.
bool Tiles(const std::vector<const std::string*>& paths, size_t begin, size_t end, size_t depth,
           int n) {
  if (end - begin == 1 && paths[begin]->size() == depth) return true;
  for (size_t i = begin; i < end; ++i)
    if (paths[i]->size() <= depth) return false;  // a leaf with descendants, or repeated
  const int dim = static_cast<unsigned char>((*paths[begin])[depth]) / 2;
  if (dim >= n) return false;
  size_t i = begin;
  for (int side = 0; side < 2; ++side) {
    size_t j = i;
    while (j < end && static_cast<unsigned char>((*paths[j])[depth]) == 2 * dim + side) ++j;
    if (j == i || !Tiles(paths, i, j, depth + 1, n)) return false;
    i = j;
  }
  return i == end;
}

}  // namespace

ReplaySummary ReplayProof(const ClosedLoop& loop, double rho, const SoundVerifierOptions& o,
                          const std::vector<ProofLeaf>& leaves) {
  o.Validate();
  CheckProblem(loop, rho);
  const Problem& p = loop.problem();
  const int n = p.n();
  const ClfBoundedController* structured = ClfLaw(loop.controller());
  ReplaySummary out;
  out.leaves = static_cast<int64_t>(leaves.size());
  const int per_side = InitialCells(o, n);
  const int64_t cells = static_cast<int64_t>(std::pow(per_side, n));
  std::vector<std::vector<const std::string*>> by_cell(cells);
  for (const ProofLeaf& leaf : leaves) {
    if (leaf.cell < 0 || leaf.cell >= cells) {
      out.problem = StrCat("a leaf names cell ", leaf.cell, " of ", cells);
      return out;
    }
    for (char step : leaf.path)
      if (static_cast<unsigned char>(step) >= 2 * n) {
        out.problem = StrCat("a leaf of cell ", leaf.cell, " splits dimension ",
                             static_cast<unsigned char>(step) / 2, " of ", n);
        return out;
      }
    by_cell[leaf.cell].push_back(&leaf.path);
  }
  for (int64_t c = 0; c < cells; ++c) {
    auto& paths = by_cell[c];
    std::sort(paths.begin(), paths.end(), [](const std::string* a, const std::string* b) {
      return std::lexicographical_compare(
          a->begin(), a->end(), b->begin(), b->end(), [](char x, char y) {
            return static_cast<unsigned char>(x) < static_cast<unsigned char>(y);
          });
    });
    if (paths.empty() || !Tiles(paths, 0, paths.size(), 0, n)) {
      out.problem =
          StrCat("the leaves of cell ", c, " do not tile it (a box missing, repeated or nested)");
      return out;
    }
  }
  std::vector<char> ok(leaves.size(), 0);
  const int threads = ResolveThreads(o.threads);
  std::vector<ClosedLoop::Workspace> ws = Workspaces(loop, threads);
#pragma omp parallel for schedule(dynamic, 64) num_threads(threads)
  for (size_t i = 0; i < leaves.size(); ++i) {
    const Decision d =
        DecideBox(loop, structured, BoxOf(p, per_side, leaves[i].cell, leaves[i].path), rho, o,
                  ws[omp_get_thread_num()]);
    ok[i] = leaves[i].verdict != ProofLeaf::Verdict::kFailed && d.verdict == leaves[i].verdict;
  }
  for (size_t i = 0; i < leaves.size(); ++i) {
    if (!ok[i]) {
      out.problem = StrCat("leaf ", i, " (cell ", leaves[i].cell, ", depth ", leaves[i].path.size(),
                           ") does not show what it records");
      return out;
    }
    ++out.rechecked;
  }
  out.valid = true;
  return out;
}

}  // namespace lyap
