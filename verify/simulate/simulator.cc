#include "verify/simulate/simulator.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <omp.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

#include "core/base/error.h"
#include "core/base/threads.h"

namespace lyap {

void SimulatorOptions::Validate() const {
  auto positive = [](const char* name, double x) {
    if (!std::isfinite(x) || !(x > 0.0))
      throw InputError(StrCat("simulator: ", name, " = ", x, " must be positive and finite"));
  };
  positive("relative_tolerance", relative_tolerance);
  positive("absolute_tolerance", absolute_tolerance);
  positive("time_limit", time_limit);
  positive("convergence_radius", convergence_radius);
  positive("output_interval", output_interval);
  positive("v_increase_tolerance", v_increase_tolerance);
  positive("max_wall_seconds", max_wall_seconds);
  positive("max_run_seconds", max_run_seconds);
  positive("switching_set_radius", switching_set_radius);
  // Looser tolerances make the integrator's error large enough to pass for V rising (a
  // contradiction) or to hide it; tighter ones than double can hold stall CVODE.
  if (relative_tolerance < 1e-14 || relative_tolerance > 1e-3 || absolute_tolerance > 1e-3)
    throw InputError(
        StrCat("simulator: relative_tolerance = ", relative_tolerance,
               " must be in [1e-14, 1e-3] and absolute_tolerance = ", absolute_tolerance,
               " at most 1e-3: a looser integration cannot tell V rising from "
               "integration error"));
  if (max_steps < 1)
    throw InputError(StrCat("simulator: max_steps = ", max_steps, " must be >= 1"));
  if (solver_failure_retries < 0 || solver_failure_retries > 5)
    throw InputError(StrCat("simulator: solver_failure_retries = ", solver_failure_retries,
                            " must be in [0, 5]"));
  ValidateThreads(threads, "simulator");
}

std::string ToString(TrajectoryOutcome outcome) {
  switch (outcome) {
    case TrajectoryOutcome::kConverged:
      return "converged";
    case TrajectoryOutcome::kLeftDomain:
      return "left_domain";
    case TrajectoryOutcome::kTimeLimit:
      return "time_limit";
    case TrajectoryOutcome::kSolverFailure:
      return "solver_failure";
    case TrajectoryOutcome::kWallClockLimit:
      return "wall_clock_limit";
  }
  return "unknown";
}

namespace {

// Sliding modes (Callbacks::mode); the other modes are 0 (the law as implemented) and +-1 (a
// side law of a controller with a switching surface, one input).
constexpr int kSliding = 2;       // on the surface c = 0 of one input, Filippov's combination
constexpr int kSlidingOnSet = 3;  // on the set c = 0 of several inputs, the equivalent control
// Rate (1/s) at which the equivalent control pulls c back to 0 against the integration's drift.
constexpr double kSetRelaxation = 100.0;

// What CVODE's callbacks see.
struct Callbacks {
  const ClosedLoop* loop = nullptr;
  ClosedLoop::Workspace ws;
  ClosedLoop::SurfaceTerms surface;
  ClosedLoop::SwitchingTerms set;
  int mode = 0;
  double radius_squared = 0.0;
  // Several inputs with a switching set: the capture radius squared (0: no such set), and
  // the sign of a when sliding on it began.
  double set_radius_squared = 0.0;
  double a_sign = 0.0;
  std::string error;  // CVODE's last error message, or ours
};

// c's rates on the set c = 0 of several inputs, c' = drift + M u_tilde (drift = dc/ds f_tilde,
// M = dc/ds g), and the equivalent control u_eq: c' = -kSetRelaxation c (0 on the set).
struct SetRates {
  InputSquareBuffer M;
  InputBuffer u_eq;
};
SetRates RatesOnSet(const ClosedLoop::SwitchingTerms& t) {
  SetRates r;
  r.M.noalias() = t.dc_ds * t.g;
  InputBuffer target(t.c.size());
  target.noalias() = -(t.dc_ds * t.f_tilde);
  target -= kSetRelaxation * t.c;
  r.u_eq = r.M.partialPivLu().solve(target);
  return r;
}

// The conditions for sliding on c = 0 with several inputs, as margins that are positive
// while they hold (2m + 2 entries): u_eq inside the box of the law's limits (2m: u_eq_i - lo_i,
// hi_i - u_eq_i); the set attracting, |c| falling under the limit law from every orthant of
// directions (one: -max over sign patterns sigma and i of sigma_i (M (u_lim(sigma) - u_eq))_i,
// M the rate matrix; for a direction d with signs sigma, d . M (u_lim - u_eq) is d/dt |c|^2 / 2
// over |c|, negative for every d of the orthant exactly when each term is); and a keeping the
// sign it had when sliding began (one: a_sign a), since the limits flip with it.
void SlidingOnSetMargins(const Controller& controller, const ClosedLoop::SwitchingTerms& t,
                         double a_sign, double* margins) {
  const int m = static_cast<int>(t.c.size());
  const SetRates rates = RatesOnSet(t);
  const InputBuffer& u_eq = rates.u_eq;
  InputBuffer lo(m), hi(m), limit(m), sigma(m);
  controller.SwitchingSetBox(lo.data(), hi.data());
  for (int i = 0; i < m; ++i) {
    margins[2 * i] = u_eq[i] - lo[i];
    margins[2 * i + 1] = hi[i] - u_eq[i];
  }
  double worst = -std::numeric_limits<double>::infinity();
  for (int pattern = 0; pattern < (1 << m); ++pattern) {
    for (int i = 0; i < m; ++i) sigma[i] = (pattern >> i) & 1 ? 1.0 : -1.0;
    controller.SwitchingSetLimit(t.a, sigma.data(), limit.data());
    const InputBuffer rate = rates.M * (limit - u_eq);
    worst = std::max(worst, sigma.cwiseProduct(rate).maxCoeff());
  }
  margins[2 * m] = -worst;
  margins[2 * m + 1] = a_sign * t.a;
  for (int i = 0; i < 2 * m + 2; ++i)
    if (!std::isfinite(margins[i])) margins[i] = -1.0;  // a singular rate matrix: no sliding
}

// The field of the current mode, with u, V and V' along it. Sliding on c = 0 (one input): the
// Filippov combination lambda F+ + (1 - lambda) F- of the side fields that keeps c' = 0; on
// the set c = 0 of several inputs: the equivalent control.
void ModeField(Callbacks& cb, const double* s, double* s_dot, double* u, double& V, double& V_dot) {
  const int n = cb.loop->problem().n();
  if (cb.mode == kSlidingOnSet) {
    const ClosedLoop::SwitchingTerms& t = cb.set;
    cb.loop->EvaluateSwitching(s, cb.set);
    const InputBuffer u_tilde = RatesOnSet(t).u_eq;
    Eigen::Map<Vec> out(s_dot, n);
    out = t.f_tilde + t.g * u_tilde;
    Eigen::Map<Vec>(u, u_tilde.size()) = cb.loop->problem().u_star + u_tilde;
    V = t.V;
    V_dot = t.grad_V.dot(out);
    return;
  }
  if (cb.mode != kSliding) {
    cb.loop->VectorField(s, s_dot, u, cb.ws, cb.mode);
    V = cb.ws.V[0];
    V_dot = cb.ws.point.V_dot;
    return;
  }
  ClosedLoop::SurfaceTerms& t = cb.surface;
  cb.loop->EvaluateSurface(s, t);
  const double rate_plus = t.grad_c.dot(t.field_plus), rate_minus = t.grad_c.dot(t.field_minus);
  const double gap = rate_minus - rate_plus;
  const double lambda = gap > 0.0 ? std::clamp(rate_minus / gap, 0.0, 1.0) : 0.5;
  Eigen::Map<Vec> out(s_dot, n);
  out = lambda * t.field_plus + (1.0 - lambda) * t.field_minus;
  u[0] = lambda * t.u_plus[0] + (1.0 - lambda) * t.u_minus[0];
  V = t.V;
  V_dot = t.grad_V.dot(out);
}

// A non-finite field is a recoverable error (CVODE retries a shorter step).
int Rhs(sunrealtype, N_Vector y, N_Vector ydot, void* data) {
  auto& cb = *static_cast<Callbacks*>(data);
  const int n = cb.loop->problem().n();
  InputBuffer u(cb.loop->problem().m());
  double V, V_dot;
  try {
    ModeField(cb, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot), u.data(), V, V_dot);
  } catch (const std::exception& e) {
    cb.error = e.what();
    return -1;
  }
  return Eigen::Map<const Vec>(N_VGetArrayPointer(ydot), n).allFinite() ? 0 : 1;
}

// The exact Jacobian of the law or a side law (the sliding field's would need third
// derivatives of V: CVODE's difference quotients steer Newton's iteration there).
int Jacobian(sunrealtype, N_Vector y, N_Vector, SUNMatrix J, void* data, N_Vector, N_Vector,
             N_Vector) {
  auto& cb = *static_cast<Callbacks*>(data);
  try {
    cb.loop->VectorFieldJacobian(N_VGetArrayPointer(y), SUNDenseMatrix_Data(J), cb.mode);
  } catch (const std::exception& e) {
    cb.error = e.what();
    return -1;
  }
  return 0;
}

// Root 0: |s - s*|^2 - r^2 (convergence); roots 1 + 2i, 2 + 2i: s_i - lo_i, hi_i - s_i
// (leaving the domain). On a side: root 1 + 2n is c (reaching the surface). Sliding: roots
// 1 + 2n and 2 + 2n are c' under F+ and under F- (leaving the surface). Several inputs with a
// switching set: root 1 + 2n is |c|^2 - radius^2 under the law (reaching the set), and while
// sliding on it roots 1 + 2n on are SlidingOnSetMargins (leaving it).
int Roots(sunrealtype, N_Vector y, sunrealtype* out, void* data) {
  auto& cb = *static_cast<Callbacks*>(data);
  const Problem& p = cb.loop->problem();
  const int n = p.n();
  const double* s = N_VGetArrayPointer(y);
  double r2 = 0.0;
  for (int i = 0; i < n; ++i) {
    r2 += (s[i] - p.s_star[i]) * (s[i] - p.s_star[i]);
    out[1 + 2 * i] = s[i] - p.domain.lo[i];
    out[2 + 2 * i] = p.domain.hi[i] - s[i];
  }
  out[0] = r2 - cb.radius_squared;
  try {
    if (cb.mode == kSlidingOnSet) {
      cb.loop->EvaluateSwitching(s, cb.set);
      SlidingOnSetMargins(cb.loop->controller(), cb.set, cb.a_sign, out + 1 + 2 * n);
    } else if (cb.mode == kSliding) {
      cb.loop->EvaluateSurface(s, cb.surface);
      out[1 + 2 * n] = cb.surface.grad_c.dot(cb.surface.field_plus);
      out[2 + 2 * n] = cb.surface.grad_c.dot(cb.surface.field_minus);
    } else if (cb.mode == 0 && cb.set_radius_squared > 0.0) {
      StateBuffer s_dot(n);
      InputBuffer u(p.m());
      cb.loop->VectorField(s, s_dot.data(), u.data(), cb.ws);
      out[1 + 2 * n] = cb.ws.point.c.squaredNorm() - cb.set_radius_squared;
    } else if (cb.mode != 0) {
      StateBuffer s_dot(n);
      InputBuffer u(1);
      cb.loop->VectorField(s, s_dot.data(), u.data(), cb.ws, cb.mode);
      out[1 + 2 * n] = cb.ws.point.c[0];
    }
  } catch (const std::exception& e) {
    cb.error = e.what();
    return -1;
  }
  return 0;
}

void ErrorHandler(int, const char*, const char* function, char* message, void* data) {
  static_cast<Callbacks*>(data)->error = StrCat(function, ": ", message);
}

// The SUNDIALS objects of one integration, freed in the order the library asks for.
struct CvodeSession {
  SUNContext context = nullptr;
  N_Vector y = nullptr;
  SUNMatrix J = nullptr;
  SUNLinearSolver solver = nullptr;
  void* memory = nullptr;
  ~CvodeSession() {
    if (y) N_VDestroy(y);
    if (J) SUNMatDestroy(J);
    if (solver) SUNLinSolFree(solver);
    if (memory) CVodeFree(&memory);
    if (context) SUNContext_Free(&context);
  }
};

void Demand(int flag, const char* call) {
  if (flag < 0) throw std::runtime_error(StrCat("CVODE: ", call, " failed (flag ", flag, ")"));
}

// How many roots Roots gives in the current mode.
int RootCount(const Callbacks& cb, int n, int m) {
  const int surface_roots = cb.mode == kSlidingOnSet                      ? 2 * m + 2
                            : cb.mode == kSliding                         ? 2
                            : cb.mode != 0 || cb.set_radius_squared > 0.0 ? 1  // reach it
                                                                          : 0;
  return 1 + 2 * n + surface_roots;
}

// Roots and Jacobian for the mode cb.mode (after CVodeInit or CVodeReInit).
void ConfigureMode(void* memory, const Callbacks& cb, int n, int m) {
  const int roots = RootCount(cb, n, m);
  Demand(CVodeRootInit(memory, roots, Roots), "CVodeRootInit");
  std::vector<int> direction(roots, -1);
  if (cb.mode == kSliding)
    direction[1 + 2 * n] = +1;  // F+ turns away into c > 0
  else if (cb.mode == +1 || cb.mode == -1)
    direction[1 + 2 * n] = -cb.mode;  // c heads for the other side
  Demand(CVodeSetRootDirection(memory, direction.data()), "CVodeSetRootDirection");
  const bool sliding = cb.mode == kSliding || cb.mode == kSlidingOnSet;
  Demand(CVodeSetJacFn(memory, sliding ? nullptr : Jacobian), "CVodeSetJacFn");
}

// The mode after reaching the surface or leaving it, from the side fields' rates c'.
int NextMode(const ClosedLoop& loop, const double* s, int mode, const int* found, int n,
             ClosedLoop::SurfaceTerms& t) {
  if (mode == kSliding) return found[1 + 2 * n] != 0 ? +1 : -1;
  loop.EvaluateSurface(s, t);
  const double rate_plus = t.grad_c.dot(t.field_plus), rate_minus = t.grad_c.dot(t.field_minus);
  if (rate_plus < 0.0 && rate_minus > 0.0) return kSliding;  // both sides push onto c = 0
  if (rate_plus < 0.0 && rate_minus <= 0.0) return -1;
  if (rate_plus >= 0.0 && rate_minus > 0.0) return +1;
  return -mode;  // a repelling surface: carry on to the other side
}

// CVODE's BDF integrator on `cb`'s field from s0, with the dense linear solver, the exact
// Jacobian refreshed every step and the options' tolerances, time and step limits.
void OpenCvode(CvodeSession& cv, Callbacks& cb, const Vec& s0, const SimulatorOptions& options) {
  const int n = static_cast<int>(s0.size());
  Demand(SUNContext_Create(nullptr, &cv.context), "SUNContext_Create");
  cv.y = N_VNew_Serial(n, cv.context);
  if (!cv.y) throw std::runtime_error("CVODE: N_VNew_Serial failed");
  Eigen::Map<Vec> y(N_VGetArrayPointer(cv.y), n);
  y = s0;
  cv.memory = CVodeCreate(CV_BDF, cv.context);
  if (!cv.memory) throw std::runtime_error("CVODE: CVodeCreate failed");
  Demand(CVodeSetErrHandlerFn(cv.memory, ErrorHandler, &cb), "CVodeSetErrHandlerFn");
  Demand(CVodeInit(cv.memory, Rhs, 0.0, cv.y), "CVodeInit");
  Demand(CVodeSStolerances(cv.memory, options.relative_tolerance, options.absolute_tolerance),
         "CVodeSStolerances");
  Demand(CVodeSetUserData(cv.memory, &cb), "CVodeSetUserData");
  cv.J = SUNDenseMatrix(n, n, cv.context);
  cv.solver = SUNLinSol_Dense(cv.y, cv.J, cv.context);
  if (!cv.J || !cv.solver) throw std::runtime_error("CVODE: dense linear solver creation failed");
  Demand(CVodeSetLinearSolver(cv.memory, cv.solver, cv.J), "CVodeSetLinearSolver");
  // A fresh Jacobian every step: a stale one from the stiff band around c = 0 (gains of
  // q1 q2) lets Newton's iteration accept wrong corrections once the state has left it.
  Demand(CVodeSetJacEvalFrequency(cv.memory, 1), "CVodeSetJacEvalFrequency");
  Demand(CVodeSetLSetupFrequency(cv.memory, 1), "CVodeSetLSetupFrequency");
  Demand(CVodeSetNoInactiveRootWarn(cv.memory), "CVodeSetNoInactiveRootWarn");
  Demand(CVodeSetStopTime(cv.memory, options.time_limit), "CVodeSetStopTime");
  Demand(CVodeSetMaxNumSteps(cv.memory, options.max_steps), "CVodeSetMaxNumSteps");
}

}  // namespace

Simulator::Simulator(SimulatorOptions options) : options_(std::move(options)) {
  options_.Validate();
}

Trajectory Simulator::Simulate(const ClosedLoop& loop, const Vec& s0) const {
  return Simulate(loop, s0, std::chrono::steady_clock::time_point::max());
}

Trajectory Simulator::Simulate(const ClosedLoop& loop, const Vec& s0,
                               std::chrono::steady_clock::time_point deadline) const {
  Trajectory traj = Integrate(loop, s0, deadline, options_);
  // CVODE's error control can fail in a layer far steeper than the state's scale (the
  // damping's tanh across one component of c, on a stiff V); tighter tolerances resolve it.
  SimulatorOptions tighter = options_;
  for (int retry = 0;
       retry < options_.solver_failure_retries && traj.outcome == TrajectoryOutcome::kSolverFailure;
       ++retry) {
    tighter.relative_tolerance = std::max(tighter.relative_tolerance / 100.0, 1e-14);
    tighter.absolute_tolerance /= 100.0;
    const int64_t steps = traj.steps, evaluations = traj.rhs_evaluations;
    traj = Integrate(loop, s0, deadline, tighter);
    traj.steps += steps;
    traj.rhs_evaluations += evaluations;
    traj.retries = retry + 1;
  }
  return traj;
}

Trajectory Simulator::Integrate(const ClosedLoop& loop, const Vec& s0,
                                std::chrono::steady_clock::time_point deadline,
                                const SimulatorOptions& options) const {
  const Problem& p = loop.problem();
  const int n = p.n(), m = p.m();
  if (s0.size() != n)
    throw InputError(StrCat("initial state has ", s0.size(), " entries, the system ", n));
  if (!s0.allFinite()) throw InputError("initial state is not finite");
  if (!p.domain.Contains(s0))
    throw InputError(StrCat("initial state (", s0.transpose(), ") is outside the domain"));

  Trajectory traj;
  traj.start = s0;
  Callbacks cb;
  cb.loop = &loop;
  cb.ws = loop.CreateWorkspace(1);
  cb.radius_squared = options.convergence_radius * options.convergence_radius;
  const bool surface = loop.controller().HasSwitchingSurface() && m == 1;
  if (loop.controller().HasSwitchingSet() && m >= 2)
    cb.set_radius_squared = options.switching_set_radius * options.switching_set_radius;
  if (surface) {
    StateBuffer s_dot(n);
    InputBuffer u(1);
    loop.VectorField(s0.data(), s_dot.data(), u.data(), cb.ws);
    cb.mode = cb.ws.point.c[0] >= 0.0 ? +1 : -1;
  }
  double V0 = 0.0;
  auto record = [&](double t, const double* s) {
    TrajectorySample sample;
    sample.t = t;
    sample.s = Eigen::Map<const Vec>(s, n);
    sample.u.resize(m);
    StateBuffer s_dot(n);
    ModeField(cb, s, s_dot.data(), sample.u.data(), sample.V, sample.V_dot);
    if (traj.samples.empty())
      V0 = sample.V;
    else {
      const double rise = sample.V - traj.samples.back().V;
      traj.max_v_increase = std::max(traj.max_v_increase, rise);
      if (rise > options.v_increase_tolerance * std::max(V0, 1e-12)) traj.v_decreasing = false;
    }
    traj.max_abs_u = std::max(traj.max_abs_u, sample.u.cwiseAbs().maxCoeff());
    if (!options.keep_samples && traj.samples.size() == 2)
      traj.samples.back() = sample;
    else
      traj.samples.push_back(sample);
    ++traj.sample_count;
  };
  auto finish = [&](double t, TrajectoryOutcome outcome) {
    traj.outcome = outcome;
    traj.end_time = t;
    traj.final_distance = (traj.samples.back().s - p.s_star).norm();
    if (outcome == TrajectoryOutcome::kConverged) traj.time_to_converge = t;
    return traj;
  };

  record(0.0, s0.data());
  if ((s0 - p.s_star).norm() < options.convergence_radius)
    return finish(0.0, TrajectoryOutcome::kConverged);

  CvodeSession cv;
  OpenCvode(cv, cb, s0, options);
  Eigen::Map<Vec> y(N_VGetArrayPointer(cv.y), n);
  ConfigureMode(cv.memory, cb, n, m);

  TrajectoryOutcome outcome = TrajectoryOutcome::kTimeLimit;
  std::vector<int> found(3 + 2 * n + 2 * m, 0);
  std::vector<double> margins(2 * m + 2);
  double t = 0.0;
  int64_t next_output = 1;
  long steps_before = 0, rhs_before = 0;  // of the CVODE runs before the last restart
  auto count = [&] {
    long steps = 0, rhs = 0;
    CVodeGetNumSteps(cv.memory, &steps);
    CVodeGetNumRhsEvals(cv.memory, &rhs);
    return std::pair<long, long>(steps, rhs);
  };
  const auto wall_start = std::chrono::steady_clock::now();
  auto wall_seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  };
  while (true) {
    if (wall_seconds() > options.max_wall_seconds) {
      outcome = TrajectoryOutcome::kWallClockLimit;
      traj.message = StrCat("stopped after ", options.max_wall_seconds, " s of computing");
      break;
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      outcome = TrajectoryOutcome::kWallClockLimit;
      traj.message = "stopped at the run's time limit";
      break;
    }
    const double t_out = std::min(next_output * options.output_interval, options.time_limit);
    const int flag = CVode(cv.memory, t_out, cv.y, &t, CV_NORMAL);
    if (flag < 0) {
      outcome = TrajectoryOutcome::kSolverFailure;
      traj.message = cb.error.empty() ? StrCat("CVode returned ", flag) : cb.error;
      break;
    }
    if (flag != CV_ROOT_RETURN) {
      record(t, y.data());
      ++next_output;
      if (t >= options.time_limit) break;
      continue;
    }
    Demand(CVodeGetRootInfo(cv.memory, found.data()), "CVodeGetRootInfo");
    if (found[0] != 0) {
      record(t, y.data());
      outcome = TrajectoryOutcome::kConverged;
      break;
    }
    if (std::any_of(found.begin() + 1, found.begin() + 1 + 2 * n, [](int f) { return f != 0; })) {
      record(t, y.data());
      outcome = TrajectoryOutcome::kLeftDomain;
      break;
    }
    // Several inputs, |c| = radius under the law: slide on c = 0 if its conditions hold,
    // else carry on with the law.
    int next_mode = 0;
    if (cb.mode == 0) {
      cb.loop->EvaluateSwitching(y.data(), cb.set);
      cb.a_sign = cb.set.a > 0.0 ? 1.0 : -1.0;
      SlidingOnSetMargins(loop.controller(), cb.set, cb.a_sign, margins.data());
      if (*std::min_element(margins.begin(), margins.end()) <= 0.0) continue;
      next_mode = kSlidingOnSet;
    } else if (cb.mode != kSlidingOnSet) {
      next_mode = NextMode(loop, y.data(), cb.mode, found.data(), n, cb.surface);
    }
    // The switching surface or set: reached or left. Restart the multistep history in the
    // next mode.
    if (++traj.mode_switches > options.max_mode_switches) {
      record(t, y.data());
      outcome = TrajectoryOutcome::kSolverFailure;
      traj.message = StrCat("more than ", options.max_mode_switches,
                            " switches at the surface c = 0 (chattering)");
      break;
    }
    cb.mode = next_mode;
    traj.sliding_entries += cb.mode == kSliding || cb.mode == kSlidingOnSet;
    const auto [steps, rhs] = count();
    steps_before += steps;
    rhs_before += rhs;
    Demand(CVodeReInit(cv.memory, t, cv.y), "CVodeReInit");
    ConfigureMode(cv.memory, cb, n, m);
  }
  const auto [steps, rhs] = count();
  traj.steps = steps_before + steps;
  traj.rhs_evaluations = rhs_before + rhs;
  return finish(t, outcome);
}

void Simulator::CheckStarts(const Problem& p, const Mat& starts) {
  if (starts.rows() != p.n())
    throw InputError(
        StrCat("initial states have ", starts.rows(), " rows, the system ", p.n(), " states"));
  for (long j = 0; j < starts.cols(); ++j) {
    if (!starts.col(j).allFinite() || !p.domain.Contains(starts.col(j)))
      throw InputError(StrCat("initial state ", j + 1, " (", starts.col(j).transpose(),
                              ") is not a finite point of the domain"));
  }
}

std::vector<Trajectory> Simulator::SimulateMany(const ClosedLoop& loop, const Mat& starts,
                                                const SimulationBatch& batch) const {
  CheckStarts(loop.problem(), starts);
  std::vector<Trajectory> out(starts.cols());
  std::string error;
  const int threads = ResolveThreads(options_.threads);
  // The batch's deadline, and never more than max_run_seconds from now.
  const auto deadline =
      std::min(batch.deadline, std::chrono::steady_clock::now() +
                                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>(options_.max_run_seconds)));
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (long j = 0; j < starts.cols(); ++j) {
    if (options_.cancel && options_.cancel->load(std::memory_order_relaxed)) continue;
    try {
      out[j] = Simulate(loop, starts.col(j), deadline);
      if (batch.trajectory_done) {
#pragma omp critical(lyap_simulate_done)
        batch.trajectory_done();
      }
    } catch (const std::exception& e) {
#pragma omp critical(lyap_simulate_error)
      if (error.empty()) error = e.what();
    }
  }
  if (options_.cancel && options_.cancel->load()) throw Cancelled();
  if (!error.empty()) throw std::runtime_error(error);
  return out;
}

}  // namespace lyap
