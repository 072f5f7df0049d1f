#include "train/train_and_certify.h"

#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "core/io/model_io.h"
#include "core/math/interval_jet.h"
#include "verify/report/certificate_json.h"
#include "verify/report/sound_files.h"

namespace lyap {

namespace {

std::string HistoryCsv(const TrainResult& r) {
  std::string csv =
      "epoch,phase,loss,loss_lyapunov,loss_clip,loss_shape,loss_roa,soft_area,"
      "fraction_above_margin,train_points,"
      "checked,check_violations,check_rho,check_area,best_area,elapsed_s\n";
  for (const EpochRecord& e : r.history)
    csv += StrCat(e.epoch, ",", TrainingPhaseName(e.phase), ",", e.loss.total, ",", e.loss.lyapunov,
                  ",", e.loss.clip, ",", e.loss.shape, ",", e.loss.roa, ",", e.loss.soft_area, ",",
                  e.loss.fraction_above_margin, ",", e.train_points, ",", e.checked ? 1 : 0, ",",
                  e.check_violations, ",", e.check_rho, ",", e.check_area, ",", e.best_area, ",",
                  e.elapsed, "\n");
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
          {"paper_criterion_epoch", t.paper_criterion_epoch},
          {"refuted_models", t.refuted_models},
          {"unproven_models", t.unproven_models},
          {"stop_reason", t.stop_reason}};
}

TrainAndCertifyResult TrainAndCertify(const Problem& problem, const MethodEntry& method,
                                      const TrainerOptions& options,
                                      const TrainAndCertifyOptions& certify,
                                      const std::function<void(const EpochRecord&)>& progress,
                                      const std::atomic<bool>* cancel) {
  options.Validate();
  TrainAndCertifyResult out;
  const bool sampled = !UsesGrids(options, problem.n());
  TrainerOptions run_options = options;
  RefuteRegionOptions gate = certify.refute;
  gate.simulations = certify.gate_simulations;
  gate.simulator.max_wall_seconds = std::min(gate.simulator.max_wall_seconds, 1.0);
  // A lighter search than the final one: the gate runs at every accepted model.
  gate.solver.grid_starts = std::min(gate.solver.grid_starts, 16);
  gate.solver.random_starts = std::min(gate.solver.random_starts, 8);
  gate.simulator.threads = options.threads;
  if (sampled)
    run_options.accept = [&](const Model& model, const GridVerificationSummary& d, Mat* refuting) {
      RegionRefutation r = RefuteRegion(model, d.rho_outside_ball, gate);
      const bool survived = r.survived();  // before the points move out
      *refuting = std::move(r.points);
      return survived;
    };
  // On a grid the sound verifier has the final say on the model the trainer returns: it must
  // prove the dense grid's level or one at most kLevelShortfall below it (the grid's minimum
  // of V on the faces is an upper bound of the true one, and a violation between grid points
  // lowers the level in the proof's level rounds), else the trainer tries its next-best model.
  // Below the grid's level the verdict is restated at the proven level (from the dense pass's
  // kept values), so the area reported is the proven region's. The proof of the returned model is
  // the one reported.
  constexpr double kLevelShortfall = 0.01;
  // The level a verdict certifies (beyond two states the sampled check's, outside its ball)
  // and the proof's options for it.
  auto sound_options = [&](const GridVerificationSummary& verdict) {
    SoundCertificateOptions so;
    so.rho = sampled ? verdict.rho_outside_ball : verdict.rho;
    so.boxes.max_boxes = sampled ? certify.sampled_prove_max_boxes : certify.sound_max_boxes;
    so.boxes.max_seconds = certify.sound_max_seconds;
    so.level_rounds = certify.sound_level_rounds;
    so.boxes.threads = static_cast<int>(options.threads);
    so.boxes.cancel = cancel;
    return so;
  };
  std::optional<SoundCertificate> returned_proof;
  double grid_rho_of_returned = 0.0;
  // Beyond two states the sampled check and the refutation decide what is returned; the
  // proof is tried once, on the first model they accept (up to kJetMaxDim states, where the
  // mean-value form and the sector test exist), and a proof that merely runs out of boxes or
  // time leaves that evidence as it is. Only true counterexamples refuse the model.
  bool sampled_proof_tried = false;
  if (sampled && certify.sound && problem.n() > kJetMaxDim)
    out.sound_not_applicable = StrCat("the quick check inside train covers up to ", kJetMaxDim,
                                      " states; run lyap verify --verifier sound");
  if (certify.sound && (!sampled || problem.n() <= kJetMaxDim))
    run_options.prove = [&](const Model& model, GridVerificationSummary& d,
                            const TrainerOptions::LowerLevel& lower) {
      if (sampled && sampled_proof_tried) return true;
      SoundCertificateOptions so = sound_options(d);
      if (!sampled) so.boxes.max_boxes = std::min(so.boxes.max_boxes, certify.prove_max_boxes);
      SoundCertificate sc;
      try {
        sc = CertifySound(model.closed_loop(), so);
      } catch (const InputError& e) {
        out.sound_not_applicable = e.what();  // e.g. a controller it cannot bound: grid only
        return true;
      }
      if (cancel && cancel->load()) throw Cancelled();
      if (sampled) {
        sampled_proof_tried = true;
        if (sc.decrease.counterexamples > 0) return false;
      } else if (!sc.proven || sc.rho < (1.0 - kLevelShortfall) * d.rho) {
        return false;
      }
      if (sc.proven && sc.rho >= (1.0 - kLevelShortfall) * so.rho) {
        grid_rho_of_returned = so.rho;
        if (sc.rho < so.rho) lower(sc.rho, d);
      }
      returned_proof = std::move(sc);
      out.sound_options = so;
      return true;
    };
  out.training = RunMethod(problem, method, run_options, progress, cancel);
  const TrainResult& t = out.training;

  CertificateContext ctx;
  ctx.method = method.name;
  ctx.verifier_options = CheckOptions(options, problem.n(), CheckLevel::kDense);
  ctx.seed = options.seed;
  ctx.settings = SettingsJson(method, options);
  ctx.train_seconds = t.train_seconds;
  ctx.training = TrainingSummaryJson(t);
  out.certificate = CertificateJson(t.model, t.certificate, ctx);
  out.verified = t.certificate.verified;
  if (returned_proof && t.certified && grid_rho_of_returned > 0.0) {
    out.certificate["level"] = {
        {"source", "sound verifier"},
        {"grid_rho", grid_rho_of_returned},
        {"proven_rho", returned_proof->rho},
        {"note",
         "the grid's certified level lowered to the level the sound verifier proved "
         "(when they differ), so the area is the proven region's"}};
  } else if (!t.certified && t.unproven_models > 0) {
    // Every model the grid passed was refused by the proof: its claim is withdrawn.
    out.verified = false;
    out.certificate["verified"] = false;
    out.certificate["domain_verified"] = false;
    out.certificate["withdrawn"] =
        StrCat("the dense grid passed ", t.unproven_models,
               " models, but the sound verifier proved none of their levels (quick check, at most ",
               certify.prove_max_boxes, " boxes)");
  }
  if (sampled && t.certificate.rho_outside_ball > 0.0) {
    RefuteRegionOptions final_check = certify.refute;
    final_check.simulator.threads = options.threads;
    out.refutation = RefuteRegion(t.model, t.certificate.rho_outside_ball, final_check);
    out.refutation_text = RecordRefutation(*out.refutation, final_check, out.certificate);
    out.verified = out.verified && out.refutation->survived();
  }

  if (certify.sound && t.certified && returned_proof) {
    out.sound = std::move(returned_proof);
  } else if (certify.sound && t.certified && out.sound_not_applicable.empty() &&
             !sampled_proof_tried && (!sampled || out.verified)) {
    // A method whose loop has no final proof (the baselines, LQR): prove its level now.
    out.sound_options = sound_options(t.certificate);
    try {
      out.sound = CertifySound(t.model.closed_loop(), out.sound_options);
    } catch (const InputError& e) {
      out.sound_not_applicable = e.what();
    }
    // The boundary and local parts are not interruptible: a cancel during them ends here.
    if (cancel && cancel->load()) throw Cancelled();
  }
  return out;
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

std::string TrainingReportText(const TrainAndCertifyResult& r) {
  const TrainResult& t = r.training;
  std::string text = CertificateText(t.model, t.certificate, t.train_seconds);
  text += StrCat("  training: ", t.epochs, " epochs, ", t.stop_reason,
                 t.certified ? StrCat(", certified model from epoch ", t.certified_epoch) : "",
                 t.refuted_models > 0 ? StrCat("; ", t.refuted_models,
                                               " models passed the dense check but were refuted")
                                      : "",
                 t.unproven_models > 0
                     ? StrCat("; ", t.unproven_models,
                              " models passed the dense check but the sound verifier did not prove "
                              "their level")
                     : "",
                 "\n");
  text += r.refutation_text;
  if (r.certificate.contains("withdrawn"))
    text += StrCat("  NOT certified: ", r.certificate["withdrawn"].get<std::string>(), "\n");
  if (r.sound) {
    const SoundCertificate& sc = *r.sound;
    text += StrCat("  sound verifier: ", SoundVerdictName(sc.verdict),
                   " on {V <= ", FormatShort(sc.rho), "}",
                   sc.decrease.box_limit_reached    ? " (box limit of this quick check reached)"
                   : sc.decrease.time_limit_reached ? " (time limit of this quick check reached)"
                                                    : "",
                   ", ", FormatShort(sc.seconds), " s; sound_certificate.json\n");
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
  return text;
}

}  // namespace lyap
