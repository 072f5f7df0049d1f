#pragma once
// The training loss of docs/training.md with its exact gradient with respect to every parameter of
// the SOS CLF's network (reverse mode through V, grad V and the controller):
//   L = lambda1 mean(max(V' + alpha V + b, 0)^2) + lambda2 mean(clip term)
//       + [shaping] eta1 mean((||H (s - s*)||^2 - eta2 V)^2)
//       + [soft_area] roa_weight (1 - mean sigmoid((1 - V / rho_soft) / roa_temperature)),
// rho_soft = (sum_j V(f_j)^-p)^(-1/p) a soft minimum of V over fixed points f_j on the faces
// of Omega: the soft share of the points inside the largest sublevel set that fits Omega.
// It is scale-free (V -> alpha V leaves it unchanged), so unlike shaping it rewards only the
// shape of the level sets, which the Lyapunov risk ties to the dynamics.
// The clip term is the paper's ||u1 - clip(u1)|| ("paper") or, by default, the bounded
// surrogate max(a + min over the clip box of c . u1_bar, 0) ("surrogate"): how much drift
// the clipped cancellation cannot remove. Near g^T grad V = 0 the paper's term has huge,
// erratic gradients that take over Adam; the surrogate penalises only clipping that costs
// V' (docs/training.md, the clipping term).
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/clf/sos_clf.h"
#include "core/control/closed_loop.h"
#include "train/losses/volume_quadratic.h"

namespace lyap {

// Throws InputError unless `target` is a valid ClfLossOptions::shape_target.
void ValidateShapeTarget(const std::string& target);
// H of the shaping target ||H (s - s*)||^2 for ClfLossOptions::shape_target `target` on
// `problem` (below); InputError as ValidateShapeTarget, or "lqr" on a linearisation that LQR
// cannot stabilise, or "clf_volume" without the controller it is designed for (its design
// runs on `threads` OpenMP threads, 0 = all).
// `margins` are the clf_volume design's (DecreaseMargins).
Mat ShapeTargetFactor(const std::string& target, const Problem& problem,
                      const Controller* controller = nullptr, int threads = 0,
                      const DecreaseMargins& margins = {});

enum class ClipLoss { kSurrogate, kPaper };
std::string ToString(ClipLoss c);
ClipLoss ClipLossFromString(const std::string& name);  // throws InputError

struct ClfLossOptions {
  double lambda1 = 1.0;   // weight of the Lyapunov risk
  double lambda2 = 1.0;   // weight of the clip term
  double margin_b = 0.1;  // training margin b: the risk pushes V' below -b
  // Decay rate alpha (1/s) of the risk: it pushes V' below -alpha V - b, so V falls at least
  // like exp(-alpha t) where it holds. 0 is the paper's risk. The certificate still asks for
  // V' < 0 only: the rate shapes what is learnt, not what is checked. Unlike b it is
  // scale-free (V -> c V scales V' and alpha V alike).
  double decay_rate = 0.0;
  bool shaping = true;  // add the geometric shaping term
  double eta1 = 1.0;    // shaping weight
  double eta2 = 1.0;    // shaping scale of V against ||H (s - s*)||^2
  // What ||H (s - s*)||^2 is: "box" (the paper's, H = I on a square Omega, diagonal to fit
  // Omega's sides otherwise) or "lqr" (ds^T P ds with P the Riccati matrix of the
  // linearisation at s*, Q = I, R = I, scaled to the box target's minimum on the faces of
  // Omega): a true CLF near s*, where |ds|^2 is none for mechanical systems (V' = 0 wherever
  // the velocities vanish), or "lqr_volume" (the same with the weights of
  // DesignLqrForVolume, core/math/riccati.h: the Riccati quadratic whose largest level set
  // inside Omega is largest; on hcw the SOS CLF trained towards it was refuted, docs/
  // training.md), or "lqr_volume_tilted" (the same with a full state weight Q, which tilts
  // the ellipsoid), or "clf_volume" (a free quadratic, from lqr_volume_tilted's, chosen for
  // the volume of a level set inside Omega that the training's controller decreases at a
  // fixed sample: DesignQuadraticForCertifiedVolume, train/losses/volume_quadratic.h;
  // cartpole's default). "auto": box up to 2 states, lqr beyond.
  std::string shape_target = "auto";
  // What "V decreases" means in the clf_volume design (train/losses/volume_quadratic.h).
  DecreaseMargins clf_volume_margins;
  // H itself when non-empty (the trainer designs it once for all its losses and the prior);
  // else ShapeTargetFactor(shape_target, problem).
  Mat shape_factor;
  // With the block-power prior (SosClf::prior_powers) the shaping target is ||H ds||^2 +
  // shape_powers_scale W(s); the trainer sets eta2 / prior_weight (and H from the prior's
  // quadratic part), so that the prior alone fits the target as a quadratic prior does.
  double shape_powers_scale = 0.0;
  ClipLoss clip_loss = ClipLoss::kSurrogate;
  // Add the soft-area ROA objective (above). roa_temperature is the sigmoid's width in units
  // of rho_soft; roa_softmin_power p sets how closely rho_soft follows the minimum
  // (rho_soft <= min_j V(f_j), within a factor count^(1/p)); roa_face_points is the number of
  // face points f_j (spread by HaltonPointOnBoxBoundary).
  bool soft_area = false;
  double roa_weight = 1.0;
  double roa_temperature = 0.05;
  double roa_softmin_power = 100.0;
  int roa_face_points = 2048;
  // The precision of the network passes (forward with tangents, backward): float by
  // default, about twice as fast here (docs/training.md); the controller, V' and the loss
  // terms are double either way, and so is everything that checks or certifies a model.
  BlockPrecision precision = BlockPrecision::kFloat;
  int block_size = 512;  // points per block in the batched evaluation
  int threads = 0;       // OpenMP threads, 0 = all
};

// Throws InputError unless roa_temperature > 0, roa_softmin_power >= 1, roa_face_points in
// [1, 2^22] and roa_weight >= 0, all finite.
void ValidateSoftArea(const ClfLossOptions& options);

struct LossTerms {
  double total = 0.0;
  double lyapunov = 0.0;               // lambda1 mean(max(V' + alpha V + b, 0)^2)
  double clip = 0.0;                   // lambda2 mean(clip term)
  double shape = 0.0;                  // eta1 mean(...)^2, 0 without shaping
  double roa = 0.0;                    // roa_weight (1 - soft_area), 0 without the objective
  double soft_area = 0.0;              // mean sigmoid(...): the soft share inside rho_soft
  double fraction_above_margin = 0.0;  // share of points with V' + alpha V + b > 0

  LossTerms& operator+=(const LossTerms& o) {
    total += o.total, lyapunov += o.lyapunov, clip += o.clip, shape += o.shape, roa += o.roa;
    soft_area += o.soft_area, fraction_above_margin += o.fraction_above_margin;
    return *this;
  }
  LossTerms& operator/=(double k) {
    total /= k, lyapunov /= k, clip /= k, shape /= k, roa /= k, soft_area /= k;
    fraction_above_margin /= k;
    return *this;
  }
};

class ClfLoss {
 public:
  // Sets H from options.shape_target (above). InputError for an unknown target, or "lqr" on
  // a linearisation that LQR cannot stabilise.
  ClfLoss(ClfLossOptions options, const Problem& problem);

  // Loss over the columns of `points` and, when gradient is non-null, its gradient with
  // respect to clf.parameters(). Deterministic: blocks are reduced in a fixed order.
  LossTerms Evaluate(const SosClf& clf, const Controller& controller, const Mat& points,
                     Vec* gradient) const;

  // Restricts the Lyapunov risk and the clip term to the points with V <= level (the
  // trainer's phase 2 beyond the set it certified; docs/training.md, "Growing a certified
  // set"); +infinity (the default) counts every point, as the paper's loss.
  void set_risk_level(double level) { risk_level_ = level; }
  double risk_level() const { return risk_level_; }

 private:
  // The soft-area objective's level over the face points, with what its backward pass needs.
  struct SoftLevelPass {
    double rho = 0.0;  // rho_soft; 0 switches the term off (V vanishes on a face)
    Vec drho_dV;       // d(rho_soft)/d(V(f_j)), with a gradient only
    std::vector<std::unique_ptr<ClfWorkspace>> blocks;  // each face block's forward pass
  };
  SoftLevelPass SoftLevel(const SosClf& clf, bool with_gradient) const;
  // Adds rho_bar d(rho_soft)/d(theta) to gradient and the phi* part to phi_star_bar.
  void BackwardThroughSoftLevel(const SosClf& clf, const SoftLevelPass& level, double rho_bar,
                                Vec& gradient, Vec& phi_star_bar) const;
  // One point's clip term of the CLF controller (u1 outside its bounds), added to `clip`, and
  // its derivatives with respect to a and c added to dL_da and dL_dc; u1 is scratch.
  void AddClipTerm(const ClfBoundedController& controller, const PointTerms& pt, double& clip,
                   double& dL_da, InputBuffer& dL_dc, InputBuffer& u1) const;
  // One point's shaping term (||H ds||^2 - eta2 V)^2, added to `shape`; returns its
  // derivative with respect to V.
  double AddShapingTerm(const double* s, double V, const PowerTerms* powers, double& shape) const;

  ClfLossOptions options_;
  const Problem& problem_;
  Mat H_;            // ||H (s - s*)||^2 is the shaping target
  Mat face_points_;  // f_j of the soft-area objective (empty without it)
  double risk_level_ = std::numeric_limits<double>::infinity();
};

}  // namespace lyap
