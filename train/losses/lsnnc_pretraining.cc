#include "train/losses/lsnnc_pretraining.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/base/error.h"
#include "core/control/closed_loop.h"
#include "core/control/controller.h"
#include "core/math/riccati.h"

namespace lyap {

namespace {
constexpr int kBlock = 256;
}  // namespace

Mat Demonstration(const Problem& problem, const LsnncOptions& o, const Mat& samples) {
  const bool energy = o.demonstration == "energy_shaping";
  if (energy && problem.system->name() != "pendulum")
    throw InputError(
        StrCat("lsnnc_demonstration = energy_shaping needs the pendulum (its energy), not ",
               problem.system->name()));
  const int n = problem.n(), m = problem.m();
  const LqrDesign design = DesignLqr(problem, Mat::Identity(n, n), Mat::Identity(m, m));
  const LqrController lqr(design.K, problem.input_bounds, problem.u_star);
  // Energy shaping: outside the largest LQR ellipse in Omega, the swing-up law on the
  // pendulum's energy above the upright's, in the terms of its Dynamics (core/systems/
  // pendulum.h: s* = 0, one input).
  double lqr_level = 0.0, mass = 0.0, l = 0.0, g = 0.0, D = 0.0;
  if (energy) {
    const ParameterValues p = problem.system->parameters();
    mass = p.at("m");
    l = p.at("l");
    g = p.at("g");
    D = p.at("D");
    lqr_level = LargestLevelInside(design.P, problem);
  }
  Mat targets(m, samples.cols());
  StateBuffer ds(n), P_ds(n);
  InputBuffer u_tilde(m);
  for (long j = 0; j < samples.cols(); ++j) {
    ds = samples.col(j) - problem.s_star;
    if (energy) {
      P_ds.noalias() = design.P * ds;
      if (ds.dot(P_ds) > lqr_level) {
        const double theta = ds[0], omega = ds[1];
        const double excess =
            0.5 * mass * l * l * omega * omega + mass * g * l * (std::cos(theta) - 1.0);
        const double u = D * omega - o.energy_gain * omega * excess;
        targets(0, j) = std::clamp(u, problem.input_bounds.lo[0], problem.input_bounds.hi[0]);
        continue;
      }
    }
    lqr.Compute(ds.data(), 0.0, nullptr, u_tilde.data(), nullptr);
    targets.col(j) = problem.u_star + u_tilde;
  }
  return targets;
}

double ImitationLoss(const NetworkController& controller, const Problem& problem, const Mat& points,
                     const Mat& targets, Vec* gradient) {
  const int n = problem.n(), m = problem.m(), Q = controller.num_parameters();
  const Mlp& psi = controller.psi();
  if (gradient) gradient->setZero(Q);
  auto ws = psi.CreateWorkspace(kBlock);
  Mat bar = Mat::Zero(m, (n + 1) * kBlock);
  Vec psi_star(m), star_bar = Vec::Zero(m);
  psi.PointValue(problem.s_star.data(), psi_star.data());
  const double N = static_cast<double>(points.cols());
  double loss = 0.0;
  for (long first = 0; first < points.cols(); first += kBlock) {
    const int B = static_cast<int>(std::min<long>(kBlock, points.cols() - first));
    psi.Forward(points.middleCols(first, B), ws);
    const auto out = psi.output(ws);
    bar.setZero();
    for (int j = 0; j < B; ++j)
      for (int k = 0; k < m; ++k) {
        const double r = out(k, j) - psi_star[k] + problem.u_star[k] - targets(k, first + j);
        loss += r * r / N;
        bar(k, j) = 2.0 * r / N;
        star_bar[k] -= 2.0 * r / N;
      }
    if (gradient) psi.Backward(bar.leftCols((n + 1) * B), ws, *gradient);
  }
  if (gradient) {
    auto star_ws = psi.CreateWorkspace(1);
    psi.Forward(problem.s_star, star_ws);
    Mat b = Mat::Zero(m, n + 1);
    b.col(0) = star_bar;
    psi.Backward(b, star_ws, *gradient);
  }
  return loss;
}

Vec CostToGo(const Problem& problem, const Clf& clf, const Controller& controller,
             const Mat& starts, double dt, int horizon) {
  const int n = problem.n();
  const ClosedLoop loop(problem, clf, controller);
  ClosedLoop::Workspace ws = loop.CreateWorkspace(kBlock);
  Vec J(starts.cols());
  Mat S(n, kBlock);
  Vec V(kBlock), V_dot(kBlock);
  const Box& domain = problem.domain;
  for (long first = 0; first < starts.cols(); first += kBlock) {
    const int B = static_cast<int>(std::min<long>(kBlock, starts.cols() - first));
    S.leftCols(B) = starts.middleCols(first, B);
    auto cost = J.segment(first, B);
    cost.setZero();
    for (int t = 0; t < horizon; ++t) {
      loop.EvaluateBlock(S.leftCols(B), V.head(B), V_dot.head(B), ws);
      for (int j = 0; j < B; ++j) {
        if (std::isnan(cost[j])) continue;
        cost[j] +=
            dt * ((S.col(j) - problem.s_star).squaredNorm() + ws.U_tilde.col(j).squaredNorm());
        S.col(j) += dt * ws.S_dot.col(j);
        const auto s = S.col(j).array();
        if (!S.col(j).allFinite() || (s < domain.lo.array()).any() || (s > domain.hi.array()).any())
          cost[j] = std::numeric_limits<double>::quiet_NaN();
      }
    }
  }
  return J;
}

double CostToGoLoss(const NetworkClf& clf, const Mat& points, const Vec& targets, Vec* gradient) {
  const int n = clf.state_dim(), P = clf.num_parameters();
  if (gradient) gradient->setZero(P);
  auto ws = clf.CreateWorkspace(kBlock);
  Vec V(kBlock), V_bar(kBlock);
  Mat grad_V(n, kBlock), zero = Mat::Zero(n, kBlock);
  long count = 0;
  for (long i = 0; i < targets.size(); ++i) count += std::isfinite(targets[i]);
  if (count == 0) return 0.0;
  const double N = static_cast<double>(count);
  double loss = 0.0, V_bar_sum = 0.0;
  for (long first = 0; first < points.cols(); first += kBlock) {
    const int B = static_cast<int>(std::min<long>(kBlock, points.cols() - first));
    clf.Evaluate(points.middleCols(first, B), V.head(B), grad_V.leftCols(B), *ws);
    for (int j = 0; j < B; ++j) {
      const double target = targets[first + j];
      const double r = std::isfinite(target) ? V[j] - target : 0.0;
      loss += r * r / N;
      V_bar[j] = 2.0 * r / N;
    }
    if (gradient) {
      clf.Backward(V_bar.head(B), zero.leftCols(B), *ws, *gradient);
      V_bar_sum += V_bar.head(B).sum();
    }
  }
  if (gradient) clf.BackwardThroughEquilibrium(V_bar_sum, *gradient);
  return loss;
}

}  // namespace lyap
