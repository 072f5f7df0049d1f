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
  // With a prior, the prior alone (phi's output layer zero, so V = ds^T P ds + the log term)
  // is checked before epoch 0 and is a candidate like any checked model: where training only
  // bends V away from a prior designed for the certified volume, that prior is the best model
  // (and its proof skips the network: SosClf::network_constant).
  bool prior_candidate = true;
  // Train the prior too (SosClf::MakePriorTrainable: P = L L^T, L from P's Cholesky factor),
  // so that the quadratic part of V can tilt and widen with the network (docs/training.md).
  bool train_prior = false;
  // With a prior on a system whose linearisation splits into decoupled blocks of states:
  // prior_power >= 2 replaces it by sum_k (q_k + prior_power_weight q_k^prior_power), one
  // quadratic q_k per block, shaped by the sampled check (train/losses/block_powers.h), whose
  // level sets fill more of Omega than one ellipsoid (docs/training.md, "Block powers");
  // 0 (the default): the quadratic prior as it is. Fixed, so not with train_prior.
  int prior_power = 0;
  double prior_power_weight = 10.0;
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
  // Where phase 1 cannot meet the paper's whole-domain criterion (cartpole: V' < 0 on all of
  // Omega is out of the input's reach), grow_from_best starts phase 2 after max_epochs from
  // the best checked model instead of stopping; that model stays the fallback. With
  // grow_risk_level r > 0, phase 2's risk and clip term count only the points with
  // V <= r v_face, v_face the last check's smallest V on the faces of Omega (no certified set
  // reaches beyond it), so the risk no longer fights for V' < 0 where no certificate can
  // be (docs/training.md, "Growing a certified set").
  bool grow_from_best = false;
  double grow_risk_level = 0.0;
  // Phase 2 adds to each counterexample this many Gaussian neighbours, of standard deviation
  // grow_counterexample_spread times Omega's half-widths (0: the counterexamples alone).
  int grow_counterexample_copies = 0;
  // Phase 2 asks TrainerOptions::accept (the solver and simulations beyond two states) about
  // each model that would be the best so far, and learns from the states that refute it.
  bool grow_gate = false;
  // At each phase-2 check, up to this many of the training points the risk counts are moved
  // onto the switching surface c = g^T grad V = 0 and trained on (train/loop/
  // switching_points.h); 0: none.
  int64_t grow_switching_points = 0;
  // At each phase-2 check with a risk level, up to this many points uniform in {V <= that
  // level} (from 16 times as many draws in its estimated bounding box) join the training set
  // and seed the switching points; 0: none.
  int64_t grow_set_points = 0;
  double grow_counterexample_spread = 0.01;
  int grow_verify_every = 5;
  int grow_epochs = 300;
  int patience = 8;
  double min_improvement = 0.005;
  // At a plateau phase 2 restarts this many times from the best checked model, Adam's moments
  // reset and its learning rate multiplied by grow_restart_lr_factor each time; the
  // counterexamples of the check that followed that model stay in the training set. Growth
  // that stepped onto a violation it cannot see between the training points tries again from
  // its best, more slowly. 2 lifted the path-following kappa = 1.2 means by 0.05-0.14 and a
  // stalled pendulum run from 26.5 to 60.7, at 1.2-1.3 times the time of the default
  // pendulum and path-following runs and up to 2.4 times on kappa = 1.2 (docs/training.md).
  // 0: stop at the first plateau. -1 (auto): 2 where the loop checks on grids (UsesGrids), 0
  // beyond, where each phase-2 check is sampled and slow and restarts were not measured.
  int grow_restarts = -1;
  double grow_restart_lr_factor = 0.5;
  // The best few phase-2 candidates are re-checked on the dense grid at the end, best first.
  int dense_confirmations = 3;

  // Minibatch size; 0 = the whole training set (one Adam step per epoch, as the paper).
  int64_t batch_size = 0;
};

}  // namespace lyap
