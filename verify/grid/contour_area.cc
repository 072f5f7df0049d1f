#include "verify/grid/contour_area.h"

#include <cmath>

#include "core/base/error.h"

namespace lyap {

double SublevelAreaByContour(const Grid& grid, const std::vector<double>& V, double rho) {
  if (grid.dim() != 2) throw InputError("contour area: the grid must be 2-D");
  if (static_cast<int64_t>(V.size()) != grid.size())
    throw InputError("contour area: one value per grid point is needed");
  const int nx = grid.points_per_dim()[0], ny = grid.points_per_dim()[1];
  const double hx = grid.spacing()[0], hy = grid.spacing()[1];
  double area = 0.0;
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      // Corners counter-clockwise in cell coordinates.
      const double cx[4] = {0.0, hx, hx, 0.0}, cy[4] = {0.0, 0.0, hy, hy};
      const double v[4] = {V[j * nx + i], V[j * nx + i + 1], V[(j + 1) * nx + i + 1],
                           V[(j + 1) * nx + i]};
      int inside = 0;
      for (double x : v) inside += x <= rho;
      if (inside == 0) continue;
      if (inside == 4) {
        area += hx * hy;
        continue;
      }
      // The polygon {V <= rho} of this cell: inside corners and edge crossings, in order.
      double px[8], py[8];
      int k = 0;
      for (int c = 0; c < 4; ++c) {
        const int d = (c + 1) % 4;
        if (v[c] <= rho) px[k] = cx[c], py[k] = cy[c], ++k;
        if ((v[c] <= rho) != (v[d] <= rho)) {
          const double t = (rho - v[c]) / (v[d] - v[c]);
          px[k] = cx[c] + t * (cx[d] - cx[c]);
          py[k] = cy[c] + t * (cy[d] - cy[c]);
          ++k;
        }
      }
      double twice = 0.0;
      for (int a = 0; a < k; ++a) {
        const int b = (a + 1) % k;
        twice += px[a] * py[b] - px[b] * py[a];
      }
      area += 0.5 * std::abs(twice);
    }
  }
  return area;
}

}  // namespace lyap
