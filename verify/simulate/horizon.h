#pragma once
// How long to simulate a closed loop so that its trajectories can converge. A certificate
// claims convergence, not a rate: a loop that decays slowly near s* (path following's default
// model takes 140-170 s to reach |s - s*| < 1e-3) is no counterexample, and a fixed 30 s
// horizon reports it as inconclusive. The horizon comes from the slowest mode of the
// closed loop's linearisation at s*, with a margin for what the linearisation misses.
#include <string>

#include "core/control/closed_loop.h"
#include "verify/simulate/simulator.h"

namespace lyap {

struct SimulationHorizonOptions {
  double minimum = 30.0;    // seconds; also the horizon when s* has no decaying linear mode
  double maximum = 3000.0;  // seconds (the refutation's horizon, verify/refute_region.h)
  double margin = 3.0;      // times the linear estimate
  // Samples per trajectory at most: the output interval grows with the horizon, from
  // min_interval, so that the CSV and the figures' memory stay bounded.
  double max_samples = 3000.0;
  double min_interval = 0.01;
};

struct SimulationHorizon {
  double time_limit = 30.0;       // seconds simulated at most (SimulatorOptions::time_limit)
  double output_interval = 0.01;  // seconds between samples (SimulatorOptions::output_interval)
  // The slowest decay rate of the linearisation at s*: min over the eigenvalues of the
  // closed-loop Jacobian of -Re(lambda), 1/s (<= 0 or NaN: no decaying linear mode).
  double slowest_rate = 0.0;
  std::string reason;  // one line: how the horizon was chosen

  // Sets options' time_limit and output_interval to these.
  void ApplyTo(SimulatorOptions& options) const {
    options.time_limit = time_limit;
    options.output_interval = output_interval;
  }
};

// A horizon given by the user: time_limit as is, with the same bounded sampling.
SimulationHorizon GivenSimulationHorizon(double time_limit,
                                         const SimulationHorizonOptions& options = {});

// For trajectories from the columns of `starts` (n x k) that count as converged once
// |s - s*| < convergence_radius: margin times the time the slowest linear mode takes from the
// farthest start to that radius, within [minimum, maximum].
SimulationHorizon ChooseSimulationHorizon(const ClosedLoop& loop, const Mat& starts,
                                          double convergence_radius,
                                          const SimulationHorizonOptions& options = {});

}  // namespace lyap
