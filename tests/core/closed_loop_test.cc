#include <gtest/gtest.h>

#include "core/clf/quadratic_clf.h"
#include "core/control/closed_loop.h"
#include "core/math/riccati.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/loop/trainer.h"

namespace lyap {
namespace {

struct Case {
  std::string name;
  Model model;
};

std::vector<Case> Cases() {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  std::vector<Case> cases;
  for (const std::string system : {"pendulum", "path_following"}) {
    TrainerOptions o;
    o.sos.network.hidden = {12, 10};
    o.sos.network.output_dim = 6;
    const Problem p = Problem::Default(registry.Create(system, {}));
    cases.push_back({system + "/sos+clf", Trainer(o).InitialModel(p)});
    const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
    cases.push_back({system + "/quadratic+lqr",
                     Model(p, std::make_unique<QuadraticClf>(lqr.P, p.s_star),
                           std::make_unique<LqrController>(lqr.K, p.input_bounds, p.u_star))});
    cases.push_back({system + "/sos+tanh_lqr", Model(p, Trainer(o).InitialModel(p).clf->Clone(),
                                                     std::make_unique<TanhLqrController>(
                                                         lqr.K, Vec(), p.input_bounds, p.u_star))});
  }
  return cases;
}

double BlockVdot(const ClosedLoop& loop, const Vec& s) {
  auto ws = loop.CreateWorkspace(1);
  Vec V(1), V_dot(1);
  loop.EvaluateBlock(s, V, V_dot, ws);
  return V_dot[0];
}

// The per-point AD path agrees with the batched path, and its gradient of V' matches
// central differences wherever V' is smooth (clip and saturation kinks are skipped: there
// two step sizes disagree).
TEST(ClosedLoopTest, ExactGradientOfVdot) {
  for (const Case& c : Cases()) {
    const ClosedLoop loop = c.model.closed_loop();
    const int n = c.model.problem.n();
    std::mt19937_64 rng(6);
    int checked = 0;
    for (int trial = 0; trial < 60; ++trial) {
      const Vec s = testing::RandomPoint(c.model.problem.domain, rng);
      Vec grad(n), grad_V(n), grad_V_block;
      const double V_dot = loop.VdotWithGradient(s.data(), grad.data());
      EXPECT_NEAR(V_dot, BlockVdot(loop, s), 1e-9 * (1 + std::abs(V_dot))) << c.name;
      const double V = loop.VWithGradient(s.data(), grad_V.data());
      EXPECT_NEAR(V, testing::EvaluateV(*c.model.clf, s, &grad_V_block), 1e-12 * (1 + V));
      EXPECT_LT((grad_V - grad_V_block).norm(), 1e-10 * (1 + grad_V.norm()));
      for (int j = 0; j < n; ++j) {
        auto F = [&](const Vec& x) { return BlockVdot(loop, x); };
        const double fd1 = testing::CentralDifference(F, s, j, 1e-6);
        const double fd2 = testing::CentralDifference(F, s, j, 5e-7);
        if (std::abs(fd1 - fd2) > 1e-5 * (1 + std::abs(fd1))) continue;  // a kink in between
        EXPECT_NEAR(grad[j], fd1, 1e-5 * (1 + std::abs(fd1))) << c.name << " at " << s.transpose();
        ++checked;
      }
    }
    EXPECT_GT(checked, 90) << c.name;  // most points are smooth
  }
}

}  // namespace
}  // namespace lyap
