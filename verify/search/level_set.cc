#include "verify/search/level_set.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/base/error.h"

namespace lyap {

void LevelSetOptions::Validate() const {
  if (starts_per_face < 1 || face_points < 2 || face_search.max_evaluations < 1 || max_rounds < 1)
    throw InputError(
        "level set: starts_per_face, max_evaluations, max_rounds >= 1, face_points >= 2");
  if (!(face_search.xtol_rel > 0.0) || !(relative_margin >= 0.0 && relative_margin < 1.0))
    throw InputError("level set: xtol_rel > 0 and relative_margin in [0, 1)");
  solver.Validate();
}

namespace {

// The grid of the face s_fixed = value (face_points per side, at most ~2e5 points) with V at
// each point, the starts of the face's local searches.
std::vector<std::pair<double, Vec>> FaceSeeds(const ClosedLoop& loop, int fixed, double value,
                                              int face_points) {
  const Box& box = loop.problem().domain;
  const int n = box.dim();
  const int free_dims = n - 1;
  const int per_side =
      free_dims == 0
          ? 1
          : std::max(2, std::min(face_points, static_cast<int>(std::pow(2e5, 1.0 / free_dims))));
  int64_t total = 1;
  for (int d = 0; d < free_dims; ++d) total *= per_side;
  std::vector<std::pair<double, Vec>> seeds;
  Vec s(n), g(n);
  for (int64_t idx = 0; idx < total; ++idx) {
    int64_t rest = idx;
    for (int i = 0; i < n; ++i) {
      if (i == fixed) {
        s[i] = value;
        continue;
      }
      const int k = static_cast<int>(rest % per_side);
      rest /= per_side;
      s[i] = box.lo[i] + (box.hi[i] - box.lo[i]) * k / std::max(1, per_side - 1);
    }
    seeds.push_back({loop.VWithGradient(s.data(), g.data()), s});
  }
  return seeds;
}

}  // namespace

double MinimumOfVOnBoundary(const ClosedLoop& loop, const LevelSetOptions& options, Vec* argmin,
                            int64_t* evaluations) {
  const Box& box = loop.problem().domain;
  const int n = box.dim();
  double best = std::numeric_limits<double>::infinity();
  Vec best_s(n), g(n);
  int64_t evals = 0;
  for (int fixed = 0; fixed < n; ++fixed) {
    for (double value : {box.lo[fixed], box.hi[fixed]}) {
      std::vector<std::pair<double, Vec>> seeds =
          FaceSeeds(loop, fixed, value, options.face_points);
      const size_t k = std::min<size_t>(options.starts_per_face, seeds.size());
      std::partial_sort(seeds.begin(), seeds.begin() + k, seeds.end(),
                        [](const auto& a, const auto& b) { return a.first < b.first; });
      for (size_t i = 0; i < k; ++i) {
        if (seeds[i].first < best) best = seeds[i].first, best_s = seeds[i].second;
        if (n == 1) continue;  // a face of a 1-D box is a point
        const int face = 2 * fixed + (value == box.lo[fixed] ? 0 : 1);
        const Vec full =
            LocalMinimumOnFace(loop, face, seeds[i].second, options.face_search, evals);
        const double V = loop.VWithGradient(full.data(), g.data());
        if (V < best) best = V, best_s = full;
      }
    }
  }
  if (argmin) *argmin = best_s;
  if (evaluations) *evaluations += evals;
  return best;
}

LevelSetSummary FindLevelSet(const ClosedLoop& loop, const LevelSetOptions& options,
                             double rho_cap) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  LevelSetSummary out;
  out.boundary_min_v = MinimumOfVOnBoundary(loop, options, &out.argmin_boundary, &out.evaluations);
  double hi = out.boundary_min_v * (1.0 - options.relative_margin);
  if (rho_cap > 0.0) hi = std::min(hi, rho_cap);
  double lo = 0.0;
  const IpoptVerifier solver(options.solver);
  auto violation_free = [&](double rho) {
    ++out.rounds;
    return !solver.Verify(loop, rho).violation_found;
  };
  if (hi > 0.0 && violation_free(hi)) {
    lo = hi;
  } else {
    while (hi > 0.0 && out.rounds < options.max_rounds && hi - lo > options.rho_tolerance * hi) {
      const double mid = 0.5 * (lo + hi);
      (violation_free(mid) ? lo : hi) = mid;
    }
  }
  out.rho = lo;
  out.rho_upper = hi;
  out.violation_free = lo > 0.0;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::string LevelSetSummary::BriefReport() const {
  return StrCat("rho = ", rho, " (bracket [", rho, ", ", rho_upper, "], min V on the boundary ",
                boundary_min_v, "), ", rounds, " solver searches, ", seconds, " s");
}

}  // namespace lyap
