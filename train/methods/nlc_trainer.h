#pragma once
// The NLC (Chang et al. 2019) and ULC (Zhou et al. 2022) baselines, run by lyap's machinery:
// a network CLF V = phi(s) and an LQR-type controller (options.controller: "lqr" for NLC's
// u = K ds + u*, clipped to the input bounds as every method here; "tanh_lqr" for ULC's
// u = u_amp tanh(K ds) + u*) whose gain starts at the LQR gain (Q = I, R = I) and is trained
// with phi; the multi-term risk of train/losses/nlc_loss.h; the falsifier is the grid verifier
// with the method's overlooked ball (instead of dReal), its counterexamples join the
// training points. Like NLC it stops at the first model whose check passes outside the ball
// on the whole domain and that passes the dense grid too; there is no ROA-growth phase.
#include <atomic>
#include <functional>

#include "train/loop/trainer.h"

namespace lyap {

TrainResult TrainNlc(const Problem& problem, const TrainerOptions& options,
                     const std::function<void(const EpochRecord&)>& progress = nullptr,
                     const std::atomic<bool>* cancel = nullptr);

}  // namespace lyap
