#include "train/loop/trainer.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>

#include "core/base/error.h"
#include "core/math/riccati.h"
#include "train/loop/counterexamples.h"
#include "train/loop/initial_controller.h"
#include "train/losses/clf_loss.h"
#include "train/optim/adam.h"

namespace lyap {

const char* TrainingPhaseName(TrainingPhase phase) {
  return phase == TrainingPhase::kGrow ? "grow" : "find";
}

Trainer::Trainer(TrainerOptions options) : options_(std::move(options)) { options_.Validate(); }

Model Trainer::InitialModel(const Problem& problem) const {
  std::unique_ptr<Controller> controller =
      FindInitialControllerKind(options_.controller).make(problem, options_);
  return Model(
      problem,
      std::make_unique<SosClf>(SosClf::Random(options_.network, problem.s_star, options_.seed)),
      std::move(controller));
}

namespace {

struct Candidate {
  double check_area;
  int epoch;
  Vec theta;
};

// What training pursues: the claim outside the overlooked ball when there is one (NLC-style
// methods), which is the whole-domain verdict when there is none.
struct Claim {
  bool verified, domain_verified;
  double area;
};
Claim ClaimOf(const GridVerificationSummary& s) {
  return {s.verified_outside_ball, s.domain_verified_outside_ball, s.roa_area_outside_ball};
}

}  // namespace

TrainResult Trainer::Train(const Problem& problem,
                           const std::function<void(const EpochRecord&)>& progress,
                           const std::atomic<bool>* cancel) const {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };

  TrainResult result;
  Model model = InitialModel(problem);
  auto& clf = static_cast<SosClf&>(*model.clf);
  const ClosedLoop loop = model.closed_loop();
  // Phase 1: the paper's loss (shaping as configured, paused after find_shaping_epochs);
  // phase 2: the ROA objective.
  ClfLossOptions loss_options = options_.loss;
  loss_options.threads = options_.threads;
  loss_options.soft_area = false;
  const ClfLoss find_loss(loss_options, model.problem);
  ClfLossOptions unshaped_options = loss_options;
  unshaped_options.shaping = false;
  const ClfLoss unshaped_loss(unshaped_options, model.problem);
  ClfLossOptions grow_options = loss_options;
  grow_options.lambda1 *= options_.grow_risk_factor;
  if (GrowsSoftArea(options_, problem.n())) {
    grow_options.shaping = false;
    grow_options.soft_area = true;
  }
  const ClfLoss grow_loss(grow_options, model.problem);

  GridVerifierOptions check_options = CheckOptions(options_, problem.n(), CheckLevel::kLoop);
  check_options.cancel = cancel;
  check_options.max_counterexamples = options_.max_train_counterexamples;
  const GridVerifier check(check_options);
  GridVerifierOptions dense_options = CheckOptions(options_, problem.n(), CheckLevel::kDense);
  dense_options.cancel = cancel;
  dense_options.max_counterexamples = options_.max_train_counterexamples;
  const GridVerifier dense(dense_options);
  check.RequireMemory(problem.domain);  // before the epochs, not after them
  dense.RequireMemory(problem.domain);

  const Mat learn_grid = TrainingPoints(options_, problem.domain);
  Mat counterexamples(problem.n(), 0);
  Mat train_set = learn_grid;
  auto set_counterexamples = [&](const Mat& cex) {
    counterexamples = TrainingCounterexamples(cex, problem.s_star, options_.overlooked_radius,
                                              options_.max_train_counterexamples);
    train_set.resize(problem.n(), learn_grid.cols() + counterexamples.cols());
    train_set << learn_grid, counterexamples;
  };

  // The second opinion on a dense-checked model (options_.accept); refusals are counted.
  Mat refuting(problem.n(), 0);
  auto accepted = [&](const GridVerificationSummary& d) {
    refuting.resize(problem.n(), 0);
    if (!options_.accept || options_.accept(model, d, &refuting)) return true;
    ++result.refuted_models;
    return false;
  };

  Vec theta = clf.parameters();
  Adam adam(AdamOptions{options_.lr}, static_cast<int>(theta.size()));
  std::mt19937_64 rng(options_.seed ^ 0x9e3779b97f4a7c15ull);

  // Models whose check-grid ROA beat the best so far, in order (so the last is the best).
  std::vector<Candidate> candidates;
  // The phase-1 model that met the paper's criterion on the dense grid, if any.
  std::optional<Candidate> found;
  // Its dense verdict, once run (at once without `prove`, else when it is the fallback).
  std::optional<GridVerificationSummary> found_summary;
  double best_check_area = 0.0;  // over all checks: decides candidates
  double grow_best_area = 0.0;   // over phase 2 only: decides the plateau
  int stale = 0, grow_epoch = 0;
  bool growing = false;

  int epoch = 0;
  for (;; ++epoch) {
    if (cancel && cancel->load()) throw Cancelled();
    EpochRecord rec;
    rec.epoch = epoch;
    const int every = growing ? options_.grow_verify_every : options_.verify_every;
    if ((growing ? grow_epoch : epoch) % every == 0) {
      const GridVerificationSummary summary = check.Verify(loop);
      const Claim s = ClaimOf(summary);
      rec.checked = true;
      rec.check_violations = summary.violations - summary.ball_violations;
      rec.check_rho = summary.rho_outside_ball;
      rec.check_area = s.area;
      set_counterexamples(summary.counterexamples);
      const bool improved =
          s.verified && s.area > best_check_area * (1.0 + options_.min_improvement);
      if (improved) {
        best_check_area = s.area;
        candidates.push_back({s.area, epoch, clf.parameters()});
      }
      if (!growing && s.domain_verified) {
        // The paper's stop rule, confirmed on the dense grid; then phase 2 starts. When
        // `prove` decides what is returned, the confirmation waits until the phase-1 model is
        // needed as the fallback (below).
        std::optional<GridVerificationSummary> d;
        if (!options_.prove) d = dense.Verify(loop);
        if (d && ClaimOf(*d).domain_verified && !accepted(*d)) {
          set_counterexamples(refuting);
        } else if (!d || ClaimOf(*d).domain_verified) {
          found = Candidate{s.area, epoch, clf.parameters()};
          result.paper_criterion_epoch = epoch;
          found_summary = d;
          grow_best_area = s.area;
          growing = true;
          adam = Adam(AdamOptions{options_.grow_lr}, static_cast<int>(theta.size()));
        } else {
          set_counterexamples(d->counterexamples);
        }
      } else if (growing) {
        const bool grew = s.verified && s.area > grow_best_area * (1.0 + options_.min_improvement);
        if (grew) grow_best_area = s.area;
        stale = grew ? 0 : stale + 1;
      }
    }
    rec.best_area = best_check_area;
    rec.train_points = train_set.cols();
    // The phase of this epoch's step: the check above may have just started phase 2.
    rec.phase = growing ? TrainingPhase::kGrow : TrainingPhase::kFind;

    // Stop rules, checked before the step so the last check describes the final model.
    std::string stop;
    if (growing && stale >= options_.patience)
      stop = "ROA plateau";
    else if (growing && grow_epoch >= options_.grow_epochs)
      stop = "grow_epochs reached";
    else if (!growing && epoch >= options_.max_epochs)
      stop = "max_epochs reached before the paper's criterion was met";
    else if (elapsed() > options_.max_seconds)
      stop = "max_seconds reached";
    if (!stop.empty()) {
      result.stop_reason = stop;
      rec.elapsed = elapsed();
      result.history.push_back(rec);
      if (progress) progress(rec);
      break;
    }

    // One epoch of Adam.
    const bool pause_shaping = !growing && epoch >= options_.find_shaping_epochs;
    const ClfLoss& epoch_loss = growing ? grow_loss : pause_shaping ? unshaped_loss : find_loss;
    Vec gradient;
    if (options_.batch_size == 0 || options_.batch_size >= train_set.cols()) {
      rec.loss = epoch_loss.Evaluate(clf, *model.controller, train_set, &gradient);
      adam.Step(gradient, theta);
      clf.set_parameters(theta);
    } else {
      std::vector<int64_t> order(train_set.cols());
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), rng);
      LossTerms sum;
      int batches = 0;
      Mat batch;
      for (int64_t first = 0; first < train_set.cols(); first += options_.batch_size) {
        const int64_t count = std::min<int64_t>(options_.batch_size, train_set.cols() - first);
        batch.resize(problem.n(), count);
        for (int64_t i = 0; i < count; ++i) batch.col(i) = train_set.col(order[first + i]);
        sum += epoch_loss.Evaluate(clf, *model.controller, batch, &gradient);
        adam.Step(gradient, theta);
        clf.set_parameters(theta);
        ++batches;
      }
      rec.loss = sum /= batches;
    }
    if (!theta.allFinite()) {
      result.stop_reason = "training diverged (non-finite parameters)";
      break;
    }
    if (growing) ++grow_epoch;
    rec.stepped = true;
    rec.elapsed = elapsed();
    result.history.push_back(rec);
    if (progress) progress(rec);
  }
  result.epochs = epoch;

  // Confirm the best candidates on the dense grid, best first; the first whose dense ROA
  // beats the phase-1 model's (if any) and that `prove` accepts is returned, else the phase-1
  // model if `prove` accepts it.
  // The dense verdicts below keep their level data, so `prove` can lower a level for free.
  GridLevelData level_data;
  const TrainerOptions::LowerLevel lower = [&](double max_rho, GridVerificationSummary& d) {
    dense.LowerLevel(level_data, max_rho, d);
  };
  auto proven = [&](GridVerificationSummary& d) {
    if (!options_.prove || options_.prove(model, d, lower)) return true;
    ++result.unproven_models;
    return false;
  };
  int tried = 0;
  for (auto it = candidates.rbegin();
       it != candidates.rend() && tried < options_.dense_confirmations; ++it, ++tried) {
    if (found && it->epoch == found->epoch) break;  // the phase-1 model: tried last
    clf.set_parameters(it->theta);
    GridVerificationSummary d = dense.Verify(loop, &level_data);
    const double found_area = !found          ? 0.0
                              : found_summary ? ClaimOf(*found_summary).area
                                              : found->check_area;
    if (ClaimOf(d).verified && (!found || ClaimOf(d).area > found_area) && accepted(d) &&
        proven(d)) {
      result.certified = true;
      result.certificate = d;
      result.certified_epoch = it->epoch;
      break;
    }
  }
  if (!result.certified && found) {
    clf.set_parameters(found->theta);
    bool confirmed = true;
    if (!found_summary) {
      found_summary = dense.Verify(loop, &level_data);
      confirmed = ClaimOf(*found_summary).domain_verified && accepted(*found_summary);
    }
    if (confirmed && proven(*found_summary)) {
      result.certified = true;
      result.certified_epoch = found->epoch;
    }
    result.certificate = *found_summary;
  }
  if (!result.certified && !found) {
    // No ROA passed the dense grid: report the last model's verdict.
    clf.set_parameters(theta);
    result.certificate = dense.Verify(loop);
  }
  result.verify_seconds = result.certificate.seconds;
  result.train_seconds = elapsed() - result.verify_seconds;
  result.model = model;
  return result;
}

}  // namespace lyap
