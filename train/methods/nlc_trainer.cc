#include "train/methods/nlc_trainer.h"

#include "core/base/error.h"
#include "core/clf/network_clf.h"
#include "core/math/riccati.h"
#include "train/loop/baseline_loop.h"
#include "train/loop/initial_controller.h"
#include "train/losses/nlc_loss.h"

namespace lyap {

TrainResult TrainNlc(const Problem& problem, const TrainerOptions& options,
                     const std::function<void(const EpochRecord&)>& progress,
                     const std::atomic<bool>* cancel) {
  options.Validate();
  const int n = problem.n(), m = problem.m();
  const InitialControllerKind& kind = FindInitialControllerKind(options.controller);
  if (!kind.make_gain)
    throw InputError("nlc/ulc train an LQR-type controller: option controller must be one of " +
                     InitialControllerNames(/*gain_laws_only=*/true) + ", is " + kind.name);
  std::unique_ptr<GainController> controller = kind.make_gain(problem);
  NetworkClf clf(
      Mlp::Random(n, {options.nlc.hidden}, 1, Activation::kTanh, Activation::kTanh, options.seed));
  NlcLossOptions loss_options = options.nlc.loss;
  if (!options.shaping) loss_options.w_tune = 0.0;
  const NlcLoss loss(loss_options, problem);
  const int P = clf.num_parameters();

  BaselineLearner learner;
  // With a fixed gain the learner's parameters are V's alone.
  const int gains = options.nlc.train_gain ? m * n : 0;
  learner.parameters = [&] {
    Vec theta(P + gains);
    theta.head(P) = clf.parameters();
    if (gains > 0) theta.tail(gains) = Eigen::Map<const Vec>(controller->K().data(), gains);
    return theta;
  };
  learner.set_parameters = [&](const Vec& theta) {
    clf.set_parameters(theta.head(P));
    if (gains > 0) controller->set_K(Eigen::Map<const Mat>(theta.tail(gains).data(), m, n));
  };
  learner.loss = [&](const Mat& points, Vec* gradient) {
    const NlcLossTerms t = loss.Evaluate(clf, *controller, points, gradient);
    if (gradient && gains == 0) gradient->conservativeResize(P);
    return BaselineLossTerms{t.total, t.risk, t.tune, t.origin + t.grad_samples,
                             t.fraction_vdot_active};
  };
  learner.model = [&] { return Model(problem, clf.Clone(), controller->Clone()); };
  return RunBaselineLoop(problem, options, learner, progress, cancel);
}

}  // namespace lyap
