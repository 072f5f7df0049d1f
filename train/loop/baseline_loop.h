#pragma once
// The training loop the baselines share (NLC, ULC, LSNNC; docs/methods.md): uniform samples
// plus the counterexamples found, Adam on the learner's flat parameters, and every
// baseline_verify_every epochs the check grid as the falsifier, with the method's overlooked
// ball. Each check adds baseline_counterexamples_per_check of its counterexamples (those of the
// dense grid when it refutes a passing check), the oldest dropped past the cap. It stops, like
// NLC, at the first model valid outside the ball on the whole domain that the dense grid
// confirms; an attempt that reaches baseline_max_epochs is followed, up to baseline_attempts,
// by one from the same initialisation with the counterexamples kept; max_seconds ends it all.
// No ROA growth.
#include <atomic>
#include <functional>

#include "train/loop/trainer.h"

namespace lyap {

struct BaselineLossTerms {
  double total = 0.0;
  double risk = 0.0;             // the Lyapunov-condition terms (history.csv: loss_lyapunov)
  double tune = 0.0;             // a shaping/tuning term (loss_shape)
  double origin = 0.0;           // terms at s* (loss_clip)
  double fraction_active = 0.0;  // share of points where the V' term is active
};

// What the loop trains: flat parameters, the loss on points with its exact gradient, and
// the model the current parameters stand for.
struct BaselineLearner {
  std::function<Vec()> parameters;
  std::function<void(const Vec&)> set_parameters;
  std::function<BaselineLossTerms(const Mat& points, Vec* gradient)> loss;
  std::function<Model()> model;
};

TrainResult RunBaselineLoop(const Problem& problem, const TrainerOptions& options,
                            const BaselineLearner& learner,
                            const std::function<void(const EpochRecord&)>& progress,
                            const std::atomic<bool>* cancel);

}  // namespace lyap
