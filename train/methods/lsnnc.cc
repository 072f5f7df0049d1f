#include "train/methods/lsnnc.h"

#include <cmath>

#include "core/base/error.h"
#include "core/clf/network_clf.h"
#include "core/control/network_controller.h"
#include "train/loop/baseline_loop.h"
#include "train/losses/lsnnc_loss.h"
#include "train/losses/lsnnc_pretraining.h"
#include "train/optim/adam.h"
#include "verify/grid/initial_states.h"

namespace lyap {

namespace {

// R's start: I, then e_i + e_{i+1} and e_i - e_{i+1} in turn (cyclic), so that |R ds|_1 is a
// norm from the start (4 x 2: the rows (1, 0), (0, 1), (1, 1), (1, -1)); empty: R = I, fixed.
Mat InitialL1Matrix(const LsnncOptions& o, int n) {
  if (!o.learn_l1_matrix) return Mat();
  const int rows = n + o.l1_extra_rows;
  Mat R = Mat::Zero(rows, n);
  for (int i = 0; i < rows; ++i) {
    if (i < n) {
      R(i, i) = 1.0;
      continue;
    }
    const int k = i - n, j = (k / 2) % n;
    R(i, j) = 1.0;
    R(i, (j + 1) % n) += k % 2 == 0 ? 1.0 : -1.0;
  }
  return R;
}

// Adam steps of `loss` (value and gradient of the parameters) from `theta`. Throws InputError
// when the loss stops being finite, as the dynamics fit does (the learning rate is too high).
template <typename Loss>
Vec Minimise(const Loss& loss, Vec theta, int iterations, double lr, const char* stage) {
  Adam adam(AdamOptions{lr}, static_cast<int>(theta.size()));
  Vec gradient;
  for (int i = 0; i < iterations; ++i) {
    const double value = loss(theta, &gradient);
    if (!std::isfinite(value) || !gradient.allFinite())
      throw InputError(StrCat("lsnnc pre-training (", stage, ") diverged at step ", i, " (loss ",
                              value, "); lower lr"));
    adam.Step(gradient, theta);
  }
  return theta;
}

// The two pre-training stages (train/losses/lsnnc_pretraining.h) on the training samples.
void Pretrain(const Problem& problem, const TrainerOptions& options, NetworkClf& clf,
              NetworkController& controller) {
  const LsnncOptions& o = options.lsnnc;
  const Mat samples =
      SampleBox(problem.domain, static_cast<int>(options.baseline.samples), options.seed);
  // 1. The controller imitates the demonstration.
  const Mat targets = Demonstration(problem, o, samples);
  controller.set_parameters(Minimise(
      [&](const Vec& theta, Vec* g) {
        NetworkController c = controller;
        c.set_parameters(theta);
        return ImitationLoss(c, problem, samples, targets, g);
      },
      controller.parameters(), o.pretrain_iterations, options.lr, "imitation"));
  // 2. V regresses that controller's cost-to-go.
  const double dt = o.dt > 0.0 ? o.dt : 0.01;
  const Vec J = CostToGo(problem, clf, controller, samples, dt, o.pretrain_horizon);
  clf.set_parameters(Minimise(
      [&](const Vec& theta, Vec* g) {
        NetworkClf v = clf;
        v.set_parameters(theta);
        return CostToGoLoss(v, samples, J, g);
      },
      clf.parameters(), o.pretrain_iterations, options.lr, "cost-to-go"));
}

}  // namespace

TrainResult TrainLsnnc(const Problem& problem, const TrainerOptions& options,
                       const std::function<void(const EpochRecord&)>& progress,
                       const std::atomic<bool>* cancel) {
  options.Validate();
  const LsnncOptions& o = options.lsnnc;
  const int n = problem.n(), m = problem.m();
  NetworkClf clf(Mlp::Random(n, o.hidden, 1, o.activation, Activation::kIdentity, options.seed),
                 /*subtract_at_equilibrium=*/true, o.lambda, problem.s_star, InitialL1Matrix(o, n));
  NetworkController controller(
      Mlp::Random(n, o.controller_hidden, m, o.activation, Activation::kIdentity, options.seed + 1),
      problem.input_bounds, problem.s_star, problem.u_star);
  if (o.pretrain_iterations > 0) Pretrain(problem, options, clf, controller);
  const LsnncLoss loss(o, problem);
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
