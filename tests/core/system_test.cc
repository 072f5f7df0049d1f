#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/math/interval.h"
#include "core/systems/cartpole.h"
#include "core/systems/hcw.h"
#include "core/systems/path_following.h"
#include "core/systems/pendulum.h"
#include "core/systems/problem.h"
#include "core/systems/quadrotor2d.h"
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
  for (const SystemEntry& entry : registry.entries()) {
    auto system = registry.Create(entry.name, {});
    ExpectJacobiansMatch(*system, system->equilibrium_state());
    for (int trial = 0; trial < 20; ++trial)
      ExpectJacobiansMatch(*system, RandomPoint(system->default_domain(), rng));
  }
}

// s* is an equilibrium with u* (to rounding), inside Omega and the input box, for every
// built-in; and the interval extension encloses the point values on random small boxes.
TEST(SystemTest, EveryBuiltinHasItsEquilibriumAndEnclosesItsValues) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  std::mt19937_64 rng(3);
  for (const SystemEntry& entry : registry.entries()) {
    SCOPED_TRACE(entry.name);
    const Problem p = Problem::Default(registry.Create(entry.name, {}));
    const int n = p.n(), m = p.m();
    EXPECT_TRUE(p.domain.Contains(p.s_star));
    EXPECT_TRUE(p.input_bounds.Contains(p.u_star));
    Vec f(n);
    Mat g(n, m);
    p.system->Evaluate(p.s_star.data(), f.data(), g.data());
    EXPECT_LT((f + g * p.u_star).cwiseAbs().maxCoeff(), 1e-12);
    for (int trial = 0; trial < 20; ++trial) {
      const Vec center = RandomPoint(p.domain, rng);
      const Vec width = 0.05 * (p.domain.hi - p.domain.lo);
      std::vector<Interval> box(n), fi(n), gi(n * m);
      for (int i = 0; i < n; ++i) box[i] = Interval(center[i] - width[i], center[i] + width[i]);
      p.system->EvaluateInterval(box.data(), fi.data(), gi.data());
      for (int k = 0; k < 5; ++k) {
        Vec s(n);
        for (int i = 0; i < n; ++i)
          s[i] = center[i] + width[i] * std::uniform_real_distribution<double>(-1, 1)(rng);
        p.system->Evaluate(s.data(), f.data(), g.data());
        for (int i = 0; i < n; ++i) EXPECT_TRUE(fi[i].contains(f[i])) << i;
        for (int i = 0; i < n * m; ++i) EXPECT_TRUE(gi[i].contains(g.data()[i])) << i;
      }
    }
  }
}

TEST(SystemTest, HcwAsPrintedInThePaperAndTextbookOnRequest) {
  const double n = 1.1127e-3, s[4] = {0.3, -0.2, 0.5, -0.7};
  double f[4], g[8];
  Hcw({{"n", n}, {"textbook", 0.0}}).Evaluate(s, f, g);
  EXPECT_DOUBLE_EQ(f[0], 0.5);
  EXPECT_DOUBLE_EQ(f[1], -0.7);
  EXPECT_NEAR(f[2], 3 * n * n * 0.3 + 2 * n * -0.7, 1e-18);
  EXPECT_NEAR(f[3], -2 * n * -0.7, 1e-18);
  const double g_expected[8] = {0, 0, 1, 0, 0, 0, 0, 1};
  for (int k = 0; k < 8; ++k) EXPECT_EQ(g[k], g_expected[k]);
  Hcw({{"n", n}, {"textbook", 1.0}}).Evaluate(s, f, g);
  EXPECT_NEAR(f[3], -2 * n * 0.5, 1e-18);
}

TEST(SystemTest, QuadrotorHoversAtHalfItsWeightPerRotor) {
  const Quadrotor2d q({{"m", 0.486}, {"l", 0.25}, {"I", 0.00383}, {"g", 9.81}});
  EXPECT_NEAR(q.equilibrium_input()[0], 0.486 * 9.81 / 2, 1e-15);
  const double s[6] = {0.1, -0.2, 0.25, 0.3, -0.4, 0.2}, u[2] = {2.0, 3.0};
  double f[6], g[12];
  q.Evaluate(s, f, g);
  const double acc[6] = {0.3,
                         -0.4,
                         0.2,
                         -std::sin(0.25) * 5.0 / 0.486,
                         std::cos(0.25) * 5.0 / 0.486 - 9.81,
                         0.25 * (2.0 - 3.0) / 0.00383};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(f[i] + g[i] * u[0] + g[6 + i] * u[1], acc[i], 1e-12);
}

// u* = W / 2 with W = fl(m g) is an exact equilibrium, and the grouped interval drift shows it
// (its enclosure at (s*, u*) is the point 0); elsewhere that drift encloses f + g u at points
// of random boxes and inputs.
TEST(SystemTest, QuadrotorEquilibriumIsExactAndItsGroupedDriftEnclosesTheModel) {
  const Quadrotor2d q({{"m", 0.486}, {"l", 0.25}, {"I", 0.00383}, {"g", 9.81}});
  const Vec u_star = q.equilibrium_input();
  Interval s[6], out[6];
  for (int i = 0; i < 6; ++i) s[i] = Interval(0.0);
  q.EncloseDriftWithInput(s, u_star.data(), out);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(out[i].lo, 0.0) << i;
    EXPECT_EQ(out[i].hi, 0.0) << i;
  }
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Box domain = q.default_domain();
  for (int trial = 0; trial < 200; ++trial) {
    Vec lo(6), hi(6), point(6);
    for (int i = 0; i < 6; ++i) {
      const double a = domain.lo[i] + (domain.hi[i] - domain.lo[i]) * unit(rng);
      const double w = (trial % 2 == 0 ? 0.0 : 0.1 * unit(rng));
      lo[i] = a;
      hi[i] = a + w;
      point[i] = a + w * unit(rng);
      s[i] = Interval(lo[i], hi[i]);
    }
    const double u[2] = {q.default_input_bounds().hi[0] * unit(rng),
                         q.default_input_bounds().hi[1] * unit(rng)};
    q.EncloseDriftWithInput(s, u, out);
    double f[6], g[12];
    q.Evaluate(point.data(), f, g);
    for (int i = 0; i < 6; ++i) {
      const double v = f[i] + g[i] * u[0] + g[6 + i] * u[1];
      EXPECT_LE(out[i].lo, v + 1e-12) << trial << " " << i;
      EXPECT_GE(out[i].hi, v - 1e-12) << trial << " " << i;
    }
  }
}

// The control-affine split against the cart-pole equations as usually written (Florian 2007,
// frictionless): theta'' from the force, then x'' from theta''.
TEST(SystemTest, CartPoleMatchesTheUnsplitEquations) {
  const double M = 1.0, mp = 0.1, l = 0.5, grav = 9.8;
  const CartPole cp({{"M", M}, {"m_p", mp}, {"l", l}, {"g", grav}});
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec s = RandomPoint(cp.default_domain(), rng);
    const double u = std::uniform_real_distribution<double>(-10, 10)(rng);
    const double th = s[1], w = s[3], total = M + mp;
    const double theta_acc =
        (grav * std::sin(th) + std::cos(th) * (-u - mp * l * w * w * std::sin(th)) / total) /
        (l * (4.0 / 3.0 - mp * std::cos(th) * std::cos(th) / total));
    const double x_acc = (u + mp * l * (w * w * std::sin(th) - theta_acc * std::cos(th))) / total;
    double f[4], g[4];
    cp.Evaluate(s.data(), f, g);
    EXPECT_NEAR(f[2] + g[2] * u, x_acc, 1e-12);
    EXPECT_NEAR(f[3] + g[3] * u, theta_acc, 1e-12);
    EXPECT_EQ(f[0], s[2]);
    EXPECT_EQ(f[1], s[3]);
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
  EXPECT_THROW(registry.Create("acrobot", {}), InputError);
  EXPECT_THROW(registry.Create("pendulum", {{"mass", 1.0}}), InputError);
  EXPECT_THROW(registry.Create("pendulum", {{"m", std::nan("")}}), InputError);
  EXPECT_THROW(registry.Create("pendulum", {{"m", INFINITY}}), InputError);
  EXPECT_THROW(registry.Create("pendulum", {{"m", -1.0}}), InputError);
  try {
    registry.Create("acrobot", {});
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

// s' = (1 / (x0 - 0.6), 0, 0, 0): a pole inside [-1, 1]^4 that the sample of Omega reaches.
class PoleSystem final : public testing::CubeTestSystem<PoleSystem> {
 public:
  PoleSystem() : CubeTestSystem(4, 2, 1.0, 1.0) {}
  std::string name() const override { return "pole"; }
  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    f[0] = s[0] * s[0] / (s[0] - 0.6);  // 0 at s* = 0
    for (int i = 1; i < 4; ++i) f[i] = T(0.0);
    for (int i = 0; i < 8; ++i) g[i] = T(i % 5 == 0 ? 1.0 : 0.0);
  }
};

TEST(SystemTest, DynamicsThatAreNotFiniteInsideTheDomainAreRefused) {
  try {
    Problem::Default(std::make_shared<PoleSystem>());
    ADD_FAILURE() << "a pole at x0 = 0.6 inside the domain was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("are not finite at s = "), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lyap
