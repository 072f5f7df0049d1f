#pragma once
// The LSNNC baseline's loss (after Dai et al. 2021, in continuous time): ReLU networks
//   V(s) = phi(s) - phi(s*) + lambda |s - s*|_1,  u = clip(psi(s) - psi(s*) + u*, u_min, u_max),
// trained on the hinge violations of the two conditions lyap then verifies,
//   mean( relu(V' + decay V) + relu(positivity |s - s*|_1 - V) ),
// with the exact gradient with respect to both networks' weights (reverse mode through
// V, grad V and the unclipped inputs).
#include "core/clf/network_clf.h"
#include "core/control/network_controller.h"
#include "core/nn/activation.h"
#include "core/systems/problem.h"

namespace lyap {

struct LsnncOptions {
  int width = 16;  // two hidden ReLU layers of this width, for V and for the controller
  // Their activation: relu, or leaky_relu (slope 0.1 below 0, LSNNC's code).
  Activation activation = Activation::kRelu;
  double lambda = 0.1;       // weight of |s - s*|_1 in V (R = I)
  double decay = 0.01;       // V' <= -decay V
  double positivity = 0.01;  // V >= positivity |s - s*|_1
};

struct LsnncLossTerms {
  double total = 0.0;
  double decrease = 0.0;         // mean relu(V' + decay V)
  double positive = 0.0;         // mean relu(positivity |ds|_1 - V)
  double fraction_active = 0.0;  // share of points with V' + decay V > 0
};

class LsnncLoss {
 public:
  LsnncLoss(LsnncOptions options, const Problem& problem);
  // gradient: d loss / d [V's parameters; the controller's parameters].
  LsnncLossTerms Evaluate(const NetworkClf& clf, const NetworkController& controller,
                          const Mat& points, Vec* gradient) const;

 private:
  LsnncOptions options_;
  const Problem& problem_;
};

}  // namespace lyap
