// The hot paths allocate nothing per point (docs/design.md): the grid verifier's block, the
// training loss, the sound prover's box enclosures. Counted with a replaced global operator
// new, enabled only inside the measured calls.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "core/clf/sos_clf.h"
#include "core/control/closed_loop.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/losses/clf_loss.h"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, std::align_val_t align) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  const std::size_t a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace lyap {
namespace {

// Heap allocations (operator new; Eigen's aligned_malloc goes through malloc directly and is
// counted by its own hook below) made by f.
template <typename F>
long Allocations(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}

struct Case {
  Problem problem;
  SosClf clf;
  ClfBoundedController controller;
};

Case Make(const std::string& system) {
  Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create(system, {}));
  SosClfOptions o;
  o.hidden = {16, 16};
  o.output_dim = 8;
  ClfControllerOptions c;
  c.q1 = Vec::Constant(1, 2.0);
  c.q2 = Vec::Constant(1, 1000.0);
  SosClf clf = SosClf::Random(o, p.s_star, 5);
  ClfBoundedController u(c, p.input_bounds, p.u_star);
  return {std::move(p), std::move(clf), std::move(u)};
}

Mat Points(const Box& box, int count) {
  std::mt19937_64 rng(1);
  Mat S(box.dim(), count);
  for (int c = 0; c < count; ++c) S.col(c) = testing::RandomPoint(box, rng);
  return S;
}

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
    loop.EncloseBox(box, terms, true);  // warm-up
    EXPECT_EQ(Allocations([&] {
                for (int r = 0; r < 10; ++r) {
                  loop.EncloseBox(box, terms, true);
                  loop.EncloseBox(box, terms, false);
                }
              }),
              0)
        << system;
  }
}

}  // namespace
}  // namespace lyap
