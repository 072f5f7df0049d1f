#pragma once
// A regular grid over a box: N_i points per dimension including both faces, spacing
// h_i = (hi_i - lo_i)/(N_i - 1) <= the requested spacing. Points are numbered with
// dimension 0 fastest.
#include <cstdint>

#include "core/math/box.h"

namespace lyap {

class Grid {
 public:
  // Throws InputError if the spacing is not positive and finite, or the grid would exceed
  // max_points.
  Grid(const Box& box, double spacing, int64_t max_points);

  // The number of points such a grid would have (as a double: it can exceed any integer
  // type), without building it. Spacing must be positive.
  static double PointCount(const Box& box, double spacing);

  int dim() const { return box_.dim(); }
  const Box& box() const { return box_; }
  int64_t size() const { return size_; }
  const Eigen::VectorXi& points_per_dim() const { return count_; }
  const Vec& spacing() const { return h_; }
  double cell_volume() const { return h_.prod(); }

  // Writes point `index` into s (dim entries).
  void Point(int64_t index, double* s) const;
  // Points first .. first+count-1 into the columns of S (dim x count, column-major) and
  // whether each lies on a face; one division per block instead of per point.
  void Points(int64_t first, int count, double* S, uint8_t* on_boundary) const;

 private:
  Box box_;
  Eigen::VectorXi count_;
  Vec h_;
  int64_t size_ = 0;
};

}  // namespace lyap
