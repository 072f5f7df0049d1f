#include "verify/grid/initial_states.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/base/error.h"
#include "core/math/random_points.h"

namespace lyap {

Mat SampleBox(const Box& box, int count, uint64_t seed) {
  Mat S(box.dim(), count);
  for (int j = 0; j < count; ++j) UniformPointInBox(box, seed, j, S.col(j).data());
  return S;
}

namespace {

void RequireLevel(double rho) {
  if (!std::isfinite(rho) || !(rho > 0.0))
    throw InputError(
        StrCat("cannot sample {V <= rho} for rho = ", rho, ": there is no certified region"));
}

// Draws points begin .. begin+draws-1 of the stream `seed`, uniform in `from`, and calls
// inside(s) for each with V(s) <= rho, in order, until it returns false.
template <typename Inside>
void DrawInside(const Clf& clf, const Box& from, double rho, uint64_t seed, int64_t begin,
                int64_t draws, Inside&& inside) {
  constexpr int kBlock = 1024;
  auto ws = clf.CreateWorkspace(kBlock);
  Mat block(from.dim(), kBlock), grad(from.dim(), kBlock);
  Vec V(kBlock);
  for (int64_t first = begin; first < begin + draws; first += kBlock) {
    const int count = static_cast<int>(std::min<int64_t>(kBlock, begin + draws - first));
    for (int c = 0; c < count; ++c) UniformPointInBox(from, seed, first + c, block.col(c).data());
    clf.Evaluate(block.leftCols(count), V.head(count), grad.leftCols(count), *ws);
    for (int c = 0; c < count; ++c)
      if (V[c] <= rho && !inside(block.col(c))) return;
  }
}

}  // namespace

Mat PointsInSublevelSet(const Clf& clf, const Mat& points, double rho) {
  constexpr int kBlock = 1024;
  const int n = static_cast<int>(points.rows());
  auto ws = clf.CreateWorkspace(kBlock);
  Mat grad(n, kBlock);
  Vec V(kBlock);
  std::vector<long> keep;
  for (long first = 0; first < points.cols(); first += kBlock) {
    const int count = static_cast<int>(std::min<long>(kBlock, points.cols() - first));
    clf.Evaluate(points.middleCols(first, count), V.head(count), grad.leftCols(count), *ws);
    for (int c = 0; c < count; ++c)
      if (V[c] <= rho) keep.push_back(first + c);
  }
  Mat out(n, static_cast<long>(keep.size()));
  for (size_t i = 0; i < keep.size(); ++i) out.col(static_cast<long>(i)) = points.col(keep[i]);
  return out;
}

Box SublevelBoundingBox(const Clf& clf, const Box& box, double rho, const Vec& center,
                        uint64_t seed, int samples) {
  RequireLevel(rho);
  constexpr int kMinInside = 64, kMaxRounds = 40;
  const int n = box.dim();
  Box search = box;
  for (int round = 0; round < kMaxRounds; ++round) {
    Vec lo = Vec::Constant(n, 1e300), hi = Vec::Constant(n, -1e300);
    int inside = 0;
    DrawInside(clf, search, rho, seed + round, 0, samples, [&](const auto& s) {
      ++inside;
      lo = lo.cwiseMin(s);
      hi = hi.cwiseMax(s);
      return true;
    });
    const Vec spacing = (search.hi - search.lo) * std::pow(double(samples), -1.0 / n);
    if (inside < kMinInside) {
      // Too few points inside: look closer to the centre.
      search.lo = center + 0.5 * (search.lo - center);
      search.hi = center + 0.5 * (search.hi - center);
      continue;
    }
    const Box found{(lo - 2 * spacing).cwiseMax(box.lo), (hi + 2 * spacing).cwiseMin(box.hi)};
    bool reaches_side = false;
    for (int i = 0; i < n; ++i) {
      reaches_side |= found.lo[i] <= search.lo[i] && search.lo[i] > box.lo[i];
      reaches_side |= found.hi[i] >= search.hi[i] && search.hi[i] < box.hi[i];
    }
    if (!reaches_side) return found;
    search.lo = (center + 2.0 * (search.lo - center)).cwiseMax(box.lo);
    search.hi = (center + 2.0 * (search.hi - center)).cwiseMin(box.hi);
  }
  return box;  // no stable estimate: the whole box, which holds the set by definition
}

Mat SampleSublevelSet(const Clf& clf, const Box& box, const Vec& center, double rho, int count,
                      uint64_t seed, int64_t max_draws) {
  RequireLevel(rho);
  {
    auto ws = clf.CreateWorkspace(1);
    Mat grad(box.dim(), 1);
    Vec V_center(1);
    clf.Evaluate(center, V_center, grad, *ws);
    if (!(V_center[0] <= rho))
      throw InputError(StrCat("{V <= ", rho, "} is empty: V(s*) = ", V_center[0],
                              " is above that level, so no start can be drawn from it"));
  }
  Mat S(box.dim(), count);
  int found = 0;
  bool hopeless = false;
  int64_t drawn = 0;
  // Draws from `from` until `count` are found or `draws` are spent, or, after 2^20 draws,
  // until the rate so far says `draws` cannot suffice: even at the upper end of its range,
  // (found + 3) / drawn (the 95 % bound for a rare event), count / rate exceeds `draws`.
  auto draw = [&](const Box& from, int64_t draws) {
    drawn = 0;
    while (found < count && drawn < draws && !hopeless) {
      const int64_t segment = std::min(draws - drawn, std::max<int64_t>(int64_t(1) << 20, drawn));
      DrawInside(clf, from, rho, seed, drawn, segment, [&](const auto& s) {
        S.col(found++) = s;
        return found < count;
      });
      drawn += segment;
      hopeless = found < count && drawn >= (int64_t(1) << 20) &&
                 static_cast<double>(count) * static_cast<double>(drawn) / (found + 3.0) >
                     static_cast<double>(draws);
    }
  };
  const int64_t trial = std::min<int64_t>(max_draws, 1000 * int64_t(count) + 1024);
  draw(box, trial);
  if (found < count && max_draws > 0) {
    found = 0;  // start over in the smaller box, so the sample stays uniform in the set
    hopeless = false;
    draw(SublevelBoundingBox(clf, box, rho, center, seed), max_draws);
  }
  if (found < count)
    throw InputError(StrCat(
        "found only ", found, " of ", count, " states with V <= ", rho, " in ", drawn,
        " uniform draws",
        hopeless ? StrCat(" (at that rate more than ", max_draws, " would be needed)") : "",
        "; the set is too small a part of the domain to sample: give a larger level or fewer "
        "starts"));
  return S;
}

}  // namespace lyap
