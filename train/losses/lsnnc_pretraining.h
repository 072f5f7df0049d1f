#pragma once
// LSNNC's two pre-training stages (Dai et al. 2021; docs/methods.md), before its Lyapunov loss:
//   1. the controller imitates a demonstration law on the training samples,
//        mean |psi(s) - psi(s*) + u* - u_demo(s)|^2   (the output before the clip);
//   2. V regresses the cost-to-go of that controller,
//        mean (V(s) - J(s))^2,  J(s0) = sum_{t < T} dt (|s_t - s*|^2 + |u_t - u*|^2)
//      along the Euler steps s_{t+1} = s_t + dt s'(s_t) of the closed loop, over the starts
//      whose T steps stay in Omega (the others have no cost-to-go in the domain and are left out).
// Both with exact gradients (FD-tested in tests/train/baselines_test.cc).
#include "core/clf/network_clf.h"
#include "core/control/network_controller.h"
#include "core/systems/problem.h"
#include "train/losses/lsnnc_loss.h"

namespace lyap {

// Stage 1's targets u_demo at the columns of samples (LsnncOptions::demonstration): the
// clipped LQR law (Q = I, R = I), or on the pendulum the energy-shaping law outside the
// largest LQR ellipse inside Omega. Throws InputError for energy_shaping on another system.
Mat Demonstration(const Problem& problem, const LsnncOptions& options, const Mat& samples);

// Stage 1's loss; gradient (when non-null): d loss / d the controller's parameters. targets:
// u_demo at the columns of points (m x N).
double ImitationLoss(const NetworkController& controller, const Problem& problem, const Mat& points,
                     const Mat& targets, Vec* gradient);

// J at the columns of starts for the closed loop of `controller` (V is not used by it; clf
// only completes the loop), NaN where a trajectory leaves Omega or stops being finite.
Vec CostToGo(const Problem& problem, const Clf& clf, const Controller& controller,
             const Mat& starts, double dt, int horizon);

// Stage 2's loss on the points with a finite target; gradient: d loss / d V's parameters.
double CostToGoLoss(const NetworkClf& clf, const Mat& points, const Vec& targets, Vec* gradient);

}  // namespace lyap
