#pragma once
// The counterexample-guided training loop (paper's Algorithm 1) followed by ROA growth
// (docs/training.md): lyap keeps training after the first certificate and returns the best model
// that passed the dense grid.
//
//   phase 1  S = sparse grid (learn_spacing) + counterexamples; one Adam step per epoch
//            (or minibatches); every verify_every epochs the check grid (check_spacing) is
//            verified and its counterexamples replace the previous ones. A check with no
//            violation anywhere in Omega (the paper's criterion) is confirmed on the dense
//            grid (verify_spacing); if that passes phase 2 starts, otherwise the dense
//            counterexamples join S.
//   phase 2  Adam at grow_lr; checks every grow_verify_every epochs; stop after `patience`
//            checks without a better ROA, or grow_epochs epochs.
//   In both phases a check whose certified ROA beats the best so far by min_improvement
//   makes the model a candidate. With TrainerOptions::prove set, phase 2 starts on the check
//   grid's verdict and the phase-1 model is confirmed on the dense grid only if it is the
//   fallback (below), since nothing is returned that the final check has not seen.
//   At the end the best candidates are confirmed on the dense
//   grid, best first; the first that passes with a larger ROA than the phase-1 model (and
//   that TrainerOptions::prove accepts, when set) is returned, else the phase-1 model (if
//   prove accepts it). A returned certified model has always passed the dense grid (its ROA,
//   and for the phase-1 model the whole domain); certificate.domain_verified says whether
//   the paper's whole-domain criterion holds for it.
#include <atomic>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/model/model.h"
#include "train/loop/trainer_options.h"
#include "verify/grid/grid_verifier.h"

namespace lyap {
struct BlockPowersDesign;  // train/losses/block_powers.h
}

namespace lyap {

// Phase 1 finds a first certificate, phase 2 grows its ROA (above).
enum class TrainingPhase { kFind, kGrow };
const char* TrainingPhaseName(TrainingPhase phase);  // "find", "grow"

struct EpochRecord {
  int epoch = 0;
  TrainingPhase phase = TrainingPhase::kFind;
  bool stepped = false;  // an Adam epoch ran (the final record of a run has none)
  LossTerms loss;
  int64_t train_points = 0;
  bool checked = false;  // a grid check ran before this epoch's step
  int64_t check_violations = -1;
  double check_rho = 0.0;
  double check_area = 0.0;
  double best_area = 0.0;  // best certified ROA so far (check grid in phase 2)
  double elapsed = 0.0;    // seconds since the start
  int attempt = 0;         // TrainerOptions::attempts: which run, from 0
};

struct TrainResult {
  bool certified = false;               // `model` passed the dense grid (and TrainerOptions::prove)
  Model model;                          // the certified model, or the last one if none
  GridVerificationSummary certificate;  // dense-grid verdict of `model`
  int epochs = 0;                       // Adam epochs run
  int certified_epoch = -1;             // epoch of the returned model
  bool prior_alone = false;             // it is the prior without the network (epoch 0)
  // The block-power prior (SosTrainerOptions::prior_power): its blocks and blends, and the
  // sampled shares of Omega that chose it; empty when there is none.
  std::string prior_powers;
  // First epoch whose check met the method's own stop rule (the paper's success criterion:
  // no violation on the check anywhere in the domain outside the overlooked ball), -1 if none.
  int paper_criterion_epoch = -1;
  int refuted_models = 0;   // dense-checked models that TrainerOptions::accept turned down
  int unproven_models = 0;  // models about to be returned that TrainerOptions::prove refused
  int grow_restarts = 0;    // phase-2 restarts from the best model (SosTrainerOptions)
  // TrainerOptions::attempts: how many ran, which one `model` comes from (from 0) and its
  // seed; `history` holds every attempt's epochs, the other fields are the returned one's.
  int attempts_run = 1;
  int attempt = 0;
  uint64_t attempt_seed = 0;
  std::string stop_reason;
  double train_seconds = 0.0;   // everything except the final dense verdict
  double verify_seconds = 0.0;  // the final dense verdict
  std::vector<EpochRecord> history;
};

class Trainer {
 public:
  // Validates the options (InputError).
  explicit Trainer(TrainerOptions options);
  // `progress` (optional) is called after every epoch. When `cancel` becomes true the run
  // stops within one block of work and throws lyap::Cancelled (nothing is returned).
  TrainResult Train(const Problem& problem,
                    const std::function<void(const EpochRecord&)>& progress = {},
                    const std::atomic<bool>* cancel = nullptr) const;
  // The SOS CLF with the CLF controller, as initialised from the seed; with `shape_factor`,
  // also the shaping target's H designed for that controller (ShapeTargetFactor, once); with
  // `block_powers`, the block-power prior's design when SosTrainerOptions::prior_power asks
  // for one.
  Model InitialModel(const Problem& problem, Mat* shape_factor = nullptr,
                     BlockPowersDesign* block_powers = nullptr) const;

 private:
  TrainerOptions options_;
};

}  // namespace lyap
