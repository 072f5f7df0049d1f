#include "train/methods/lsnnc.h"

#include "core/clf/network_clf.h"
#include "core/control/network_controller.h"
#include "train/loop/baseline_loop.h"
#include "train/losses/lsnnc_loss.h"

namespace lyap {

TrainResult TrainLsnnc(const Problem& problem, const TrainerOptions& options,
                       const std::function<void(const EpochRecord&)>& progress,
                       const std::atomic<bool>* cancel) {
  options.Validate();
  const int n = problem.n(), m = problem.m(), w = options.lsnnc.width;
  NetworkClf clf(
      Mlp::Random(n, {w, w}, 1, options.lsnnc.activation, Activation::kIdentity, options.seed),
      /*subtract_at_equilibrium=*/true, options.lsnnc.lambda, problem.s_star);
  NetworkController controller(
      Mlp::Random(n, {w, w}, m, options.lsnnc.activation, Activation::kIdentity, options.seed + 1),
      problem.input_bounds, problem.s_star, problem.u_star);
  const LsnncLoss loss(options.lsnnc, problem);
  const int P = clf.num_parameters(), Q = controller.num_parameters();

  BaselineLearner learner;
  learner.parameters = [&] {
    Vec theta(P + Q);
    theta << clf.parameters(), controller.parameters();
    return theta;
  };
  learner.set_parameters = [&](const Vec& theta) {
    clf.set_parameters(theta.head(P));
    controller.set_parameters(theta.tail(Q));
  };
  learner.loss = [&](const Mat& points, Vec* gradient) {
    const LsnncLossTerms t = loss.Evaluate(clf, controller, points, gradient);
    return BaselineLossTerms{t.total, t.decrease, 0.0, t.positive, t.fraction_active};
  };
  learner.model = [&] { return Model(problem, clf.Clone(), controller.Clone()); };
  return RunBaselineLoop(problem, options, learner, progress, cancel);
}

}  // namespace lyap
