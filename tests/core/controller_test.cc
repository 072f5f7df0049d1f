#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/control/closed_loop.h"
#include "core/control/controller.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

using testing::RandomPoint;

ClfControllerOptions PaperOptions() {
  ClfControllerOptions o;
  o.q1 = Vec::Constant(1, 2.0);
  o.q2 = Vec::Constant(1, 1000.0);
  return o;
}

Problem MakeProblem(const std::string& name, const ParameterValues& params = {}) {
  return Problem::Default(SystemRegistry::WithBuiltins().Create(name, params));
}

// u stays inside the bounds for any a and c, including huge a and c near 0 where u1 blows up.
TEST(ClfBoundedControllerTest, OutputInsideBounds) {
  for (const std::string name : {"pendulum", "path_following"}) {
    const Problem p = MakeProblem(name);
    const ClfBoundedController u(PaperOptions(), p.input_bounds, p.u_star);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> N(0.0, 1.0);
    for (int trial = 0; trial < 20000; ++trial) {
      const double a = std::pow(10.0, 4 * N(rng)) * (N(rng) > 0 ? 1 : -1);
      const double c =
          std::pow(10.0, 4 * N(rng)) * (N(rng) > 0 ? 1 : -1) * (trial % 7 == 0 ? 0 : 1);
      double ut;
      u.Compute(nullptr, a, &c, &ut, nullptr);
      const double uu = ut + p.u_star[0];
      EXPECT_GE(uu, p.input_bounds.lo[0]);
      EXPECT_LE(uu, p.input_bounds.hi[0]);
    }
  }
}

// The PF trap: with grad V(s*) = 0 the implemented controller must give u(s*) = u* = v, so
// s* is an equilibrium of the closed loop.
TEST(ClfBoundedControllerTest, KeepsEquilibriumInput) {
  for (double v : {1.0, 1.5, 2.0}) {
    const Problem p = MakeProblem("path_following", {{"v", v}});
    const ClfBoundedController u(PaperOptions(), p.input_bounds, p.u_star);
    SosClfOptions o;
    const SosClf clf = SosClf::Random(o, p.s_star, 10);
    const ClosedLoop loop(p, clf, u);
    Vec grad;
    testing::EvaluateV(clf, p.s_star, &grad);
    PointTerms pt;
    loop.EvaluatePoint(p.s_star.data(), grad.data(), pt);
    EXPECT_EQ(pt.u_tilde[0], 0.0);
    EXPECT_EQ(pt.u_tilde[0] + p.u_star[0], v);
    EXPECT_NEAR((pt.f_tilde + pt.g * pt.u_tilde).norm(), 0.0, 1e-15);
  }
}

// Where u1 is not clipped, V' = a eps/(c^2+eps) - q1 c tanh(q2 c) (the paper's eq. (6)).
TEST(ClfBoundedControllerTest, CancelsDriftWhereUnclipped) {
  const Problem p = MakeProblem("pendulum");
  const ClfBoundedController u(PaperOptions(), p.input_bounds, p.u_star);
  for (double a : {-3.0, 0.5, 7.0})
    for (double c : {0.4, -1.0, 2.5}) {
      double ut;
      u.Compute(nullptr, a, &c, &ut, nullptr);
      const double V_dot = a + c * ut;
      EXPECT_NEAR(V_dot, -2.0 * c * std::tanh(1000.0 * c), 1e-10);
    }
}

TEST(ClfBoundedControllerTest, PartialsMatchFiniteDifferences) {
  const Problem p = MakeProblem("path_following");
  const ClfBoundedController u(PaperOptions(), p.input_bounds, p.u_star);
  auto U = [&](double a, double c) {
    double ut;
    u.Compute(nullptr, a, &c, &ut, nullptr);
    return ut;
  };
  // Unclipped, clipped, and near the saturation boundary on either side.
  for (auto [a, c] : {std::pair{0.3, 0.5},
                      {5.0, 0.1},
                      {-0.01, 0.002},
                      {-0.001, 0.002},
                      {-1.9, 1.0},
                      {-2.1, 1.0}}) {
    double ut;
    ControlPartials d;
    u.Compute(nullptr, a, &c, &ut, &d);
    const double h = 1e-7;
    EXPECT_NEAR(d.du_da[0], (U(a + h, c) - U(a - h, c)) / (2 * h), 1e-5) << a << " " << c;
    EXPECT_NEAR(d.du_dc(0, 0), (U(a, c + h) - U(a, c - h)) / (2 * h),
                1e-4 * (1 + std::abs(d.du_dc(0, 0))))
        << a << " " << c;
  }
}

TEST(ClfBoundedControllerTest, RejectsBoundsWithoutRoomForUStar) {
  const Problem p = MakeProblem("path_following", {{"v", 4.0}});  // u* = 4, u_max - q1 = 3
  EXPECT_THROW(ClfBoundedController(PaperOptions(), p.input_bounds, p.u_star), InputError);
  ClfControllerOptions bad = PaperOptions();
  bad.q2[0] = -1;
  EXPECT_THROW(ClfBoundedController(bad, p.input_bounds, p.u_star), InputError);
}

TEST(LqrControllersTest, StayInsideBoundsAndVanishAtEquilibrium) {
  const Problem p = MakeProblem("path_following", {{"v", 2.0}});
  Mat K(1, 2);
  K << -30.0, -12.0;
  const LqrController lqr(K, p.input_bounds, p.u_star);
  const TanhLqrController tanh_lqr(K, Vec(), p.input_bounds, p.u_star);
  EXPECT_DOUBLE_EQ(tanh_lqr.u_amp()[0], 3.0);  // min(5 - 2, 2 + 5)
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 1000; ++trial) {
    const Vec ds = RandomPoint(p.domain, rng);
    for (const Controller* u :
         {static_cast<const Controller*>(&lqr), static_cast<const Controller*>(&tanh_lqr)}) {
      double ut;
      u->Compute(ds.data(), 0.0, nullptr, &ut, nullptr);
      EXPECT_GE(ut + p.u_star[0], p.input_bounds.lo[0]);
      EXPECT_LE(ut + p.u_star[0], p.input_bounds.hi[0]);
    }
  }
  const Vec zero = Vec::Zero(2);
  double ut;
  lqr.Compute(zero.data(), 0.0, nullptr, &ut, nullptr);
  EXPECT_EQ(ut, 0.0);
  tanh_lqr.Compute(zero.data(), 0.0, nullptr, &ut, nullptr);
  EXPECT_EQ(ut, 0.0);
  EXPECT_THROW(TanhLqrController(K, Vec::Constant(1, 4.0), p.input_bounds, p.u_star), InputError);
}

}  // namespace
}  // namespace lyap
