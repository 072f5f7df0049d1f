#pragma once
// The multi-term Lyapunov risk of NLC (Chang et al. 2019, its inverted-pendulum code) and
// ULC, for a network CLF V = phi(s) and an LQR-type controller whose gain K is trained too:
//   mean( w_positive relu(-V) + w_vdot relu(V' + vdot_margin) + w_tune (|s - s*| - alpha V)^2 )
//   + w_origin V(s*)^2 + w_grad_origin |grad V(s*)| + w_grad_samples ||[grad V(s_i)]_i||_F,
// with its exact gradient with respect to phi's weights and K (reverse mode; no finite
// differences).
#include "core/clf/network_clf.h"
#include "core/control/controller.h"
#include "core/systems/problem.h"

namespace lyap {

struct NlcLossOptions {
  double w_positive = 1.0;  // NLC: relu(-V); ULC's path following has no such term
  double w_vdot = 1.5;      // NLC: 1.5 relu(L_V + 0.5)
  double vdot_margin = 0.5;
  double w_tune = 2.2;  // NLC's circle-tuning term 2.2 (|x| - 6 V)^2
  double tune_alpha = 6.0;
  double w_origin = 1.0;       // NLC: V(0)^2
  double w_grad_origin = 1.0;  // |grad V(0)| (ULC's)
  // ULC's path following: 1e-4 times the norm of the samples' dV/ds, the Frobenius norm of the
  // n x N matrix of their gradients (not a mean, so it grows like sqrt(N)).
  double w_grad_samples = 0.0;
};

// NLC's and ULC's CLF V = phi(s): one hidden tanh layer of `hidden` units and a tanh output
// (NLC: 6), trained with `loss`.
struct NlcOptions {
  int hidden = 6;
  // Train the gain K with V, as both originals do (from the LQR gain); false keeps K at its
  // initial LQR value. Measured on lyap's pendulum (docs/methods.md): the trained gain drifts
  // to K_theta above -m g l (an unstable upright loop) and 0 of 10 seeds meet the disc
  // criterion; with K fixed 5 of 10 do, 9 of 10 with tune_alpha = 4, nlc's pendulum setting
  // (train/methods/methods.cc).
  bool train_gain = true;
  // Its w_tune term is the originals' shaping: the seed paper's shaping rows for NLC and ULC
  // are these methods with it, its no-shaping rows without it (TrainerOptions::shaping false
  // sets w_tune = 0, train/methods/nlc_trainer.cc).
  NlcLossOptions loss;
};

struct NlcLossTerms {
  double total = 0.0;
  double risk = 0.0;                  // mean(w_positive relu(-V) + w_vdot relu(V' + margin))
  double tune = 0.0;                  // mean(w_tune (...)^2)
  double origin = 0.0;                // w_origin V(s*)^2 + w_grad_origin |grad V(s*)|
  double grad_samples = 0.0;          // w_grad_samples ||[grad V(s_i)]_i||_F
  double fraction_vdot_active = 0.0;  // share of points with V' + margin > 0
};

class NlcLoss {
 public:
  NlcLoss(NlcLossOptions options, const Problem& problem);
  // Over the columns of `points`; when gradient is non-null it gets d(loss)/d[theta; vec(K)]
  // (phi's flat parameters, then K column-major).
  NlcLossTerms Evaluate(const NetworkClf& clf, const GainController& controller, const Mat& points,
                        Vec* gradient) const;

 private:
  NlcLossOptions options_;
  const Problem& problem_;
};

}  // namespace lyap
