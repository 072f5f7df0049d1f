#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/systems/path_following.h"
#include "core/systems/pendulum.h"
#include "core/systems/problem.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

using testing::CentralDifference;
using testing::RandomPoint;

// Df and Dg from automatic differentiation against central differences of f and g.
void ExpectJacobiansMatch(const ControlAffineSystem& system, const Vec& s) {
  const int n = system.state_dim(), m = system.input_dim();
  Mat Df(n, n), Dg(n, n * m);
  system.EvaluateJacobians(s.data(), Df.data(), Dg.data());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      auto fi = [&](const Vec& x) {
        Vec f(n);
        Mat g(n, m);
        system.Evaluate(x.data(), f.data(), g.data());
        return f[i];
      };
      EXPECT_NEAR(Df(i, j), CentralDifference(fi, s, j, 1e-6), 1e-6 * (1 + std::abs(Df(i, j))));
      for (int k = 0; k < m; ++k) {
        auto gik = [&](const Vec& x) {
          Vec f(n);
          Mat g(n, m);
          system.Evaluate(x.data(), f.data(), g.data());
          return g(i, k);
        };
        EXPECT_NEAR(Dg(i, k * n + j), CentralDifference(gik, s, j, 1e-6), 1e-6);
      }
    }
}

TEST(SystemTest, JacobiansMatchFiniteDifferences) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  std::mt19937_64 rng(1);
  for (const std::string name : {"pendulum", "path_following"}) {
    auto system = registry.Create(name, {});
    ExpectJacobiansMatch(*system, system->equilibrium_state());
    for (int trial = 0; trial < 20; ++trial)
      ExpectJacobiansMatch(*system, RandomPoint(system->default_domain(), rng));
  }
}

TEST(SystemTest, PendulumDynamicsAsInThePaper) {
  const InvertedPendulum p({{"m", 1.2}, {"l", 0.8}, {"g", 9.81}, {"D", 0.1}});
  const double s[2] = {0.7, -1.3};
  double f[2], g[2];
  p.Evaluate(s, f, g);
  const double inertia = 1.2 * 0.8 * 0.8;
  EXPECT_DOUBLE_EQ(f[0], -1.3);
  EXPECT_NEAR(f[1], (1.2 * 9.81 * 0.8 * std::sin(0.7) + 0.1 * 1.3) / inertia, 1e-14);
  EXPECT_NEAR(g[1], 1.0 / inertia, 1e-15);
  EXPECT_EQ(g[0], 0.0);
}

TEST(SystemTest, PathFollowingEquilibriumNeedsUStarEqualToV) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("path_following", {{"v", 1.5}}));
  EXPECT_DOUBLE_EQ(p.u_star[0], 1.5);
  double f[2], g[2];
  p.system->Evaluate(p.s_star.data(), f, g);
  EXPECT_NEAR(f[1], -1.5, 1e-15);  // f(s*) != 0: the drift needs u* to vanish
  EXPECT_NEAR(f[1] + g[1] * p.u_star[0], 0.0, 1e-15);
}

TEST(SystemTest, RegistryRejectsBadNamesAndValues) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  EXPECT_THROW(registry.Create("cartpole", {}), InputError);
  EXPECT_THROW(registry.Create("pendulum", {{"mass", 1.0}}), InputError);
  EXPECT_THROW(registry.Create("pendulum", {{"m", std::nan("")}}), InputError);
  EXPECT_THROW(registry.Create("pendulum", {{"m", INFINITY}}), InputError);
  EXPECT_THROW(registry.Create("pendulum", {{"m", -1.0}}), InputError);
  try {
    registry.Create("cartpole", {});
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pendulum"), std::string::npos) << e.what();
  }
}

TEST(SystemTest, ProblemValidationNamesTheProblem) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  Problem p = Problem::Default(registry.Create("pendulum", {}));
  Problem bad = p;
  bad.domain.lo << 0.5, -4;  // excludes s* = 0
  EXPECT_THROW(bad.Validate(), InputError);
  bad = p;
  bad.input_bounds.lo[0] = 1.0;  // excludes u* = 0
  EXPECT_THROW(bad.Validate(), InputError);
  bad = p;
  bad.domain.hi[1] = std::nan("");
  EXPECT_THROW(bad.Validate(), InputError);
  bad = p;
  bad.u_star[0] = 3.0;  // not an equilibrium input
  EXPECT_THROW(bad.Validate(), InputError);

  Problem pf = Problem::Default(registry.Create("path_following", {}));
  pf.input_bounds.lo[0] = 1.5;  // u* = v = 1 outside [1.5, 5]
  EXPECT_THROW(pf.Validate(), InputError);
  // kappa = 1.3: d_e = 1/kappa lies inside the default domain, where the model is singular.
  EXPECT_THROW(Problem::Default(registry.Create("path_following", {{"kappa", 1.3}})), InputError);
  EXPECT_NO_THROW(Problem::Default(registry.Create("path_following", {{"kappa", 1.2}})));
}

}  // namespace
}  // namespace lyap
