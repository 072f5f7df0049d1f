#include "train/loop/baseline_loop.h"

#include <chrono>

#include "core/base/error.h"
#include "train/loop/counterexamples.h"
#include "train/optim/adam.h"
#include "verify/grid/grid_verifier.h"
#include "verify/grid/initial_states.h"

namespace lyap {

TrainResult RunBaselineLoop(const Problem& problem, const TrainerOptions& options,
                            const BaselineLearner& learner,
                            const std::function<void(const EpochRecord&)>& progress,
                            const std::atomic<bool>* cancel) {
  options.Validate();
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  const int n = problem.n();

  GridVerifierOptions check_options = CheckOptions(options, n, CheckLevel::kLoop);
  check_options.cancel = cancel;
  check_options.max_counterexamples = options.max_train_counterexamples;
  GridVerifierOptions dense_options = CheckOptions(options, n, CheckLevel::kDense);
  dense_options.cancel = cancel;
  dense_options.max_counterexamples = options.max_train_counterexamples;
  GridVerifier(check_options).RequireMemory(problem.domain);  // before the epochs
  GridVerifier(dense_options).RequireMemory(problem.domain);
  // The stop rule: the method's own criterion on the disc, or lyap's on the whole domain.
  const bool disc = options.baseline.criterion == "disc";
  check_options.disc_outer_radius = dense_options.disc_outer_radius =
      DiscOuterRadius(options, problem);
  auto met = [&](const GridVerificationSummary& s) {
    return disc ? s.disc_verified : s.domain_verified_outside_ball;
  };
  auto refuting_points = [&](const GridVerificationSummary& s) -> const Mat& {
    return disc ? s.disc_counterexamples : s.counterexamples;
  };

  Mat train_set =
      SampleBox(problem.domain, static_cast<int>(options.baseline.samples), options.seed);
  const int64_t samples = train_set.cols();
  const Vec theta0 = learner.parameters();
  Vec theta = theta0;

  TrainResult result;
  auto model = [&] {
    Model out = learner.model();
    out.overlooked_radius = options.overlooked_radius;
    out.disc_outer_radius = check_options.disc_outer_radius;
    return out;
  };
  // NLC keeps its counterexamples: they join the training points, the oldest leaving past the
  // cap, so the set never freezes.
  auto add_counterexamples = [&](const Mat& found) {
    const Mat cex = TrainingCounterexamples(found, problem.s_star, options.overlooked_radius,
                                            options.baseline.counterexamples_per_check);
    train_set.conservativeResize(n, train_set.cols() + cex.cols());
    train_set.rightCols(cex.cols()) = cex;
    const int64_t excess = train_set.cols() - samples - options.max_train_counterexamples;
    if (excess > 0) {
      const int64_t keep = train_set.cols() - samples - excess;
      train_set.middleCols(samples, keep) = train_set.rightCols(keep).eval();
      train_set.conservativeResize(n, samples + keep);
    }
  };
  int epoch = 0;  // over all attempts, as history.csv numbers them
  for (int attempt = 0; attempt < options.baseline.attempts && result.stop_reason.empty();
       ++attempt) {
    if (attempt > 0) {  // the same initialisation, the counterexamples kept
      theta = theta0;
      learner.set_parameters(theta);
    }
    Adam adam(AdamOptions{options.lr}, static_cast<int>(theta.size()));
    for (int local = 0;; ++local, ++epoch) {
      if (cancel && cancel->load()) throw Cancelled();
      EpochRecord rec;
      rec.epoch = epoch;
      rec.phase = TrainingPhase::kFind;
      if (local % options.baseline.verify_every == 0) {
        const Model current = model();
        const GridVerificationSummary s = GridVerifier(check_options).Verify(current.closed_loop());
        rec.checked = true;
        rec.check_violations = s.violations - s.ball_violations;
        rec.check_rho = s.rho_outside_ball;
        rec.check_area = s.roa_area_outside_ball;
        if (met(s)) {
          const GridVerificationSummary d =
              GridVerifier(dense_options).Verify(current.closed_loop());
          Mat refuting(n, 0);
          const bool accepted =
              met(d) && (!options.accept || options.accept(current, d, &refuting));
          result.refuted_models += met(d) && !accepted;
          if (accepted) {
            result.certified = true;
            result.certificate = d;
            result.certified_epoch = epoch;
            result.paper_criterion_epoch = epoch;
            result.stop_reason =
                disc ? "the method's own criterion met on its disc (NLC's stop rule)"
                     : "valid outside the overlooked ball (NLC's stop rule)";
          } else {
            add_counterexamples(met(d) ? refuting : refuting_points(d));
          }
        } else {
          add_counterexamples(refuting_points(s));
        }
      }
      rec.train_points = train_set.cols();
      std::string stop = result.stop_reason;
      const bool last_attempt = attempt + 1 == options.baseline.attempts;
      if (stop.empty() && local >= options.baseline.max_epochs && last_attempt)
        stop = StrCat("baseline_max_epochs reached in each of ", options.baseline.attempts,
                      options.baseline.attempts == 1 ? " attempt" : " attempts");
      if (stop.empty() && elapsed() > options.max_seconds) stop = "max_seconds reached";
      if (!stop.empty() || local >= options.baseline.max_epochs) {
        result.stop_reason = stop;
        rec.elapsed = elapsed();
        result.history.push_back(rec);
        if (progress) progress(rec);
        if (stop.empty()) ++epoch;  // the next attempt's first epoch
        break;
      }
      Vec gradient;
      const BaselineLossTerms t = learner.loss(train_set, &gradient);
      adam.Step(gradient, theta);
      if (!theta.allFinite()) {
        result.stop_reason = "training diverged (non-finite parameters)";
        break;
      }
      learner.set_parameters(theta);
      rec.loss.total = t.total;
      rec.loss.lyapunov = t.risk;
      rec.loss.shape = t.tune;
      rec.loss.clip = t.origin;
      rec.loss.fraction_above_margin = t.fraction_active;
      rec.stepped = true;
      rec.elapsed = elapsed();
      result.history.push_back(rec);
      if (progress) progress(rec);
    }
  }
  result.epochs = epoch;
  result.model = model();
  if (!result.certified)
    result.certificate = GridVerifier(dense_options).Verify(result.model.closed_loop());
  result.verify_seconds = result.certificate.seconds;
  result.train_seconds = elapsed() - result.verify_seconds;
  return result;
}

}  // namespace lyap
