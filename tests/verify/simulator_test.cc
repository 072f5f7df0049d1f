// The CVODE simulator: accuracy against exact solutions and a fine reference, the stopping
// rules, the sliding treatment of the CLF controller's switching surface, and its Jacobian.
#include "verify/simulate/simulator.h"

#include <gtest/gtest.h>

#include <unsupported/Eigen/MatrixFunctions>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>

#include "core/base/error.h"
#include "core/clf/quadratic_clf.h"
#include "core/control/controller.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "verify/grid/initial_states.h"
#include "verify/simulate/horizon.h"
#include "verify/simulate_model.h"

namespace lyap {
namespace {

using testing::LinearLqrModel;

Vec Vec2(double a, double b) { return (Vec(2) << a, b).finished(); }

// The pendulum (m = l = 1) with its LQR Riccati CLF and the paper's CLF controller, whose
// law jumps across g^T grad V = 0.
Model PendulumClfModel() {
  Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("pendulum", {}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  ClfControllerOptions o;
  o.q1 = Vec::Constant(1, 2.0);
  o.q2 = Vec::Constant(1, 1000.0);
  return Model(p, std::make_unique<QuadraticClf>(lqr.P, p.s_star),
               std::make_unique<ClfBoundedController>(o, p.input_bounds, p.u_star));
}

TEST(SimulatorTest, LinearClosedLoopMatchesTheMatrixExponential) {
  const Model model = LinearLqrModel();
  const ClosedLoop loop = model.closed_loop();
  const auto& lqr = static_cast<const LqrController&>(*model.controller);
  Mat A(2, 2), B(2, 1);
  A << 0.0, 1.0, 2.0, -1.0;
  B << 0.0, 1.0;
  const Mat closed = A + B * lqr.K();
  const Vec s0 = Vec2(0.6, -0.4);
  const Trajectory t = Simulator().Simulate(loop, s0);
  ASSERT_TRUE(t.converged()) << ToString(t.outcome) << " " << t.message;
  ASSERT_GT(t.samples.size(), 100u);
  double worst = 0.0;
  for (const TrajectorySample& s : t.samples) {
    const Vec exact = (closed * s.t).exp() * s0;
    worst = std::max(worst, (s.s - exact).norm());
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_TRUE(t.v_decreasing);
  EXPECT_LT((t.samples.back().s).norm(), 1e-3 * (1 + 1e-6));
  EXPECT_NEAR(t.time_to_converge, t.end_time, 0.0);
  // V' recorded along the trajectory is the closed loop's: -s^T (Q + K^T R K) s.
  const Mat M = Mat::Identity(2, 2) + lqr.K().transpose() * lqr.K();
  for (size_t k = 0; k < t.samples.size(); k += 50)
    EXPECT_NEAR(t.samples[k].V_dot, -t.samples[k].s.dot(M * t.samples[k].s), 1e-9);
}

// The horizon from the linearisation at s*: s' = diag(-0.01, -2) s + u with a zero gain has
// its slowest mode at rate 0.01, so a start at distance 0.8 needs ln(0.8 / 1e-3) / 0.01 =
// 668 s; the horizon is 3 times that, and with it the slow start converges where 30 s does
// not. A fast loop gets the minimum, a loop without a decaying mode the minimum too.
TEST(SimulatorTest, HorizonFollowsTheSlowestLinearMode) {
  auto linear_loop_model = [](double a0, double a1) {
    Mat A = Mat::Zero(2, 2);
    A(0, 0) = a0;
    A(1, 1) = a1;
    const Problem p =
        Problem::Default(std::make_shared<testing::LinearSystem>(A, Mat::Identity(2, 2)));
    return Model(p, std::make_unique<QuadraticClf>(Mat::Identity(2, 2), p.s_star),
                 std::make_unique<LqrController>(Mat::Zero(2, 2), p.input_bounds, p.u_star));
  };
  Mat starts(2, 2);
  starts << 0.8, 0.1, 0.0, 0.3;
  const Model slow = linear_loop_model(-0.01, -2.0);
  const SimulationHorizon h = ChooseSimulationHorizon(slow.closed_loop(), starts, 1e-3);
  EXPECT_NEAR(h.slowest_rate, 0.01, 1e-12);
  const double linear = std::log(0.8 / 1e-3) / 0.01;
  EXPECT_NEAR(h.time_limit, 3.0 * linear, 1e-9 * linear);
  EXPECT_NEAR(h.output_interval, h.time_limit / 3000.0, 1e-12);
  EXPECT_NE(h.reason.find("slowest linear mode"), std::string::npos) << h.reason;
  SimulatorOptions o;
  h.ApplyTo(o);
  EXPECT_EQ(o.time_limit, h.time_limit);
  EXPECT_EQ(o.output_interval, h.output_interval);
  EXPECT_TRUE(Simulator(o).Simulate(slow.closed_loop(), starts.col(0)).converged());
  // A given horizon keeps its length and gets the same bounded sampling.
  EXPECT_EQ(GivenSimulationHorizon(300.0).time_limit, 300.0);
  EXPECT_DOUBLE_EQ(GivenSimulationHorizon(300.0).output_interval, 0.1);
  EXPECT_EQ(GivenSimulationHorizon(10.0).output_interval, 0.01);
  EXPECT_THROW(GivenSimulationHorizon(0.0), InputError);
  EXPECT_FALSE(Simulator().Simulate(slow.closed_loop(), starts.col(0)).converged());

  const SimulationHorizon fast =
      ChooseSimulationHorizon(linear_loop_model(-3.0, -2.0).closed_loop(), starts, 1e-3);
  EXPECT_EQ(fast.time_limit, 30.0);
  EXPECT_EQ(fast.output_interval, 0.01);
  const SimulationHorizon none =
      ChooseSimulationHorizon(linear_loop_model(0.5, -2.0).closed_loop(), starts, 1e-3);
  EXPECT_LT(none.slowest_rate, 0.0);
  EXPECT_EQ(none.time_limit, 30.0);
  EXPECT_NE(none.reason.find("no decaying mode"), std::string::npos) << none.reason;
  SimulationHorizonOptions bad;
  bad.maximum = 10.0;
  EXPECT_THROW(ChooseSimulationHorizon(slow.closed_loop(), starts, 1e-3, bad), InputError);
}

TEST(SimulatorTest, LeavingTheDomainIsDetectedOnItsBoundary) {
  Model model = LinearLqrModel();
  model.controller = std::make_unique<LqrController>(Mat::Zero(1, 2), model.problem.input_bounds,
                                                     model.problem.u_star);  // open loop: unstable
  const Trajectory t = Simulator().Simulate(model.closed_loop(), Vec2(0.3, 0.3));
  EXPECT_EQ(t.outcome, TrajectoryOutcome::kLeftDomain);
  EXPECT_FALSE(t.converged());
  const Vec end = t.samples.back().s;
  EXPECT_NEAR(end.cwiseAbs().maxCoeff(), 1.0, 1e-7);  // on the face of [-1, 1]^2
  EXPECT_GT(t.end_time, 0.1);
  EXPECT_FALSE(t.v_decreasing);
}

TEST(SimulatorTest, TimeLimitAndBadStarts) {
  SimulatorOptions o;
  o.time_limit = 0.05;
  const Model model = LinearLqrModel();
  const Trajectory t = Simulator(o).Simulate(model.closed_loop(), Vec2(0.6, -0.4));
  EXPECT_EQ(t.outcome, TrajectoryOutcome::kTimeLimit);
  EXPECT_DOUBLE_EQ(t.end_time, 0.05);
  EXPECT_THROW(Simulator().Simulate(model.closed_loop(), Vec2(1.5, 0.0)), InputError);
  EXPECT_THROW(Simulator().Simulate(model.closed_loop(), Vec2(std::nan(""), 0.0)), InputError);
  o.relative_tolerance = -1.0;
  EXPECT_THROW(Simulator{o}, InputError);
  // Too loose to tell V rising from integration error (`--rtol 1`), or below double.
  for (double rtol : {1.0, 1e-2, 1e-16}) {
    o.relative_tolerance = rtol;
    EXPECT_THROW(Simulator{o}, InputError) << rtol;
  }
  o.relative_tolerance = 1e-6;
  o.absolute_tolerance = 0.1;
  EXPECT_THROW(Simulator{o}, InputError);
}

// A solver failure is integrated again with tolerances 100 times tighter (once by default):
// too few steps per output interval fail at both, and the trajectory says it was retried and
// counts both integrations' steps; without retries it is not; a good trajectory is never.
TEST(SimulatorTest, SolverFailuresAreRetriedWithTighterTolerances) {
  const Model model = LinearLqrModel();
  const ClosedLoop loop = model.closed_loop();
  SimulatorOptions o;
  o.max_steps = 5;
  const Trajectory retried = Simulator(o).Simulate(loop, Vec2(0.6, -0.4));
  EXPECT_EQ(retried.outcome, TrajectoryOutcome::kSolverFailure);
  EXPECT_EQ(retried.retries, 1);
  o.solver_failure_retries = 0;
  const Trajectory once = Simulator(o).Simulate(loop, Vec2(0.6, -0.4));
  EXPECT_EQ(once.outcome, TrajectoryOutcome::kSolverFailure);
  EXPECT_EQ(once.retries, 0);
  EXPECT_GT(retried.steps, once.steps);
  const Trajectory good = Simulator().Simulate(loop, Vec2(0.6, -0.4));
  EXPECT_TRUE(good.converged());
  EXPECT_EQ(good.retries, 0);
  for (int bad : {-1, 6}) {
    o.solver_failure_retries = bad;
    EXPECT_THROW(Simulator{o}, InputError) << bad;
  }
}

// keep_samples = false keeps a trajectory's ends only, and changes nothing else.
TEST(SimulatorTest, KeepingOnlyTheEndsChangesNoVerdict) {
  const Model model = LinearLqrModel();
  SimulatorOptions all;
  all.time_limit = 2.0;
  SimulatorOptions ends = all;
  ends.keep_samples = false;
  for (const Vec& s0 : {Vec2(0.6, -0.4), Vec2(-0.9, 0.9)}) {
    const Trajectory a = Simulator(all).Simulate(model.closed_loop(), s0);
    const Trajectory b = Simulator(ends).Simulate(model.closed_loop(), s0);
    ASSERT_GT(a.samples.size(), 10u);
    ASSERT_EQ(b.samples.size(), 2u);
    EXPECT_EQ(b.sample_count, a.sample_count);
    EXPECT_EQ(b.outcome, a.outcome);
    EXPECT_EQ(b.v_decreasing, a.v_decreasing);
    EXPECT_DOUBLE_EQ(b.max_v_increase, a.max_v_increase);
    EXPECT_DOUBLE_EQ(b.max_abs_u, a.max_abs_u);
    EXPECT_DOUBLE_EQ(b.end_time, a.end_time);
    EXPECT_EQ(b.samples.front().s, a.samples.front().s);
    EXPECT_EQ(b.samples.back().s, a.samples.back().s);
  }
}

// Integrates the implemented law of `loop` from the trajectory's start with the explicit midpoint
// rule, step h, and returns the largest distance to the trajectory's samples at the same times (the
// reference for the sliding treatments: its chattering at a step this small averages to the
// sliding motion). `compared` counts the samples compared.
double DistanceToFineReference(const ClosedLoop& loop, const Trajectory& t, double h,
                               size_t& compared) {
  const int n = loop.problem().n();
  auto ws = loop.CreateWorkspace(1);
  Vec s = t.start, k1(n), k2(n), mid(n), u(loop.problem().m());
  compared = 1;
  double worst = 0.0;
  const int steps = static_cast<int>(std::lround(t.end_time / h));
  for (int step = 1; step <= steps; ++step) {
    loop.VectorField(s.data(), k1.data(), u.data(), ws);
    mid = s + 0.5 * h * k1;
    loop.VectorField(mid.data(), k2.data(), u.data(), ws);
    s += h * k2;
    while (compared < t.samples.size() && std::abs(t.samples[compared].t - step * h) < 0.5 * h) {
      worst = std::max(worst, (t.samples[compared].s - s).norm());
      ++compared;
    }
  }
  return worst;
}

// The hybrid integration (side laws, Filippov sliding on c = 0) against a fine explicit
// integration of the law exactly as implemented, whose chattering across the surface averages
// to the sliding motion. The system s' = (-s2, u) with V = s1^2 + s1 s2 + s2^2 has a > 0 on
// c = s1 + 2 s2 = 0, where the CLF controller's jump pushes both sides onto the surface.
TEST(SimulatorTest, SlidingOnTheSwitchingSurfaceMatchesAFineReference) {
  Mat A(2, 2), B(2, 1), P(2, 2);
  A << 0.0, -1.0, 0.0, 0.0;
  B << 0.0, 1.0;
  P << 1.0, 0.5, 0.5, 1.0;
  const Problem p = Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 5.0));
  ClfControllerOptions co;
  co.q1 = Vec::Constant(1, 1.0);
  co.q2 = Vec::Constant(1, 1000.0);
  const Model model(p, std::make_unique<QuadraticClf>(P, p.s_star),
                    std::make_unique<ClfBoundedController>(co, p.input_bounds, p.u_star));
  const ClosedLoop loop = model.closed_loop();
  ASSERT_TRUE(model.controller->HasSwitchingSurface());
  SimulatorOptions o;
  o.time_limit = 1.0;
  const Vec s0 = Vec2(0.5, 0.3);
  const Trajectory t = Simulator(o).Simulate(loop, s0);
  ASSERT_EQ(t.outcome, TrajectoryOutcome::kTimeLimit) << t.message;
  EXPECT_EQ(t.sliding_entries, 1);  // the case this test is about
  EXPECT_LT(t.steps, 5000);         // no stall at the surface
  // Sliding along c = 0, V' = a > 0: V rises, and the samples say so.
  EXPECT_NEAR(t.samples.back().s[0] + 2 * t.samples.back().s[1], 0.0, 1e-6);
  EXPECT_FALSE(t.v_decreasing);

  size_t compared = 0;
  EXPECT_LT(DistanceToFineReference(loop, t, 2e-6, compared), 1e-4);
  EXPECT_GT(compared, 50u);
}

// Two inputs: s' = A s + B u on [-1, 1]^3 with B = [I; 0], V = |s|^2 / 2, so c = (s_1, s_2) and
// the switching set c = 0 is the s_3 axis, where a = a33 s_3^2. With a33 > 0 the CLF law's
// limits pull c to 0 from every direction, and on the axis s_3' = a33 s_3 with the equivalent
// control u = -(a13, -0.2) s_3: V rises, as the certificate's condition a < 0 on c = 0 would
// forbid. With a13 = 5 that control leaves the cancellation box [-4, 4] at s_3 = 0.8.
Model SlidingSetModel(double a13, double a33) {
  Mat A = Mat::Zero(3, 3), B = Mat::Zero(3, 2);
  A(0, 2) = a13;
  A(1, 2) = -0.2;
  A(2, 2) = a33;
  B(0, 0) = B(1, 1) = 1.0;
  const Problem p = Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 5.0));
  ClfControllerOptions co;
  co.q1 = Vec::Constant(2, 1.0);
  co.q2 = Vec::Constant(2, 1000.0);
  return Model(p, std::make_unique<QuadraticClf>(Mat::Identity(3, 3), p.s_star),
               std::make_unique<ClfBoundedController>(co, p.input_bounds, p.u_star));
}

TEST(SimulatorTest, SlidingOnTheSwitchingSetOfTwoInputsMatchesAFineReference) {
  SimulatorOptions o;
  o.time_limit = 0.6;
  const Vec s0 = (Vec(3) << 0.2, -0.1, 0.5).finished();
  {
    // Slides until the equivalent control meets the box (s_3 = 0.8: t = ln 1.6 = 0.47 from
    // s_3 = 0.5), then leaves the set. Integrated as it is, this loop stalls near that exit
    // (CVODE's corrector fails at t = 0.438, measured).
    const Model model = SlidingSetModel(5.0, 1.0);
    const ClosedLoop loop = model.closed_loop();
    ASSERT_TRUE(model.controller->HasSwitchingSet());
    ASSERT_FALSE(model.controller->HasSwitchingSurface());
    const Trajectory t = Simulator(o).Simulate(loop, s0);
    ASSERT_EQ(t.outcome, TrajectoryOutcome::kTimeLimit) << t.message;
    EXPECT_EQ(t.sliding_entries, 1);
    EXPECT_EQ(t.mode_switches, 2);  // onto the set and off it
    EXPECT_LT(t.steps, 5000);
    EXPECT_FALSE(t.v_decreasing);
    const auto on_axis = [](const TrajectorySample& x) { return std::hypot(x.s[0], x.s[1]); };
    const auto at = [&](double time) {
      return *std::min_element(t.samples.begin(), t.samples.end(), [&](auto& x, auto& y) {
        return std::abs(x.t - time) < std::abs(y.t - time);
      });
    };
    EXPECT_LT(on_axis(at(0.3)), 1e-6);           // sliding
    EXPECT_GT(on_axis(t.samples.back()), 1e-4);  // left the set
    size_t compared = 0;
    EXPECT_LT(DistanceToFineReference(loop, t, 2e-6, compared), 1e-4);
    EXPECT_GT(compared, 50u);
  }
  {
    // a < 0 on the set: the limits push c away from it, so no sliding, and V falls.
    const Model model = SlidingSetModel(5.0, -1.0);
    const ClosedLoop loop = model.closed_loop();
    const Trajectory t = Simulator(o).Simulate(loop, s0);
    ASSERT_EQ(t.outcome, TrajectoryOutcome::kTimeLimit) << t.message;
    EXPECT_EQ(t.sliding_entries, 0);
    EXPECT_TRUE(t.v_decreasing);
    size_t compared = 0;
    EXPECT_LT(DistanceToFineReference(loop, t, 2e-6, compared), 1e-4);
  }
}

TEST(SimulatorTest, CertifiedRegionConvergesWithVDecreasing) {
  const Model model = PendulumClfModel();
  const ClosedLoop loop = model.closed_loop();
  // A small level of the Riccati CLF, where the CLF controller is certainly stabilising.
  const Mat starts =
      SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star, 2.0, 8, 3);
  SimulatorOptions o;
  o.threads = 2;
  const auto many = Simulator(o).SimulateMany(loop, starts);
  o.threads = 1;
  const auto one = Simulator(o).SimulateMany(loop, starts);
  ASSERT_EQ(many.size(), 8u);
  for (size_t j = 0; j < many.size(); ++j) {
    EXPECT_TRUE(many[j].converged())
        << j << " " << ToString(many[j].outcome) << " " << many[j].message;
    EXPECT_TRUE(many[j].v_decreasing) << j;
    EXPECT_LE(many[j].max_abs_u, 20.0 + 1e-12);                // inside the input bounds
    ASSERT_EQ(many[j].samples.size(), one[j].samples.size());  // independent of the threads
    EXPECT_EQ(many[j].samples.back().s, one[j].samples.back().s);
  }
}

TEST(SimulatorTest, InitialStatesLieInTheSublevelSet) {
  const Model model = LinearLqrModel();
  const Mat S =
      SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star, 0.5, 200, 7);
  for (long j = 0; j < S.cols(); ++j) {
    EXPECT_LE(testing::EvaluateV(*model.clf, S.col(j)), 0.5);
    EXPECT_TRUE(model.problem.domain.Contains(S.col(j)));
  }
  EXPECT_EQ(S, SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star, 0.5, 200,
                                 7));  // by seed
  EXPECT_NE(S,
            SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star, 0.5, 200, 8));
  EXPECT_THROW(
      SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star, 0.0, 10, 1),
      InputError);
  EXPECT_THROW(
      SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star, 0.5, 10, 1, 0),
      InputError);
}

// A run past its time limit keeps what it simulated and names the rest as not simulated: an
// inconclusive run, never a contradiction.
TEST(SimulatorTest, RunTimeLimitReportsTheStartsNotSimulated) {
  const Model model = testing::LinearLqrModel();
  const Mat starts = SampleBox(Box(Vec::Constant(2, -0.5), Vec::Constant(2, 0.5)), 7, 3);
  SimulatorOptions o;
  o.max_run_seconds = 1e-9;
  SimulationStream stream;
  stream.chunk_size = 3;
  const ModelSimulation sim = SimulateModel(model, starts, o, {}, "box", {}, stream);
  EXPECT_EQ(sim.not_simulated, 7);
  EXPECT_TRUE(sim.trajectories.empty());
  EXPECT_TRUE(sim.contradictions.empty());
  EXPECT_NE(sim.inconclusive.find("STOPPED: the run's time limit"), std::string::npos)
      << sim.inconclusive;
  EXPECT_EQ(sim.json["not_simulated"], 7);
  EXPECT_EQ(sim.json["requested"], 7);
  // A trajectory already past the deadline stops at once, as a wall-clock stop.
  SimulationBatch late;
  late.deadline = std::chrono::steady_clock::now();
  const auto stopped = Simulator().SimulateMany(model.closed_loop(), starts.leftCols(2), late);
  for (const Trajectory& t : stopped) {
    EXPECT_EQ(t.outcome, TrajectoryOutcome::kWallClockLimit);
    EXPECT_EQ(t.message, "stopped at the run's time limit");
  }
  o.max_run_seconds = 0.0;
  EXPECT_THROW(Simulator{o}, InputError);
}

// An empty or hopelessly thin set is refused quickly: V(s*) above the level at once, and a
// set the draws do not find after 2^20 of them, not after the whole budget.
TEST(SimulatorTest, SublevelSamplingGivesUpOnSetsItCannotFind) {
  const Model model = testing::LinearLqrModel();
  const Problem& p = model.problem;
  const QuadraticClf unit(Mat::Identity(2, 2), p.s_star);
  try {  // the centre given has V = 1.62 > 0.5
    SampleSublevelSet(unit, p.domain, Vec::Constant(2, 0.9), 0.5, 10, 1);
    ADD_FAILURE() << "an empty set was sampled";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is empty"), std::string::npos) << e.what();
  }
  // V = 1e300 |s|^2: {V <= 1} has radius 1e-150, far below any box the search can shrink to.
  const QuadraticClf steep(1e300 * Mat::Identity(2, 2), p.s_star);
  try {
    SampleSublevelSet(steep, p.domain, p.s_star, 1.0, 100, 1);
    ADD_FAILURE() << "a set of radius 1e-150 was sampled";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("at that rate more than 100000000"), std::string::npos) << what;
    // It gave up after a few million draws, far short of the 1e8 of its budget.
    const size_t at = what.find(" in ");
    ASSERT_NE(at, std::string::npos) << what;
    EXPECT_LT(std::stoll(what.substr(at + 4)), 10'000'000) << what;
  }
}

// A set that is a tiny part of the box (1e-8 of its area) is still sampled, from its
// estimated bounding box, and the estimate holds the whole set.
TEST(SimulatorTest, TinySublevelSetsAreSampledFromTheirBoundingBox) {
  const Model model = LinearLqrModel();
  const double rho = 1e-7;
  const Mat S =
      SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star, rho, 50, 2, 10000);
  for (long j = 0; j < S.cols(); ++j) EXPECT_LE(testing::EvaluateV(*model.clf, S.col(j)), rho);
  const Box box =
      SublevelBoundingBox(*model.clf, model.problem.domain, rho, model.problem.s_star, 4);
  EXPECT_LT(box.Volume(), 1e-4 * model.problem.domain.Volume());
  const Mat many =
      SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star, rho, 2000, 9);
  for (long j = 0; j < many.cols(); ++j) EXPECT_TRUE(box.Contains(many.col(j)));
}

// The Jacobian CVODE gets (automatic differentiation) against central differences of the
// field, for the law as implemented and for both side laws.
TEST(SimulatorTest, VectorFieldJacobianMatchesFiniteDifferences) {
  const Model model = PendulumClfModel();
  const ClosedLoop loop = model.closed_loop();
  auto ws = loop.CreateWorkspace(1);
  std::mt19937_64 rng(5);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Vec s = testing::RandomPoint(model.problem.domain, rng);
    for (int side : {0, -1, 1}) {
      double J[4];
      loop.VectorFieldJacobian(s.data(), J, side);
      for (int j = 0; j < 2; ++j) {
        const double h = 1e-7;
        Vec a = s, b = s, fa(2), fb(2);
        a[j] += h;
        b[j] -= h;
        double u;
        loop.VectorField(a.data(), fa.data(), &u, ws, side);
        loop.VectorField(b.data(), fb.data(), &u, ws, side);
        const Vec fd = (fa - fb) / (2 * h);
        // A point within a step of one of clip's kinks (one-sided slopes differ) is skipped;
        // a wrong Jacobian fails nearly every column.
        const Eigen::Map<const Vec> column(J + 2 * j, 2);
        checked += (fd - column).norm() < 1e-4 * (1 + column.norm());
      }
    }
  }
  EXPECT_GT(checked, 200);  // nearly all of the 240 columns
}

// A large run in chunks: each chunk reaches the sink in order, progress after each, and past
// keep_samples only the first and last sample stay in memory while trajectories.csv holds all.
TEST(SimulatorTest, LargeRunsStreamInChunksAndKeepLittle) {
  const Model model = testing::LinearLqrModel();
  const Mat starts = SampleBox(Box(Vec::Constant(2, -0.5), Vec::Constant(2, 0.5)), 7, 3);
  SimulationStream stream;
  stream.chunk_size = 3;
  stream.keep_samples = 2;
  stream.progress_interval = 0.0;  // a progress call after every trajectory
  std::vector<int64_t> firsts, done;
  std::vector<int64_t> counts(7, -1);
  stream.chunk_done = [&](int64_t first, const std::vector<Trajectory>& chunk) {
    firsts.push_back(first);
    for (size_t j = 0; j < chunk.size(); ++j)
      counts[static_cast<size_t>(first) + j] = static_cast<int64_t>(chunk[j].samples.size());
  };
  stream.progress = [&](int64_t d, int64_t total, double) {
    EXPECT_EQ(total, 7);
    done.push_back(d);
  };
  CertifiedRegion region;
  const ModelSimulation sim = SimulateModel(model, starts, {}, region, "box", {}, stream);
  EXPECT_EQ(firsts, (std::vector<int64_t>{0, 3, 6}));
  EXPECT_EQ(done, (std::vector<int64_t>{1, 2, 3, 4, 5, 6, 7}));
  ASSERT_EQ(sim.trajectories.size(), 7u);
  EXPECT_EQ(sim.not_simulated, 0);
  for (size_t j = 0; j < 7; ++j) {
    const Trajectory& t = sim.trajectories[j];
    EXPECT_EQ(t.sample_count, counts[j]);  // the sink saw every sample
    EXPECT_GT(t.sample_count, 2);
    EXPECT_EQ(static_cast<int64_t>(t.samples.size()), j < 2 ? t.sample_count : 2) << j;
    if (j >= 2) {
      EXPECT_EQ(t.samples.capacity(), 2u) << j;  // the memory is given back
    }
  }
  // Into a directory: one CSV row per recorded sample, and no temporary file left.
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / StrCat("lyap_stream_", ::getpid());
  std::filesystem::create_directories(dir);
  const ModelSimulation into = SimulateModelInto(model, starts, {}, region, "box", {}, dir, stream);
  std::ifstream csv(dir / "trajectories.csv");
  std::string line;
  std::vector<int64_t> rows(7, 0);
  std::getline(csv, line);  // header
  while (std::getline(csv, line)) ++rows[std::stoul(line.substr(0, line.find(',')))];
  for (size_t j = 0; j < 7; ++j) EXPECT_EQ(rows[j], into.trajectories[j].sample_count);
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) files += !!entry.exists();
  EXPECT_EQ(files, 2);  // trajectories.csv and simulation.json
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lyap
