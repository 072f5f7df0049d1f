#include "cli/figures.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "cli/gnuplot.h"
#include "core/base/error.h"
#include "core/io/atomic_file.h"

namespace lyap {

namespace fs = std::filesystem;

void FigureOptions::Validate(int n) const {
  if (width < 64 || height < 64 || width > 8000 || height > 8000)
    throw InputError(
        StrCat("figure size ", width, "x", height, " must be between 64x64 and 8000x8000"));
  if (resolution < 11 || resolution > 4001)
    throw InputError(StrCat("figure resolution ", resolution, " must be in [11, 4001]"));
  if (slice_x < 0 || slice_x >= n || slice_y < 0 || slice_y >= n || slice_x == slice_y)
    throw InputError(
        StrCat("slice (", slice_x, ", ", slice_y, ") must name two different states of ", n));
  if (slice_at.size() != 0 && slice_at.size() != n)
    throw InputError(StrCat("the slice point has ", slice_at.size(), " entries, the system ", n));
  if (slice_at.size() != 0 && !slice_at.allFinite())
    throw InputError("the slice point is not finite");
}

namespace {

std::string Num(double x) { return StrCat(x); }

// V and dV/dt on the slice, in gnuplot's "nonuniform matrix" layout.
struct SliceMaps {
  Vec xs, ys;
  Mat V, V_dot;  // rows: y, columns: x
};

SliceMaps EvaluateSlice(const Model& model, const FigureOptions& o) {
  const Problem& p = model.problem;
  const ClosedLoop loop = model.closed_loop();
  const int n = p.n(), N = o.resolution;
  SliceMaps maps;
  maps.xs = Vec::LinSpaced(N, p.domain.lo[o.slice_x], p.domain.hi[o.slice_x]);
  maps.ys = Vec::LinSpaced(N, p.domain.lo[o.slice_y], p.domain.hi[o.slice_y]);
  maps.V.resize(N, N);
  maps.V_dot.resize(N, N);
  const Vec at = o.slice_at.size() ? o.slice_at : p.s_star;
  auto ws = loop.CreateWorkspace(N);
  Mat S(n, N);
  Vec V(N), V_dot(N);
  for (int r = 0; r < N; ++r) {
    for (int c = 0; c < N; ++c) {
      S.col(c) = at;
      S(o.slice_x, c) = maps.xs[c];
      S(o.slice_y, c) = maps.ys[r];
    }
    loop.EvaluateBlock(S, V, V_dot, ws);
    maps.V.row(r) = V.transpose();
    maps.V_dot.row(r) = V_dot.transpose();
  }
  return maps;
}

void WriteMatrix(const fs::path& path, const SliceMaps& maps, const Mat& values) {
  std::ofstream f(path);
  f.precision(9);
  f << maps.xs.size();
  for (double x : maps.xs) f << ' ' << x;
  f << '\n';
  for (long r = 0; r < values.rows(); ++r) {
    f << maps.ys[r];
    for (long c = 0; c < values.cols(); ++c) f << ' ' << values(r, c);
    f << '\n';
  }
  if (!f) throw InputError("cannot write the figure data to " + path.string());
}

double Quantile(const Mat& values, double q) {
  std::vector<double> v(values.data(), values.data() + values.size());
  const size_t k = static_cast<size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The certificate's counterexamples that lie on the slice (within 1 % of the domain's width
// in every other state) into cex.dat; their count.
int WriteSliceCounterexamples(const Model& model, const CertifiedRegion& region,
                              const FigureOptions& options, const Vec& at, const fs::path& tmp) {
  const Problem& p = model.problem;
  const int n = p.n(), ix = options.slice_x, iy = options.slice_y;
  std::ofstream f(tmp / "cex.dat");
  int on_slice_count = 0;
  for (const Vec& c : region.counterexamples) {
    if (c.size() != n) continue;
    bool on_slice = true;
    for (int k = 0; k < n; ++k)
      if (k != ix && k != iy && std::abs(c[k] - at[k]) > 0.01 * (p.domain.hi[k] - p.domain.lo[k]))
        on_slice = false;
    if (!on_slice) continue;
    f << c[ix] << ' ' << c[iy] << '\n';
    ++on_slice_count;
  }
  return on_slice_count;
}

// The trajectories' samples (converged and not, apart), starts and ends projected on the
// slice; the count of those that did not converge.
int WriteTrajectoryData(const std::vector<Trajectory>& trajectories, int n, int ix, int iy,
                        const fs::path& tmp) {
  std::ofstream ok(tmp / "traj_ok.dat"), bad(tmp / "traj_bad.dat"), starts(tmp / "starts.dat"),
      ends(tmp / "ends.dat");
  int failed = 0;
  for (const Trajectory& t : trajectories) {
    if (t.samples.empty() || t.start.size() != n) continue;
    std::ofstream& f = t.converged() ? ok : bad;
    failed += !t.converged();
    for (const TrajectorySample& s : t.samples)
      f << s.s[ix] << ' ' << s.s[iy] << ' ' << s.t << ' ' << std::max(s.V, 1e-300) << '\n';
    f << "\n";
    starts << t.start[ix] << ' ' << t.start[iy] << '\n';
    ends << t.samples.back().s[ix] << ' ' << t.samples.back().s[iy] << '\n';
  }
  return failed;
}

// The level sets drawn on the V figure: around the certified level, else fractions of the
// largest V on the map.
std::string ContourLevels(double rho, double v_max) {
  std::string levels;
  const double base = rho > 0 ? rho : v_max;
  static constexpr std::array<double, 4> kAroundRho = {1.0 / 16, 1.0 / 4, 4.0, 16.0};
  static constexpr std::array<double, 4> kOfMax = {0.001, 0.01, 0.1, 0.5};
  for (double f : rho > 0 ? kAroundRho : kOfMax)
    levels += (levels.empty() ? "" : ",") + Num(f * base);
  return levels;
}

}  // namespace

std::vector<fs::path> WriteFigures(const Model& model, const CertifiedRegion& region,
                                   const std::vector<Trajectory>& trajectories,
                                   const FigureOptions& options, const fs::path& dir) {
  const Problem& p = model.problem;
  const int n = p.n(), ix = options.slice_x, iy = options.slice_y;
  options.Validate(n);
  if (fs::exists(dir) && !fs::is_directory(dir))
    throw InputError("--out '" + dir.string() +
                     "' is a file: the figures go into a directory (figure_*.png); name one");
  if (!fs::is_directory(dir))
    throw InputError("figure directory '" + dir.string() + "' does not exist");
  const ScratchDirectory scratch;
  const fs::path& tmp = scratch.path();
  auto file = [&](const char* name) { return GnuplotQuote((tmp / name).string()); };

  // ---- data ----
  const SliceMaps maps = EvaluateSlice(model, options);
  const double v_max = std::max(maps.V.maxCoeff(), 1e-300);
  const double v_floor = std::max(v_max * 1e-6, 1e-300);
  WriteMatrix(tmp / "v.dat", maps, maps.V.cwiseMax(v_floor));
  WriteMatrix(tmp / "v_raw.dat", maps, maps.V);
  double q = Quantile(maps.V_dot.cwiseAbs(), 0.98);
  // Map points with dV/dt >= 0 other than s* (where dV/dt = 0 by construction).
  const int64_t nonnegative = ((maps.V_dot.array() >= 0.0) && (maps.V.array() > 0.0)).count();
  if (!(q > 0.0) || !std::isfinite(q)) q = 1.0;
  WriteMatrix(tmp / "vdot.dat", maps, maps.V_dot.cwiseMax(-q).cwiseMin(q));
  WriteMatrix(tmp / "vdot_raw.dat", maps, maps.V_dot);

  const Vec at = options.slice_at.size() ? options.slice_at : p.s_star;
  const int counterexamples_on_slice = WriteSliceCounterexamples(model, region, options, at, tmp);
  const int failed = WriteTrajectoryData(trajectories, n, ix, iy, tmp);

  // ---- titles ----
  const auto names = p.system->state_names();
  const std::string xname = names[ix], yname = names[iy];
  std::string what =
      region.verified && region.rho > 0
          ? StrCat("certified ROA {V <= ", FormatShort(region.rho), "} (", region.description, ")")
          : StrCat("NOT certified (",
                   region.description.empty() ? "no certificate" : region.description, ")");
  std::string slice;
  if (n > 2) {
    slice = "\nslice through";
    for (int k = 0; k < n; ++k)
      if (k != ix && k != iy) slice += StrCat(" ", names[k], " = ", at[k]);
  }
  const std::string head = StrCat(p.system->name(), ", ", model.clf->kind(), " CLF, ",
                                  model.controller->kind(), " controller");

  // ---- script ----
  std::ostringstream gp;
  gp.precision(12);
  gp << "set terminal pngcairo noenhanced size " << options.width << "," << options.height
     << " font 'Sans,10'\n";
  gp << "set xrange [" << Num(p.domain.lo[ix]) << ":" << Num(p.domain.hi[ix]) << "]\n";
  gp << "set yrange [" << Num(p.domain.lo[iy]) << ":" << Num(p.domain.hi[iy]) << "]\n";
  gp << "set xlabel " << GnuplotQuote(xname) << "\nset ylabel " << GnuplotQuote(yname) << "\n";
  // Contour lines come from gnuplot's own contouring, tabulated first and drawn on 2-D plots.
  gp << "set contour base\nunset surface\nset view map\n";
  const double rho = region.verified ? region.rho : 0.0;
  const std::string levels = ContourLevels(rho, v_max);
  gp << "set cntrparam levels discrete " << levels << "\nset table " << file("v_levels.dat")
     << "\nsplot " << file("v_raw.dat") << " nonuniform matrix\nunset table\n";
  if (rho > 0)
    gp << "set cntrparam levels discrete " << Num(rho) << "\nset table " << file("roa.dat")
       << "\nsplot " << file("v_raw.dat") << " nonuniform matrix\nunset table\n";
  gp << "set cntrparam levels discrete 0\nset table " << file("vdot_zero.dat") << "\nsplot "
     << file("vdot_raw.dat") << " nonuniform matrix\nunset table\n";
  gp << "unset contour\nset key top right opaque box\nset size ratio -1\n";
  const std::string roa_line =
      rho > 0 ? StrCat(", ", file("roa.dat"),
                       " using 1:2 with lines lw 3 lc rgb '#d62728' title 'certified ROA V = rho'")
              : "";
  const std::string domain_box =
      StrCat("set object 1 rect from ", Num(p.domain.lo[ix]), ",", Num(p.domain.lo[iy]), " to ",
             Num(p.domain.hi[ix]), ",", Num(p.domain.hi[iy]),
             " fs empty border lc rgb 'black' lw 1 front\n");
  gp << domain_box;

  // (a) V
  gp << "set output " << file("figure_v.png") << "\n";
  gp << "set palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n";
  gp << "set logscale cb\nset cbrange [" << Num(v_floor) << ":" << Num(v_max)
     << "]\nset cblabel 'V (log scale)'\n";
  gp << "set title " << GnuplotQuote(StrCat("V: ", head, slice, "\n", what)) << "\n";
  gp << "plot " << file("v.dat") << " nonuniform matrix with image notitle, "
     << file("v_levels.dat")
     << " using 1:2 with lines lw 1 lc rgb '#dddddd' title 'level sets of V'" << roa_line << "\n";
  gp << "unset logscale cb\n";

  // (b) dV/dt
  gp << "set output " << file("figure_vdot.png") << "\n";
  gp << "set palette defined (-1 '#2166ac', 0 '#f7f7f7', 1 '#b2182b')\n";
  gp << "set cbrange [" << Num(-q) << ":" << Num(q) << "]\nset cblabel "
     << GnuplotQuote(StrCat("dV/dt (colour clipped to +-", FormatShort(q), ")")) << "\n";
  const std::string sign_note =
      nonnegative == 0
          ? StrCat("dV/dt < 0 at all ", maps.V.size(), " map points but s*")
          : StrCat("dV/dt >= 0 at ", nonnegative, " of ", maps.V.size(), " map points (outlined)");
  gp << "set title " << GnuplotQuote(StrCat("dV/dt: ", head, slice, "\n", sign_note, "\n", what))
     << "\n";
  gp << "plot " << file("vdot.dat") << " nonuniform matrix with image notitle" << roa_line;
  if (nonnegative > 0)
    gp << ", " << file("vdot_zero.dat")
       << " using 1:2 with lines lw 2 lc rgb 'black' title 'dV/dt = 0 (outline of dV/dt >= 0)'";
  if (counterexamples_on_slice > 0)
    gp << ", " << file("cex.dat") << " using 1:2 with points pt 2 ps 1.2 lc rgb '#ff7f0e' title "
       << GnuplotQuote(StrCat("counterexamples (", counterexamples_on_slice,
                              n > 2 ? " near the slice" : "", " of the certificate's sample)"));
  gp << "\n";

  // (c) trajectories over the ROA
  const std::string traj_what =
      StrCat(trajectories.size(), " closed-loop trajectories (CVODE BDF), ",
             trajectories.size() - failed, " converged", n > 2 ? ", projected" : "");
  gp << "set output " << file("figure_trajectories.png") << "\nunset colorbox\n";
  gp << "set title "
     << GnuplotQuote(StrCat("Trajectories: ", head, slice, "\n", traj_what, "\n", what)) << "\n";
  gp << "plot " << file("v_levels.dat")
     << " using 1:2 with lines lw 1 lc rgb '#bbbbbb' title 'level sets of V'" << roa_line << ", "
     << file("traj_ok.dat") << " using 1:2 with lines lw 1 lc rgb '#1f77b4' title 'converged', ";
  if (failed > 0)
    gp << file("traj_bad.dat")
       << " using 1:2 with lines lw 2 lc rgb '#ff7f0e' title 'not converged', ";
  gp << file("starts.dat") << " using 1:2 with points pt 6 ps 0.8 lc rgb 'black' title 'start', "
     << file("ends.dat") << " using 1:2 with points pt 7 ps 0.6 lc rgb '#2ca02c' title 'end'\n";

  // (d) V(t)
  gp << "set output " << file("figure_v_of_t.png") << "\nset size noratio\nunset object 1\n";
  gp << "set autoscale xy\nset logscale y\nset format y '%.0e'\nset xlabel 't (s)'\nset ylabel "
        "'V(s(t)) (log scale)'\n";
  gp << "set title " << GnuplotQuote(StrCat("V along the trajectories: ", head, "\n", traj_what))
     << "\n";
  gp << "plot " << file("traj_ok.dat")
     << " using 3:4 with lines lw 1 lc rgb '#1f77b4' title 'converged'";
  if (failed > 0)
    gp << ", " << file("traj_bad.dat")
       << " using 3:4 with lines lw 2 lc rgb '#ff7f0e' title 'not converged'";
  if (rho > 0) gp << ", " << Num(rho) << " with lines dt 2 lw 2 lc rgb '#d62728' title 'rho'";
  gp << "\n";
  {
    std::ofstream f(tmp / "figures.gp");
    f << gp.str();
  }
  const std::string error = RunGnuplot(tmp / "figures.gp", tmp / "gnuplot.err");
  if (!error.empty()) throw InputError(error);

  return CopyGnuplotOutputs(
      tmp, {"figure_v.png", "figure_vdot.png", "figure_trajectories.png", "figure_v_of_t.png"},
      dir);
}

}  // namespace lyap
