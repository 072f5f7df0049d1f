#include "verify/sound/sound_verifier.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/base/error.h"
#include "core/base/threads.h"
#include "verify/sound/structured_sup.h"

namespace lyap {

void SoundVerifierOptions::Validate() const {
  if (!std::isfinite(ball_radius) || ball_radius < 0.0)
    throw InputError(StrCat("sound verifier: ball_radius = ", ball_radius, " must be >= 0"));
  if (!std::isfinite(min_half_width) || !(min_half_width > 0.0))
    throw InputError(
        StrCat("sound verifier: min_half_width = ", min_half_width, " must be positive"));
  if (initial_cells < 1 || initial_cells > 4096 || max_boxes < 1)
    throw InputError("sound verifier: initial_cells in [1, 4096], max_boxes >= 1");
  if (!(max_seconds > 0.0))
    throw InputError(StrCat("sound verifier: max_seconds = ", max_seconds, " must be positive"));
  ValidateThreads(threads, "sound verifier");
}

namespace {

constexpr int kMaxProverDim = 8;  // a child index fits a byte

struct Cell {
  StateBuffer lo, hi;
  int64_t cell = 0;
  std::string path;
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

Cell InitialCell(const Problem& p, int cells, int64_t index) {
  Cell c{StateBuffer(p.n()), StateBuffer(p.n()), index, {}};
  p.domain.Cell(cells, index, c.lo.data(), c.hi.data());
  return c;
}

Cell Child(const Cell& parent, int child) {
  Cell c = parent;
  for (int j = 0; j < parent.lo.size(); ++j) {
    const double mid = 0.5 * (parent.lo[j] + parent.hi[j]);
    if (child >> j & 1)
      c.lo[j] = mid;
    else
      c.hi[j] = mid;
  }
  c.path.push_back(static_cast<char>(child));
  return c;
}

// The implemented loop (in double) at the box's centre: V' there, and whether that is a true
// counterexample (V' >= 0 with the centre inside {V <= rho}).
struct CentreCheck {
  double vdot;
  bool counterexample;
};
CentreCheck CheckCentre(const ClosedLoop& loop, const Cell& c, double rho,
                        ClosedLoop::Workspace& ws) {
  const StateBuffer centre = 0.5 * (c.lo + c.hi);
  StateBuffer s_dot(loop.problem().n());
  InputBuffer u(loop.problem().m());
  loop.VectorField(centre.data(), s_dot.data(), u.data(), ws);
  return {ws.point.V_dot, ws.point.V_dot >= 0.0 && ws.V[0] <= rho};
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
  bool split;  // undecided and still wider than min_half_width
};

// What one box shows: the one decision the prover and the replay share.
Decision DecideBox(const ClosedLoop& loop, const ClfBoundedController* structured, const Cell& c,
                   double rho, const SoundVerifierOptions& o, ClosedLoop::Workspace& ws) {
  const Problem& p = loop.problem();
  const int n = p.n();
  Interval box[kMaxStateDim];
  bool in_ball = true;
  double half = 0.0;
  for (int j = 0; j < n; ++j) {
    box[j] = Interval(c.lo[j], c.hi[j]);
    // Inside C_R: both ends within R of s*, with the subtraction rounded outward.
    const Interval d = box[j] - p.s_star[j];
    in_ball = in_ball && d.lo >= -o.ball_radius && d.hi <= o.ball_radius;
    half = std::max(half, 0.5 * (c.hi[j] - c.lo[j]));
  }
  if (in_ball) return {ProofLeaf::Verdict::kBall, 0.0, false};
  ClosedLoop::BoxTerms t;
  loop.EncloseBox(box, t, o.mean_value);
  if (t.V.lo > rho) return {ProofLeaf::Verdict::kOutside, t.V.lo, false};
  const double bound = structured ? ClfVdotUpperBound(t.a, t.c, *structured) : t.vdot.hi;
  if (bound < 0.0) return {ProofLeaf::Verdict::kProven, bound, false};
  // Undecided. A centre inside {V <= rho} with V' > 0 there is a true counterexample: no
  // splitting can prove the box, so it fails now.
  const bool splittable = half > o.min_half_width;
  return {ProofLeaf::Verdict::kFailed, t.V.lo,
          splittable && !(CheckCentre(loop, c, rho, ws).counterexample)};
}

}  // namespace

namespace {

Cell CellOfLeaf(const Problem& p, int initial_cells, const ProofLeaf& leaf) {
  Cell c = InitialCell(p, initial_cells, leaf.cell);
  for (char child : leaf.path) c = Child(c, static_cast<unsigned char>(child));
  return c;
}

}  // namespace

void LeafBox(const Problem& p, int initial_cells, const ProofLeaf& leaf, double* lo, double* hi) {
  const Cell c = CellOfLeaf(p, initial_cells, leaf);
  for (int j = 0; j < p.n(); ++j) lo[j] = c.lo[j], hi[j] = c.hi[j];
}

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
  out.vdot_bound = !structured ? "interval enclosure of V'"
                   : p.m() == 1
                       ? "structured supremum over [a] x [b] (CLF controller)"
                       : "structured upper bound over [a] x [c] (CLF controller, m inputs)";
  out.smallest_half_width = std::numeric_limits<double>::infinity();

  std::vector<Cell> level;
  const int64_t cells = static_cast<int64_t>(std::pow(o.initial_cells, n));
  for (int64_t index = 0; index < cells; ++index)
    level.push_back(InitialCell(p, o.initial_cells, index));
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
      decision[i] = DecideBox(loop, structured, level[i], rho, o, ws[omp_get_thread_num()]);
    }
    if (out_of_time.load()) {
      out.time_limit_reached = true;
      break;
    }
    std::vector<Cell> next;
    for (size_t i = 0; i < level.size(); ++i) {
      const Decision& d = decision[i];
      if (d.split) {
        for (int child = 0; child < (1 << n); ++child) next.push_back(Child(level[i], child));
        continue;
      }
      out.leaves.push_back({level[i].cell, level[i].path, d.verdict, d.bound});
      switch (d.verdict) {
        case ProofLeaf::Verdict::kProven:
          ++out.proven_leaves;
          max_bound = std::max(max_bound, d.bound);
          for (int j = 0; j < n; ++j)
            out.smallest_half_width =
                std::min(out.smallest_half_width, 0.5 * (level[i].hi[j] - level[i].lo[j]));
          break;
        case ProofLeaf::Verdict::kOutside:
          ++out.outside_leaves;
          break;
        case ProofLeaf::Verdict::kBall:
          ++out.ball_leaves;
          break;
        case ProofLeaf::Verdict::kFailed: {
          const CentreCheck centre = CheckCentre(loop, level[i], rho, ws[0]);
          FailedBox f{level[i].lo, level[i].hi, 0.5 * (level[i].lo + level[i].hi),
                      centre.vdot, d.bound,     centre.counterexample};
          out.counterexamples += f.counterexample;
          out.failed.push_back(std::move(f));
          break;
        }
      }
    }
    if (o.progress)
      o.progress({depth, static_cast<int64_t>(level.size()), out.boxes,
                  static_cast<int64_t>(out.failed.size()), elapsed()});
    level.swap(next);
  }
  out.proven = !out.box_limit_reached && !out.time_limit_reached && out.failed.empty();
  out.delta = out.proven_leaves > 0 ? -max_bound : 0.0;
  if (out.proven_leaves == 0) out.smallest_half_width = 0.0;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

namespace {

// The paths of one cell's leaves, sorted, tile the cell iff they form a complete prefix-free
// code over 2^n children: checked recursively on the range [begin, end) sharing `depth` chars.
bool Tiles(const std::vector<const std::string*>& paths, size_t begin, size_t end, size_t depth,
           int children) {
  if (end - begin == 1 && paths[begin]->size() == depth) return true;
  size_t i = begin;
  for (int child = 0; child < children; ++child) {
    size_t j = i;
    while (j < end && paths[j]->size() > depth &&
           static_cast<unsigned char>((*paths[j])[depth]) == child)
      ++j;
    if (j == i || !Tiles(paths, i, j, depth + 1, children)) return false;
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
  const int64_t cells = static_cast<int64_t>(std::pow(o.initial_cells, n));
  std::vector<std::vector<const std::string*>> by_cell(cells);
  for (const ProofLeaf& leaf : leaves) {
    if (leaf.cell < 0 || leaf.cell >= cells) {
      out.problem = StrCat("a leaf names cell ", leaf.cell, " of ", cells);
      return out;
    }
    for (char child : leaf.path)
      if (static_cast<unsigned char>(child) >= (1u << n)) {
        out.problem = StrCat("a leaf of cell ", leaf.cell, " names child ",
                             static_cast<int>(static_cast<unsigned char>(child)));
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
    if (paths.empty() || !Tiles(paths, 0, paths.size(), 0, 1 << n)) {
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
    const Decision d = DecideBox(loop, structured, CellOfLeaf(p, o.initial_cells, leaves[i]), rho,
                                 o, ws[omp_get_thread_num()]);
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
