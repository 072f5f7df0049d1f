#include "train/loop/trainer.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>

#include "core/base/error.h"
#include "core/control/switching_points.h"
#include "core/math/riccati.h"
#include "train/loop/counterexamples.h"
#include "train/loop/initial_controller.h"
#include "train/losses/block_powers.h"
#include "train/losses/clf_loss.h"
#include "train/optim/adam.h"
#include "verify/grid/initial_states.h"

namespace lyap {

const char* TrainingPhaseName(TrainingPhase phase) {
  return phase == TrainingPhase::kGrow ? "grow" : "find";
}

Trainer::Trainer(TrainerOptions options) : options_(std::move(options)) { options_.Validate(); }

Model Trainer::InitialModel(const Problem& problem, Mat* shape_factor,
                            BlockPowersDesign* block_powers) const {
  std::unique_ptr<Controller> controller =
      FindInitialControllerKind(options_.controller).make(problem, options_);
  SosClf clf = SosClf::Random(options_.sos.network, problem.s_star, options_.seed);
  const bool needs_factor = shape_factor != nullptr || options_.sos.prior_weight > 0.0;
  const Mat H = needs_factor
                    ? ShapeTargetFactor(options_.sos.loss.shape_target, problem, controller.get(),
                                        options_.threads, options_.sos.loss.clf_volume_margins)
                    : Mat();
  if (shape_factor) *shape_factor = H;
  if (options_.sos.prior_weight > 0.0) {
    const Mat P = (options_.sos.prior_weight / options_.sos.loss.eta2) * (H.transpose() * H);
    const Mat prior = 0.5 * (P + P.transpose());
    BlockPowersDesign powers;
    if (options_.sos.prior_power > 0) {
      BlockPowersOptions design;
      design.power = options_.sos.prior_power;
      design.weight = options_.sos.prior_power_weight;
      design.threads = options_.threads;
      design.seed = options_.seed;
      // A tenth of the final check's points, and as many switching-set starts (10^6 each at
      // the default verify_points).
      design.check_points = std::max<int64_t>(options_.verify_points / 10, 1000);
      design.switching_starts = design.check_points;
      powers = DesignBlockPowers(problem, *controller, clf, prior, design);
      if (block_powers) *block_powers = powers;
      // The shaping target follows the prior (ClfLossOptions::shape_powers_scale):
      // H^T H = (eta2 / prior_weight) P with H upper triangular.
      if (shape_factor && !powers.forms.empty())
        *shape_factor = std::sqrt(options_.sos.loss.eta2 / options_.sos.prior_weight) *
                        Mat(Eigen::LLT<Mat>(powers.P).matrixL()).transpose();
    }
    clf = WithBlockPowerPrior(clf, problem.s_star, powers.forms.empty() ? prior : powers.P,
                              powers.forms, options_.sos.prior_power,
                              options_.sos.prior_power_weight);
    clf.ScaleOutputLayer(options_.sos.prior_network_scale);
    if (options_.sos.train_prior) clf.MakePriorTrainable();
  } else if (options_.sos.train_prior) {
    throw InputError("option train_prior = true needs a prior (prior_weight > 0)");
  }
  return Model(problem, std::make_unique<SosClf>(std::move(clf)), std::move(controller));
}

namespace {

struct Candidate {
  double check_area;
  int epoch;
  Vec theta;
  double boundary_minimum = 0.0;  // the check's smallest V on the faces of Omega
  bool prior_alone = false;       // the prior without the network (checked before epoch 0)
};

bool SameCandidate(const Candidate& a, const Candidate& b) {
  return a.epoch == b.epoch && a.prior_alone == b.prior_alone;
}

// What training pursues: the claim outside the overlooked ball when there is one (NLC-style
// methods), which is the whole-domain verdict when there is none.
struct Claim {
  bool verified, domain_verified;
  double area;
};
Claim ClaimOf(const GridVerificationSummary& s) {
  return {s.verified_outside_ball, s.domain_verified_outside_ball, s.roa_area_outside_ball};
}

// Why training stops before this epoch's step ("" to go on).
std::string StopReason(const TrainerOptions& o, bool growing, int stale, int grow_epoch, int epoch,
                       double seconds) {
  if (growing && stale >= o.sos.patience) return "ROA plateau";
  if (growing && grow_epoch >= o.sos.grow_epochs) return "grow_epochs reached";
  if (!growing && epoch >= o.sos.max_epochs)
    return "max_epochs reached before the paper's criterion was met";
  if (seconds > o.max_seconds) return "max_seconds reached";
  return "";
}

// One epoch of Adam on `train_set`: one full-batch step, or one step per shuffled minibatch
// of batch_size points (0: full batch); the mean of the minibatches' terms.
LossTerms StepEpoch(const ClfLoss& loss, SosClf& clf, const Controller& controller,
                    const Mat& train_set, int64_t batch_size, Adam& adam, Vec& theta,
                    std::mt19937_64& rng) {
  Vec gradient;
  if (batch_size == 0 || batch_size >= train_set.cols()) {
    const LossTerms terms = loss.Evaluate(clf, controller, train_set, &gradient);
    adam.Step(gradient, theta);
    clf.set_parameters(theta);
    return terms;
  }
  std::vector<int64_t> order(train_set.cols());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  LossTerms sum;
  int batches = 0;
  Mat batch;
  for (int64_t first = 0; first < train_set.cols(); first += batch_size) {
    const int64_t count = std::min<int64_t>(batch_size, train_set.cols() - first);
    batch.resize(train_set.rows(), count);
    for (int64_t i = 0; i < count; ++i) batch.col(i) = train_set.col(order[first + i]);
    sum += loss.Evaluate(clf, controller, batch, &gradient);
    adam.Step(gradient, theta);
    clf.set_parameters(theta);
    ++batches;
  }
  return sum /= batches;
}

// The three losses of a run: phase 1 (the paper's, shaping as configured), phase 1 with
// shaping paused (after find_shaping_epochs), and phase 2 (the ROA objective).
struct PhaseLosses {
  PhaseLosses(const TrainerOptions& o, const Problem& problem, const Mat& shape_factor)
      : find(Find(o, shape_factor), problem),
        unshaped(Unshaped(o, shape_factor), problem),
        grow(Grow(o, problem, shape_factor), problem) {}
  static ClfLossOptions Find(const TrainerOptions& o, const Mat& shape_factor) {
    ClfLossOptions l = o.sos.loss;
    l.shape_factor = shape_factor;
    if (o.sos.prior_power > 0) l.shape_powers_scale = o.sos.loss.eta2 / o.sos.prior_weight;
    l.shaping = o.shaping;
    l.threads = o.threads;
    l.soft_area = false;
    return l;
  }
  static ClfLossOptions Unshaped(const TrainerOptions& o, const Mat& shape_factor) {
    ClfLossOptions l = Find(o, shape_factor);
    l.shaping = false;
    return l;
  }
  static ClfLossOptions Grow(const TrainerOptions& o, const Problem& problem,
                             const Mat& shape_factor) {
    ClfLossOptions l = Find(o, shape_factor);
    l.lambda1 *= o.sos.grow_risk_factor;
    if (GrowsSoftArea(o, problem.n())) {
      l.shaping = false;
      l.soft_area = true;
    }
    return l;
  }
  ClfLoss find, unshaped, grow;
};

// Phase 2's check: the loop's, but with a risk level its counterexamples are the violations
// of smallest V, which set the certified level (an even subsample misses the few inside it).
GridVerifierOptions GrowCheckOptions(const TrainerOptions& o, int n,
                                     const std::atomic<bool>* cancel) {
  GridVerifierOptions g = TrainingCheckOptions(o, n, CheckLevel::kLoop, cancel);
  g.lowest_v_counterexamples = o.sos.grow_risk_level > 0.0;
  return g;
}

// One run of the SOS trainer: the model, its training set, the checks and what they decided
// so far (the candidates, the phase-1 model, the plateau), and the final choice.
class SosTrainingRun {
 public:
  // shape_factor: the shaping target's H for the losses (Trainer::InitialModel's).
  SosTrainingRun(const TrainerOptions& o, Model model, const Mat& shape_factor,
                 const std::atomic<bool>* cancel)
      : o_(o),
        model_(std::move(model)),
        clf_(static_cast<SosClf&>(*model_.clf)),
        loop_(model_.closed_loop()),
        n_(model_.problem.n()),
        max_restarts_(o.sos.grow_restarts >= 0 ? o.sos.grow_restarts
                      : UsesGrids(o, n_)       ? 2
                                               : 0),
        losses_(o_, model_.problem, shape_factor),
        check_(TrainingCheckOptions(o, n_, CheckLevel::kLoop, cancel)),
        grow_check_(GrowCheckOptions(o, n_, cancel)),
        dense_(TrainingCheckOptions(o, n_, CheckLevel::kDense, cancel)),
        learn_set_(TrainingPoints(o, model_.problem.domain)),
        train_set_(learn_set_),
        refuting_(n_, 0),
        theta_(clf_.parameters()),
        initial_theta_(theta_),
        adam_(AdamOptions{o.lr}, static_cast<int>(theta_.size())),
        rng_(o.seed ^ 0x9e3779b97f4a7c15ull) {}

  // The memory of the checks, before the first epoch (InputError).
  void RequireMemory() const {
    check_.RequireMemory(model_.problem.domain);
    grow_check_.RequireMemory(model_.problem.domain);
    dense_.RequireMemory(model_.problem.domain);
  }

  // The loop's check at `epoch`, when one is due: candidates, the training set, phase 2's
  // start (the paper's stop rule, confirmed on the dense grid) and the plateau count.
  void CheckIfDue(int epoch, EpochRecord& rec) {
    const int every = growing_ ? o_.sos.grow_verify_every : o_.sos.verify_every;
    if ((growing_ ? grow_epoch_ : epoch) % every != 0) return;
    const GridVerificationSummary summary = (growing_ ? grow_check_ : check_).Verify(loop_);
    const Claim s = ClaimOf(summary);
    rec.checked = true;
    rec.check_violations = summary.violations - summary.ball_violations;
    rec.check_rho = summary.rho_outside_ball;
    rec.check_area = s.area;
    if (growing_) {
      SetRiskLevel(summary.min_v_boundary);
      SetPhaseTwoPoints();
    }
    bool best = s.verified && s.area > best_check_area_ * (1.0 + o_.sos.min_improvement);
    // grow_gate: a phase-2 model that would be the best is refuted (or not) at once, and the
    // states that refute it join the counterexamples.
    const bool refuted = best && growing_ && o_.sos.grow_gate && !Accepted(summary);
    if (refuted) {
      best = false;
      Mat both(n_, summary.counterexamples.cols() + refuting_.cols());
      both << summary.counterexamples, refuting_;
      SetCounterexamples(both);
    } else {
      SetCounterexamples(summary.counterexamples);
    }
    if (growing_ && last_check_was_best_) after_best_ = summary.counterexamples;
    last_check_was_best_ = best;
    if (best) {
      best_check_area_ = s.area;
      candidates_.push_back({s.area, epoch, clf_.parameters(), summary.min_v_boundary});
    }
    if (!growing_ && s.domain_verified) {
      MaybeStartGrowing(s.area, epoch);
    } else if (growing_) {
      const bool grew =
          s.verified && !refuted && s.area > grow_best_area_ * (1.0 + o_.sos.min_improvement);
      if (grew) grow_best_area_ = s.area;
      stale_ = grew ? 0 : stale_ + 1;
    }
  }

  // The prior alone as the first candidate (SosTrainerOptions::prior_candidate): the loop's
  // check of the model with phi's output layer zero. Its counterexamples are not kept: the
  // network's epoch-0 check, which follows, sets the training set.
  void CheckPriorAlone() {
    if (!o_.sos.prior_candidate || clf_.prior().size() == 0) return;
    clf_.ScaleOutputLayer(0.0);
    const Vec theta = clf_.parameters();
    const GridVerificationSummary summary = check_.Verify(loop_);
    clf_.set_parameters(theta_);
    const Claim s = ClaimOf(summary);
    if (!s.verified || !(s.area > 0.0)) return;
    best_check_area_ = s.area;
    candidates_.push_back({s.area, 0, theta, summary.min_v_boundary, /*prior_alone=*/true});
  }

  // One epoch of Adam with the loss of the current phase; false when training diverged.
  bool Step(int epoch, EpochRecord& rec) {
    const bool pause_shaping = !growing_ && epoch >= o_.sos.find_shaping_epochs;
    const ClfLoss& loss = growing_ ? losses_.grow : pause_shaping ? losses_.unshaped : losses_.find;
    rec.loss = StepEpoch(loss, clf_, *model_.controller, train_set_, o_.sos.batch_size, adam_,
                         theta_, rng_);
    if (!theta_.allFinite()) return false;
    if (growing_) ++grow_epoch_;
    return true;
  }

  // Confirms the best candidates on the dense grid, best first: the first whose dense ROA
  // beats the phase-1 model's (if any) and that `prove` accepts is returned, else the
  // phase-1 model if `prove` accepts it, else the last model's verdict, not certified.
  void Choose() {
    // Each restart's growth brings its own best few, so each gets the confirmations too.
    const int confirmations = o_.sos.dense_confirmations * (1 + result_.grow_restarts);
    int tried = 0;
    for (auto it = candidates_.rbegin(); it != candidates_.rend() && tried < confirmations;
         ++it, ++tried) {
      // The phase-1 model (or phase 2's start): tried last.
      if ((found_ && SameCandidate(*it, *found_)) || (start_ && SameCandidate(*it, *start_))) break;
      if (TryCandidate(*it)) return;
    }
    if (start_ && TryCandidate(*start_)) return;
    if (found_) {
      clf_.set_parameters(found_->theta);
      bool confirmed = true;
      if (!found_summary_) {
        found_summary_ = dense_.Verify(loop_, &level_data_);
        confirmed = ClaimOf(*found_summary_).domain_verified && Accepted(*found_summary_);
      }
      if (confirmed && Proven(*found_summary_)) {
        result_.certified = true;
        result_.certified_epoch = found_->epoch;
      }
      result_.certificate = *found_summary_;
      if (!confirmed) ProveUncertifiedClaim();  // a refused one is not asked twice
      return;
    }
    // No ROA passed the dense grid: report the last model's verdict.
    clf_.set_parameters(theta_);
    result_.certificate = dense_.Verify(loop_, &level_data_);
    ProveUncertifiedClaim();
  }

  // Phase 1 ended without the paper's criterion (max_epochs): with grow_from_best, phase 2
  // starts from the best checked model, whose certified set it grows.
  void MaybeGrowFromBest(int epoch) {
    if (growing_ || !o_.sos.grow_from_best || epoch < o_.sos.max_epochs || candidates_.empty())
      return;
    start_ = candidates_.back();
    // The prior alone cannot grow: with phi's output layer zero the network sits at a saddle
    // of the loss (no gradient reaches it), so phase 2 then starts from the first model, the
    // prior plus the small initial network; the prior alone stays the fallback.
    theta_ = start_->prior_alone ? initial_theta_ : start_->theta;
    clf_.set_parameters(theta_);
    StartGrowing(start_->check_area);
    SetRiskLevel(start_->boundary_minimum);
    SetPhaseTwoPoints();
    SetCounterexamples(last_counterexamples_);
  }

  // At a plateau with restarts left (SosTrainerOptions::grow_restarts): phase 2 goes on from
  // the best checked model, Adam reset at a smaller learning rate. The last check's
  // counterexamples go with the model they refuted; those of the check after the best one
  // stay to the end of the run.
  void MaybeRestartGrowth() {
    if (!growing_ || stale_ < o_.sos.patience || result_.grow_restarts >= max_restarts_ ||
        candidates_.empty())
      return;
    ++result_.grow_restarts;
    const Candidate& best = candidates_.back();
    theta_ = best.prior_alone ? initial_theta_ : best.theta;
    clf_.set_parameters(theta_);
    grow_lr_ *= o_.sos.grow_restart_lr_factor;
    adam_ = Adam(AdamOptions{grow_lr_}, static_cast<int>(theta_.size()));
    grow_best_area_ = best.check_area;
    stale_ = 0;
    SetRiskLevel(best.boundary_minimum);
    // Where the growth from that model first failed stays in the training set from now on.
    Mat kept(n_, restart_points_.cols() + after_best_.cols());
    kept << restart_points_, after_best_;
    after_best_.resize(n_, 0);
    restart_points_ = TrainingCounterexamples(BelowRiskLevel(kept), model_.problem.s_star,
                                              o_.overlooked_radius, o_.max_train_counterexamples);
    SetCounterexamples(Mat(n_, 0));
  }

  bool growing() const { return growing_; }
  int stale() const { return stale_; }
  int grow_epoch() const { return grow_epoch_; }
  double best_check_area() const { return best_check_area_; }
  int64_t train_points() const { return train_set_.cols(); }
  TrainResult& result() { return result_; }
  const Model& model() const { return model_; }

 private:
  void SetCounterexamples(const Mat& cex) {
    if (o_.sos.grow_from_best && !growing_) last_counterexamples_ = cex;
    const int copies = growing_ ? o_.sos.grow_counterexample_copies : 0;
    Mat kept =
        TrainingCounterexamples(growing_ ? BelowRiskLevel(cex) : cex, model_.problem.s_star,
                                o_.overlooked_radius, o_.max_train_counterexamples / (1 + copies));
    if (copies > 0) kept = WithNeighbours(kept, copies);
    train_set_.resize(n_, learn_set_.cols() + kept.cols() + set_points_.cols() +
                              surface_points_.cols() + restart_points_.cols());
    train_set_ << learn_set_, kept, set_points_, surface_points_, restart_points_;
  }

  // Phase 2's extra training points: grow_set_points uniform in {V <= risk level} (a small set
  // in a large box holds few of the learn set's points), and grow_switching_points of the
  // points the risk counts moved onto the switching surface c = 0 (train/loop/
  // switching_points.h).
  void SetPhaseTwoPoints() {
    const double level = losses_.grow.risk_level();
    if (o_.sos.grow_set_points > 0 && std::isfinite(level)) {
      // Uniform draws in the set's estimated bounding box, those inside kept: a bounded cost
      // (16 draws a point) however small the set is.
      const Box box =
          SublevelBoundingBox(clf_, model_.problem.domain, level, model_.problem.s_star, rng_());
      const int64_t wanted_inside = o_.sos.grow_set_points;
      set_points_ = BelowRiskLevel(SampleBox(box, static_cast<int>(16 * wanted_inside), rng_()));
      if (set_points_.cols() > wanted_inside) set_points_.conservativeResize(n_, wanted_inside);
    }
    const int64_t wanted = o_.sos.grow_switching_points;
    if (wanted <= 0) return;
    const Mat inside = set_points_.cols() > 0 ? set_points_ : BelowRiskLevel(learn_set_);
    const int64_t take = std::min<int64_t>(wanted, inside.cols());
    Mat starts(n_, take);
    for (int64_t i = 0; i < take; ++i) starts.col(i) = inside.col(i * inside.cols() / take);
    SwitchingPointsOptions so;
    so.threads = o_.threads;
    surface_points_ = SwitchingSurfacePoints(loop_, starts, model_.problem.domain, so);
  }

  // Each column of `points` followed by `copies` Gaussian neighbours (standard deviation
  // grow_counterexample_spread times Omega's half-widths, kept in Omega): an isolated
  // counterexample weighs 1 / N in the risk, and the sliver it lies in is often thinner than
  // the training points' spacing.
  Mat WithNeighbours(const Mat& points, int copies) {
    const Box& domain = model_.problem.domain;
    const Vec sigma = o_.sos.grow_counterexample_spread * 0.5 * (domain.hi - domain.lo);
    std::normal_distribution<double> normal;
    Mat out(n_, points.cols() * (1 + copies));
    for (long j = 0, k = 0; j < points.cols(); ++j) {
      out.col(k++) = points.col(j);
      for (int c = 0; c < copies; ++c, ++k)
        for (int i = 0; i < n_; ++i)
          out(i, k) =
              std::clamp(points(i, j) + sigma[i] * normal(rng_), domain.lo[i], domain.hi[i]);
    }
    return out;
  }

  // The columns of `points` the risk counts (V <= its level): the others would only dilute
  // the capped counterexamples with points the loss ignores.
  Mat BelowRiskLevel(const Mat& points) const {
    const double level = losses_.grow.risk_level();
    return std::isfinite(level) ? PointsInSublevelSet(clf_, points, level) : points;
  }

  // The second opinion on a dense-checked model (TrainerOptions::accept); refusals counted.
  bool Accepted(const GridVerificationSummary& d) {
    refuting_.resize(n_, 0);
    if (!o_.accept || o_.accept(model_, d, &refuting_)) return true;
    ++result_.refuted_models;
    return false;
  }

  // A returned model the trainer did not certify (the paper's criterion failed on the dense
  // grid) may still carry a grid ROA claim; on a grid it keeps it only if `prove` proves it,
  // else it counts as unproven and the claim is withdrawn (train/train_and_certify.cc).
  // Beyond two states the refutation of the returned set decides instead. The verdict must
  // have been computed with level_data_ (so `prove` can lower its level).
  void ProveUncertifiedClaim() {
    if (result_.certified || !ClaimOf(result_.certificate).verified || !UsesGrids(o_, n_)) return;
    Proven(result_.certificate);
  }

  // The final say (TrainerOptions::prove), which may lower the level from the kept data.
  bool Proven(GridVerificationSummary& d) {
    const TrainerOptions::LowerLevel lower = [this](double max_rho, GridVerificationSummary& v) {
      dense_.LowerLevel(level_data_, max_rho, v);
    };
    if (!o_.prove || o_.prove(model_, d, lower)) return true;
    ++result_.unproven_models;
    return false;
  }

  // The paper's stop rule met on the check: confirmed on the dense grid (at once without
  // `prove`; with it, only when the phase-1 model is needed as the fallback), then phase 2.
  void MaybeStartGrowing(double check_area, int epoch) {
    std::optional<GridVerificationSummary> d;
    if (!o_.prove) d = dense_.Verify(loop_);
    if (d && ClaimOf(*d).domain_verified && !Accepted(*d)) {
      SetCounterexamples(refuting_);
      return;
    }
    if (d && !ClaimOf(*d).domain_verified) {
      SetCounterexamples(d->counterexamples);
      return;
    }
    found_ = Candidate{check_area, epoch, clf_.parameters()};
    result_.paper_criterion_epoch = epoch;
    found_summary_ = d;
    StartGrowing(check_area);
  }

  void StartGrowing(double check_area) {
    grow_best_area_ = check_area;
    growing_ = true;
    grow_lr_ = o_.sos.grow_lr;
    adam_ = Adam(AdamOptions{grow_lr_}, static_cast<int>(theta_.size()));
  }

  // Phase 2's risk covers {V <= grow_risk_level v_face}, v_face the check's smallest V on the
  // faces of Omega: the largest sublevel set the ROA objective can ask for, whatever level
  // a violation sets (all points when grow_risk_level is 0).
  void SetRiskLevel(double v_face) {
    if (o_.sos.grow_risk_level > 0.0 && v_face > 0.0 && std::isfinite(v_face))
      losses_.grow.set_risk_level(o_.sos.grow_risk_level * v_face);
  }

  bool TryCandidate(const Candidate& c) {
    clf_.set_parameters(c.theta);
    GridVerificationSummary d = dense_.Verify(loop_, &level_data_);
    const double found_area = !found_          ? 0.0
                              : found_summary_ ? ClaimOf(*found_summary_).area
                                               : found_->check_area;
    if (!ClaimOf(d).verified || (found_ && !(ClaimOf(d).area > found_area)) || !Accepted(d) ||
        !Proven(d))
      return false;
    result_.certified = true;
    result_.certificate = d;
    result_.certified_epoch = c.epoch;
    result_.prior_alone = c.prior_alone;
    return true;
  }

  const TrainerOptions& o_;
  Model model_;
  SosClf& clf_;
  const ClosedLoop loop_;
  const int n_;
  const int max_restarts_;  // SosTrainerOptions::grow_restarts, auto resolved
  PhaseLosses losses_;
  const GridVerifier check_, grow_check_, dense_;
  const Mat learn_set_;
  Mat train_set_;
  Mat refuting_;  // states that refuted the last model `accept` turned down
  Vec theta_;
  const Vec initial_theta_;  // the first model's parameters
  Adam adam_;
  std::mt19937_64 rng_;
  GridLevelData level_data_;  // of the dense verdicts of Choose, for `prove`'s lower level
  TrainResult result_;
  // Models whose check-grid ROA beat the best so far, in order (so the last is the best).
  std::vector<Candidate> candidates_;
  // The phase-1 model that met the paper's criterion, and its dense verdict once run.
  std::optional<Candidate> found_;
  std::optional<GridVerificationSummary> found_summary_;
  Mat set_points_;      // phase 2's points in {V <= risk level} (grow_set_points)
  Mat surface_points_;  // phase 2's points on the switching surface (grow_switching_points)
  Mat after_best_;      // counterexamples of the check after the latest best candidate
  Mat restart_points_;  // those of each restart's best, kept to the end (grow_restarts)
  bool last_check_was_best_ = false;
  Mat last_counterexamples_;        // of the last phase-1 check, for grow_from_best's start
  std::optional<Candidate> start_;  // phase 2's start without the criterion (grow_from_best)
  double best_check_area_ = 0.0;    // over all checks: decides candidates
  double grow_best_area_ = 0.0;     // over phase 2 only: decides the plateau
  int stale_ = 0, grow_epoch_ = 0;
  double grow_lr_ = 0.0;  // phase 2's learning rate, lowered at each restart
  bool growing_ = false;
};

}  // namespace

TrainResult Trainer::Train(const Problem& problem,
                           const std::function<void(const EpochRecord&)>& progress,
                           const std::atomic<bool>* cancel) const {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  Mat shape_factor;
  BlockPowersDesign powers;
  Model initial = InitialModel(problem, &shape_factor, &powers);
  SosTrainingRun run(options_, std::move(initial), shape_factor, cancel);
  run.RequireMemory();  // before the epochs, not after them
  TrainResult& result = run.result();
  if (!powers.forms.empty())
    result.prior_powers = StrCat(
        "p = ", options_.sos.prior_power, ", weight ", options_.sos.prior_power_weight, " over ",
        powers.Describe(problem.system->state_names()),
        " (sampled: ", FormatShort(100.0 * powers.volume_fraction),
        " % of Omega, the quadratic prior ", FormatShort(100.0 * powers.start_fraction), " %)");
  else if (options_.sos.prior_power > 0)
    result.prior_powers =
        powers.blocks.size() < 2
            ? "none: the linearisation does not split into blocks"
            : StrCat("none: no blend beat the quadratic prior's ",
                     FormatShort(100.0 * powers.start_fraction), " % of Omega (sampled)");
  run.CheckPriorAlone();
  int epoch = 0;
  for (;; ++epoch) {
    if (cancel && cancel->load()) throw Cancelled();
    EpochRecord rec;
    rec.epoch = epoch;
    run.CheckIfDue(epoch, rec);
    run.MaybeGrowFromBest(epoch);
    run.MaybeRestartGrowth();
    rec.best_area = run.best_check_area();
    rec.train_points = run.train_points();
    // The phase of this epoch's step: the check above may have just started phase 2.
    rec.phase = run.growing() ? TrainingPhase::kGrow : TrainingPhase::kFind;
    // Stop rules, checked before the step so the last check describes the final model.
    result.stop_reason =
        StopReason(options_, run.growing(), run.stale(), run.grow_epoch(), epoch, elapsed());
    if (!result.stop_reason.empty()) {
      rec.elapsed = elapsed();
      result.history.push_back(rec);
      if (progress) progress(rec);
      break;
    }
    if (!run.Step(epoch, rec)) {
      result.stop_reason = "training diverged (non-finite parameters)";
      break;
    }
    rec.stepped = true;
    rec.elapsed = elapsed();
    result.history.push_back(rec);
    if (progress) progress(rec);
  }
  result.epochs = epoch;
  run.Choose();
  result.verify_seconds = result.certificate.seconds;
  result.train_seconds = elapsed() - result.verify_seconds;
  result.model = run.model();
  return std::move(result);
}

}  // namespace lyap
