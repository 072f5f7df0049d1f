#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/control/closed_loop.h"
#include "core/control/controller.h"
#include "core/math/autodiff.h"
#include "core/math/interval_jet.h"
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
  // The message names the largest q1 that fits (u_max - u* = 1) and a value that works.
  try {
    ClfBoundedController(PaperOptions(), p.input_bounds, p.u_star);
    ADD_FAILURE() << "u* = 4 leaves no room for q1 = 2";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("q1 must be below 1 (e.g. --set q1=0.5)"),
              std::string::npos)
        << e.what();
  }
  ClfControllerOptions fits = PaperOptions();
  fits.q1[0] = 0.5;
  EXPECT_NO_THROW(ClfBoundedController(fits, p.input_bounds, p.u_star));
  // Two inputs (hcw, |u_i| <= 1, u* = 0): the first fits, the second is named with its room.
  const Problem h = MakeProblem("hcw", {});
  ClfControllerOptions two;
  two.q1 = (Vec(2) << 0.5, 1.5).finished();
  two.q2 = Vec::Constant(2, 1000.0);
  try {
    ClfBoundedController(two, h.input_bounds, h.u_star);
    ADD_FAILURE() << "q1 = 1.5 leaves no room on input 1";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("input 1 has bounds"), std::string::npos) << what;
    EXPECT_NE(what.find("q1 must be below 1 (e.g. --set q1=0.5)"), std::string::npos) << what;
  }
  two.q1[1] = 0.5;
  EXPECT_NO_THROW(ClfBoundedController(two, h.input_bounds, h.u_star));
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

// NLC's unclipped law: u* + K ds beyond the bounds, its slope 1 everywhere, its AD path and its
// interval enclosure agree, and it says it does not respect the bounds.
TEST(LqrControllersTest, UnboundedLawLeavesTheBoundsAndSaysSo) {
  const Problem p = MakeProblem("pendulum", {});
  Mat K(1, 2);
  K << -30.0, -12.0;
  const LqrController clipped(K, p.input_bounds, p.u_star);
  const LqrController free(K, p.input_bounds, p.u_star, /*clipped=*/false);
  EXPECT_EQ(clipped.kind(), "lqr");
  EXPECT_EQ(free.kind(), "lqr_unbounded");
  EXPECT_TRUE(clipped.respects_input_bounds());
  EXPECT_FALSE(free.respects_input_bounds());
  const Vec ds = (Vec(2) << 3.0, -2.0).finished();  // K ds = -66, beyond |u| <= 20
  double u_clipped, u_free;
  clipped.Compute(ds.data(), 0.0, nullptr, &u_clipped, nullptr);
  free.Compute(ds.data(), 0.0, nullptr, &u_free, nullptr);
  EXPECT_EQ(u_clipped, -20.0);
  EXPECT_EQ(u_free, -66.0);
  double u, slope;
  free.Shape(0, -66.0, u, slope);
  EXPECT_EQ(u, -66.0);
  EXPECT_EQ(slope, 1.0);
  ADScalar ds_ad[2] = {ADScalar(3.0), ADScalar(-2.0)}, u_ad;
  free.ComputeAD(ds_ad, ADScalar(0.0), nullptr, &u_ad);
  EXPECT_EQ(u_ad.value(), -66.0);
  IntervalJet ds_box[2] = {IntervalJet(Interval(2.9, 3.1)), IntervalJet(Interval(-2.1, -1.9))};
  IntervalJet u_box;
  ASSERT_TRUE(free.ComputeBox(ds_box, &u_box));
  EXPECT_LE(u_box.v.lo, -66.0);
  EXPECT_GE(u_box.v.hi, -66.0);
  EXPECT_LT(u_box.v.lo, -20.0);  // not clipped

  // Two inputs: each component leaves its own bound, none is clipped.
  const Box bounds2(Vec::Constant(2, -1.0), Vec::Constant(2, 1.0));
  const Vec u_star2 = (Vec(2) << 0.25, -0.5).finished();
  Mat K2(2, 2);
  K2 << 3.0, 0.0, 0.0, -4.0;
  const LqrController free2(K2, bounds2, u_star2, /*clipped=*/false);
  const LqrController clipped2(K2, bounds2, u_star2);
  double u2[2], c2[2];
  free2.Compute(ds.data(), 0.0, nullptr, u2, nullptr);
  clipped2.Compute(ds.data(), 0.0, nullptr, c2, nullptr);
  EXPECT_EQ(u2[0], 9.0);  // u - u* = K ds = (9, 8)
  EXPECT_EQ(u2[1], 8.0);
  EXPECT_EQ(c2[0], 1.0 - 0.25);  // clipped at u_max - u*
  EXPECT_EQ(c2[1], 1.0 + 0.5);
  EXPECT_FALSE(free2.respects_input_bounds());
}

}  // namespace
}  // namespace lyap

// Two inputs (m = 2): the CLF controller, its bounds, its equilibrium input and its exact
// partials, on boxes that are not symmetric about u*.
namespace lyap {
namespace {

struct TwoInputs {
  Box bounds{Vec(2), Vec(2)};
  Vec u_star{Vec(2)};
  ClfControllerOptions options;
  TwoInputs() {
    bounds.lo << -1.0, 0.0;
    bounds.hi << 1.0, 4.0;
    u_star << 0.25, 2.4;  // hover-like: not the middle of the box
    options.q1 = Vec(2);
    options.q1 << 0.3, 0.5;
    options.q2 = Vec(2);
    options.q2 << 100.0, 1000.0;
  }
};

TEST(ClfBoundedControllerTest, TwoInputsStayInsideBoundsAndKeepUStar) {
  const TwoInputs k;
  const ClfBoundedController u(k.options, k.bounds, k.u_star);
  ASSERT_EQ(u.input_dim(), 2);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> N(0.0, 1.0);
  int unclipped_cases = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const double a = std::pow(10.0, 3 * N(rng)) * (N(rng) > 0 ? 1 : -1);
    double c[2];
    for (double& ci : c) ci = std::pow(10.0, 3 * N(rng)) * (N(rng) > 0 ? 1 : -1);
    if (trial % 5 == 0) c[trial % 2] = 0.0;  // one channel without authority
    double ut[2];
    u.Compute(nullptr, a, c, ut, nullptr);
    for (int i = 0; i < 2; ++i) {
      EXPECT_GE(ut[i] + k.u_star[i], k.bounds.lo[i]) << a << " " << c[0] << " " << c[1];
      EXPECT_LE(ut[i] + k.u_star[i], k.bounds.hi[i]) << a << " " << c[0] << " " << c[1];
    }
    // Where no channel clips, the drift is cancelled up to the regulariser (u1 = -a c /
    // (|c|^2 + eps)): V' = a eps / (|c|^2 + eps) - sum q1_i c_i tanh(q2_i c_i).
    const double c2 = c[0] * c[0] + c[1] * c[1];
    const double eps = k.options.epsilon;
    bool unclipped = true;
    for (int i = 0; i < 2 && unclipped; ++i) {
      const double u1 = -a * c[i] / (c2 + eps);
      unclipped = u1 > k.bounds.lo[i] - k.u_star[i] + k.options.q1[i] &&
                  u1 < k.bounds.hi[i] - k.u_star[i] - k.options.q1[i];
    }
    if (unclipped) {
      ++unclipped_cases;
      const double expected = a * eps / (c2 + eps) -
                              k.options.q1[0] * c[0] * std::tanh(k.options.q2[0] * c[0]) -
                              k.options.q1[1] * c[1] * std::tanh(k.options.q2[1] * c[1]);
      EXPECT_NEAR(a + c[0] * ut[0] + c[1] * ut[1], expected,
                  1e-12 * (1 + std::abs(a) + std::abs(expected)))
          << a << " " << c[0] << " " << c[1];
    }
  }
  EXPECT_GT(unclipped_cases, 1000);  // the cancellation was exercised
  // grad V(s*) = 0 gives a = 0 and c = 0: u(s*) = u* exactly.
  const double zero_c[2] = {0.0, 0.0};
  double ut[2];
  u.Compute(nullptr, 0.0, zero_c, ut, nullptr);
  EXPECT_EQ(ut[0], 0.0);
  EXPECT_EQ(ut[1], 0.0);
}

TEST(ClfBoundedControllerTest, TwoInputPartialsMatchFiniteDifferences) {
  const TwoInputs k;
  const ClfBoundedController u(k.options, k.bounds, k.u_star);
  auto U = [&](double a, double c0, double c1, int i) {
    const double c[2] = {c0, c1};
    double ut[2];
    u.Compute(nullptr, a, c, ut, nullptr);
    return ut[i];
  };
  // Unclipped, one channel clipped, both clipped (the count of clipped channels is checked).
  for (auto [a, c0, c1, clipped] :
       {std::tuple{0.05, 0.5, -0.7, 0}, {1.5, 0.1, -1.0, 1}, {8.0, 0.3, 0.4, 2}}) {
    const double c[2] = {c0, c1};
    int clipped_channels = 0;
    for (int i = 0; i < 2; ++i) {
      const double u1 = -a * c[i] / (c0 * c0 + c1 * c1 + k.options.epsilon);
      clipped_channels += u1 <= k.bounds.lo[i] - k.u_star[i] + k.options.q1[i] ||
                          u1 >= k.bounds.hi[i] - k.u_star[i] - k.options.q1[i];
    }
    EXPECT_EQ(clipped_channels, clipped) << a << " " << c0 << " " << c1;
    double ut[2];
    ControlPartials d;
    u.Compute(nullptr, a, c, ut, &d);
    const double h = 1e-7;
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(d.du_da[i], (U(a + h, c0, c1, i) - U(a - h, c0, c1, i)) / (2 * h), 1e-5);
      EXPECT_NEAR(d.du_dc(i, 0), (U(a, c0 + h, c1, i) - U(a, c0 - h, c1, i)) / (2 * h),
                  1e-4 * (1 + std::abs(d.du_dc(i, 0))));
      EXPECT_NEAR(d.du_dc(i, 1), (U(a, c0, c1 + h, i) - U(a, c0, c1 - h, i)) / (2 * h),
                  1e-4 * (1 + std::abs(d.du_dc(i, 1))));
    }
  }
}

// Two inputs: along c = r d with r small but >> sqrt(eps), the cancellation term is the
// limit the simulator slides with (SwitchingSetLimit), and the limits lie in its box.
TEST(ClfBoundedControllerTest, SwitchingSetLimitIsTheLawNearCEqualsZero) {
  const TwoInputs k;
  const ClfBoundedController u(k.options, k.bounds, k.u_star);
  ASSERT_TRUE(u.HasSwitchingSet());
  double lo[2], hi[2];
  u.SwitchingSetBox(lo, hi);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0.1, 1.0);
  int upper = 0, lower = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double a = U(rng) * (trial % 2 ? 1 : -1);
    const double d[2] = {U(rng) * (trial % 3 ? 1 : -1), U(rng) * (trial % 5 ? -1 : 1)};
    const double r = 1e-5, c[2] = {r * d[0], r * d[1]};
    double ut[2], limit[2];
    u.Compute(nullptr, a, c, ut, nullptr);
    u.SwitchingSetLimit(a, d, limit);
    for (int i = 0; i < 2; ++i) {
      const double u1 = ut[i] + k.options.q1[i] * std::tanh(k.options.q2[i] * c[i]);
      EXPECT_NEAR(u1, limit[i], 1e-12) << a << " " << d[0] << " " << d[1];
      EXPECT_TRUE(limit[i] == lo[i] || limit[i] == hi[i]);
      upper += limit[i] == hi[i];
      lower += limit[i] == lo[i];
    }
  }
  EXPECT_GT(upper, 50);
  EXPECT_GT(lower, 50);
  for (int i = 0; i < 2; ++i) {
    EXPECT_DOUBLE_EQ(lo[i], k.bounds.lo[i] - k.u_star[i] + k.options.q1[i]);
    EXPECT_DOUBLE_EQ(hi[i], k.bounds.hi[i] - k.u_star[i] - k.options.q1[i]);
  }
  // One input has a switching surface with sides instead.
  const ClfBoundedController one(
      ClfControllerOptions{Vec::Constant(1, 1.0), Vec::Constant(1, 10.0)},
      Box(Vec::Constant(1, -5.0), Vec::Constant(1, 5.0)), Vec::Zero(1));
  EXPECT_FALSE(one.HasSwitchingSet());
  EXPECT_TRUE(one.HasSwitchingSurface());
}

// A 4-state, 2-input closed loop (two double integrators, coupled in the inputs): with the
// SOS CLF, V' of the closed loop is the derivative of V along s' = f + g u (central
// differences), and s* stays an equilibrium of the implemented loop.
TEST(ClosedLoopTest, FourStatesTwoInputs) {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = 1.0;
  A(1, 3) = 1.0;
  B(2, 0) = 1.0;
  B(3, 1) = 1.0;
  B(2, 1) = 0.3;
  const Problem p = Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 2.0));
  ClfControllerOptions o;
  o.q1 = Vec::Constant(2, 0.5);
  o.q2 = Vec::Constant(2, 100.0);
  const ClfBoundedController u(o, p.input_bounds, p.u_star);
  SosClfOptions net;
  net.hidden = {8, 8};
  net.output_dim = 4;
  const SosClf clf = SosClf::Random(net, p.s_star, 3);
  const ClosedLoop loop(p, clf, u);
  std::mt19937_64 rng(4);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec s = RandomPoint(p.domain, rng);
    Vec grad;
    testing::EvaluateV(clf, s, &grad);
    PointTerms pt;
    loop.EvaluatePoint(s.data(), grad.data(), pt);
    const Vec s_dot = pt.f_tilde + pt.g * pt.u_tilde.head(2);
    const double h = 1e-6;
    const double fd =
        (testing::EvaluateV(clf, s + h * s_dot) - testing::EvaluateV(clf, s - h * s_dot)) / (2 * h);
    EXPECT_NEAR(pt.V_dot, fd, 1e-5 * (1 + std::abs(fd)));
    for (int i = 0; i < 2; ++i) {
      EXPECT_GE(pt.u_tilde[i] + p.u_star[i], p.input_bounds.lo[i]);
      EXPECT_LE(pt.u_tilde[i] + p.u_star[i], p.input_bounds.hi[i]);
    }
  }
  Vec grad;
  testing::EvaluateV(clf, p.s_star, &grad);
  PointTerms at_star;
  loop.EvaluatePoint(p.s_star.data(), grad.data(), at_star);
  EXPECT_EQ(at_star.u_tilde[0], 0.0);
  EXPECT_EQ(at_star.u_tilde[1], 0.0);
  EXPECT_EQ((at_star.f_tilde + at_star.g * at_star.u_tilde.head(2)).norm(), 0.0);

  // EvaluateSwitching, which the simulator's sliding on c = 0 and the projection onto it use:
  // c = g^T grad V as the point evaluation has it, and c' = dc/ds (f_tilde + g u_tilde), so its
  // rates along f_tilde and along each column of g against central differences of c.
  auto C = [&](const Vec& x) {
    ClosedLoop::SwitchingTerms t;
    loop.EvaluateSwitching(x.data(), t);
    return Vec(t.c);
  };
  for (int trial = 0; trial < 20; ++trial) {
    const Vec s = RandomPoint(p.domain, rng);
    ClosedLoop::SwitchingTerms t;
    loop.EvaluateSwitching(s.data(), t);
    Vec grad;
    testing::EvaluateV(clf, s, &grad);
    PointTerms pt;
    loop.EvaluatePoint(s.data(), grad.data(), pt);
    EXPECT_LT((pt.c - t.c).norm(), 1e-12 * (1 + pt.c.norm()));
    EXPECT_NEAR(t.a, pt.a, 1e-12 * (1 + std::abs(pt.a)));
    const double h = 1e-6;
    const Vec f_tilde = t.f_tilde;
    const Vec drift_rate = t.dc_ds * t.f_tilde;
    const Mat rate_matrix = t.dc_ds * t.g;
    EXPECT_LT(((C(s + h * f_tilde) - C(s - h * f_tilde)) / (2 * h) - drift_rate).norm(),
              1e-6 * (1 + drift_rate.norm()));
    for (int l = 0; l < 2; ++l) {
      const Vec g_l = t.g.col(l);
      EXPECT_LT(((C(s + h * g_l) - C(s - h * g_l)) / (2 * h) - rate_matrix.col(l)).norm(),
                1e-6 * (1 + rate_matrix.norm()));
    }
  }
}

}  // namespace
}  // namespace lyap
