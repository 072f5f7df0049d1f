#include "verify/grid/grid.h"

#include <algorithm>
#include <cmath>

#include "core/base/error.h"

namespace lyap {

namespace {

// Points along one side of width `width`: both ends and at most `spacing` apart.
double PointsAlong(double width, double spacing) {
  return std::max(1.0, std::ceil(width / spacing - 1e-9)) + 1;
}

}  // namespace

double Grid::PointCount(const Box& box, double spacing) {
  double count = 1.0;
  for (int i = 0; i < box.dim(); ++i) count *= PointsAlong(box.hi[i] - box.lo[i], spacing);
  return count;
}

Grid::Grid(const Box& box, double spacing, int64_t max_points) : box_(box) {
  if (!std::isfinite(spacing) || !(spacing > 0.0))
    throw InputError(StrCat("grid spacing ", spacing, " must be positive and finite"));
  const int n = box.dim();
  count_.resize(n);
  h_.resize(n);
  size_ = 1;
  for (int i = 0; i < n; ++i) {
    const double points = PointsAlong(box.hi[i] - box.lo[i], spacing);
    if (points > static_cast<double>(max_points) || points > 2e9)
      throw InputError(StrCat("grid spacing ", spacing, " gives too many points"));
    count_[i] = static_cast<int>(points);
    h_[i] = (box.hi[i] - box.lo[i]) / (count_[i] - 1);
    if (static_cast<double>(size_) * count_[i] > static_cast<double>(max_points))
      throw InputError(StrCat("a grid of spacing ", spacing, " over the domain has more than ",
                              max_points, " points; choose a larger spacing"));
    size_ *= count_[i];
  }
}

void Grid::Point(int64_t index, double* s) const {
  for (int i = 0; i < dim(); ++i) {
    const int k = static_cast<int>(index % count_[i]);
    index /= count_[i];
    // Last point exactly on hi, so faces are hit without rounding.
    s[i] = k + 1 == count_[i] ? box_.hi[i] : box_.lo[i] + k * h_[i];
  }
}

void Grid::Points(int64_t first, int count, double* S, uint8_t* on_boundary) const {
  const int n = dim();
  int k[kMaxStateDim];
  int64_t rest = first;
  for (int i = 0; i < n; ++i) {
    k[i] = static_cast<int>(rest % count_[i]);
    rest /= count_[i];
  }
  for (int c = 0; c < count; ++c) {
    bool face = false;
    for (int i = 0; i < n; ++i) {
      S[c * n + i] = k[i] + 1 == count_[i] ? box_.hi[i] : box_.lo[i] + k[i] * h_[i];
      face |= k[i] == 0 || k[i] + 1 == count_[i];
    }
    on_boundary[c] = face;
    for (int i = 0; i < n && ++k[i] == count_[i]; ++i) k[i] = 0;  // odometer
  }
}

}  // namespace lyap
