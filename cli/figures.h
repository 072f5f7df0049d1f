#pragma once
// The figures users look at, drawn by gnuplot (Debian's gnuplot-nox, pngcairo terminal):
//   figure_v.png             V as a colour map with level sets and the certified ROA contour
//   figure_vdot.png          dV/dt with its zero contour outlined and counterexamples marked
//   figure_trajectories.png  closed-loop trajectories over the ROA, start and end points
//   figure_v_of_t.png        V(t) along the trajectories
// For n > 2 the maps are a 2-D slice through the chosen states, the others held fixed, and
// trajectories are projected onto it (the titles say so).
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/model/model.h"
#include "verify/report/certified_region.h"
#include "verify/simulate/simulator.h"

namespace lyap {

struct FigureOptions {
  int width = 900;  // pixels
  int height = 720;
  int resolution = 301;  // map samples per axis
  int slice_x = 0;       // state indices on the axes
  int slice_y = 1;
  Vec slice_at;  // the other states' values for n > 2; empty: s*
  // Throws InputError on a size below 64 x 64 or above 8000 x 8000, a resolution outside
  // [11, 4001], slice indices out of range or equal, or slice_at of the wrong size.
  void Validate(int state_dim) const;
};

// Writes the four figures into `dir` (each atomically) and returns their paths. Throws
// InputError when gnuplot is missing or fails (its messages are included).
// The names WriteFigures writes, as a pattern (core/io/atomic_file.h).
inline constexpr const char* kFigureNames = "figure_*.png";
std::vector<std::filesystem::path> WriteFigures(const Model& model, const CertifiedRegion& region,
                                                const std::vector<Trajectory>& trajectories,
                                                const FigureOptions& options,
                                                const std::filesystem::path& dir);

}  // namespace lyap
