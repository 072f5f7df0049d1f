#include "train/losses/block_powers.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdlib>
#include <numeric>

#include "core/base/error.h"
#include "core/control/closed_loop.h"
#include "core/math/random_points.h"
#include "core/math/riccati.h"
#include "train/loop/switching_points.h"
#include "verify/grid/grid_verifier.h"

namespace lyap {

std::vector<std::vector<int>> DecoupledBlocks(const Mat& A) {
  const int n = static_cast<int>(A.rows());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (A(i, j) != 0.0) parent[root(i)] = root(j);
  std::vector<std::vector<int>> blocks;
  std::vector<int> index(n, -1);
  for (int i = 0; i < n; ++i) {
    int& b = index[root(i)];
    if (b < 0) {
      b = static_cast<int>(blocks.size());
      blocks.emplace_back();
    }
    blocks[b].push_back(i);
  }
  return blocks;
}

namespace {

// Q restricted to `block` (zero elsewhere), scaled so that {ds^T Q ds <= 1} touches the
// block's faces: LargestLevelInside of the block's submatrix and face distances d is 1.
Mat TouchingForm(const Mat& Q, const std::vector<int>& block, const Vec& d) {
  const int b = static_cast<int>(block.size()), n = static_cast<int>(Q.rows());
  Mat Qbb(b, b);
  Vec db(b);
  for (int i = 0; i < b; ++i) {
    db[i] = d[block[i]];
    for (int j = 0; j < b; ++j) Qbb(i, j) = Q(block[i], block[j]);
  }
  const double level = LargestLevelInside(Qbb, db);
  Mat P = Mat::Zero(n, n);
  for (int i = 0; i < b; ++i)
    for (int j = 0; j < b; ++j) P(block[i], block[j]) = Qbb(i, j) / level;
  return P;
}

}  // namespace

std::string BlockPowersDesign::Describe(const std::vector<std::string>& names) const {
  if (forms.empty()) return "";
  std::string text;
  for (size_t k = 0; k < blocks.size(); ++k) {
    text += k ? ", {" : "{";
    for (size_t i = 0; i < blocks[k].size(); ++i) text += (i ? ", " : "") + names[blocks[k][i]];
    text += StrCat("} ", paths[k] == 0 ? "blend " : "correlations blend ", blends[k]);
  }
  return text;
}

BlockPowersDesign DesignBlockPowers(const Problem& problem, const Controller& controller,
                                    const SosClf& base, const Mat& P_start,
                                    const BlockPowersOptions& options) {
  const int n = problem.n();
  if (P_start.rows() != n || P_start.cols() != n || !P_start.allFinite() ||
      (P_start - P_start.transpose()).norm() > 1e-9 * (1.0 + P_start.norm()) ||
      Eigen::LLT<Mat>(P_start).info() != Eigen::Success)
    throw InputError(StrCat("block powers: the start must be a ", n, " x ", n,
                            " symmetric positive definite matrix"));
  if (options.power < 2 || options.power > 16)
    throw InputError(StrCat("block powers: the power ", options.power, " must be in [2, 16]"));
  if (!(options.weight > 0.0) || !std::isfinite(options.weight))
    throw InputError(StrCat("block powers: the weight ", options.weight, " must be > 0"));
  if (options.blends.empty() || options.check_points <= 0 || options.switching_points < 0)
    throw InputError("block powers: needs blends, check_points > 0 and switching_points >= 0");
  for (double t : options.blends)
    if (!(t >= 0.0 && t <= 1.0))
      throw InputError(StrCat("block powers: the blend ", t, " is outside [0, 1]"));

  BlockPowersDesign design;
  design.blocks = DecoupledBlocks(Linearize(problem).A);
  design.P = P_start;
  const int blocks = static_cast<int>(design.blocks.size());
  if (blocks < 2) return design;

  // Distances from s* to the nearer faces: s* need not be Omega's centre.
  const Vec d = FaceDistances(problem);
  SosClf network_zero = base;
  network_zero.ScaleOutputLayer(0.0);
  GridVerifierOptions check;
  UseSampledCheck(check, options.check_points, options.seed);
  check.threads = options.threads;
  const double domain_volume = problem.domain.Volume();
  Mat starts(n, options.switching_points);
  for (int j = 0; j < options.switching_points; ++j)
    UniformPointInBox(problem.domain, options.seed ^ 0x5eedb10cULL, j, starts.col(j).data());
  SwitchingPointsOptions surface;
  surface.threads = options.threads;
  auto certified_fraction = [&](const Mat& P, const std::vector<Mat>* forms) {
    SosClf clf(network_zero.phi(), network_zero.k(), problem.s_star, P);
    if (forms)
      clf.SetPriorPowers(PowerTerms(*forms, options.power, options.weight, problem.s_star));
    const ClosedLoop loop(problem, clf, controller);
    GridVerifierOptions with_surface = check;
    if (options.switching_points > 0)
      with_surface.extra_points = SwitchingSurfacePoints(loop, starts, problem.domain, surface);
    const GridVerificationSummary s = GridVerifier(with_surface).Verify(loop);
    ++design.checks;
    return s.verified ? std::max(s.roa_volume_sampled, 0.0) / domain_volume : 0.0;
  };
  design.start_fraction = certified_fraction(P_start, nullptr);

  // Two paths from each block's start to the box's diagonal: the matrices blended as they
  // are, and the start's correlations (its form with unit diagonal in box-normalised
  // coordinates) shrunk towards none. A thin start (the quadrotor's vertical block) reaches
  // round shapes only near the end of the first path; a chain whose shape matters (its
  // horizontal block) loses it at once on the second.
  std::vector<Mat> start_forms(blocks), correlation_forms(blocks), box_forms(blocks);
  for (int k = 0; k < blocks; ++k) {
    const std::vector<int>& block = design.blocks[k];
    start_forms[k] = TouchingForm(P_start, block, d);
    Mat C = Mat::Zero(n, n);
    for (int i : block)
      for (int j : block)
        C(i, j) = start_forms[k](i, j) / std::sqrt(start_forms[k](i, i) * start_forms[k](j, j)) /
                  (d[i] * d[j]);
    correlation_forms[k] = TouchingForm(C, block, d);
    box_forms[k] = TouchingForm(Mat(d.cwiseInverse().cwiseAbs2().asDiagonal()), block, d);
  }
  auto forms_of = [&](const std::vector<double>& t, const std::vector<int>& path) {
    std::vector<Mat> forms(blocks);
    for (int k = 0; k < blocks; ++k) {
      const Mat& from = path[k] == 0 ? start_forms[k] : correlation_forms[k];
      forms[k] = TouchingForm((1.0 - t[k]) * from + t[k] * box_forms[k], design.blocks[k], d);
    }
    return forms;
  };
  auto quadratic_part = [&](const std::vector<Mat>& forms) {
    Mat P = Mat::Zero(n, n);
    for (const Mat& f : forms) P += f;
    return P;
  };
  std::vector<double> t(blocks, 0.0);
  std::vector<int> path(blocks, 0);
  double best = -1.0;
  for (int k = 0; k < blocks; ++k) {
    double best_t = t[k];
    int best_path = path[k];
    for (int p = 0; p < 2; ++p)
      for (double candidate : options.blends) {
        std::vector<double> trial = t;
        std::vector<int> trial_path = path;
        trial[k] = candidate;
        trial_path[k] = p;
        const std::vector<Mat> forms = forms_of(trial, trial_path);
        const double fraction = certified_fraction(quadratic_part(forms), &forms);
        design.trials.push_back({trial, trial_path, fraction});
        if (fraction > best) {
          best = fraction;
          best_t = candidate;
          best_path = p;
        }
      }
    t[k] = best_t;
    path[k] = best_path;
  }
  if (!(best > design.start_fraction)) return design;
  design.blends = t;
  design.paths = path;
  design.forms = forms_of(t, path);
  design.P = quadratic_part(design.forms);
  design.volume_fraction = best;
  return design;
}

}  // namespace lyap
