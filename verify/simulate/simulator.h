#pragma once
// Closed-loop simulation of a model with SUNDIALS CVODE, the controller as certified.
//
// The stiff part: the damping term -q1 tanh(q2 c), q2 = 1000, has gains ~ q1 q2 in a band
// |c| <~ 1e-3 around c = g^T grad V = 0, so CVODE runs BDF with Newton's iteration on the exact
// (automatic-differentiation) Jacobian, refreshed every step.
//
// The saturation: clip and tanh are continuous, but for one input the CLF controller's
// clipped u1 = -a c/(c^2 + eps) swings between its bounds across c = 0 inside |c| < sqrt(eps)
// (1e-6) wherever a != 0: a jump no step size can resolve (the integrator stalls there, at
// steps of 1e-11). So the simulator treats the loop as the discontinuous ODE it is
// (Controller::HasSwitchingSurface): it integrates the law of the side it is on, extended
// smoothly across c = 0, finds the crossing by CVODE's root finding, and restarts there
// either on the other side or, when both sides' fields push onto c = 0, sliding along it
// with Filippov's convex combination (the limit of the implemented law as the layer's
// width, ~eps/|a|, goes to 0); it leaves the surface when one side's field turns away.
// Several inputs: the CLF law is continuous except on the set c = 0 (codimension m), where its
// limit depends on the direction c comes from (Controller::HasSwitchingSet). Once |c| falls
// to a small radius the simulator tests whether c = 0 attracts from every direction and the
// equivalent control (the input that keeps c' = 0) lies in the box those limits span; if so
// it slides on the set with that input, V' = a there, until one of those conditions fails.
// Every restart is counted; too many (chattering) and too many steps are reported as a solver
// failure, never a hang. Other controllers are continuous and integrated as they are.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/control/closed_loop.h"

namespace lyap {

struct SimulatorOptions {
  // CVODE's relative and absolute tolerances (scalar; states are O(1) in the built-ins).
  double relative_tolerance = 1e-8;
  double absolute_tolerance = 1e-10;
  // Stop and report "time_limit" at this time (s).
  double time_limit = 30.0;
  // Stop and report "converged" when |s - s*| (Euclidean) falls below this radius.
  double convergence_radius = 1e-3;
  // Samples of the trajectory (what the CSV holds and the V check sees) every this many
  // seconds, plus the start and the end.
  double output_interval = 0.01;
  // Keep every sample in Trajectory::samples (the CSV's rows), or only the start and the
  // latest: the V check and the summary see every sample either way, and a long horizon then
  // costs no memory (the refutation's 100 trajectories of up to 3000 s, a sample of about
  // 230 bytes every 0.01 s, would hold up to 7 GB).
  bool keep_samples = true;
  // CVODE internal steps allowed per output interval before "solver_failure".
  int64_t max_steps = 200000;
  // A trajectory that ends in "solver_failure" is integrated again from its start with both
  // tolerances 100 times tighter (the relative one at least 1e-14), up to this many times:
  // on the quadrotor's block-power model CVODE failed on 4 of 300 starts at 1e-8 / 1e-10
  // and on none of them at 1e-10 / 1e-12 (docs/simulation.md). 0: no retry.
  int solver_failure_retries = 1;
  // Several inputs: the CLF law's limit at c = g^T grad V = 0 depends on the direction of c
  // (Controller::HasSwitchingSet), so once |c| falls to this radius under the law the
  // simulator tests whether the trajectory slides on c = 0 and, if so, follows it there with
  // the equivalent control (docs/simulation.md). Near sqrt(epsilon) = 1e-6 of the default law,
  // inside which the law is smooth again.
  double switching_set_radius = 1e-6;
  // Restarts at a switching surface or set allowed per trajectory before "solver_failure".
  int64_t max_mode_switches = 10000;
  // V counts as decreasing while V(t_k+1) <= V(t_k) + tol * max(V(s0), 1e-12) at the samples:
  // room for the integrator's error (relative_tolerance) and nothing more.
  double v_increase_tolerance = 1e-6;
  // Stop and report "wall_clock_limit" once a trajectory has taken this many seconds of
  // computing (checked at every output sample): a stiff or chattering closed loop cannot hold
  // a run up for ever. Such a trajectory is unfinished, not a counterexample.
  double max_wall_seconds = 60.0;
  // Stop a whole run (SimulateModel, over all its chunks) once it has taken this many seconds
  // of wall clock: the trajectories in flight end as "wall_clock_limit" and no more are
  // started. What was simulated is reported, and the rest is named as not simulated.
  double max_run_seconds = 600.0;
  // OpenMP threads for SimulateMany (0 = all).
  int threads = 0;
  // When non-null and raised, SimulateMany starts no further trajectory and throws
  // lyap::Cancelled once those in flight end (SIGINT in `lyap simulate`).
  const std::atomic<bool>* cancel = nullptr;

  // Throws InputError on a non-positive or non-finite setting.
  void Validate() const;
};

enum class TrajectoryOutcome {
  kConverged,
  kLeftDomain,
  kTimeLimit,
  kSolverFailure,
  kWallClockLimit
};
std::string ToString(TrajectoryOutcome outcome);

struct TrajectorySample {
  double t = 0.0;
  StateBuffer s;
  InputBuffer u;
  double V = 0.0;
  double V_dot = 0.0;
};

struct Trajectory {
  Vec start;
  // Start, every output_interval, end (SimulatorOptions::keep_samples false: start and end).
  std::vector<TrajectorySample> samples;
  // Samples recorded; `samples` may hold only the first and last of them (SimulateModel
  // trims the trajectories of a large run, whose samples went to trajectories.csv).
  int64_t sample_count = 0;
  TrajectoryOutcome outcome = TrajectoryOutcome::kSolverFailure;
  bool converged() const { return outcome == TrajectoryOutcome::kConverged; }
  double end_time = 0.0;
  double final_distance = 0.0;   // |s(end) - s*|
  double time_to_converge = -1;  // end_time when converged, else -1
  bool v_decreasing = true;      // see SimulatorOptions::v_increase_tolerance
  double max_v_increase = 0.0;   // largest V(t_k+1) - V(t_k) over the samples (>= 0)
  double max_abs_u = 0.0;        // over the samples, all inputs
  int64_t steps = 0;             // CVODE internal steps
  int64_t rhs_evaluations = 0;
  int64_t mode_switches = 0;    // arrivals at and departures from the switching surface
  int64_t sliding_entries = 0;  // of which entries into sliding along it
  std::string message;          // CVODE's error for a solver failure
  int retries = 0;              // integrations again after a solver failure (the last one kept)
};

// How a batch of trajectories is run: a wall-clock deadline for all of them (trajectories
// in flight then end as "wall_clock_limit") and a callback after each one (from the thread
// that ran it, one call at a time).
struct SimulationBatch {
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
  std::function<void()> trajectory_done;
};

class Simulator {
 public:
  explicit Simulator(SimulatorOptions options = {});
  const SimulatorOptions& options() const { return options_; }

  // One trajectory from s0 (n entries). Throws InputError if s0 is not finite or not inside
  // the domain. V and V' in the samples are along the field integrated (in sliding, the
  // Filippov field, where V' = a).
  Trajectory Simulate(const ClosedLoop& loop, const Vec& s0) const;
  // One trajectory per column of `starts` (n x N), in parallel, within max_run_seconds of the
  // call (and the batch's deadline); the results do not depend on the thread count.
  std::vector<Trajectory> SimulateMany(const ClosedLoop& loop, const Mat& starts,
                                       const SimulationBatch& batch = {}) const;
  // Throws InputError, naming the first bad column (from 1), unless `starts` has n rows of
  // finite points of the domain.
  static void CheckStarts(const Problem& problem, const Mat& starts);

 private:
  Trajectory Simulate(const ClosedLoop& loop, const Vec& s0,
                      std::chrono::steady_clock::time_point deadline) const;
  // One integration with `options` (options_ or tighter tolerances).
  Trajectory Integrate(const ClosedLoop& loop, const Vec& s0,
                       std::chrono::steady_clock::time_point deadline,
                       const SimulatorOptions& options) const;

  SimulatorOptions options_;
};

}  // namespace lyap
