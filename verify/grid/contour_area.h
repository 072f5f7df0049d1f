#pragma once
// Area of a sublevel set {V <= rho} in 2-D from V on a grid: marching squares with linear
// interpolation along the cell edges, the piece of each cell enclosed by the contour measured
// by the shoelace formula (Green's theorem on the contour, cell by cell), as the paper does.
// Exact for V affine on each cell edge; error O(h^2) for smooth V.
#include <vector>

#include "verify/grid/grid.h"

namespace lyap {

// V holds one value per grid point in the grid's order. Throws InputError unless the grid
// is 2-D and V has its size.
double SublevelAreaByContour(const Grid& grid, const std::vector<double>& V, double rho);

}  // namespace lyap
