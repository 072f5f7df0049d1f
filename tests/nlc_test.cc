// The NLC/ULC baselines: the network CLF's gradient, the multi-term risk's exact gradient
// (against finite differences), model.json round trips, and a short training run.
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/model_io.h"
#include "core/network_clf.h"
#include "core/riccati.h"
#include "core/system_registry.h"
#include "tests/test_utilities.h"
#include "train/nlc_loss.h"
#include "train/nlc_trainer.h"

namespace lyap {
namespace {

Problem Pendulum() { return Problem::Default(SystemRegistry::WithBuiltins().Create("pendulum", {})); }

NetworkClf RandomNetwork(uint64_t seed) {
  return NetworkClf(Mlp::Random(2, {6}, 1, Activation::kTanh, Activation::kTanh, seed));
}

TEST(NlcTest, NetworkClfGradientMatchesFiniteDifferences) {
  const NetworkClf clf = RandomNetwork(4);
  std::mt19937_64 rng(1);
  const Box box = Pendulum().domain;
  for (int trial = 0; trial < 20; ++trial) {
    const Vec s = testing::RandomPoint(box, rng);
    Vec grad;
    testing::EvaluateV(clf, s, &grad);
    for (int j = 0; j < 2; ++j) {
      const double fd = testing::CentralDifference([&](const Vec& x) { return testing::EvaluateV(clf, x); }, s, j, 1e-6);
      EXPECT_NEAR(grad[j], fd, 1e-7 * (1 + std::abs(fd)));
    }
    // The AD path (solver verifier, simulator) agrees with the batched one.
    ADScalar x[2] = {Independent(s[0], 2, 0), Independent(s[1], 2, 1)}, V, g[2];
    clf.EvaluatePointAD(x, V, g);
    EXPECT_NEAR(V.value(), testing::EvaluateV(clf, s), 1e-14);
    EXPECT_NEAR(g[1].value(), grad[1], 1e-12);
  }
  EXPECT_THROW(NetworkClf(Mlp::Random(2, {6}, 2, Activation::kTanh, Activation::kTanh, 1)), InputError);
}

// d loss / d [theta; vec K] against central differences, for the clipped LQR (NLC) and the
// tanh-LQR (ULC) laws.
TEST(NlcTest, LossGradientMatchesFiniteDifferences) {
  const Problem p = Pendulum();
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  std::mt19937_64 rng(3);
  Mat points(2, 60);
  for (int c = 0; c < points.cols(); ++c) points.col(c) = testing::RandomPoint(p.domain, rng);
  for (int law = 0; law < 2; ++law) {
    NetworkClf clf = RandomNetwork(7 + law);
    std::unique_ptr<GainController> u;
    // Small gains keep the clip inactive at the sample points (its kink has no derivative).
    const Mat K = 0.05 * lqr.K;
    if (law == 0) u = std::make_unique<LqrController>(K, p.input_bounds, p.u_star);
    else u = std::make_unique<TanhLqrController>(K, Vec(), p.input_bounds, p.u_star);
    const NlcLoss loss(NlcLossOptions{}, p);
    Vec gradient;
    const NlcLossTerms t = loss.Evaluate(clf, *u, points, &gradient);
    EXPECT_NEAR(t.total, t.risk + t.tune + t.origin, 1e-12);
    const int P = clf.num_parameters();
    ASSERT_EQ(gradient.size(), P + 2);
    Vec theta(P + 2);
    theta << clf.parameters(), Eigen::Map<const Vec>(u->K().data(), 2);
    auto value = [&](const Vec& th) {
      NetworkClf c = clf;
      c.set_parameters(th.head(P));
      std::unique_ptr<GainController> v(static_cast<GainController*>(u->Clone().release()));
      v->set_K(Eigen::Map<const Mat>(th.tail(2).data(), 1, 2));
      return loss.Evaluate(c, *v, points, nullptr).total;
    };
    int close = 0;
    for (int i = 0; i < theta.size(); ++i) {
      const double fd = testing::CentralDifference(value, theta, i, 1e-6);
      close += std::abs(gradient[i] - fd) < 1e-5 * (1 + std::abs(fd));
    }
    // relu's kinks can sit within a step of a sample; nearly every entry must agree.
    EXPECT_GE(close, theta.size() - 1) << "law " << law;
  }
}

TEST(NlcTest, ModelJsonRoundTrip) {
  const Problem p = Pendulum();
  Model m(p, std::make_unique<NetworkClf>(RandomNetwork(2)),
          std::make_unique<LqrController>(Mat::Constant(1, 2, -3.0), p.input_bounds, p.u_star));
  m.method = "nlc";
  m.overlooked_radius = 0.2;
  const Model back = ParseModel(ModelToJson(m).dump(), SystemRegistry::WithBuiltins(), "test");
  EXPECT_EQ(back.clf->kind(), "mlp");
  EXPECT_EQ(back.method, "nlc");
  EXPECT_EQ(back.overlooked_radius, 0.2);
  const Vec s = (Vec(2) << 0.3, -1.1).finished();
  EXPECT_EQ(testing::EvaluateV(*back.clf, s), testing::EvaluateV(*m.clf, s));
}

TEST(NlcTest, ShortTrainingRunsToAVerdictWithTheBall) {
  TrainerOptions o;
  o.controller = "tanh_lqr";
  o.overlooked_radius = 0.2;
  o.check_spacing = 0.1;
  o.verify_spacing = 0.05;
  o.random_points = 1000;
  o.nlc_max_epochs = 30;
  o.quiet = true;
  const TrainResult r = TrainNlc(Pendulum(), o);
  EXPECT_EQ(r.model.clf->kind(), "mlp");
  EXPECT_EQ(r.model.controller->kind(), "tanh_lqr");
  EXPECT_EQ(r.model.overlooked_radius, 0.2);
  EXPECT_EQ(r.certificate.overlooked_radius, 0.2);
  EXPECT_FALSE(r.stop_reason.empty());
  EXPECT_EQ(r.certified, r.certificate.domain_verified_outside_ball);
  // The gain moved from the LQR gain: K is trained.
  const LqrDesign lqr = DesignLqr(Pendulum(), Mat::Identity(2, 2), Mat::Identity(1, 1));
  EXPECT_GT((static_cast<const GainController&>(*r.model.controller).K() - lqr.K).norm(), 1e-6);
  o.controller = "clf_bounded";
  EXPECT_THROW(TrainNlc(Pendulum(), o), InputError);
}

}  // namespace
}  // namespace lyap
