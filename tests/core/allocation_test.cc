// The hot paths allocate nothing per point (docs/design.md): the grid verifier's block, the
// training loss, the sound prover's box enclosures, and the per-point AD of the solver
// verifier's callbacks and the integrator's Jacobian. Counted by interposing malloc, calloc and
// realloc (glibc's own __libc_* do the work): operator new and Eigen's aligned_malloc both
// end there, so a std::vector and an Eigen temporary are both seen. Counting is enabled only
// inside the measured calls.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>

#include "core/clf/network_clf.h"
#include "core/clf/quadratic_clf.h"
#include "core/clf/sos_clf.h"
#include "core/control/closed_loop.h"
#include "core/control/network_controller.h"
#include "core/control/switching_points.h"
#include "core/systems/learned_system.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/losses/clf_loss.h"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void Count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
}
}  // namespace

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* malloc(std::size_t size) {
  Count();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  Count();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  Count();
  return __libc_realloc(p, size);
}
}

namespace lyap {
namespace {

// Heap allocations made by f (every thread's).
template <typename F>
long Allocations(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}

using Case = testing::SosClfCase;

Case Make(const std::string& system) { return testing::MakeSosClfCase(system, 5, {16, 16}, 8); }

Mat Points(const Box& box, int count) { return testing::RandomPoints(box, count, 1); }

TEST(AllocationTest, GridBlockAllocatesNothing) {
  const Case k = Make("pendulum");
  const ClosedLoop loop(k.problem, k.clf, k.controller);
  constexpr int kBlock = 1024;
  ClosedLoop::Workspace ws = loop.CreateWorkspace(kBlock);
  const Mat S = Points(k.problem.domain, kBlock);
  Vec V(kBlock), V_dot(kBlock);
  loop.EvaluateBlock(S, V, V_dot, ws);  // warm-up
  EXPECT_EQ(Allocations([&] { loop.EvaluateBlock(S, V, V_dot, ws); }), 0);
  EXPECT_EQ(
      Allocations([&] { loop.EvaluateBlock(S.leftCols(17), V.head(17), V_dot.head(17), ws); }), 0);
}

// Allocations of one EvaluateBlock over the first `count` columns of S (after a warm-up).
long BlockAllocations(const ClosedLoop& loop, const Mat& S, int count) {
  ClosedLoop::Workspace ws = loop.CreateWorkspace(static_cast<int>(S.cols()));
  Vec V(S.cols()), V_dot(S.cols());
  loop.EvaluateBlock(S, V, V_dot, ws);
  return Allocations(
      [&] { loop.EvaluateBlock(S.leftCols(count), V.head(count), V_dot.head(count), ws); });
}

// The quadratic CLF (the LQR baseline's) with the LQR law.
TEST(AllocationTest, QuadraticClfBlockAllocatesNothing) {
  const Case k = Make("pendulum");
  const QuadraticClf clf((Mat(2, 2) << 3.0, 1.0, 1.0, 2.0).finished(), k.problem.s_star);
  const LqrController u(Mat::Constant(1, 2, -1.0), k.problem.input_bounds, k.problem.u_star);
  const ClosedLoop loop(k.problem, clf, u);
  EXPECT_EQ(BlockAllocations(loop, Points(k.problem.domain, 256), 256), 0);
}

// The same block on learned dynamics (two network passes per block, core/systems/
// learned_system.h), with u* != 0 (path following) and with two inputs (hcw). With four
// states the SOS CLF's block products allocate a fixed few buffers per call (the same without
// learned dynamics: Eigen's product blocking for larger blocks), not one per point.
TEST(AllocationTest, LearnedDynamicsBlockAllocatesPerCallNotPerPoint) {
  for (const Case& k : {Make("path_following"), testing::MakeSosClfCase("hcw", 5, {16, 16}, 8,
                                                                        /*q1=*/0.5)}) {
    const int n = k.problem.n(), m = k.problem.m();
    Problem p = k.problem;
    p.system = std::make_shared<LearnedSystem>(
        k.problem.system, Mlp::Random(n, {32}, n * n, Activation::kTanh, Activation::kIdentity, 1),
        Mlp::Random(n, {32}, n * m, Activation::kTanh, Activation::kIdentity, 2), p.s_star,
        p.u_star);
    const ClosedLoop loop(p, k.clf, k.controller);
    const ClosedLoop base(k.problem, k.clf, k.controller);
    const Mat S = Points(p.domain, 256);
    const long learned = BlockAllocations(loop, S, 256);
    EXPECT_LE(learned, 4) << "m = " << m;  // a per-point allocation would give 256 or more
    EXPECT_EQ(learned, BlockAllocations(base, S, 256)) << "m = " << m;  // nothing of its own
    if (n == 2) {
      EXPECT_EQ(learned, 0);
    }
  }
}

// The projection onto the switching surface (two inputs, hcw, with a prior): each call
// allocates its result and bookkeeping, the same for 20 starts as for 200, nothing per
// point or Gauss-Newton step.
TEST(AllocationTest, SwitchingSurfacePointsAllocateNothingPerPoint) {
  const Case k = testing::MakeSosClfCase("hcw", 5, {16, 16}, 8, /*q1=*/0.5);
  const int n = k.problem.n();
  const SosClf with_prior(k.clf.phi(), k.clf.k(), k.problem.s_star,
                          Mat::Identity(n, n) + Mat::Constant(n, n, 0.25));
  const ClosedLoop loop(k.problem, with_prior, k.controller);
  const Mat S = Points(k.problem.domain, 200);
  SwitchingPointsOptions o;
  o.threads = 1;
  const Mat warm = SwitchingSurfacePoints(loop, S, k.problem.domain, o);
  ASSERT_GT(warm.cols(), 10);
  const Mat few = S.leftCols(20);
  const long per_call =
      Allocations([&] { SwitchingSurfacePoints(loop, few, k.problem.domain, o); });
  EXPECT_EQ(Allocations([&] { SwitchingSurfacePoints(loop, S, k.problem.domain, o); }), per_call);
  EXPECT_LE(per_call, 8);
}

// The SOS CLF with a quadratic prior (hcw's default V): the prior's product P ds adds nothing
// per call in 2-D and nothing of its own beyond the SOS block's fixed buffers in 4-D; its box
// enclosures (mean-value and second-order) allocate nothing.
TEST(AllocationTest, QuadraticPriorAddsNothingPerPoint) {
  for (const Case& k : {Make("pendulum"), testing::MakeSosClfCase("hcw", 5, {16, 16}, 8,
                                                                  /*q1=*/0.5)}) {
    const int n = k.problem.n();
    const SosClf with_prior(k.clf.phi(), k.clf.k(), k.problem.s_star,
                            Mat::Identity(n, n) + Mat::Constant(n, n, 0.25));
    const ClosedLoop loop(k.problem, with_prior, k.controller);
    const ClosedLoop base(k.problem, k.clf, k.controller);
    const Mat S = Points(k.problem.domain, 256);
    EXPECT_EQ(BlockAllocations(loop, S, 256), BlockAllocations(base, S, 256)) << "n = " << n;
    EXPECT_LE(BlockAllocations(loop, S, 256), 4) << "n = " << n;  // per point: 256 or more
    if (n == 2) {
      EXPECT_EQ(BlockAllocations(loop, S, 256), 0);
    }
    Interval box[kMaxStateDim];
    for (int i = 0; i < n; ++i) box[i] = Interval(0.01 * i, 0.01 * i + 0.02);
    ClosedLoop::BoxTerms terms;
    loop.EncloseBox(box, terms, ClosedLoop::BoxForm::kMeanValue);  // warm-up (thread-local scratch)
    EXPECT_EQ(Allocations([&] { loop.EncloseBox(box, terms, ClosedLoop::BoxForm::kMeanValue); }), 0)
        << "n = " << n;
    // The second-order step too (its jets' network scratch is thread-local as well).
    EXPECT_TRUE(loop.NarrowBySecondOrder(box, terms));
    EXPECT_EQ(Allocations([&] { loop.NarrowBySecondOrder(box, terms); }), 0) << "n = " << n;
  }
}

// LSNNC's pair (a leaky ReLU V with a learned R, a network controller) on the grid verifier's
// block with its Euler step (the discrete-time criterion), with one input (pendulum) and two
// (hcw): nothing per point.
TEST(AllocationTest, LsnncBlockAndEulerStepAllocateNothingPerPoint) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  for (const char* name : {"pendulum", "hcw"}) {
    const Problem p = Problem::Default(registry.Create(name, {}));
    const int n = p.n(), m = p.m();
    Mat R = Mat::Zero(n + 2, n);
    R.topRows(n).setIdentity();
    R.bottomRows(2).setOnes();
    const NetworkClf clf(
        Mlp::Random(n, {8, 8, 6}, 1, Activation::kLeakyRelu, Activation::kIdentity, 3), true, 0.8,
        p.s_star, R);
    const NetworkController u(
        Mlp::Random(n, {8, 8}, m, Activation::kLeakyRelu, Activation::kIdentity, 4), p.input_bounds,
        p.s_star, p.u_star);
    const ClosedLoop loop(p, clf, u);
    const Mat S = Points(p.domain, 256);
    ClosedLoop::Workspace ws = loop.CreateWorkspace(256);
    Vec V(256), V_dot(256), V_next(256);
    auto block = [&](int count) {
      loop.EvaluateBlock(S.leftCols(count), V.head(count), V_dot.head(count), ws);
      loop.EvaluateEulerStep(S.leftCols(count), 0.01, V_next.head(count), ws);
    };
    block(256);  // warm-up
    const long few = Allocations([&] { block(16); }), all = Allocations([&] { block(256); });
    EXPECT_EQ(few, all) << name << ": allocations grow with the number of points";
    EXPECT_LE(all, 8) << name;
  }
}

// The loss sets up its per-thread workspaces once per call; the count must not grow with the
// number of points.
TEST(AllocationTest, LossAllocatesPerCallNotPerPoint) {
  const Case k = Make("path_following");
  const ClfLoss loss(ClfLossOptions{}, k.problem);
  const Mat few = Points(k.problem.domain, 2048), many = Points(k.problem.domain, 8 * 2048);
  Vec gradient;
  loss.Evaluate(k.clf, k.controller, many, &gradient);  // warm-up (threads, sizes)
  const long a = Allocations([&] { loss.Evaluate(k.clf, k.controller, few, &gradient); });
  const long b = Allocations([&] { loss.Evaluate(k.clf, k.controller, many, &gradient); });
  EXPECT_EQ(a, b) << "allocations grow with the number of points";
}

// The sound prover encloses V, grad V, f, g, a, c over boxes, tens of thousands per proof.
TEST(AllocationTest, BoxEnclosureAllocatesNothing) {
  for (const std::string system : {"pendulum", "path_following"}) {
    const Case k = Make(system);
    const ClosedLoop loop(k.problem, k.clf, k.controller);
    const int n = k.problem.n();
    Interval box[kMaxStateDim];
    for (int i = 0; i < n; ++i) box[i] = Interval(0.01 * i, 0.01 * i + 0.02);
    ClosedLoop::BoxTerms terms;
    loop.EncloseBox(box, terms, ClosedLoop::BoxForm::kMeanValue);  // warm-up
    EXPECT_EQ(Allocations([&] {
                for (int r = 0; r < 10; ++r) {
                  loop.EncloseBox(box, terms, ClosedLoop::BoxForm::kMeanValue);
                  loop.EncloseBox(box, terms, ClosedLoop::BoxForm::kNatural);
                }
              }),
              0)
        << system;
  }
}

// The Ipopt callbacks (V' and its exact gradient, V and its gradient) and CVODE's field and
// Jacobian run per point in AD scalars with their derivatives on the stack.
TEST(AllocationTest, PointAutomaticDifferentiationAllocatesNothing) {
  for (const std::string system : {"pendulum", "path_following", "hcw"}) {  // hcw: m = 2
    // hcw's inputs are bounded by 1, so its gain q1 must stay below that.
    const Case k = testing::MakeSosClfCase(system, 5, {16, 16}, 8, system == "hcw" ? 0.5 : 2.0);
    const ClosedLoop loop(k.problem, k.clf, k.controller);
    const int n = k.problem.n();
    const Mat S = Points(k.problem.domain, 20);
    double grad[kMaxStateDim], jacobian[kMaxStateDim * kMaxStateDim];
    loop.VdotWithGradient(S.col(0).data(), grad);  // warm-up (thread-local buffers)
    loop.VWithGradient(S.col(0).data(), grad);
    loop.VectorFieldJacobian(S.col(0).data(), jacobian);
    double sum = 0.0;
    EXPECT_EQ(Allocations([&] {
                for (int j = 0; j < S.cols(); ++j) {
                  sum += loop.VdotWithGradient(S.col(j).data(), grad);
                  sum += loop.VWithGradient(S.col(j).data(), grad);
                  loop.VectorFieldJacobian(S.col(j).data(), jacobian);
                  sum += jacobian[n * n - 1];
                }
              }),
              0)
        << system;
    EXPECT_TRUE(std::isfinite(sum));
  }
}

}  // namespace
}  // namespace lyap
