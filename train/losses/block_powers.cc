#include "train/losses/block_powers.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <optional>

#include "core/base/error.h"
#include "core/control/closed_loop.h"
#include "core/math/riccati.h"
#include "train/losses/clf_ellipsoid.h"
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

// A block's shape as b x b matrices: its quadratic part and its power forms.
struct BlockMatrices {
  Mat quadratic;
  std::vector<Mat> forms;
};

// A block's driven ellipsoid, or nothing when
// the block has no actuated or no unactuated state, its actuated states do not drive the
// others, or the bounded ellipsoid is infeasible. `input_reach`: how far each input moves
// from u*.
std::optional<BlockMatrices> DrivenEllipsoid(const Mat& A, const Mat& B, const Vec& d,
                                             const Vec& input_reach, double share,
                                             double look_ahead, double decay) {
  const int b = static_cast<int>(A.rows());
  std::vector<int> actuated, driven;
  for (int i = 0; i < b; ++i) (B.row(i).norm() > 0.0 ? actuated : driven).push_back(i);
  if (actuated.empty() || driven.empty()) return std::nullopt;
  const int r = static_cast<int>(actuated.size()), u = static_cast<int>(driven.size());
  Mat A_driven(u, u), B_driven(u, r);
  Vec d_driven(u), bounds(r), tau(r);
  for (int i = 0; i < u; ++i) {
    d_driven[i] = d[driven[i]];
    for (int j = 0; j < u; ++j) A_driven(i, j) = A(driven[i], driven[j]);
    for (int j = 0; j < r; ++j) B_driven(i, j) = A(driven[i], actuated[j]);
  }
  if (B_driven.norm() == 0.0) return std::nullopt;
  for (int j = 0; j < r; ++j) {
    bounds[j] = share * d[actuated[j]];
    // The actuation time: the full input sweeps the state over its face distance.
    const double rate = B.row(actuated[j]).cwiseAbs().dot(input_reach);
    tau[j] = look_ahead * d[actuated[j]] / rate;
  }
  ClfEllipsoidOptions options;
  options.decay = decay;
  options.input_bounds = bounds;
  const ClfEllipsoid e =
      LargestClfEllipsoid(A_driven, B_driven, d_driven, Mat::Identity(u, u), options);
  if (!e.feasible) return std::nullopt;
  // T maps the block's state to the looked-ahead driven states z_U + A_UR diag(tau) z_R; the
  // tracking rows are (z_r - K_r z_U) / d_r.
  Mat T = Mat::Zero(u, b), tracking = Mat::Zero(r, b);
  const Mat look = B_driven * tau.asDiagonal();
  for (int i = 0; i < u; ++i) {
    T(i, driven[i]) = 1.0;
    for (int j = 0; j < r; ++j) T(i, actuated[j]) = look(i, j);
  }
  for (int j = 0; j < r; ++j) {
    tracking(j, actuated[j]) = 1.0 / d[actuated[j]];
    for (int i = 0; i < u; ++i) tracking(j, driven[i]) = -e.K(j, i) / d[actuated[j]];
  }
  const Mat ellipsoid = T.transpose() * e.P * T;
  // The faces of every state: the look-ahead lets the ellipsoid reach past the driven
  // states' faces (where z_r points back inside), and the actuated states are held by theirs.
  BlockMatrices out{ellipsoid + tracking.transpose() * tracking, {ellipsoid}};
  for (int i = 0; i < b; ++i) {
    const Vec face = Vec::Unit(b, i) / d[i];
    out.forms.push_back(face * face.transpose());
  }
  return out;
}

}  // namespace

SosClf WithBlockPowerPrior(const SosClf& base, const Vec& s_star, const Mat& P,
                           const std::vector<Mat>& forms, int power, double weight) {
  SosClf clf(base.phi(), base.k(), s_star, P);
  if (!forms.empty()) clf.SetPriorPowers(PowerTerms(forms, power, weight, s_star));
  return clf;
}

std::vector<Vec> LookAheadRows(const Mat& A, const Mat& B, double horizon) {
  const int b = static_cast<int>(A.rows());
  const double tolerance = 1e-12 * (1.0 + B.norm()) * (1.0 + A.norm());
  std::vector<Vec> rows;
  for (int i = 0; i < b; ++i) {
    Vec row = Vec::Unit(b, i);
    rows.push_back(row);
    // e_i^T A^k, and the look-ahead summed until the input appears in its derivative.
    Vec power = row, look_ahead = row;
    double factor = 1.0;
    int k = 0;
    while ((B.transpose() * power).norm() <= tolerance * power.norm() && k < b) {
      ++k;
      power = A.transpose() * power;
      factor *= horizon / k;
      look_ahead += factor * power;
    }
    // k = b with the input still absent: it never reaches the state (Cayley-Hamilton).
    if (k >= 1 && (B.transpose() * power).norm() > tolerance * power.norm())
      rows.push_back(look_ahead);
  }
  return rows;
}

std::string BlockShape::Describe() const {
  switch (kind) {
    case kStart:
      return "start";
    case kClfEllipsoid:
      return StrCat("CLF ellipsoid (decay ", parameter, ")");
    case kLookAheadSlabs:
      return StrCat(
          "look-ahead slabs (horizon ", parameter, ") on ",
          base == kStart ? "the start" : StrCat("the CLF ellipsoid (decay ", base_decay, ")"));
    case kDrivenEllipsoid:
      return StrCat("driven ellipsoid (decay ", base_decay, ", actuated states within ", parameter,
                    " of their faces, look-ahead ", look_ahead, " actuation times)");
  }
  return "";
}

std::string BlockPowersDesign::Describe(const std::vector<std::string>& names) const {
  if (forms.empty()) return "";
  std::string text;
  for (size_t k = 0; k < blocks.size(); ++k) {
    text += k ? ", {" : "{";
    for (size_t i = 0; i < blocks[k].size(); ++i) text += (i ? ", " : "") + names[blocks[k][i]];
    text += "} " + shapes[k].Describe();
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
  if (options.check_points <= 0 || options.switching_starts < 0)
    throw InputError("block powers: needs check_points > 0 and switching_starts >= 0");
  for (double decay : options.decays)
    if (!(decay >= 0.0) || !std::isfinite(decay))
      throw InputError(StrCat("block powers: the decay ", decay, " must be finite and >= 0"));
  for (double horizon : options.horizons)
    if (!(horizon > 0.0) || !std::isfinite(horizon))
      throw InputError(StrCat("block powers: the horizon ", horizon, " must be finite and > 0"));
  for (double share : options.driven_bound_shares)
    if (!(share > 0.0 && share <= 1.0))
      throw InputError(
          StrCat("block powers: the driven bound share ", share, " must be in (0, 1]"));
  for (double look_ahead : options.driven_look_aheads)
    if (!(look_ahead >= 0.0) || !std::isfinite(look_ahead))
      throw InputError(
          StrCat("block powers: the driven look-ahead ", look_ahead, " must be finite and >= 0"));
  if (!(options.driven_decay >= 0.0) || !std::isfinite(options.driven_decay))
    throw InputError(StrCat("block powers: the driven decay ", options.driven_decay,
                            " must be finite and >= 0"));

  BlockPowersDesign design;
  const Linearization linear = Linearize(problem);
  design.blocks = DecoupledBlocks(linear.A);
  design.P = P_start;
  const int blocks = static_cast<int>(design.blocks.size());
  if (blocks < 2) return design;

  // Distances from s* to the nearer faces: s* need not be Omega's centre.
  const Vec d = FaceDistances(problem);
  // How far each input can move from u*, either way.
  const Vec input_reach =
      (problem.input_bounds.hi - problem.u_star).cwiseMin(problem.u_star - problem.input_bounds.lo);
  SosClf network_zero = base;
  network_zero.ScaleOutputLayer(0.0);
  GridVerifierOptions check;
  UseSampledCheck(check, options.check_points, options.seed);
  check.switching_starts = options.switching_starts;
  check.threads = options.threads;
  const double domain_volume = problem.domain.Volume();
  auto certified_fraction = [&](const Mat& P, const std::vector<Mat>& forms) {
    const SosClf clf =
        WithBlockPowerPrior(network_zero, problem.s_star, P, forms, options.power, options.weight);
    const GridVerificationSummary s =
        GridVerifier(check).Verify(ClosedLoop(problem, clf, controller));
    ++design.checks;
    return s.verified ? std::max(s.roa_volume_sampled, 0.0) / domain_volume : 0.0;
  };
  design.start_fraction = certified_fraction(P_start, {});

  // A block's shape as matrices: its quadratic part and its power forms (n x n).
  struct Candidate {
    BlockShape shape;
    Mat quadratic;
    std::vector<Mat> forms;
  };
  auto embed = [&](const Mat& Q, const std::vector<int>& block) {
    Mat out = Mat::Zero(n, n);
    for (size_t i = 0; i < block.size(); ++i)
      for (size_t j = 0; j < block.size(); ++j) out(block[i], block[j]) = Q(i, j);
    return out;
  };
  std::vector<Candidate> chosen(blocks);
  std::vector<Mat> A_block(blocks), B_block(blocks), P_block(blocks);
  std::vector<Vec> d_block(blocks);
  for (int k = 0; k < blocks; ++k) {
    const std::vector<int>& block = design.blocks[k];
    const int b = static_cast<int>(block.size());
    A_block[k].resize(b, b);
    B_block[k].resize(b, problem.m());
    P_block[k].resize(b, b);
    d_block[k].resize(b);
    for (int i = 0; i < b; ++i) {
      d_block[k][i] = d[block[i]];
      B_block[k].row(i) = linear.B.row(block[i]);
      for (int j = 0; j < b; ++j) {
        A_block[k](i, j) = linear.A(block[i], block[j]);
        P_block[k](i, j) = P_start(block[i], block[j]);
      }
    }
    const Mat start = TouchingForm(P_start, block, d);
    chosen[k] = {BlockShape{}, start, {start}};
  }
  auto check_design = [&](const std::vector<Candidate>& design_blocks) {
    Mat P = Mat::Zero(n, n);
    std::vector<Mat> forms;
    std::vector<BlockShape> shapes;
    for (const Candidate& c : design_blocks) {
      P += c.quadratic;
      forms.insert(forms.end(), c.forms.begin(), c.forms.end());
      shapes.push_back(c.shape);
    }
    const double fraction = certified_fraction(P, forms);
    design.trials.push_back({shapes, fraction});
    return fraction;
  };

  double best = check_design(chosen);
  for (int k = 0; k < blocks; ++k) {
    const std::vector<int>& block = design.blocks[k];
    Candidate best_candidate = chosen[k], best_quadratic = chosen[k];
    double best_quadratic_fraction = best;
    auto try_candidate = [&](const Candidate& candidate) {
      std::vector<Candidate> trial = chosen;
      trial[k] = candidate;
      const double fraction = check_design(trial);
      if (fraction > best) {
        best = fraction;
        best_candidate = candidate;
      }
      return fraction;
    };
    for (double decay : options.decays) {
      ClfEllipsoidOptions ellipsoid_options;
      ellipsoid_options.decay = decay;
      const ClfEllipsoid e =
          LargestClfEllipsoid(A_block[k], B_block[k], d_block[k], P_block[k], ellipsoid_options);
      if (!e.feasible) continue;
      const Mat form = TouchingForm(embed(e.P, block), block, d);
      const Candidate candidate{{BlockShape::kClfEllipsoid, decay}, form, {form}};
      if (try_candidate(candidate) > best_quadratic_fraction) {
        best_quadratic_fraction = design.trials.back().fraction;
        best_quadratic = candidate;
      }
    }
    // The slabs in box-normalised coordinates, on the block's best quadratic.
    const Vec inverse_d = d_block[k].cwiseInverse();
    const Mat A_normalised = inverse_d.asDiagonal() * A_block[k] * d_block[k].asDiagonal();
    const Mat B_normalised = inverse_d.asDiagonal() * B_block[k];
    for (double horizon : options.horizons) {
      Candidate candidate{{BlockShape::kLookAheadSlabs, horizon, best_quadratic.shape.kind,
                           best_quadratic.shape.parameter},
                          best_quadratic.quadratic,
                          {}};
      for (const Vec& row : LookAheadRows(A_normalised, B_normalised, horizon)) {
        const Vec c = row.cwiseProduct(inverse_d);
        candidate.forms.push_back(embed(c * c.transpose(), block));
      }
      try_candidate(candidate);
    }
    for (double share : options.driven_bound_shares)
      for (double look_ahead : options.driven_look_aheads) {
        const std::optional<BlockMatrices> driven =
            DrivenEllipsoid(A_block[k], B_block[k], d_block[k], input_reach, share, look_ahead,
                            options.driven_decay);
        if (!driven) continue;
        Candidate candidate{{BlockShape::kDrivenEllipsoid, share, BlockShape::kStart,
                             options.driven_decay, look_ahead},
                            embed(driven->quadratic, block),
                            {}};
        for (const Mat& form : driven->forms) candidate.forms.push_back(embed(form, block));
        try_candidate(candidate);
      }
    chosen[k] = best_candidate;
  }
  if (!(best > design.start_fraction)) return design;
  design.P = Mat::Zero(n, n);
  for (const Candidate& c : chosen) {
    design.P += c.quadratic;
    design.forms.insert(design.forms.end(), c.forms.begin(), c.forms.end());
    design.shapes.push_back(c.shape);
  }
  design.volume_fraction = best;
  return design;
}

}  // namespace lyap
