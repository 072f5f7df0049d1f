#include "train/loop/baseline_loop.h"

#include <chrono>

#include "core/base/error.h"
#include "train/loop/counterexamples.h"
#include "train/optim/adam.h"
#include "verify/grid/grid_verifier.h"
#include "verify/grid/initial_states.h"

namespace lyap {

namespace {

// The baselines' training set: the uniform samples, then the counterexamples in the order
// found; past the cap the oldest leave, so the set keeps changing (NLC keeps its own).
class BaselineTrainingSet {
 public:
  BaselineTrainingSet(const Problem& problem, const TrainerOptions& o)
      : problem_(problem),
        o_(o),
        points_(SampleBox(problem.domain, static_cast<int>(o.baseline.samples), o.seed)),
        samples_(points_.cols()) {}
  const Mat& points() const { return points_; }
  Mat counterexamples() const { return points_.rightCols(points_.cols() - samples_); }
  void Add(const Mat& found) {
    const int n = problem_.n();
    const Mat cex = TrainingCounterexamples(found, problem_.s_star, o_.overlooked_radius,
                                            o_.baseline.counterexamples_per_check);
    points_.conservativeResize(n, points_.cols() + cex.cols());
    points_.rightCols(cex.cols()) = cex;
    const int64_t excess = points_.cols() - samples_ - o_.max_train_counterexamples;
    if (excess > 0) {
      const int64_t keep = points_.cols() - samples_ - excess;
      points_.middleCols(samples_, keep) = points_.rightCols(keep).eval();
      points_.conservativeResize(n, samples_ + keep);
    }
  }

 private:
  const Problem& problem_;
  const TrainerOptions& o_;
  Mat points_;
  const int64_t samples_;
};

GridVerifierOptions BaselineCheckOptions(const TrainerOptions& o, const Problem& problem,
                                         CheckLevel level, const std::atomic<bool>* cancel) {
  GridVerifierOptions g = TrainingCheckOptions(o, problem.n(), level, cancel);
  g.disc_outer_radius = DiscOuterRadius(o, problem);
  if (o.baseline.criterion == "step") {
    g.step_dt = o.lsnnc.dt;
    g.step_rate = o.lsnnc.decay;
  }
  return g;
}

// One run of the baselines' loop: the learner, its training set, the checks and the stop rule
// (the method's own criterion on its disc or its discrete-time step, or lyap's on the whole
// domain).
class BaselineRun {
 public:
  BaselineRun(const Problem& problem, const TrainerOptions& o, const BaselineLearner& learner,
              const std::atomic<bool>* cancel)
      : o_(o),
        learner_(learner),
        check_(BaselineCheckOptions(o, problem, CheckLevel::kLoop, cancel)),
        dense_(BaselineCheckOptions(o, problem, CheckLevel::kDense, cancel)),
        set_(problem, o),
        n_(problem.n()) {
    check_.RequireMemory(problem.domain);  // before the epochs
    dense_.RequireMemory(problem.domain);
  }

  Model CurrentModel() const {
    Model out = learner_.model();
    out.overlooked_radius = o_.overlooked_radius;
    out.disc_outer_radius = check_.options().disc_outer_radius;
    out.step_dt = check_.options().step_dt;
    out.step_rate = check_.options().step_rate;
    return out;
  }

  // The check at `epoch`: a model that meets the stop rule on the check and on the dense
  // grid (and that TrainerOptions::accept takes) is the result; otherwise its
  // counterexamples join the training set.
  void Check(int epoch, EpochRecord& rec, TrainResult& result) {
    const Model current = CurrentModel();
    // The check sees the counterexamples found so far too, so that it does not pass (and
    // call the dense grid) while points the dense grid refuted still violate.
    GridVerifierOptions with_known = check_.options();
    with_known.extra_points = set_.counterexamples();
    const GridVerificationSummary s =
        GridVerifier(std::move(with_known)).Verify(current.closed_loop());
    const OwnCriterionVerdict own = OwnCriterion(s);
    rec.checked = true;
    // The stop rule's own counts, so the progress shows what it waits for.
    rec.check_violations = own.violations;
    rec.check_rho = own.rho;
    rec.check_area = own.area;
    if (!own.met) {
      set_.Add(own.counterexamples);
      return;
    }
    const GridVerificationSummary d = dense_.Verify(current.closed_loop());
    Mat refuting(n_, 0);
    const OwnCriterionVerdict dense_own = OwnCriterion(d);
    const bool accepted = dense_own.met && (!o_.accept || o_.accept(current, d, &refuting));
    result.refuted_models += dense_own.met && !accepted;
    if (!accepted) {
      set_.Add(dense_own.met ? refuting : dense_own.counterexamples);
      return;
    }
    result.certified = true;
    result.certificate = d;
    result.certified_epoch = epoch;
    result.paper_criterion_epoch = epoch;
    const std::string name = dense_own.name;
    result.stop_reason =
        name == "disc"   ? "the method's own criterion met on its disc (NLC's stop rule)"
        : name == "step" ? "the method's own discrete-time decrease met on the whole domain"
                         : "valid outside the overlooked ball (NLC's stop rule)";
  }

  // One Adam step on the training set; false when the parameters are no longer finite.
  bool Step(Adam& adam, Vec& theta, EpochRecord& rec) {
    Vec gradient;
    const BaselineLossTerms t = learner_.loss(set_.points(), &gradient);
    adam.Step(gradient, theta);
    if (!theta.allFinite()) return false;
    learner_.set_parameters(theta);
    rec.loss.total = t.total;
    rec.loss.lyapunov = t.risk;
    rec.loss.shape = t.tune;
    rec.loss.clip = t.origin;
    rec.loss.fraction_above_margin = t.fraction_active;
    return true;
  }

  int64_t train_points() const { return set_.points().cols(); }
  const GridVerifier& dense() const { return dense_; }

 private:
  const TrainerOptions& o_;
  const BaselineLearner& learner_;
  const GridVerifier check_, dense_;
  BaselineTrainingSet set_;
  const int n_;
};

// Why an attempt stops at its `local` epoch ("" to go on; the last attempt's epoch cap and
// the wall clock end the run, an earlier attempt's cap only the attempt).
std::string BaselineStop(const TrainerOptions& o, int local, bool last_attempt, double seconds) {
  if (local >= o.baseline.max_epochs && last_attempt)
    return StrCat("baseline_max_epochs reached in each of ", o.baseline.attempts,
                  o.baseline.attempts == 1 ? " attempt" : " attempts");
  if (seconds > o.max_seconds) return "max_seconds reached";
  return "";
}

}  // namespace

TrainResult RunBaselineLoop(const Problem& problem, const TrainerOptions& options,
                            const BaselineLearner& learner,
                            const std::function<void(const EpochRecord&)>& progress,
                            const std::atomic<bool>* cancel) {
  options.Validate();
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  BaselineRun run(problem, options, learner, cancel);
  const Vec theta0 = learner.parameters();
  Vec theta = theta0;
  TrainResult result;
  auto record = [&](EpochRecord& rec) {
    rec.elapsed = elapsed();
    result.history.push_back(rec);
    if (progress) progress(rec);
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
      if (local % options.baseline.verify_every == 0) run.Check(epoch, rec, result);
      rec.train_points = run.train_points();
      if (result.stop_reason.empty())
        result.stop_reason =
            BaselineStop(options, local, attempt + 1 == options.baseline.attempts, elapsed());
      if (!result.stop_reason.empty() || local >= options.baseline.max_epochs) {
        record(rec);
        if (result.stop_reason.empty()) ++epoch;  // the next attempt's first epoch
        break;
      }
      if (!run.Step(adam, theta, rec)) {
        result.stop_reason = "training diverged (non-finite parameters)";
        break;
      }
      rec.stepped = true;
      record(rec);
    }
  }
  result.epochs = epoch;
  result.model = run.CurrentModel();
  if (!result.certified) result.certificate = run.dense().Verify(result.model.closed_loop());
  result.verify_seconds = result.certificate.seconds;
  result.train_seconds = elapsed() - result.verify_seconds;
  return result;
}

}  // namespace lyap
