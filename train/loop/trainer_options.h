#pragma once
// Everything that controls a training run, with documented defaults. Each field has a
// config name (the TOML key in a config file's [train] table, the key of a system's
// training defaults, and the name in certificate.json's "settings"): one table,
// TrainerOptionTable(), maps all three onto the struct.
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/clf/sos_clf.h"
#include "core/math/box.h"
#include "core/model/model.h"
#include "train/dynamics/dynamics_fit.h"
#include "train/loop/baseline_loop_options.h"
#include "train/loop/sos_trainer_options.h"
#include "train/losses/clf_loss.h"
#include "train/losses/lsnnc_loss.h"
#include "train/losses/nlc_loss.h"
#include "verify/grid/grid_verifier.h"

namespace lyap {

// Attempt a (from 0) of a run with TrainerOptions::attempts > 1 trains with this seed, so each
// attempt can be rerun alone with --seed.
constexpr uint64_t kAttemptSeedStride = 1000;
constexpr uint64_t AttemptSeed(uint64_t seed, int attempt) {
  return seed + kAttemptSeedStride * static_cast<uint64_t>(attempt);
}

struct TrainerOptions {
  uint64_t seed = 10;  // network initialisation; the run is deterministic given the seed
  // Independent training runs, each with its own checks and proof: attempt a uses
  // AttemptSeed(seed, a) and what is left of max_seconds; the certified one with the largest
  // certified region is returned (the first when none is certified). 1: one run. Applied by
  // TrainAndCertify (train/train_and_certify.h); Trainer::Train runs one. Not
  // baseline.attempts, NLC's second try from the same initialisation inside one run.
  int attempts = 1;

  // The controller trained with the SOS CLF: "clf_bounded" (the paper's, lyap's default),
  // "tanh_lqr" (ours-t: u* + u_amp tanh(K ds)) or "lqr" (ours-l: clip(u* + K ds)); K is the
  // LQR gain of the linearisation at s* with Q = I, R = I (core/math/riccati.h).
  std::string controller = "clf_bounded";
  // Radius of the ball around s* that the verification leaves unchecked (NLC-style
  // methods; GridVerifierOptions::overlooked_radius). 0: none. Training success is then the
  // claim outside the ball; the certificate reports the whole domain beside it.
  double overlooked_radius = 0.0;
  // The shaping term, for every method that has one (MethodEntry::has_shaping_term): the
  // SOS trainer's geometric shaping (its phase-1 loss; ClfLossOptions::shaping is set from
  // this), NLC's and ULC's circle-tuning term (off: w_tune = 0). On by default.
  bool shaping = true;

  // The dynamics training uses: "true" (the problem's system) or "learned" (two MLPs fitted
  // to sampled transitions of it first, train/dynamics/dynamics_fit.h; the certificate is then
  // about the learned model, and the true system's verdict is reported beside it). ULC's
  // default, as in its code; available to every method.
  std::string dynamics = "true";
  DynamicsFitOptions dynamics_fit;

  // lyap's own trainer (the paper's method: ours, ours-t, ours-l).
  SosTrainerOptions sos;
  // The baselines' loop (NLC, ULC, LSNNC) and the methods' own networks and losses.
  BaselineLoopOptions baseline;
  NlcOptions nlc;
  LsnncOptions lsnnc;

  // Grids. learn_spacing: the sparse training grid (paper: delta_learn). check_spacing: the
  // cheap grid verified inside the loop. verify_spacing: the dense grid that certifies
  // (paper: delta_verify); every certified model has passed it.
  double learn_spacing = 0.02;
  double check_spacing = 0.01;
  double verify_spacing = 0.002;
  // Uniform random points checked with the dense grid (GridVerifierOptions::random_points).
  int64_t random_points = 250000;
  // Grids or points: "grid" uses the three grids above; "points" trains on learn_points
  // Halton points and checks with the sampled check (no grid: check_points uniform points in
  // the loop, verify_points to certify, each with a tenth as many on the faces of Omega and
  // in the box around {V <= rho}); "auto" uses grids up to 2 states and points beyond, where
  // no grid is dense (a 4-D grid at the 2-D spacing would hold 10^13 points).
  std::string sampling = "auto";
  int64_t learn_points = 1 << 15;
  int64_t check_points = 1 << 18;
  int64_t verify_points = 10'000'000;

  // Adam's learning rate (phase 1 of the SOS trainer, and the baselines' loop).
  double lr = 1e-2;

  // At most this many counterexamples join the training set (an even subsample).
  int64_t max_train_counterexamples = 20000;
  // Wall-clock cap for the whole run, seconds.
  double max_seconds = 600.0;
  int threads = 0;  // OpenMP threads, 0 = all
  bool quiet = false;

  // A second opinion on a model that passed the dense check, before it is accepted: returns
  // true to accept it; otherwise the model is not returned and the states in *refuting (true
  // counterexamples, possibly none) join the training set. TrainAndCertify sets it for the
  // sampled check (the solver and simulations from inside {V <= rho}:
  // verify/refute_region.h); empty: the dense check alone. Not a config option.
  std::function<bool(const Model&, const GridVerificationSummary&, Mat* refuting)> accept;
  // The final say on a model about to be returned, given its dense verdict (after `accept`):
  // false and the trainer tries its next-best model, and returns none certified when every
  // one is refused; true, possibly after `lower` restated the verdict at a lower level (the
  // level it proved; no second pass over the points). TrainAndCertify sets it to the sound
  // verifier for the SOS trainer on a grid (train/train_and_certify.h); empty: no final
  // check. Not a config option.
  using LowerLevel = std::function<void(double max_rho, GridVerificationSummary& verdict)>;
  std::function<bool(const Model&, GridVerificationSummary& verdict, const LowerLevel& lower)>
      prove;
  // Progress of the dense checks (GridVerifierOptions::progress), which can take minutes at a
  // fine verify_spacing. Not a config option.
  std::function<void(int64_t checked, int64_t total, double seconds)> dense_check_progress;

  // Throws InputError naming the field, its value and the rule.
  void Validate() const;
};

// The training and check sets of a run, from its options and the state dimension, for every
// trainer (the SOS loop, the baselines' loop and the LQR baseline) and the certificate.
bool UsesGrids(const TrainerOptions& options, int state_dim);
// Throws InputError unless `sampling` is "grid", "points" or "auto".
void ValidateSampling(const std::string& sampling);
// Throws InputError unless `dynamics` is "true" or "learned".
void ValidateDynamics(const std::string& dynamics);
// Throws InputError unless `objective` is "auto", "soft_area" or "shaping".
void ValidateRoaObjective(const std::string& objective);
// Whether phase 2 optimises the soft area (roa_objective, "auto" resolved for state_dim).
bool GrowsSoftArea(const TrainerOptions& options, int state_dim);
// The sparse training grid (learn_spacing) or learn_points Halton points of `domain`.
Mat TrainingPoints(const TrainerOptions& options, const Box& domain);
// The check inside the loop (check_spacing or check_points; no random points with a grid)
// or the dense one that certifies (verify_spacing + random_points, or verify_points).
enum class CheckLevel { kLoop, kDense };
GridVerifierOptions CheckOptions(const TrainerOptions& options, int state_dim, CheckLevel level);
// CheckOptions as a training loop runs them: stopped by `cancel`, with at most
// max_train_counterexamples counterexamples returned.
GridVerifierOptions TrainingCheckOptions(const TrainerOptions& options, int state_dim,
                                         CheckLevel level, const std::atomic<bool>* cancel);
// The disc criterion's outer radius for `problem` (BaselineLoopOptions::disc_outer_radius, 0
// resolved to the largest disc about s* inside the domain), or 0 unless the baselines'
// criterion is "disc".
double DiscOuterRadius(const TrainerOptions& options, const Problem& problem);

// One row per option: its config name, a sentence, and how to read and write it as text.
struct TrainerOptionInfo {
  std::string name;
  std::string description;
  std::function<void(TrainerOptions&, const std::string&)> set;  // throws InputError
  std::function<std::string(const TrainerOptions&)> get;
};
const std::vector<TrainerOptionInfo>& TrainerOptionTable();
// Sets option `name` from text ("0.01", "true", "32,32"); throws InputError for an unknown
// name or a value of the wrong type.
void SetTrainerOption(TrainerOptions& options, const std::string& name, const std::string& value);

}  // namespace lyap
