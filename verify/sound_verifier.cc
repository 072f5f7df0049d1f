#include "verify/sound_verifier.h"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "verify/structured_sup.h"

namespace lyap {

void SoundVerifierOptions::Validate() const {
  if (!std::isfinite(ball_radius) || ball_radius < 0.0)
    throw InputError(StrCat("sound verifier: ball_radius = ", ball_radius, " must be >= 0"));
  if (!std::isfinite(min_half_width) || !(min_half_width > 0.0))
    throw InputError(StrCat("sound verifier: min_half_width = ", min_half_width, " must be positive"));
  if (initial_cells < 1 || initial_cells > 4096 || max_boxes < 1 || threads < 0)
    throw InputError("sound verifier: initial_cells in [1, 4096], max_boxes >= 1, threads >= 0");
}

namespace {

struct Cell {
  StateBuffer lo, hi;
};
enum class Verdict : uint8_t { kProven, kOutside, kBall, kSplit, kFailed };

}  // namespace

SoundVerificationSummary ProveDecrease(const ClosedLoop& loop, double rho, const SoundVerifierOptions& o) {
  o.Validate();
  const auto start = std::chrono::steady_clock::now();
  const auto* controller = dynamic_cast<const ClfBoundedController*>(&loop.controller());
  const Problem& p = loop.problem();
  if (!controller || p.m() != 1)
    throw InputError("the sound verifier handles the CLF-based controller with one input (so far)");
  if (!std::isfinite(rho) || !(rho > 0.0)) throw InputError(StrCat("sound verifier: rho = ", rho, " must be positive"));
  const int n = p.n();
  SoundVerificationSummary out;
  out.rho = rho;
  out.ball_radius = o.ball_radius;
  out.delta = std::numeric_limits<double>::infinity();

  std::vector<Cell> level;
  const int64_t cells = static_cast<int64_t>(std::pow(o.initial_cells, n));
  for (int64_t index = 0; index < cells; ++index) {
    Cell c{StateBuffer(n), StateBuffer(n)};
    int64_t rest = index;
    for (int j = 0; j < n; ++j) {
      const int k = static_cast<int>(rest % o.initial_cells);
      rest /= o.initial_cells;
      const double w = (p.domain.hi[j] - p.domain.lo[j]) / o.initial_cells;
      c.lo[j] = p.domain.lo[j] + k * w;
      c.hi[j] = k + 1 == o.initial_cells ? p.domain.hi[j] : p.domain.lo[j] + (k + 1) * w;
    }
    level.push_back(c);
  }
  const int threads = o.threads > 0 ? o.threads : omp_get_max_threads();
  double max_bound = -std::numeric_limits<double>::infinity();
  while (!level.empty()) {
    if (out.boxes + static_cast<int64_t>(level.size()) > o.max_boxes) {
      out.box_limit_reached = true;
      break;
    }
    out.boxes += static_cast<int64_t>(level.size());
    std::vector<Verdict> verdict(level.size());
    std::vector<double> bound(level.size(), -std::numeric_limits<double>::infinity());
#pragma omp parallel for schedule(dynamic, 64) num_threads(threads)
    for (size_t i = 0; i < level.size(); ++i) {
      const Cell& c = level[i];
      Interval box[kMaxStateDim];
      double far2 = 0.0, half = 0.0;
      for (int j = 0; j < n; ++j) {
        box[j] = Interval(c.lo[j], c.hi[j]);
        const double d = std::max(std::abs(c.lo[j] - p.s_star[j]), std::abs(c.hi[j] - p.s_star[j]));
        far2 += d * d;
        half = std::max(half, 0.5 * (c.hi[j] - c.lo[j]));
      }
      // Inside the ball: its farthest corner is (rounded up) within R.
      if (Up(std::sqrt(Up(far2)), 2) < o.ball_radius) {
        verdict[i] = Verdict::kBall;
        continue;
      }
      ClosedLoop::BoxTerms t;
      loop.EncloseBox(box, t);
      if (t.V.lo > rho) {
        verdict[i] = Verdict::kOutside;
        continue;
      }
      bound[i] = ClfVdotUpperBound(t.a, t.c[0], *controller);
      verdict[i] = bound[i] < 0.0 ? Verdict::kProven : half > o.min_half_width ? Verdict::kSplit : Verdict::kFailed;
    }
    std::vector<Cell> next;
    auto ws = loop.CreateWorkspace(1);
    for (size_t i = 0; i < level.size(); ++i) {
      switch (verdict[i]) {
        case Verdict::kProven:
          ++out.proven_leaves;
          max_bound = std::max(max_bound, bound[i]);
          break;
        case Verdict::kOutside: ++out.outside_leaves; break;
        case Verdict::kBall: ++out.ball_leaves; break;
        case Verdict::kFailed: {
          FailedBox f{level[i].lo, level[i].hi, 0.5 * (level[i].lo + level[i].hi), 0.0};
          StateBuffer s_dot(n);
          InputBuffer u(1);
          loop.VectorField(f.centre.data(), s_dot.data(), u.data(), ws);
          f.vdot_centre = ws.point.V_dot;
          out.counterexamples += f.vdot_centre >= 0.0;
          out.failed.push_back(std::move(f));
          break;
        }
        case Verdict::kSplit:
          for (int64_t child = 0; child < (int64_t(1) << n); ++child) {
            Cell c = level[i];
            for (int j = 0; j < n; ++j) {
              const double mid = 0.5 * (level[i].lo[j] + level[i].hi[j]);
              if (child >> j & 1) c.lo[j] = mid;
              else c.hi[j] = mid;
            }
            next.push_back(c);
          }
          break;
      }
    }
    level.swap(next);
  }
  out.proven = !out.box_limit_reached && out.failed.empty();
  out.delta = out.proven_leaves > 0 ? -max_bound : 0.0;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace lyap
