#include "train/train_and_certify.h"

#include <chrono>
#include <limits>
#include <utility>

#include "core/base/error.h"
#include "core/clf/sos_clf.h"
#include "core/io/atomic_file.h"
#include "core/io/model_io.h"
#include "core/math/interval_jet.h"
#include "core/math/random_points.h"
#include "core/systems/learned_system.h"
#include "verify/report/certificate_json.h"
#include "verify/report/sound_files.h"

namespace lyap {

namespace {

std::string HistoryCsv(const TrainResult& r) {
  std::string csv =
      "epoch,phase,loss,loss_lyapunov,loss_clip,loss_shape,loss_roa,soft_area,"
      "fraction_above_margin,train_points,"
      "checked,check_violations,check_rho,check_area,best_area,elapsed_s,attempt\n";
  for (const EpochRecord& e : r.history)
    csv += StrCat(e.epoch, ",", TrainingPhaseName(e.phase), ",", e.loss.total, ",", e.loss.lyapunov,
                  ",", e.loss.clip, ",", e.loss.shape, ",", e.loss.roa, ",", e.loss.soft_area, ",",
                  e.loss.fraction_above_margin, ",", e.train_points, ",", e.checked ? 1 : 0, ",",
                  e.check_violations, ",", e.check_rho, ",", e.check_area, ",", e.best_area, ",",
                  e.elapsed, ",", e.attempt, "\n");
  return csv;
}

// The settings a certificate records: every trainer option, or for the LQR baseline (which
// trains nothing) what it used.
nlohmann::json SettingsJson(const MethodEntry& method, const TrainerOptions& options) {
  if (!method.trains)
    return {{"lqr_Q", "identity"},
            {"lqr_R", "identity"},
            {"verify_spacing", options.verify_spacing},
            {"random_points", options.random_points},
            {"overlooked_radius", options.overlooked_radius}};
  nlohmann::json settings = nlohmann::json::object();
  for (const auto& info : TrainerOptionTable()) settings[info.name] = info.get(options);
  return settings;
}

}  // namespace

nlohmann::json TrainingSummaryJson(const TrainResult& t) {
  return {{"certified", t.certified},
          {"epochs", t.epochs},
          {"certified_epoch", t.certified_epoch},
          {"prior_alone", t.prior_alone},
          {"prior_powers", t.prior_powers},
          {"paper_criterion_epoch", t.paper_criterion_epoch},
          {"refuted_models", t.refuted_models},
          {"unproven_models", t.unproven_models},
          {"grow_restarts", t.grow_restarts},
          {"attempts_run", t.attempts_run},
          {"attempt", t.attempt},
          {"attempt_seed", t.attempt_seed},
          {"stop_reason", t.stop_reason}};
}

namespace {

// On a grid the sound verifier has the final say on the model the trainer returns: it must
// prove the dense grid's level or one at most kLevelShortfall below it (the grid's minimum
// of V on the faces is an upper bound of the true one, and a violation between grid points
// lowers the level in the proof's level rounds), else the trainer tries its next-best model.
// Below the grid's level the verdict is restated at the proven level (from the dense pass's
// kept values), so the area reported is the proven region's. The proof of the returned model is
// the one reported.
constexpr double kLevelShortfall = 0.01;

// Beyond two states, a level refuted by true counterexamples near its top is lowered below
// them (ProveBelowFailures, RefuteFinalRegion): to this factor of the lowest V among them,
// once the rest has gone below kLowestRetainedLevel of the level, the model is refused
// instead. The proof retried at the lower level gets the quick check's time and boxes again.
constexpr double kLowerPastFailures = 0.99;
constexpr double kLowestRetainedLevel = 0.5;
constexpr int kRefutationLowerings = 2;

// Whether `sc` proves `wanted` or a level at most kLevelShortfall below it.
bool ProvesNearLevel(const SoundCertificate& sc, double wanted) {
  return sc.proven && sc.rho >= (1.0 - kLevelShortfall) * wanted;
}

// The sound verifier's options for a proof of {V <= rho} with at most max_boxes boxes, within
// the certify options' time and level-round limits, on the run's threads; `sampled` (beyond
// two states) with the looser boundary gap.
SoundCertificateOptions ProofOptions(const TrainAndCertifyOptions& certify,
                                     const TrainerOptions& options, bool sampled, double rho,
                                     int64_t max_boxes, const std::atomic<bool>* cancel) {
  SoundCertificateOptions so;
  so.rho = rho;
  so.boxes.max_boxes = max_boxes;
  so.boxes.max_seconds = certify.sound_max_seconds;
  so.level_rounds = certify.sound_level_rounds;
  if (sampled) so.boundary.relative_gap = certify.sampled_boundary_gap;
  so.boxes.threads = static_cast<int>(options.threads);
  so.boxes.cancel = cancel;
  so.boxes.record_leaves = false;  // train writes no box list
  return so;
}

// One TrainAndCertify: the trainer's hooks (the refutation gate beyond two states, the sound
// verifier's final say on a grid), then the certificate, the final refutation and the proof.
class CertifiedTraining {
 public:
  CertifiedTraining(const Problem& problem, const TrainerOptions& options,
                    const TrainAndCertifyOptions& certify, const std::atomic<bool>* cancel)
      : problem_(problem),
        options_(options),
        certify_(certify),
        cancel_(cancel),
        sampled_(!UsesGrids(options, problem.n())),
        gate_(GateOptions(certify, options)) {}

  TrainAndCertifyResult Run(const MethodEntry& method,
                            const std::function<void(const EpochRecord&)>& progress) {
    TrainerOptions run_options = options_;
    if (sampled_)
      run_options.accept = [this](const Model& model, const GridVerificationSummary& d,
                                  Mat* refuting) { return Accept(model, d, refuting); };
    if (sampled_ && certify_.sound && problem_.n() > kJetMaxDim)
      out_.sound_not_applicable = StrCat("the quick check inside train covers up to ", kJetMaxDim,
                                         " states; run lyap verify --verifier sound");
    if (certify_.sound && (!sampled_ || problem_.n() <= kJetMaxDim))
      run_options.prove = [this](const Model& model, GridVerificationSummary& d,
                                 const TrainerOptions::LowerLevel& lower) {
        return Prove(model, d, lower);
      };
    out_.training = RunMethod(problem_, method, run_options, progress, cancel_);
    const bool sampled_claim = sampled_ && out_.training.certificate.rho_outside_ball > 0.0;
    if (sampled_claim) ProveReturnedClaim();
    if (sampled_claim) RefuteFinalRegion();
    WriteCertificate(method);
    if (sampled_claim) RecordFinalRefutation();
    AttachProof();
    return std::move(out_);
  }

 private:
  // A lighter search than the final one: the gate runs at every accepted model.
  static RefuteRegionOptions GateOptions(const TrainAndCertifyOptions& certify,
                                         const TrainerOptions& options) {
    RefuteRegionOptions gate = certify.refute;
    gate.simulations = certify.gate_simulations;
    gate.coverage_starts = 0;  // the final refutation measures the coverage, once
    gate.simulator.max_wall_seconds = std::min(gate.simulator.max_wall_seconds, 1.0);
    gate.solver.grid_starts = std::min(gate.solver.grid_starts, 16);
    gate.solver.random_starts = std::min(gate.solver.random_starts, 8);
    gate.simulator.threads = options.threads;
    return gate;
  }

  // Beyond two states: the solver and simulations try to refute the sampled check's set.
  bool Accept(const Model& model, const GridVerificationSummary& d, Mat* refuting) const {
    RegionRefutation r = RefuteRegion(model, d.rho_outside_ball, gate_);
    const bool survived = r.survived();  // before the points move out
    *refuting = std::move(r.points);
    return survived;
  }

  // The level a verdict certifies (beyond two states the sampled check's, outside its ball)
  // and the proof's options for it.
  SoundCertificateOptions SoundOptions(const GridVerificationSummary& verdict) const {
    return ProofOptions(
        certify_, options_, sampled_, sampled_ ? verdict.rho_outside_ball : verdict.rho,
        sampled_ ? certify_.sampled_prove_max_boxes : certify_.sound_max_boxes, cancel_);
  }

  // The sound verifier's say on a model the trainer is about to return. Beyond two states the
  // sampled check and the refutation decide; the proof is tried once, on the first model they
  // accept (up to kJetMaxDim states, where the mean-value form and the sector test exist), and
  // a proof that merely runs out of boxes or time leaves that evidence as it is: only true
  // counterexamples refuse the model.
  bool Prove(const Model& model, GridVerificationSummary& d,
             const TrainerOptions::LowerLevel& lower) {
    if (sampled_ && sampled_proof_tried_) return true;
    SoundCertificateOptions so = SoundOptions(d);
    if (!sampled_) so.boxes.max_boxes = std::min(so.boxes.max_boxes, certify_.prove_max_boxes);
    SoundCertificate sc;
    try {
      sc = CertifySound(model.closed_loop(), so);
    } catch (const InputError& e) {
      out_.sound_not_applicable = e.what();  // e.g. a controller it cannot bound: grid only
      return true;
    }
    if (cancel_ && cancel_->load()) throw Cancelled();
    if (sampled_) {
      sampled_proof_tried_ = true;
      if (sc.decrease.counterexamples > 0) return ProveBelowFailures(model, sc, d, lower);
    } else if (!ProvesNearLevel(sc, d.rho)) {
      return false;
    }
    if (ProvesNearLevel(sc, so.rho)) {
      grid_rho_of_returned_ = so.rho;
      if (sc.rho < so.rho) lower(sc.rho, d);
    }
    returned_proof_ = std::move(sc);
    out_.sound_options = so;
    return true;
  }

  // Beyond two states, the proof of a model that passed the gate found true counterexamples
  // near the top of its set (typically where the set meets a thin region of V' > 0 that the
  // sample missed): the level drops below every failed box, to no less than
  // kLowestRetainedLevel of it, and the proof is tried once more there.
  // The sampled evidence holds at the lower level (its set is a subset of the one that
  // passed). True: the model stands at the lower level (proven, or on the sampled evidence
  // when the retry stops at its limits) and `d` is restated there; false: refused, `d` as it
  // was.
  bool ProveBelowFailures(const Model& model, const SoundCertificate& first,
                          GridVerificationSummary& d, const TrainerOptions::LowerLevel& lower) {
    double lowest = std::numeric_limits<double>::infinity();
    for (const FailedBox& f : first.decrease.failed) lowest = std::min(lowest, f.v_lo);
    const double wanted = d.rho_outside_ball;
    const double below = kLowerPastFailures * lowest;
    if (!(below >= kLowestRetainedLevel * wanted) || !(below < wanted)) return false;
    GridVerificationSummary lowered = d;
    lower(below, lowered);
    if (!lowered.verified || !(lowered.rho_outside_ball > 0.0)) return false;
    const SoundCertificateOptions so = SoundOptions(lowered);
    SoundCertificate sc = CertifySound(model.closed_loop(), so);
    if (cancel_ && cancel_->load()) throw Cancelled();
    if (sc.decrease.counterexamples > 0) return false;
    if (ProvesNearLevel(sc, so.rho)) {
      grid_rho_of_returned_ = so.rho;
      if (sc.rho < so.rho) lower(sc.rho, lowered);
    }
    d = std::move(lowered);
    out_.level_lowered = StrCat("the sound verifier found ", first.decrease.counterexamples,
                                " true counterexamples in {V <= ", wanted,
                                "}, the lowest failed box at V >= ", lowest,
                                ": the level was lowered to ", so.rho, ", below all of them");
    out_.sound_options = so;
    returned_proof_ = std::move(sc);
    return true;
  }

  // Beyond two states, a returned model whose sampled set passed and on which no proof was
  // tried (the paper's criterion did not certify it, or a baseline's loop, which runs none):
  // proven now, before the refutation, as a certified one is in training, so that its true
  // counterexamples withdraw the claim. A proof within kLevelShortfall of the sampled level
  // restates the sampled check there (the boundary bound's gap puts it just below), so the volume
  // is the proven set's and the solver only cross-checks it (RefuteFinalRegion).
  void ProveReturnedClaim() {
    TrainResult& t = out_.training;
    // Beyond kJetMaxDim states sound_not_applicable is already set (Run).
    if (!certify_.sound || returned_proof_ || sampled_proof_tried_ ||
        !out_.sound_not_applicable.empty() || !t.certificate.verified)
      return;
    sampled_proof_tried_ = true;
    const SoundCertificateOptions so = SoundOptions(t.certificate);
    try {
      returned_proof_ = CertifySound(t.model.closed_loop(), so);
    } catch (const InputError& e) {
      out_.sound_not_applicable = e.what();
      return;
    }
    if (cancel_ && cancel_->load()) throw Cancelled();
    out_.sound_options = so;
    const SoundCertificate& sc = *returned_proof_;
    if (sc.decrease.counterexamples > 0) {
      const SoundCertificate first = *std::exchange(returned_proof_, std::nullopt);
      const auto restate = [this](double max_rho, GridVerificationSummary& v) {
        v = SampledCheckAtMost(max_rho);
      };
      // Refused: the first proof's counterexamples withdraw the claim (RecordFinalRefutation).
      if (!ProveBelowFailures(t.model, first, t.certificate, restate)) returned_proof_ = first;
      return;
    }
    if (!ProvesNearLevel(sc, so.rho) || !(sc.rho < so.rho)) return;
    GridVerificationSummary restated = SampledCheckAtMost(sc.rho);
    if (!restated.verified || restated.rho_outside_ball > sc.rho) return;
    grid_rho_of_returned_ = so.rho;
    t.certificate = std::move(restated);
  }

  // The sampled check of the returned model, as the trainer's dense one, with its level at
  // most max_rho.
  GridVerificationSummary SampledCheckAtMost(double max_rho) const {
    GridVerifierOptions o =
        TrainingCheckOptions(options_, problem_.n(), CheckLevel::kDense, cancel_);
    o.max_rho = max_rho;
    return GridVerifier(o).Verify(out_.training.model.closed_loop());
  }

  // certificate.json, with the level the proof restated or the claim it withdrew.
  void WriteCertificate(const MethodEntry& method) {
    const TrainResult& t = out_.training;
    CertificateContext ctx;
    ctx.method = method.name;
    ctx.verifier_options = CheckOptions(options_, problem_.n(), CheckLevel::kDense);
    ctx.seed = options_.seed;
    ctx.settings = SettingsJson(method, options_);
    ctx.train_seconds = t.train_seconds;
    ctx.training = TrainingSummaryJson(t);
    out_.certificate = CertificateJson(t.model, t.certificate, ctx);
    out_.verified = t.certificate.verified;
    if (!out_.level_lowered.empty()) out_.certificate["level_lowered"] = out_.level_lowered;
    if (returned_proof_ && grid_rho_of_returned_ > 0.0) {
      out_.certificate["level"] = {
          {"source", "sound verifier"},
          {"grid_rho", grid_rho_of_returned_},
          {"proven_rho", returned_proof_->rho},
          {"note",
           "the grid's certified level lowered to the level the sound verifier proved "
           "(when they differ), so the area is the proven region's"}};
    } else if (!sampled_ && !t.certified && t.unproven_models > 0) {
      // Every model the grid passed was refused by the proof: its claim is withdrawn. (Beyond
      // two states the returned claim has its own proof and refutation, which decide it.)
      out_.verified = false;
      out_.certificate["verified"] = false;
      out_.certificate["domain_verified"] = false;
      out_.certificate["withdrawn"] = StrCat(
          "the dense grid passed ", t.unproven_models,
          " models, but the sound verifier proved none of their levels (quick check, at most ",
          certify_.prove_max_boxes, " boxes)");
    }
  }

  // The sound verifier proved the returned level, or refuted it with true counterexamples
  // (they lie in {V <= rho} at a level at most this one).
  bool LevelProven() const {
    return returned_proof_ && returned_proof_->proven &&
           returned_proof_->rho >= out_.training.certificate.rho_outside_ball;
  }
  bool RefutedByProof() const {
    return returned_proof_ && returned_proof_->decrease.counterexamples > 0;
  }

  // The final refutation's options. A level the sound verifier decided needs no search: the
  // solver then runs the gate's few starts as a cross-check (a minute less on hcw), and the
  // simulations still measure the coverage.
  RefuteRegionOptions FinalCheckOptions() const {
    RefuteRegionOptions final_check = certify_.refute;
    final_check.simulator.threads = options_.threads;
    if (LevelProven() || RefutedByProof()) final_check.solver = gate_.solver;
    return final_check;
  }

  // Beyond two states: the full refutation of the returned model's set. Where it finds true
  // counterexamples only near the top of a set the sound verifier did not decide, the level
  // drops below the violating regions they lie in (as in ProveBelowFailures) and the
  // refutation runs again there, at most kRefutationLowerings times.
  void RefuteFinalRegion() {
    TrainResult& t = out_.training;
    const RefuteRegionOptions final_check = FinalCheckOptions();
    const double first_rho = t.certificate.rho_outside_ball;
    out_.refutation = RefuteRegion(t.model, first_rho, final_check);
    const bool decided = LevelProven() || RefutedByProof();
    for (int round = 0; round < kRefutationLowerings && !decided && out_.refutation->refuted();
         ++round) {
      // The bottom of the violating regions they lie in: a level just below the states found
      // would keep those regions' lower parts (the solver's maxima sit on the set's boundary).
      const double lowest =
          LowestViolatingV(t.model.closed_loop(), out_.refutation->points, final_check.solver);
      const double below = kLowerPastFailures * lowest;
      if (!(below >= kLowestRetainedLevel * first_rho) || !(below < t.certificate.rho_outside_ball))
        break;
      GridVerificationSummary restated = SampledCheckAtMost(below);
      if (!restated.verified || !(restated.rho_outside_ball > 0.0)) break;
      out_.level_lowered = StrCat(
          out_.level_lowered.empty() ? "" : StrCat(out_.level_lowered, "; then "),
          "the refutation found ", out_.refutation->points.cols(),
          " true counterexamples in {V <= ", t.certificate.rho_outside_ball,
          "}; the lowest V where V' >= 0 near them (Ipopt) is ", lowest,
          ": the level was lowered to ", restated.rho_outside_ball, " and refuted again there");
      t.certificate = std::move(restated);
      out_.refutation = RefuteRegion(t.model, t.certificate.rho_outside_ball, final_check);
    }
  }

  // The final refutation in certificate.json and the terminal.
  void RecordFinalRefutation() {
    const RefuteRegionOptions final_check = FinalCheckOptions();
    const bool proven = LevelProven(), refuted_by_proof = RefutedByProof();
    out_.refutation_text =
        RecordRefutation(*out_.refutation, final_check, out_.certificate, proven);
    if (proven || refuted_by_proof) {
      out_.certificate["refutation"]["solver_note"] =
          StrCat("a cross-check of the sound ", proven ? "proof" : "refutation",
                 " with the training gate's starts; the sound verifier, not the search, decides");
      out_.refutation_text +=
          StrCat("  (the solver's few starts cross-check the sound ",
                 proven ? "proof of this level" : "verifier's refutation", ")\n");
    }
    out_.verified = out_.verified && out_.refutation->stands(proven);
    // Also when the search refuted the set first: the certificate and the terminal then name
    // the proof's counterexamples too.
    if (refuted_by_proof) {
      out_.verified = false;
      out_.certificate["verified"] = false;
      out_.certificate["domain_verified"] = false;
      out_.certificate["withdrawn"] =
          StrCat("the sound verifier found ", returned_proof_->decrease.counterexamples,
                 " true counterexamples (V' >= 0 at a point of the set; sound_certificate.json)");
    }
  }

  // The proof reported: the returned model's from the trainer's hook, or, for a method whose
  // loop has no final proof (the baselines, LQR), one run now.
  void AttachProof() {
    const TrainResult& t = out_.training;
    if (!certify_.sound) return;
    if (returned_proof_) {  // the returned model's, certified or a proven fallback claim
      out_.sound = std::move(returned_proof_);
      return;
    }
    // Beyond two states the trainer's hook or ProveReturnedClaim has had the one try.
    if (sampled_ || !t.certified || !out_.sound_not_applicable.empty()) return;
    out_.sound_options = SoundOptions(t.certificate);
    try {
      out_.sound = CertifySound(t.model.closed_loop(), out_.sound_options);
    } catch (const InputError& e) {
      out_.sound_not_applicable = e.what();
    }
    // The boundary and local parts are not interruptible: a cancel during them ends here.
    if (cancel_ && cancel_->load()) throw Cancelled();
  }

  const Problem& problem_;
  const TrainerOptions& options_;
  const TrainAndCertifyOptions& certify_;
  const std::atomic<bool>* cancel_;
  const bool sampled_;
  const RefuteRegionOptions gate_;
  TrainAndCertifyResult out_;
  std::optional<SoundCertificate> returned_proof_;
  double grid_rho_of_returned_ = 0.0;
  bool sampled_proof_tried_ = false;
};

}  // namespace

namespace {

// The largest |grad V| over `samples` uniform points of Omega in the region a claim covers
// (`inside`): with the fit's largest error e, |V'_true - V'_learned| <= |grad V| e wherever
// the error is at most e, which the margin b is meant to cover. An estimate from samples, not
// a bound.
double MaxGradientIn(const Model& model, const std::function<bool(const Vec& s, double V)>& inside,
                     int64_t samples, uint64_t seed) {
  const Problem& p = model.problem;
  const int n = p.n();
  constexpr int kBlock = 256;
  auto ws = model.clf->CreateWorkspace(kBlock);
  Mat S(n, kBlock), grad(n, kBlock);
  Vec V(kBlock);
  double best = 0.0;
  for (int64_t first = 0; first < samples; first += kBlock) {
    const int B = static_cast<int>(std::min<int64_t>(kBlock, samples - first));
    for (int c = 0; c < B; ++c) UniformPointInBox(p.domain, seed, first + c, S.col(c).data());
    model.clf->Evaluate(S.leftCols(B), V.head(B), grad.leftCols(B), *ws);
    for (int c = 0; c < B; ++c)
      if (inside(S.col(c), V[c])) best = std::max(best, grad.col(c).norm());
  }
  return best;
}

// The returned model (trained and certified on the learned dynamics) on the true system.
void CheckOnTrueSystem(TrainAndCertifyResult& r, const MethodEntry& method,
                       const TrainerOptions& options, const TrainAndCertifyOptions& certify,
                       const std::atomic<bool>* cancel) {
  const TrainResult& t = r.training;
  Model on_true = t.model;
  on_true.problem.system = TrueSystem(t.model.problem.system);
  const double claimed = t.certificate.rho_outside_ball;
  GridVerifierOptions check = CheckOptions(options, on_true.problem.n(), CheckLevel::kDense);
  check.threads = static_cast<int>(options.threads);
  check.cancel = cancel;
  // The claim's own terms: its ball and, for nlc/ulc, their disc.
  check.overlooked_radius = t.certificate.overlooked_radius;
  check.disc_outer_radius = t.certificate.disc_outer_radius;
  check.step_dt = t.certificate.step_dt;
  check.step_rate = t.certificate.step_rate;
  if (claimed > 0.0) check.max_rho = claimed;
  r.true_system = GridVerifier(check).Verify(on_true.closed_loop());
  const GridVerificationSummary& v = *r.true_system;
  const double kept = v.rho_outside_ball;
  const bool whole_claim = claimed > 0.0 && kept >= claimed * (1.0 - 1e-12);
  if (certify.sound && kept > 0.0 && on_true.problem.n() <= kJetMaxDim) {
    try {
      r.true_system_sound =
          CertifySound(on_true.closed_loop(),
                       ProofOptions(certify, options, !UsesGrids(options, on_true.problem.n()),
                                    kept, certify.sound_max_boxes, cancel));
    } catch (const InputError& e) {
      r.true_system_sound_not_applicable = e.what();
    }
    if (cancel && cancel->load()) throw Cancelled();
  }
  const DynamicsFitReport& fit = *r.dynamics_fit;
  const double b = DecreaseMargin(method, options);
  // The region the claim covers: {V <= rho}, or the disc of a method whose own criterion
  // is checked there (nlc, ulc) when it claims no level.
  const Vec& s_star = t.model.problem.s_star;
  const double r_in = t.certificate.overlooked_radius, r_out = t.certificate.disc_outer_radius;
  std::string region = "{V <= rho}";
  std::function<bool(const Vec&, double)> inside = [claimed](const Vec&, double V) {
    return V <= claimed;
  };
  if (!(claimed > 0.0) && r_out > 0.0) {
    region = "the method's disc";
    inside = [&](const Vec& x, double) {
      const double r = (x - s_star).norm();
      return r >= r_in && r <= r_out;
    };
  }
  const double M = MaxGradientIn(t.model, inside, 20000, options.seed);
  nlohmann::json true_json = {
      {"checked", v.verifier == "grid" ? "the dense grid (and its random points), capped at the "
                                         "certified level"
                                       : "the sampled check, capped at the certified level"},
      {"claimed_rho", claimed},
      {"rho", kept},
      {"whole_claim_holds", whole_claim},
      {"roa_area", v.roa_area},  // as the certificate's own roa_area
      {"roa_fraction", v.roa_fraction},
      {"violations", v.violations},
      {"max_vdot", v.max_vdot},
      {"domain_verified", v.domain_verified_outside_ball}};
  if (v.disc_outer_radius > 0.0) true_json["disc_verified"] = v.disc_verified;
  if (v.step_dt > 0.0) true_json["step_domain_verified"] = v.step_domain_verified;
  if (r.true_system_sound)
    true_json["sound"] = {{"verdict", SoundVerdictName(r.true_system_sound->verdict)},
                          {"proven", r.true_system_sound->proven},
                          {"rho", r.true_system_sound->rho},
                          {"counterexamples", r.true_system_sound->decrease.counterexamples},
                          {"seconds", r.true_system_sound->seconds}};
  else if (!r.true_system_sound_not_applicable.empty())
    true_json["sound"] = {{"not_applicable", r.true_system_sound_not_applicable}};
  r.certificate["dynamics"] = {
      {"kind", "learned"},
      {"claim",
       "verified, rho and the sound verdict above are about the learned model (model.json's "
       "system.learned_dynamics); true_system is the same V and controller on the system itself"},
      {"fit", ToJson(fit)},
      {"margin_b", b},
      {"max_grad_v", M},
      {"max_grad_v_region", region},
      {"grad_v_times_max_error", M * fit.test_max_error},
      {"margin_note",
       "max |grad V| over 20000 uniform points of Omega in max_grad_v_region times the largest "
       "held-out error: an estimate of how far V' may differ between the models there, not a "
       "bound"},
      {"true_system", true_json}};
}

// Which of two finished attempts is returned (TrainerOptions::attempts): the verified one
// (beyond two states after its refutation), then the certified (proven on a grid) one, then
// the larger certified region, which is the proven region's where a proof lowered the level;
// on a tie the earlier.
bool BetterAttempt(const TrainAndCertifyResult& a, const TrainAndCertifyResult& b) {
  if (a.verified != b.verified) return a.verified;
  if (a.training.certified != b.training.certified) return a.training.certified;
  return a.verified && a.training.certificate.roa_area_outside_ball >
                           b.training.certificate.roa_area_outside_ball;
}

// TrainerOptions::attempts independent CertifiedTraining runs, each with its own seed, its own
// proof and (beyond two states) its own refutation; the best by BetterAttempt is returned
// with every attempt's epochs in its history.
TrainAndCertifyResult CertifiedAttempts(const Problem& problem, const MethodEntry& method,
                                        const TrainerOptions& options,
                                        const TrainAndCertifyOptions& certify,
                                        const std::function<void(const EpochRecord&)>& progress,
                                        const std::atomic<bool>* cancel) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  std::optional<TrainAndCertifyResult> best;
  std::vector<EpochRecord> history;
  int run = 0;
  for (int a = 0; a < options.attempts; ++a) {
    TrainerOptions o = options;
    o.seed = AttemptSeed(options.seed, a);
    const double offset = elapsed();
    o.max_seconds = options.max_seconds - offset;
    if (a > 0 && !(o.max_seconds > 0.0)) break;  // the first attempt always runs
    const auto tagged = [&](const EpochRecord& e) {
      EpochRecord r = e;
      r.attempt = a;
      r.elapsed += offset;
      if (progress) progress(r);
    };
    TrainAndCertifyResult r = CertifiedTraining(problem, o, certify, cancel).Run(method, tagged);
    for (EpochRecord& e : r.training.history) {
      e.attempt = a;
      e.elapsed += offset;
      history.push_back(e);
    }
    r.training.attempt = a;
    r.training.attempt_seed = o.seed;
    ++run;
    if (!best || BetterAttempt(r, *best)) best = std::move(r);
  }
  TrainResult& t = best->training;
  t.history = std::move(history);
  t.attempts_run = run;
  // Training is everything but the returned attempt's final verdict.
  t.train_seconds = elapsed() - t.verify_seconds;
  if (best->certificate.contains("training"))
    best->certificate["training"] = TrainingSummaryJson(t);
  if (best->certificate.contains("train_seconds"))
    best->certificate["train_seconds"] = t.train_seconds;
  return std::move(*best);
}

}  // namespace

TrainAndCertifyResult TrainAndCertify(const Problem& problem, const MethodEntry& method,
                                      const TrainerOptions& options,
                                      const TrainAndCertifyOptions& certify,
                                      const std::function<void(const EpochRecord&)>& progress,
                                      const std::atomic<bool>* cancel) {
  options.Validate();
  if (options.dynamics != "learned")
    return CertifiedAttempts(problem, method, options, certify, progress, cancel);
  LearnedDynamics fit =
      FitDynamics(problem, options.dynamics_fit, options.seed, options.threads, cancel);
  Problem learned = problem;
  learned.system = fit.system;
  learned.Validate();
  TrainAndCertifyResult r = CertifiedAttempts(learned, method, options, certify, progress, cancel);
  r.dynamics_fit = fit.report;
  CheckOnTrueSystem(r, method, options, certify, cancel);
  return r;
}

std::vector<std::pair<std::string, std::string>> TrainingOutputFiles(
    const TrainAndCertifyResult& r) {
  std::vector<std::pair<std::string, std::string>> files = {
      {"model.json", ModelToJson(r.training.model).dump(1) + "\n"},
      {"certificate.json", r.certificate.dump(2) + "\n"},
      {"history.csv", HistoryCsv(r.training)}};
  if (r.sound)
    files.emplace_back(
        "sound_certificate.json",
        SoundCertificateJson(r.training.model, *r.sound, r.sound_options).dump(2) + "\n");
  return files;
}

void WriteTrainingOutputs(const TrainAndCertifyResult& r, const std::filesystem::path& dir) {
  for (const auto& [name, contents] : TrainingOutputFiles(r))
    WriteFileAtomically(dir / name, contents);
}

namespace {

// The learned-dynamics lines of the summary: the fit and the true system's verdict.
std::string TrueSystemText(const TrainAndCertifyResult& r) {
  const DynamicsFitReport& fit = *r.dynamics_fit;
  const nlohmann::json& d = r.certificate["dynamics"];
  std::string text = StrCat(
      "  dynamics: LEARNED (the lines above are about the learned model): ", fit.samples,
      " samples, ", fit.iterations, " Adam steps, ", FormatShort(fit.seconds),
      " s; held-out error rms ", FormatShort(fit.test_rms_error), ", max ",
      FormatShort(fit.test_max_error), "; margin b = ", FormatShort(d["margin_b"].get<double>()),
      " against max |grad V| x max error = ",
      FormatShort(d["grad_v_times_max_error"].get<double>()), " (an estimate)\n");
  if (!r.true_system) return text;
  const GridVerificationSummary& v = *r.true_system;
  const nlohmann::json& tj = d["true_system"];
  text += StrCat(
      "  on the true system: ",
      tj["whole_claim_holds"].get<bool>()
          ? "the certified level holds on the " + v.verifier + " check"
          : StrCat("the ", v.verifier, " check keeps rho = ", FormatShort(v.rho_outside_ball),
                   " of the certified ", FormatShort(tj["claimed_rho"].get<double>())),
      " (", v.violations, " violating points in Omega, max V' ", FormatShort(v.max_vdot), ")");
  const OwnCriterionVerdict own = OwnCriterion(v);
  if (std::string(own.name) != "domain")
    text += StrCat("; the method's own criterion (its ",
                   std::string(own.name) == "disc" ? "disc" : "Euler step", ") ",
                   own.met ? "met" : "NOT met", " there");
  if (r.true_system_sound)
    text += StrCat("; sound verifier: ", SoundVerdictName(r.true_system_sound->verdict),
                   " on {V <= ", FormatShort(r.true_system_sound->rho), "}");
  else if (!r.true_system_sound_not_applicable.empty())
    text += StrCat("; sound verifier: not applicable (", r.true_system_sound_not_applicable, ")");
  return text + "\n";
}

}  // namespace

bool PriorHasPowers(const Model& model) {
  const auto* sos = dynamic_cast<const SosClf*>(model.clf.get());
  return sos && sos->prior_powers();
}

std::string TrainingReportText(const TrainAndCertifyResult& r) {
  const TrainResult& t = r.training;
  const bool sampled = t.certificate.verifier == "sampled";
  const char* check = sampled ? "sampled" : "dense";
  std::string text = CertificateText(t.model, t.certificate, t.train_seconds);
  text += StrCat(
      "  training: ", t.epochs, " epochs, ", t.stop_reason,
      t.grow_restarts > 0
          ? StrCat(" (after ", t.grow_restarts, " restart", t.grow_restarts > 1 ? "s" : "",
                   " of phase 2 from its best model)")
          : "",
      t.attempts_run > 1 ? StrCat("; attempt ", t.attempt + 1, " of ", t.attempts_run, " (seed ",
                                  t.attempt_seed, "), the one with the largest certified region")
                         : "",
      t.certified
          ? StrCat(", certified model from epoch ", t.certified_epoch,
                   t.prior_alone
                       ? StrCat(" (the ", PriorHasPowers(t.model) ? "block-power" : "quadratic",
                                " prior alone: the network's output layer is zero)")
                       : "")
          : "",
      t.refuted_models > 0
          ? StrCat("; ", t.refuted_models, " models passed the ", check, " check but were refuted")
          : "",
      t.unproven_models > 0
          ? StrCat("; ", t.unproven_models, " models passed the ", check,
                   sampled ? " check but the sound verifier found true counterexamples in their "
                             "sets"
                           : " check but the sound verifier did not prove their level")
          : "",
      "\n");
  if (!t.prior_powers.empty()) text += StrCat("  block-power prior: ", t.prior_powers, "\n");
  if (!r.level_lowered.empty()) text += StrCat("  level lowered: ", r.level_lowered, "\n");
  text += r.refutation_text;
  if (r.certificate.contains("withdrawn"))
    text += StrCat("  NOT certified: ", r.certificate["withdrawn"].get<std::string>(), "\n");
  if (r.sound) {
    const SoundCertificate& sc = *r.sound;
    text += StrCat("  sound verifier: ", SoundVerdictName(sc.verdict),
                   " on {V <= ", FormatShort(sc.rho), "}",
                   sc.decrease.box_limit_reached      ? " (box limit of this quick check reached)"
                   : sc.decrease.time_limit_reached   ? " (time limit of this quick check reached)"
                   : sc.decrease.memory_limit_reached ? " (out of memory for its next level)"
                                                      : "",
                   ", ", FormatShort(sc.seconds), " s; sound_certificate.json\n");
    if (const std::string growth = LevelGrowthText(sc.decrease); !growth.empty())
      text += StrCat("  ", growth, "\n");
    // The quick check's budget is not the prover's: say how to give it more, unless it found
    // counterexamples, which no budget proves away.
    if (!sc.proven && sc.decrease.counterexamples == 0 &&
        (sc.decrease.box_limit_reached || sc.decrease.time_limit_reached))
      text += StrCat("  a longer proof: lyap verify DIR/model.json --verifier sound --max-seconds ",
                     FormatShort(10 * std::max(sc.seconds, 60.0)), " --max-boxes ",
                     10 * std::max<int64_t>(sc.decrease.boxes, 3'000'000), "\n");
    if (sc.proven && t.model.problem.n() > 2)
      text += StrCat("  so {V <= ", FormatShort(sc.rho),
                     "} ∩ Omega is PROVEN (interval arithmetic) to be forward invariant and to lie "
                     "in the region of attraction",
                     t.certificate.rho_outside_ball <= sc.rho
                         ? "; its volume is the sampled estimate above\n"
                         : " (a smaller set than the sampled level above)\n");
  } else if (!r.sound_not_applicable.empty()) {
    text += StrCat("  sound verifier: not applicable (", r.sound_not_applicable, ")\n");
  }
  if (r.dynamics_fit) text += TrueSystemText(r);
  return text;
}

}  // namespace lyap
