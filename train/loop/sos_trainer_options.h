#pragma once
// The options of lyap's own trainer (train/loop/trainer.h: the paper's Algorithm 1, then the
// ROA growth): the SOS CLF, the CLF controller's gains, the loss and the two phases. The
// options every method shares (seed, training and check sets, threads, limits) are
// TrainerOptions' own (train/loop/trainer_options.h).
#include <cstdint>
#include <string>

#include "core/clf/sos_clf.h"
#include "train/losses/clf_loss.h"

namespace lyap {

struct SosTrainerOptions {
  // The SOS CLF (docs/training.md); widths and k as in SosClfOptions.
  SosClfOptions network;
  // A fixed quadratic prior in V (SosClf's P): prior_weight ||H (s - s*)||^2 / eta2, with H the
  // shaping target of loss.shape_target, so that with the shaping term the prior alone already
  // fits the target and the network learns the correction; 0 (the default, the paper's V):
  // none. With a prior, phi's output layer starts scaled by prior_network_scale, so that the
  // first model is close to the prior (a zero layer would be a saddle: no gradient reaches it).
  double prior_weight = 0.0;
  double prior_network_scale = 0.1;
  // The CLF controller (paper: q1 = 2, q2 = 1000), one value used for every input.
  double q1 = 2.0;
  double q2 = 1000.0;
  double epsilon = 1e-12;  // u1's regulariser, see ClfControllerOptions
  // Loss weights (paper's table). Its `shaping` is not read: TrainerOptions::shaping, shared
  // with the other methods, decides it.
  ClfLossOptions loss;
  // What phase 2 (ROA growth) optimises besides the Lyapunov risk and the clip term:
  // "soft_area" (the soft-area objective of train/losses/clf_loss.h, without shaping),
  // "shaping" (the shaping term when shaping is on, else nothing) or "auto": soft_area up to
  // 2 states, shaping beyond (hcw: 0.77 % of Omega with soft_area, 17.8 % with shaping;
  // docs/training.md). Phase 1 is the paper's Algorithm 1 either way.
  std::string roa_objective = "auto";

  // Phase 1 (find a certificate, paper's Algorithm 1): Adam at TrainerOptions::lr, verify every
  // verify_every epochs, counterexamples replace the previous ones in the training set.
  int verify_every = 1;
  int max_epochs = 300;
  // Phase 1 keeps the shaping term (when on) for at most this many epochs; if no certificate
  // has been found by then it is switched off until the first one (a V shaped like
  // ||s - s*||^2 can fight V' < 0 on the whole domain, e.g. a heavy pendulum near its input
  // limit), and phase 2 switches it back on to grow the ROA.
  int find_shaping_epochs = 30;
  // Phase 2 (grow the ROA): from the phase-1 model, keep training at grow_lr, check every
  // grow_verify_every epochs; stop after `patience` checks in which the ROA did not beat
  // phase 2's best by min_improvement (relative), or after grow_epochs epochs.
  double grow_lr = 3e-3;
  // Phase 2's Lyapunov-risk weight is lambda1 times this; phase 1 keeps the paper's weight.
  // 3 rescued pendulum runs whose growth stalled on a few counterexamples but stalled as many
  // others, so the default is 1 (docs/training.md).
  double grow_risk_factor = 1.0;
  int grow_verify_every = 5;
  int grow_epochs = 300;
  int patience = 8;
  double min_improvement = 0.005;
  // The best few phase-2 candidates are re-checked on the dense grid at the end, best first.
  int dense_confirmations = 3;

  // Minibatch size; 0 = the whole training set (one Adam step per epoch, as the paper).
  int64_t batch_size = 0;
};

}  // namespace lyap
