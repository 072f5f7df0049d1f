#include "train/trainer.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>

#include "core/error.h"
#include "train/adam.h"
#include "train/clf_loss.h"

namespace lyap {

Trainer::Trainer(TrainerOptions options) : options_(std::move(options)) { options_.Validate(); }

Model Trainer::InitialModel(const Problem& problem) const {
  const int m = problem.m();
  ClfControllerOptions c;
  c.q1 = Vec::Constant(m, options_.q1);
  c.q2 = Vec::Constant(m, options_.q2);
  c.epsilon = options_.epsilon;
  return Model(problem,
               std::make_unique<SosClf>(SosClf::Random(options_.network, problem.s_star, options_.seed)),
               std::make_unique<ClfBoundedController>(c, problem.input_bounds, problem.u_star));
}

namespace {

Mat GridPoints(const Box& box, double spacing) {
  const Grid grid(box, spacing, int64_t(1) << 26);
  Mat points(box.dim(), grid.size());
  for (int64_t i = 0; i < grid.size(); ++i) grid.Point(i, points.col(i).data());
  return points;
}

// An even subsample of at most `cap` columns.
Mat Subsample(const Mat& points, int64_t cap) {
  const int64_t k = points.cols();
  if (k <= cap) return points;
  Mat out(points.rows(), cap);
  for (int64_t i = 0; i < cap; ++i) out.col(i) = points.col(i * k / cap);
  return out;
}

struct Candidate {
  double check_area;
  int epoch;
  Vec theta;
};

}  // namespace

TrainResult Trainer::Train(const Problem& problem,
                           const std::function<void(const EpochRecord&)>& progress,
                           const std::atomic<bool>* cancel) const {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };

  Model model = InitialModel(problem);
  auto& clf = static_cast<SosClf&>(*model.clf);
  const ClosedLoop loop = model.closed_loop();
  ClfLossOptions loss_options = options_.loss;
  loss_options.threads = options_.threads;
  const ClfLoss loss(loss_options, model.problem);

  GridVerifierOptions check_options;
  check_options.spacing = options_.check_spacing;
  check_options.threads = options_.threads;
  check_options.max_counterexamples = options_.max_train_counterexamples;
  const GridVerifier check(check_options);
  GridVerifierOptions dense_options = check_options;
  dense_options.spacing = options_.verify_spacing;
  const GridVerifier dense(dense_options);

  const Mat learn_grid = GridPoints(problem.domain, options_.learn_spacing);
  Mat counterexamples(problem.n(), 0);
  Mat train_set = learn_grid;
  auto set_counterexamples = [&](const Mat& cex) {
    counterexamples = Subsample(cex, options_.max_train_counterexamples);
    train_set.resize(problem.n(), learn_grid.cols() + counterexamples.cols());
    train_set << learn_grid, counterexamples;
  };

  Vec theta = clf.parameters();
  Adam adam(AdamOptions{options_.lr}, static_cast<int>(theta.size()));
  std::mt19937_64 rng(options_.seed ^ 0x9e3779b97f4a7c15ull);

  TrainResult result;
  std::optional<Vec> certified_theta;  // phase-1 model that passed the dense grid
  GridVerificationSummary certified_summary;
  int certified_epoch = -1;
  std::vector<Candidate> candidates;
  double best_check_area = 0.0;
  int stale = 0, grow_epoch = 0;
  bool growing = false;

  int epoch = 0;
  for (;; ++epoch) {
    if (cancel && cancel->load()) throw TrainingCancelled();
    EpochRecord rec;
    rec.epoch = epoch;
    rec.phase = growing ? "grow" : "find";
    const int every = growing ? options_.grow_verify_every : options_.verify_every;
    if ((growing ? grow_epoch : epoch) % every == 0) {
      const GridVerificationSummary s = check.Verify(loop);
      rec.checked = true;
      rec.check_violations = s.violations;
      rec.check_rho = s.rho;
      rec.check_area = s.roa_area;
      set_counterexamples(s.counterexamples);
      if (!growing) {
        if (s.verified) {
          const GridVerificationSummary d = dense.Verify(loop);
          if (d.verified) {
            certified_theta = clf.parameters();
            certified_summary = d;
            certified_epoch = epoch;
            best_check_area = s.roa_area;
            growing = true;
            adam = Adam(AdamOptions{options_.grow_lr}, static_cast<int>(theta.size()));
          } else {
            set_counterexamples(d.counterexamples);
          }
        }
      } else if (s.verified && s.roa_area > best_check_area * (1.0 + options_.min_improvement)) {
        best_check_area = s.roa_area;
        candidates.push_back({s.roa_area, epoch, clf.parameters()});
        stale = 0;
      } else {
        ++stale;
      }
    }
    rec.best_area = growing ? best_check_area : 0.0;
    rec.train_points = train_set.cols();

    // Stop rules, checked before the step so the last check describes the final model.
    if (growing && (stale >= options_.patience || grow_epoch >= options_.grow_epochs)) {
      result.stop_reason = stale >= options_.patience ? "ROA plateau" : "grow_epochs reached";
      rec.elapsed = elapsed();
      result.history.push_back(rec);
      if (progress) progress(rec);
      break;
    }
    if (!growing && epoch >= options_.max_epochs) {
      result.stop_reason = "max_epochs reached without a certificate";
      break;
    }
    if (elapsed() > options_.max_seconds) {
      result.stop_reason = "max_seconds reached";
      break;
    }

    // One epoch of Adam.
    Vec gradient;
    if (options_.batch_size == 0 || options_.batch_size >= train_set.cols()) {
      rec.loss = loss.Evaluate(clf, *model.controller, train_set, &gradient);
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
        const LossTerms t = loss.Evaluate(clf, *model.controller, batch, &gradient);
        adam.Step(gradient, theta);
        clf.set_parameters(theta);
        sum.total += t.total, sum.lyapunov += t.lyapunov, sum.clip += t.clip, sum.shape += t.shape;
        sum.fraction_above_margin += t.fraction_above_margin;
        ++batches;
      }
      rec.loss = sum;
      rec.loss.total /= batches, rec.loss.lyapunov /= batches, rec.loss.clip /= batches;
      rec.loss.shape /= batches, rec.loss.fraction_above_margin /= batches;
    }
    if (!theta.allFinite()) {
      result.stop_reason = "training diverged (non-finite parameters)";
      break;
    }
    if (growing) ++grow_epoch;
    rec.elapsed = elapsed();
    result.history.push_back(rec);
    if (progress) progress(rec);
  }
  result.epochs = epoch;

  // Confirm the best phase-2 candidates on the dense grid, best first.
  GridVerificationSummary final_summary;
  bool have_final = false;
  int tried = 0;
  for (auto it = candidates.rbegin(); it != candidates.rend() && tried < options_.dense_confirmations;
       ++it, ++tried) {
    clf.set_parameters(it->theta);
    const GridVerificationSummary d = dense.Verify(loop);
    if (d.verified && d.roa_area > certified_summary.roa_area) {
      final_summary = d;
      certified_epoch = it->epoch;
      have_final = true;
      break;
    }
  }
  if (!have_final && certified_theta) {
    clf.set_parameters(*certified_theta);
    final_summary = certified_summary;
    have_final = true;
  }
  if (have_final) {
    result.certified = true;
    result.certificate = final_summary;
    result.certified_epoch = certified_epoch;
  } else {
    // Uncertified: report the dense verdict of the last model.
    result.certificate = dense.Verify(loop);
  }
  result.verify_seconds = result.certificate.seconds;
  result.train_seconds = elapsed() - result.verify_seconds;
  result.model = model;
  return result;
}

}  // namespace lyap
