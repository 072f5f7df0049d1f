#include "train/losses/volume_quadratic.h"

#include <nlopt.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "core/base/error.h"
#include "core/base/threads.h"
#include "core/clf/quadratic_clf.h"
#include "core/control/closed_loop.h"
#include "core/math/lower_factor.h"
#include "core/math/random_points.h"
#include "core/math/riccati.h"

namespace lyap {

namespace {

// What "V decreases" means at a point (DecreaseMargins): V' < -margin V max(V / face, floor).
bool Decreases(double V_dot, double V, double face, double margin, double floor) {
  return V_dot < -margin * V * std::max(V / face, floor);
}

// The sample's decrease test under one P: with `violations` null, the smallest V at a point
// below `cap` where V does not decrease (cap if none); else every such point (V, index)
// is collected and the smallest V returned. Per point, no temporaries of the sample's size; V' is
// evaluated only below the lowest violation this thread has seen when only the minimum is asked for
// (the minimum does not depend on the order or the thread count).
double ScanDecrease(const Problem& problem, const Controller& controller, const Mat& P,
                    const Eigen::Ref<const Mat>& S, const Eigen::Ref<const Mat>& F,
                    const Eigen::Ref<const Mat>& G, double margin, double floor, double cap,
                    int threads, std::vector<std::pair<double, long>>* violations) {
  const QuadraticClf clf(P, problem.s_star);
  const ClosedLoop loop(problem, clf, controller);
  const int n = problem.n();
  const double face = LargestLevelInside(P, problem);
  double level = cap;
  const long N = S.cols();
#pragma omp parallel num_threads(ResolveThreads(threads))
  {
    PointTerms terms;
    StateBuffer ds(n), grad_V(n);
    std::vector<std::pair<double, long>> found;
    double local = cap;
#pragma omp for schedule(static)
    for (long j = 0; j < N; ++j) {
      ds = S.col(j) - problem.s_star;
      grad_V.noalias() = P * ds;
      const double V = ds.dot(grad_V);
      if (!(V < (violations ? cap : local)) || V <= 0.0) continue;
      grad_V *= 2.0;
      loop.EvaluatePointWithDynamics(S.col(j).data(), F.col(j).data(), G.col(j).data(),
                                     grad_V.data(), terms);
      if (Decreases(terms.V_dot, V, face, margin, floor)) continue;
      local = std::min(local, V);
      if (violations) found.emplace_back(V, j);
    }
#pragma omp critical
    {
      level = std::min(level, local);
      if (violations) violations->insert(violations->end(), found.begin(), found.end());
    }
  }
  return level;
}

// The same test on the switching set c = g^T grad V = 0, where V' = a whatever the input and
// the violations sit in a wedge |c| < a / (input range) too thin for any fixed sample (on the
// cart-pole 58 of 412 000 uniform points inside a level set). Each unit-ball point z maps to
// x = sqrt(cap) L^-T z (V = cap |z|^2, with P = L L^T) and is projected P-orthogonally onto
// {g^T P x = 0} with g frozen at the current point, twice: V only falls, and the residual c
// is of second order. The law's V' is then tested there.
double ScanSwitchingSet(const Problem& problem, const Controller& controller, const Mat& P,
                        const Eigen::Ref<const Mat>& ball, double margin, double floor, double cap,
                        int threads) {
  if (ball.cols() == 0) return cap;
  const Eigen::LLT<Mat> llt(P);
  if (llt.info() != Eigen::Success) return 0.0;
  const Mat X0 = std::sqrt(cap) * llt.matrixU().solve(ball);  // L^T x = z: V(x) = cap |z|^2
  const QuadraticClf clf(P, problem.s_star);
  const ClosedLoop loop(problem, clf, controller);
  const int n = problem.n(), m = problem.m();
  const double face = LargestLevelInside(P, problem);
  double level = cap;
  const long N = ball.cols();
#pragma omp parallel num_threads(ResolveThreads(threads))
  {
    PointTerms terms;
    StateBuffer x(n), s(n), grad_V(n);
    InputMatrixBuffer Pg(n, m);
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxInputDim, kMaxInputDim> gPg(m, m);
    double local = cap;
#pragma omp for schedule(static)
    for (long j = 0; j < N; ++j) {
      x = X0.col(j);
      for (int step = 0; step <= 2; ++step) {
        s = problem.s_star + x;
        grad_V.noalias() = 2.0 * (P * x);
        loop.EvaluatePoint(s.data(), grad_V.data(), terms);
        if (step == 2) break;
        Pg.noalias() = P * terms.g;
        gPg.noalias() = terms.g.transpose() * Pg;
        // x - g (g^T P g)^-1 g^T P x: the P-nearest point of the plane c = 0 (c = 2 g^T P x).
        x.noalias() -= terms.g * gPg.ldlt().solve(0.5 * terms.c);
      }
      const double V = 0.5 * x.dot(grad_V);  // grad_V = 2 P x at the final x
      if (!(V < local) || V <= 0.0 || !x.allFinite()) continue;
      if (!Decreases(terms.V_dot, V, face, margin, floor)) local = V;
    }
#pragma omp critical
    level = std::min(level, local);
  }
  return level;
}

}  // namespace

SampledDecreaseLevel SampledCertifiedLevel(const Problem& problem, const Controller& controller,
                                           const Mat& P, const Mat& S, const Mat& F, const Mat& G,
                                           const Mat& ball, const DecreaseMargins& margins,
                                           int threads) {
  SampledDecreaseLevel out;
  out.face_level = LargestLevelInside(P, problem);
  if (!std::isfinite(out.face_level) || !(out.face_level > 0.0)) return out;
  const double sampled = ScanDecrease(problem, controller, P, S, F, G, margins.decrease,
                                      margins.floor, out.face_level, threads, nullptr);
  out.level = ScanSwitchingSet(problem, controller, P, ball, margins.switching, margins.floor,
                               sampled, threads);
  out.volume_fraction = SublevelVolumeFraction(P, problem, out.level);
  return out;
}

namespace {

struct Search {
  const Problem& problem;
  const Controller& controller;
  const Mat& S;
  const Mat& F;
  const Mat& G;
  const Mat& ball;
  const VolumeQuadraticOptions& options;
  double margin_scale = 1.0;  // of both margins: the continuation's stage
  int evaluations = 0;
  DecreaseMargins Margins() const {
    DecreaseMargins m = options.margins;
    m.decrease *= margin_scale;
    m.switching *= margin_scale;
    return m;
  }
};

double LogShare(unsigned /*dim*/, const double* x, double* /*gradient*/, void* data) {
  Search& search = *static_cast<Search*>(data);
  ++search.evaluations;
  const int n = search.problem.n();
  const Mat P = FromLowerFactor(x, n);
  // A singular or non-finite factor is no candidate (its "ellipsoid" is unbounded).
  if (!P.allFinite() || !(Eigen::LLT<Mat>(P).info() == Eigen::Success) || !(P.determinant() > 0.0))
    return -std::numeric_limits<double>::max();
  const SampledDecreaseLevel level =
      SampledCertifiedLevel(search.problem, search.controller, P, search.S, search.F, search.G,
                            search.ball, search.Margins(), search.options.threads);
  const double share = level.volume_fraction;
  return share > 0.0 && std::isfinite(share) ? std::log(share)
                                             : -std::numeric_limits<double>::max();
}

void Validate(const Problem& problem, const Mat& P_start, const VolumeQuadraticOptions& o) {
  const int n = problem.n();
  if (P_start.rows() != n || P_start.cols() != n || !P_start.allFinite() ||
      !P_start.isApprox(P_start.transpose(), 1e-9) ||
      Eigen::LLT<Mat>(P_start).info() != Eigen::Success)
    throw InputError(StrCat("the volume quadratic's start must be a ", n, " x ", n,
                            " symmetric positive definite matrix"));
  if (o.domain_points < 1 || o.central_points < 0 || o.rounds < 1 || o.evaluations_per_round < 1 ||
      o.check_points < 0 || o.counterexamples_per_check < 1 || o.max_checks < 1 ||
      !(o.margins.decrease >= 0.0) || !std::isfinite(o.margins.decrease) ||
      !(o.margins.switching >= 0.0) || !std::isfinite(o.margins.switching) ||
      !(o.margins.floor >= 0.0 && o.margins.floor <= 1.0) ||
      !(o.central_scale > 0.0 && o.central_scale <= 1.0))
    throw InputError(StrCat(
        "the volume quadratic needs domain_points >= 1, central_points >= 0, rounds >= 1, "
        "evaluations_per_round >= 1, check_points >= 0, counterexamples_per_check >= 1, "
        "max_checks >= 1, finite margins >= 0, a floor in [0, 1] and central_scale in (0, 1]"));
  ValidateThreads(o.threads, "the volume quadratic's threads");
}

// The sample: Halton points of Omega and of the central box, then counterexamples; f and g
// at each, which do not depend on P.
struct Sample {
  Mat S, F, G;
  void Append(const ClosedLoop& loop, const Mat& points) {
    if (points.cols() == 0) return;
    ClosedLoop::DynamicsWorkspace ws =
        loop.CreateDynamicsWorkspace(static_cast<int>(points.cols()));
    loop.EvaluateDynamicsBlock(points, ws);
    const long old = S.cols(), add = points.cols();
    S.conservativeResize(points.rows(), old + add);
    F.conservativeResize(ws.F.rows(), old + add);
    G.conservativeResize(ws.G.rows(), old + add);
    S.rightCols(add) = points;
    F.rightCols(add) = ws.F.leftCols(add);
    G.rightCols(add) = ws.G.leftCols(add);
  }
};

// `count` points of the unit ball: Halton points z of [-1, 1]^n mapped radially,
// z |z|_inf / |z|_2, so each cube shell lands on the ball shell of the same radius (no
// rejection, whose acceptance falls like the ball's share of the cube: 8 % in 6-D).
Mat UnitBallPoints(int n, int count) {
  Mat ball(n, count);
  const Box cube{Vec::Constant(n, -1.0), Vec::Constant(n, 1.0)};
  Vec z(n);
  for (int j = 0; j < count; ++j) {
    HaltonPointInBox(cube, j + 1, z.data());
    const double norm = z.norm();
    ball.col(j) = norm > 0.0 ? Vec(z * (z.lpNorm<Eigen::Infinity>() / norm)) : z;
  }
  return ball;
}

// The lowest-V violations below `cap` among check_points fresh uniform points (stream `seed`),
// at most counterexamples_per_check, by blocks so the check's memory stays small.
struct Violations {
  Mat points;
  double lowest = std::numeric_limits<double>::infinity();  // V's smallest value among them
};
Violations LowestViolations(const Problem& problem, const Controller& controller, const Mat& P,
                            const VolumeQuadraticOptions& o, double cap, uint64_t seed) {
  const int n = problem.n();
  const QuadraticClf clf(P, problem.s_star);
  const ClosedLoop loop(problem, clf, controller);
  const long block = 65536;
  ClosedLoop::DynamicsWorkspace ws = loop.CreateDynamicsWorkspace(static_cast<int>(block));
  Mat S(n, block);
  std::vector<std::pair<double, Vec>> kept;  // the lowest so far, unsorted beyond `count`
  for (long first = 0; first < o.check_points; first += block) {
    const long count = std::min(block, o.check_points - first);
    for (long j = 0; j < count; ++j)
      UniformPointInBox(problem.domain, seed, first + j, S.col(j).data());
    loop.EvaluateDynamicsBlock(S.leftCols(count), ws);
    std::vector<std::pair<double, long>> found;
    ScanDecrease(problem, controller, P, S.leftCols(count), ws.F.leftCols(count),
                 ws.G.leftCols(count), o.margins.decrease, o.margins.floor, cap, o.threads, &found);
    for (const auto& [V, j] : found) kept.emplace_back(V, S.col(j));
    if (static_cast<long>(kept.size()) > o.counterexamples_per_check) {
      std::nth_element(kept.begin(), kept.begin() + o.counterexamples_per_check, kept.end(),
                       [](const auto& x, const auto& y) { return x.first < y.first; });
      kept.resize(o.counterexamples_per_check);
    }
  }
  Violations out;
  out.points.resize(n, static_cast<long>(kept.size()));
  for (size_t k = 0; k < kept.size(); ++k) {
    out.points.col(static_cast<long>(k)) = kept[k].second;
    out.lowest = std::min(out.lowest, kept[k].first);
  }
  return out;
}

}  // namespace

VolumeQuadratic DesignQuadraticForCertifiedVolume(const Problem& problem,
                                                  const Controller& controller, const Mat& P_start,
                                                  const VolumeQuadraticOptions& options) {
  Validate(problem, P_start, options);
  const int n = problem.n();
  Box central = problem.domain;
  for (int i = 0; i < n; ++i) {
    central.lo[i] =
        problem.s_star[i] - options.central_scale * (problem.s_star[i] - problem.domain.lo[i]);
    central.hi[i] =
        problem.s_star[i] + options.central_scale * (problem.domain.hi[i] - problem.s_star[i]);
  }
  Mat halton(n, static_cast<long>(options.domain_points) + options.central_points);
  for (long j = 0; j < options.domain_points; ++j)
    HaltonPointInBox(problem.domain, j + 1, halton.col(j).data());
  for (long j = 0; j < options.central_points; ++j)
    HaltonPointInBox(central, j + 1, halton.col(options.domain_points + j).data());
  const QuadraticClf start_clf(0.5 * (P_start + P_start.transpose()), problem.s_star);
  const ClosedLoop start_loop(problem, start_clf, controller);
  Sample sample;
  sample.S.resize(n, 0);
  sample.Append(start_loop, halton);

  VolumeQuadratic out;
  const Mat L0 = Eigen::LLT<Mat>(start_clf.P()).matrixL();
  std::vector<double> x = LowerFactorParameters(L0);
  const unsigned dim = static_cast<unsigned>(x.size());
  const Mat ball = UnitBallPoints(n, options.switching_points);
  Search search{problem, controller, sample.S, sample.F, sample.G, ball, options};
  out.start_fraction = std::exp(LogShare(dim, x.data(), nullptr, &search));
  // The local searches from x on the sample as it now is (x becomes their best point; the
  // best so far is re-evaluated, since new counterexamples lower it).
  auto search_from = [&](std::vector<double>& x) {
    double best_log = LogShare(dim, x.data(), nullptr, &search);
    std::vector<double> best = x;
    for (int round = 0; round < options.rounds; ++round) {
      // Subplex and Nelder-Mead stall at different kinks of this piecewise-smooth objective
      // (the face level against the sampled decrease), so alternating them keeps gaining.
      nlopt_opt opt = nlopt_create(round % 2 == 0 ? NLOPT_LN_SBPLX : NLOPT_LN_NELDERMEAD, dim);
      nlopt_set_max_objective(opt, LogShare, &search);
      nlopt_set_maxeval(opt, options.evaluations_per_round);
      // Steps relative to the factor's scale: the share does not change with P's.
      double scale = 0.0;
      for (int i = 0; i < n; ++i) scale = std::max(scale, std::abs(x[LowerFactorDiagonalIndex(i)]));
      std::vector<double> step(dim);
      for (unsigned k = 0; k < dim; ++k) step[k] = 0.05 * std::max(std::abs(x[k]), 0.01 * scale);
      nlopt_set_initial_step(opt, step.data());
      double value = -std::numeric_limits<double>::max();
      nlopt_optimize(opt, x.data(), &value);  // a stop by maxeval is its normal end
      nlopt_destroy(opt);
      if (value > best_log) {
        best_log = value;
        best = x;
      } else {
        x = best;
      }
    }
  };
  // Continuation in the margins: a start that decreases V only barely (the tilted Riccati
  // quadratic on the cart-pole holds 0.04 % of Omega at margins 1e-2 / 0.1, 7.37 % at the
  // defaults) leaves the search nowhere to climb, so it first climbs at a tenth and a third
  // of them.
  for (double stage : {0.1, 0.3}) {
    search.margin_scale = stage;
    search_from(x);
  }
  search.margin_scale = 1.0;
  for (int check = 0;; ++check) {
    search_from(x);
    out.P = FromLowerFactor(x.data(), n);
    out.P = 0.5 * (out.P + out.P.transpose());
    const SampledDecreaseLevel level =
        SampledCertifiedLevel(problem, controller, out.P, sample.S, sample.F, sample.G, ball,
                              options.margins, options.threads);
    out.volume_fraction = level.volume_fraction;
    out.level = level.level;
    out.decrease_limits = level.level < level.face_level;
    out.checks = check + 1;
    // A fresh uniform sample of the design's level set: the Halton points miss thin
    // violating sets (near c = 0, where a > 0 and the clipped cancellation cannot remove
    // it); their lowest-V points join the sample and the search goes on.
    const Violations violations =
        LowestViolations(problem, controller, out.P, options, level.level, check + 1);
    out.checked_level = std::min(level.level, violations.lowest);
    out.checked_fraction = SublevelVolumeFraction(out.P, problem, out.checked_level);
    if (violations.points.cols() == 0 || check + 1 >= options.max_checks) break;
    sample.Append(start_loop, violations.points);
  }
  out.evaluations = search.evaluations;
  // The continuation climbs at smaller margins, and a start that already suits the full ones
  // may beat where it ended: then the start is the design (as a result of the same tests).
  const SampledDecreaseLevel start_level =
      SampledCertifiedLevel(problem, controller, start_clf.P(), sample.S, sample.F, sample.G, ball,
                            options.margins, options.threads);
  if (start_level.volume_fraction > out.volume_fraction) {
    out.P = start_clf.P();
    out.volume_fraction = out.checked_fraction = start_level.volume_fraction;
    out.level = out.checked_level = start_level.level;
    out.decrease_limits = start_level.level < start_level.face_level;
  }
  return out;
}

}  // namespace lyap
