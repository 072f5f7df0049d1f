#pragma once
// The LSNNC baseline's loss (Dai et al. 2021; docs/methods.md): (leaky) ReLU networks
//   V(s) = phi(s) - phi(s*) + lambda |R (s - s*)|_1,  u = clip(psi(s) - psi(s*) + u*, u_min,
//   u_max),
// trained on the hinge violations of the two conditions the method verifies,
//   mean( relu(decrease) + relu(positivity |R (s - s*)|_1 - V) ),
// where decrease is, in discrete time (dt > 0, the original: the explicit Euler step
// s+ = s + dt s'), V(s+) - V(s) + decay V(s), and in continuous time (dt = 0, lyap's variant
// lsnnc-ct) V' + decay V. Exact gradients with respect to both networks' weights and R
// (reverse mode through V, grad V and the unclipped inputs).
#include <string>
#include <vector>

#include "core/clf/network_clf.h"
#include "core/control/network_controller.h"
#include "core/nn/activation.h"
#include "core/systems/problem.h"

namespace lyap {

struct LsnncOptions {
  std::vector<int> hidden = {16, 16};             // phi's hidden layers (V)
  std::vector<int> controller_hidden = {16, 16};  // psi's hidden layers (the controller)
  // Their activation: relu, or leaky_relu (slope 0.1 below 0, the original's).
  Activation activation = Activation::kRelu;
  double lambda = 0.1;  // weight of |R (s - s*)|_1 in V
  // R: fixed at I, or learned with the networks from [I; e_1 + e_2; e_1 - e_2; ...], with
  // l1_extra_rows rows below I (the original: 4 x 2, two extra rows).
  bool learn_l1_matrix = false;
  int l1_extra_rows = 0;
  // 0: continuous time, V' <= -decay V. > 0: the step of the discrete-time condition
  // V(s + dt s') - V(s) <= -decay V(s), decay then per step.
  double dt = 0.0;
  double decay = 0.01;
  double positivity = 0.01;  // V >= positivity |R (s - s*)|_1
  // The original's two pre-training stages, Adam steps each (0: none): psi imitates the
  // clipped LQR law (Q = I, R = I), then V regresses the cost-to-go of that controller
  // (train/losses/lsnnc_pretraining.h).
  int pretrain_iterations = 0;
  // Euler steps of dt (0.01 s when dt = 0) over which the cost-to-go is summed.
  int pretrain_horizon = 500;
  // The law stage 1 imitates: "lqr", the clipped LQR law on all of Omega, or
  // "energy_shaping" (the pendulum only, as in the original's pendulum demonstrations): the
  // clipped LQR law inside the largest LQR ellipse {ds^T P ds <= rho} that fits Omega, and
  // outside it the energy-pumping law clip(D omega - energy_gain omega (E - E*)), E - E* =
  // m l^2 omega^2 / 2 + m g l (cos theta - 1), which drives the energy to the upright's.
  std::string demonstration = "lqr";
  double energy_gain = 1.0;
};

struct LsnncLossTerms {
  double total = 0.0;
  double decrease = 0.0;         // mean relu(decrease)
  double positive = 0.0;         // mean relu(positivity |R ds|_1 - V)
  double fraction_active = 0.0;  // share of points with decrease > 0
};

class LsnncLoss {
 public:
  LsnncLoss(LsnncOptions options, const Problem& problem);
  // gradient: d loss / d [V's parameters (phi, then R); the controller's parameters].
  LsnncLossTerms Evaluate(const NetworkClf& clf, const NetworkController& controller,
                          const Mat& points, Vec* gradient) const;

 private:
  LsnncOptions options_;
  const Problem& problem_;
};

}  // namespace lyap
