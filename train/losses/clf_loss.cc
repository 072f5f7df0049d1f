#include "train/losses/clf_loss.h"

#include <omp.h>

#include <cmath>

#include "core/base/error.h"
#include "core/base/threads.h"
#include "core/math/random_points.h"
#include "core/math/riccati.h"
#include "train/losses/volume_quadratic.h"

namespace lyap {

std::string ToString(ClipLoss c) { return c == ClipLoss::kPaper ? "paper" : "surrogate"; }

ClipLoss ClipLossFromString(const std::string& name) {
  if (name == "paper") return ClipLoss::kPaper;
  if (name == "surrogate") return ClipLoss::kSurrogate;
  throw InputError("unknown clip loss '" + name + "'; valid: surrogate, paper");
}

void ValidateShapeTarget(const std::string& target) {
  if (target != "auto" && target != "box" && target != "lqr" && target != "lqr_volume" &&
      target != "lqr_volume_tilted" && target != "clf_volume")
    throw InputError("unknown shape_target '" + target +
                     "'; valid: auto, box, lqr, lqr_volume, lqr_volume_tilted, clf_volume");
}

void ValidateSoftArea(const ClfLossOptions& o) {
  if (!(o.roa_temperature > 0.0) || !std::isfinite(o.roa_temperature) ||
      !(o.roa_softmin_power >= 1.0) || !std::isfinite(o.roa_softmin_power) ||
      o.roa_face_points < 1 || o.roa_face_points > (1 << 22) || !(o.roa_weight >= 0.0) ||
      !std::isfinite(o.roa_weight))
    throw InputError(StrCat("the soft-area objective needs roa_temperature > 0 (is ",
                            o.roa_temperature, "), roa_softmin_power >= 1 (is ",
                            o.roa_softmin_power, "), roa_face_points in [1, 2^22] (is ",
                            o.roa_face_points, ") and roa_weight >= 0 (is ", o.roa_weight, ")"));
}

ClfLoss::ClfLoss(ClfLossOptions options, const Problem& problem)
    : options_(options), problem_(problem) {
  ValidateSoftArea(options_);
  if (options_.soft_area) {
    face_points_.resize(problem.n(), options_.roa_face_points);
    for (int j = 0; j < options_.roa_face_points; ++j)
      HaltonPointOnBoxBoundary(problem.domain, options_.roa_face_points, j,
                               face_points_.col(j).data());
  }
  H_ = options_.shape_factor.size() > 0 ? options_.shape_factor
                                        : ShapeTargetFactor(options_.shape_target, problem);
  if (H_.rows() != problem.n() || H_.cols() != problem.n() || !H_.allFinite())
    throw InputError(StrCat("the shaping target's factor H must be a finite ", problem.n(), " x ",
                            problem.n(), " matrix"));
}

Mat ShapeTargetFactor(const std::string& target, const Problem& problem,
                      const Controller* controller, int threads, const DecreaseMargins& margins) {
  ValidateShapeTarget(target);
  const Vec half = 0.5 * (problem.domain.hi - problem.domain.lo);
  if (target == "box" || (target == "auto" && problem.n() <= 2))
    return (half.maxCoeff() * half.cwiseInverse()).asDiagonal();
  const int n = problem.n();
  if (target == "clf_volume" && controller == nullptr)
    throw InputError(
        "shape_target clf_volume is designed for the training's controller, which "
        "was not given");
  const bool tilted = target == "lqr_volume_tilted" || target == "clf_volume";
  Mat P = target == "lqr_volume" || tilted
              ? DesignLqrForVolume(problem, tilted).lqr.P
              : DesignLqr(problem, Mat::Identity(n, n), Mat::Identity(problem.m(), problem.m())).P;
  if (target == "clf_volume") {
    VolumeQuadraticOptions design;
    design.threads = threads;
    design.margins = margins;
    P = DesignQuadraticForCertifiedVolume(problem, *controller, P, design).P;
  }
  // The box target's smallest value on the faces is (max half-width)^2; the quadratic's on the
  // face ds_i = half_i is half_i^2 / (P^-1)_ii.
  const Vec inverse_diagonal = P.inverse().diagonal();
  const double face_min = (half.array().square() / inverse_diagonal.array()).minCoeff();
  const Mat scaled = P * (half.maxCoeff() * half.maxCoeff() / face_min);
  return Eigen::LLT<Mat>(scaled).matrixU();
}

namespace {

// One block's sums; its gradient parts are columns of one matrix per call (no allocation
// per block), reduced in block order so the result does not depend on the thread count.
struct BlockResult {
  double lyapunov = 0.0, clip = 0.0, shape = 0.0;
  double area = 0.0, rho_bar = 0.0;  // sum of sigmoids, sum of d(loss)/d(rho_soft)
  int64_t above = 0;
};

}  // namespace

// Serial over the face points (a few thousand, against the loss's 10^5): the sums are then
// in a fixed order whatever the thread count. Each block keeps its workspace, so the backward
// pass does not evaluate the face points again.
ClfLoss::SoftLevelPass ClfLoss::SoftLevel(const SosClf& clf, bool with_gradient) const {
  const int F = static_cast<int>(face_points_.cols()), n = problem_.n();
  const int B = options_.block_size;
  SoftLevelPass out;
  Vec V(F);
  Mat grad_V(n, B);
  for (int first = 0; first < F; first += B) {
    const int count = std::min(B, F - first);
    out.blocks.push_back(clf.CreateWorkspace(count, options_.precision));
    clf.Evaluate(face_points_.middleCols(first, count), V.segment(first, count),
                 grad_V.leftCols(count), *out.blocks.back());
  }
  const double v_min = V.minCoeff();
  if (!(v_min > 0.0) || !std::isfinite(v_min)) return out;  // no level: the term is off
  // rho = v_min (sum_j (v_min / V_j)^p)^(-1/p): every ratio <= 1, no overflow.
  const double p = options_.roa_softmin_power;
  double sum = 0.0;
  for (int j = 0; j < F; ++j) sum += std::pow(v_min / V[j], p);
  out.rho = v_min * std::pow(sum, -1.0 / p);
  if (with_gradient) {
    out.drho_dV.resize(F);
    for (int j = 0; j < F; ++j) out.drho_dV[j] = std::pow(out.rho / V[j], p + 1.0);
  }
  return out;
}

void ClfLoss::BackwardThroughSoftLevel(const SosClf& clf, const SoftLevelPass& level,
                                       double rho_bar, Vec& gradient, Vec& phi_star_bar) const {
  const int F = static_cast<int>(face_points_.cols()), n = problem_.n();
  const int B = options_.block_size;
  const Mat grad_V_bar = Mat::Zero(n, B);
  for (int first = 0, b = 0; first < F; first += B, ++b) {
    const int count = std::min(B, F - first);
    clf.Backward(rho_bar * level.drho_dV.segment(first, count), grad_V_bar.leftCols(count),
                 *level.blocks[b], gradient, phi_star_bar);
  }
}

void ClfLoss::AddClipTerm(const ClfBoundedController& controller, const PointTerms& pt,
                          double& clip, double& dL_da, InputBuffer& dL_dc, InputBuffer& u1) const {
  const int m = problem_.m();
  const Vec& lo = controller.u1_lo();
  const Vec& hi = controller.u1_hi();
  if (options_.clip_loss == ClipLoss::kSurrogate) {
    double e = pt.a;
    for (int i = 0; i < m; ++i) e += pt.c[i] > 0.0 ? pt.c[i] * lo[i] : pt.c[i] * hi[i];
    if (e <= 0.0) return;
    clip += options_.lambda2 * e;
    dL_da += options_.lambda2;
    for (int i = 0; i < m; ++i) dL_dc[i] += options_.lambda2 * (pt.c[i] > 0.0 ? lo[i] : hi[i]);
    return;
  }
  controller.CancellationTerm(pt.a, pt.c.data(), u1.data());
  const InputBuffer excess_u = u1 - u1.cwiseMax(lo).cwiseMin(hi);
  const double e = excess_u.norm();
  if (e <= 0.0) return;
  clip += options_.lambda2 * e;
  const double D = pt.c.squaredNorm() + controller.epsilon();
  const InputBuffer w = options_.lambda2 * excess_u / e;
  // u1 = -a c / D.
  dL_da += -w.dot(pt.c) / D;
  dL_dc += -pt.a * (w / D - 2.0 * pt.c * (w.dot(pt.c)) / (D * D));
}

double ClfLoss::AddShapingTerm(const double* s, double V, const PowerTerms* powers,
                               double& shape) const {
  const int n = problem_.n();
  double target = 0.0;  // ||H ds||^2, H upper triangular (no temporaries)
  for (int i = 0; i < n; ++i) {
    double row = 0.0;
    for (int j = i; j < n; ++j) row += H_(i, j) * (s[j] - problem_.s_star[j]);
    target += row * row;
  }
  if (powers) target += options_.shape_powers_scale * powers->ValueAt(s);
  const double h = target - options_.eta2 * V;
  shape += options_.eta1 * h * h;
  return -2.0 * options_.eta1 * options_.eta2 * h;
}

LossTerms ClfLoss::Evaluate(const SosClf& clf, const Controller& controller, const Mat& points,
                            Vec* gradient) const {
  const int n = problem_.n(), m = problem_.m();
  const long N = points.cols();
  LYAP_DEMAND(N > 0 && points.rows() == n);
  const int B = options_.block_size;
  const long num_blocks = (N + B - 1) / B;
  const auto* clf_controller = dynamic_cast<const ClfBoundedController*>(&controller);
  const ClosedLoop loop(problem_, clf, controller);
  const int P = clf.num_parameters(), l = clf.phi().output_dim();
  const double inv_N = 1.0 / static_cast<double>(N);
  std::vector<BlockResult> results(num_blocks);
  Mat block_gradient(gradient ? P : 0, gradient ? num_blocks : 0);
  Mat block_phi_star_bar(gradient ? l : 0, gradient ? num_blocks : 0);
  const int threads = ResolveThreads(options_.threads);
  // The soft-area objective's level; rho = 0 switches it off.
  const SoftLevelPass level =
      face_points_.cols() ? SoftLevel(clf, gradient != nullptr) : SoftLevelPass{};
  const double rho = level.rho;
  const double tau = options_.roa_temperature, w = options_.roa_weight;

#pragma omp parallel num_threads(threads)
  {
    auto ws = clf.CreateWorkspace(B, options_.precision);
    Vec V(B), V_bar(B);
    Mat grad_V(n, B), grad_V_bar(n, B);
    PointTerms pt;
    ControlPartials partials;
    InputBuffer u1(m), dL_dc(m);
    ClosedLoop::DynamicsWorkspace dyn = loop.CreateDynamicsWorkspace(B);
#pragma omp for schedule(dynamic, 1)
    for (long blk = 0; blk < num_blocks; ++blk) {
      const long first = blk * B;
      const int count = static_cast<int>(std::min<long>(B, N - first));
      const auto S = points.middleCols(first, count);
      clf.Evaluate(S, V.head(count), grad_V.leftCols(count), *ws);
      loop.EvaluateDynamicsBlock(S, dyn);
      BlockResult& r = results[blk];
      for (int c = 0; c < count; ++c) {
        loop.EvaluatePointWithDynamics(S.col(c).data(), dyn.F.col(c).data(), dyn.G.col(c).data(),
                                       grad_V.col(c).data(), pt, gradient ? &partials : nullptr);
        // Lyapunov risk, on the points below the risk level only.
        const bool at_risk = V[c] <= risk_level_;
        const double alpha = options_.decay_rate;
        const double excess =
            at_risk ? std::max(pt.V_dot + alpha * V[c] + options_.margin_b, 0.0) : 0.0;
        r.lyapunov += options_.lambda1 * excess * excess;
        r.above += excess > 0.0;
        const double dL_dVdot = 2.0 * options_.lambda1 * excess;
        double dL_da = 0.0;
        dL_dc.setZero(m);
        if (gradient && excess > 0.0) {
          // V' = a + c . u(a, c).
          dL_da += dL_dVdot * (1.0 + pt.c.dot(partials.du_da));
          dL_dc += dL_dVdot * (pt.u_tilde + partials.du_dc.transpose() * pt.c);
        }
        if (clf_controller && at_risk) AddClipTerm(*clf_controller, pt, r.clip, dL_da, dL_dc, u1);
        double dL_dV = options_.shaping
                           ? AddShapingTerm(S.col(c).data(), V[c], clf.prior_powers(), r.shape)
                           : 0.0;
        if (excess > 0.0) dL_dV += dL_dVdot * alpha;
        // Soft area: sigma(z), z = (1 - V / rho) / tau.
        if (rho > 0.0) {
          const double sig = 1.0 / (1.0 + std::exp(-(1.0 - V[c] / rho) / tau));
          const double dsig = sig * (1.0 - sig);
          r.area += sig;
          dL_dV += w * dsig / (tau * rho);
          r.rho_bar -= w * dsig * V[c] / (tau * rho * rho);
        }
        if (gradient) {
          V_bar[c] = dL_dV * inv_N;
          // a = grad V . f_tilde, c = g^T grad V.
          grad_V_bar.col(c) = (dL_da * pt.f_tilde + pt.g * dL_dc) * inv_N;
        }
      }
      if (gradient) {
        block_gradient.col(blk).setZero();
        block_phi_star_bar.col(blk).setZero();
        clf.Backward(V_bar.head(count), grad_V_bar.leftCols(count), *ws, block_gradient.col(blk),
                     block_phi_star_bar.col(blk));
      }
    }
  }

  LossTerms terms;
  int64_t above = 0;
  Vec phi_star_bar = Vec::Zero(l);
  double area = 0.0, rho_bar = 0.0;
  if (gradient) gradient->setZero(P);
  for (long blk = 0; blk < num_blocks; ++blk) {
    const BlockResult& r = results[blk];
    terms.lyapunov += r.lyapunov;
    terms.clip += r.clip;
    terms.shape += r.shape;
    area += r.area;
    rho_bar += r.rho_bar;
    above += r.above;
    if (gradient) {
      *gradient += block_gradient.col(blk);
      phi_star_bar += block_phi_star_bar.col(blk);
    }
  }
  if (gradient && rho > 0.0)
    BackwardThroughSoftLevel(clf, level, rho_bar * inv_N, *gradient, phi_star_bar);
  if (gradient) clf.BackwardThroughPhiStar(phi_star_bar, *gradient);
  terms.lyapunov *= inv_N;
  terms.clip *= inv_N;
  terms.shape *= inv_N;
  if (rho > 0.0) {
    terms.soft_area = area * inv_N;
    terms.roa = w * (1.0 - terms.soft_area);
  }
  terms.total = terms.lyapunov + terms.clip + terms.shape + terms.roa;
  terms.fraction_above_margin = above * inv_N;
  return terms;
}

}  // namespace lyap
