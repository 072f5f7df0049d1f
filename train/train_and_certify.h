#pragma once
// The main job as a library function: train a method on a problem, certify the result on the
// dense grid and prove its level with the sound verifier (bounded), which for the SOS trainer
// on a grid decides which model is returned (the best whose level it proves). Beyond two
// states, where the check is sampled, every model the trainer accepts must also survive the
// solver's search and simulations from inside its set (RefuteRegion), and the verdict says it
// is not a proof. `lyap train` and the benchmark both call it; WriteTrainingOutputs writes
// what `lyap train` leaves in its output directory.
//
// This is the one place that joins training to the solver-backed verifiers: lyap_train itself
// links only the grid check (docs/design.md), lyap_pipeline links both.
#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "train/loop/trainer.h"
#include "train/methods/methods.h"
#include "verify/refute_region.h"
#include "verify/sound/sound_certificate.h"

namespace lyap {

struct TrainAndCertifyOptions {
  // Prove the grid's certified level with the sound verifier. On a grid (up to 2 states) it
  // is the SOS trainer's final check (TrainerOptions::prove): a model is returned as
  // certified only when its dense-grid level is proven; for the baselines it runs after.
  // With the sampled check (3 to 6 states) the SOS trainer's first accepted model is proven
  // once: a proof lowers the level to the one proven, true counterexamples lower it below them
  // (keeping at least half of it; the proof is then tried once more there) or else refuse the
  // model, and a proof that stops at its limits leaves the sampled evidence as it was.
  bool sound = true;
  // The proof's bounds: a failing proof stops at this many boxes and, after training, level
  // rounds (`lyap verify --verifier sound` goes further).
  int64_t sound_max_boxes = 500'000;
  int sound_level_rounds = 2;
  // The trainer's final check proves each model it would return with at most this many
  // boxes (and sound_level_rounds): a refused model costs at most this much before the next.
  int64_t prove_max_boxes = 200'000;
  // Beyond two states (the sampled check) the proof is tried once, on the first model the
  // refutation accepts, with at most this many boxes (kHighDimensionalMaxBoxes, which `lyap
  // verify` uses there too: what it takes is measured beside it); sound_max_seconds bounds
  // its time.
  int64_t sampled_prove_max_boxes = kHighDimensionalMaxBoxes;
  // Beyond two states the proof's boundary bound closes its gap to min V on the faces of
  // Omega only to this fraction (BoundaryLevelOptions::relative_gap; see there).
  double sampled_boundary_gap = kHighDimensionalBoundaryGap;
  // And at most this many seconds per proof (a model whose enclosures are slow, e.g. huge
  // weights, cannot hold training up for long). 180: quadrotor2d's proof with the quadratic
  // prior takes about 155 s on 2 cores (docs/verification.md); with its block-power default
  // the quick proof stops at this limit unproven.
  double sound_max_seconds = 180.0;
  // With the sampled check (n > 2; TrainerOptions::sampling), the solver search and the
  // simulations that must fail to refute the returned model, and with gate_simulations
  // simulations instead, each model the trainer accepts.
  RefuteRegionOptions refute;
  int gate_simulations = 20;
};

struct TrainAndCertifyResult {
  TrainResult training;
  // The certificate's claim: the trainer's dense check passed and nothing refuted it.
  bool verified = false;
  nlohmann::json certificate;  // certificate.json (docs/model-format.md)
  // The sound check's outcome, when it ran (sound on and the model certified).
  std::optional<SoundCertificate> sound;
  // With the sampled check: the attempts to refute the returned model's {V <= rho}.
  std::optional<RegionRefutation> refutation;
  std::string refutation_text;  // its terminal lines (RecordRefutation)
  // Beyond two states: why the level is below the one the sampled check first certified (true
  // counterexamples near the top of the set, found by the sound verifier or the final
  // refutation), empty when it is not (certificate.json's "level_lowered").
  std::string level_lowered;
  SoundCertificateOptions sound_options;
  // Why the sound check did not run although asked for (e.g. a controller it cannot bound);
  // empty otherwise.
  std::string sound_not_applicable;

  // With learned dynamics (TrainerOptions::dynamics = "learned") everything above is about
  // the learned model (training.model's system); then the fit, and what holds for the same V
  // and controller on the true system: the dense check capped at the certified level (its
  // level is the part of the claim that holds there) and the sound verifier at that level.
  std::optional<DynamicsFitReport> dynamics_fit;
  std::optional<GridVerificationSummary> true_system;
  std::optional<SoundCertificate> true_system_sound;
  std::string true_system_sound_not_applicable;
};

// The training summary that certificate.json carries in "training".
nlohmann::json TrainingSummaryJson(const TrainResult& result);

// `options` is validated first (InputError). `progress` and `cancel` as in Trainer::Train;
// `cancel` also stops the sound check (throws Cancelled when cancelled). With learned
// dynamics the model is fitted first (train/dynamics/dynamics_fit.h) and the method trains
// and is certified on it; the true system's verdict follows.
TrainAndCertifyResult TrainAndCertify(
    const Problem& problem, const MethodEntry& method, const TrainerOptions& options,
    const TrainAndCertifyOptions& certify = {},
    const std::function<void(const EpochRecord&)>& progress = nullptr,
    const std::atomic<bool>* cancel = nullptr);

// model.json, certificate.json, history.csv and (when the sound check ran)
// sound_certificate.json: names and contents.
std::vector<std::pair<std::string, std::string>> TrainingOutputFiles(
    const TrainAndCertifyResult& result);
// Writes TrainingOutputFiles into `dir`, each atomically.
void WriteTrainingOutputs(const TrainAndCertifyResult& result, const std::filesystem::path& dir);
// Their names (what a retraining into the same directory replaces; core/io/atomic_file.h).
inline const std::vector<std::string> kTrainingOutputNames = {
    "model.json", "certificate.json", "history.csv", "sound_certificate.json"};

// The terminal summary `lyap train` prints: the certificate, the training and the sound check.
std::string TrainingReportText(const TrainAndCertifyResult& result);

}  // namespace lyap
