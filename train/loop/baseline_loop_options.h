#pragma once
// The options of the baselines' training loop (train/loop/baseline_loop.h), which NLC, ULC and
// LSNNC share; the methods' own networks and losses have their own options
// (train/losses/nlc_loss.h, train/losses/lsnnc_loss.h).
#include <cstdint>
#include <string>

namespace lyap {

struct BaselineLoopOptions {
  // `samples` uniform training points (NLC: 500) plus the counterexamples found, Adam at
  // TrainerOptions::lr, a check every verify_every epochs, at most max_epochs epochs (NLC: 2000
  // iterations).
  int64_t samples = 500;
  int max_epochs = 2000;
  int verify_every = 10;
  // Counterexamples one check adds to the training set (an even subsample of what it found;
  // NLC adds 10 points per falsifier answer). Past TrainerOptions::max_train_counterexamples
  // the oldest are dropped, so the set keeps changing instead of freezing.
  int64_t counterexamples_per_check = 1000;
  // Attempts, each of at most max_epochs: an attempt after the first restarts from the same
  // initialisation and keeps the counterexamples found (NLC: 2).
  int attempts = 1;
  // What the loop stops on: "domain" (lyap's: no violation anywhere in the box outside the
  // ball, V > V(s*), V' < 0) or "disc" (NLC's and ULC's code: V >= 0, V' <= 0 on
  // overlooked_radius <= |s - s*| <= disc_outer_radius; GridVerifierOptions) or "step"
  // (LSNNC's code: V > 0 and V(s + dt s') - V(s) < -decay V(s) everywhere in the domain, dt and
  // decay of LsnncOptions). The certificate states the method's own and lyap's either way.
  std::string criterion = "domain";
  // The disc's outer radius; 0: the largest disc about s* inside the domain.
  double disc_outer_radius = 0.0;
};

}  // namespace lyap
