#include "core/clf/power_terms.h"

#include <gtest/gtest.h>

#include <random>

#include "core/base/error.h"
#include "core/clf/sos_clf.h"
#include "core/math/interval.h"
#include "core/math/interval_jet.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

using testing::CentralDifference;
using testing::EvaluateV;

constexpr int kN = 6;

// The quadratic of `block`'s coordinates of a random positive definite matrix, zero elsewhere.
Mat BlockForm(const std::vector<int>& block, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  const int b = static_cast<int>(block.size());
  Mat L(b, b);
  for (int i = 0; i < b; ++i)
    for (int j = 0; j < b; ++j) L(i, j) = normal(rng);
  const Mat Q = L * L.transpose() + 0.3 * Mat::Identity(b, b);
  Mat P = Mat::Zero(kN, kN);
  for (int i = 0; i < b; ++i)
    for (int j = 0; j < b; ++j) P(block[i], block[j]) = Q(i, j);
  return P;
}

std::vector<Mat> QuadrotorLikeForms(uint64_t seed) {
  std::mt19937_64 rng(seed);
  return {BlockForm({1, 4}, rng), BlockForm({0, 2, 3, 5}, rng)};
}

// A 6-state SOS CLF with a prior and, unless `power` is 0, the power terms of two blocks.
SosClf MakeClf(int power, double weight = 3.0) {
  SosClfOptions o;
  o.hidden = {12, 10};
  o.output_dim = 6;
  const Vec s_star = Vec::LinSpaced(kN, -0.1, 0.2);
  SosClf base = SosClf::Random(o, s_star, 4);
  base.ScaleOutputLayer(0.3);
  const std::vector<Mat> forms = QuadrotorLikeForms(9);
  SosClf clf(base.phi(), 0.4, s_star, forms[0] + forms[1]);
  if (power > 0) clf.SetPriorPowers(PowerTerms(forms, power, weight, s_star));
  return clf;
}

// V adds weight sum_k q_k^p and its gradient exactly, in the block and the per-point (AD)
// evaluations; grad V matches central differences; V and grad V vanish at s*; V stays above
// the quadratic prior, the verifiers' minorant.
TEST(PowerTermsTest, AddTheirValueAndGradient) {
  std::mt19937_64 rng(5);
  const Box box{Vec::Constant(kN, -0.8), Vec::Constant(kN, 0.8)};
  const std::vector<Mat> forms = QuadrotorLikeForms(9);
  for (int power : {2, 3, 4}) {
    const SosClf with = MakeClf(power), without = MakeClf(0);
    ASSERT_NE(with.prior_powers(), nullptr);
    const int B = 29;
    Mat S(kN, B);
    for (int c = 0; c < B; ++c) S.col(c) = testing::RandomPoint(box, rng);
    auto ws = with.CreateWorkspace(32);
    Vec V(B);
    Mat G(kN, B);
    with.Evaluate(S, V, G, *ws);
    for (int c = 0; c < B; ++c) {
      const Vec ds = S.col(c) - with.s_star();
      double W = 0.0;
      Vec grad_W = Vec::Zero(kN);
      for (const Mat& P : forms) {
        const double q = ds.dot(P * ds);
        W += 3.0 * std::pow(q, power);
        grad_W += 3.0 * power * std::pow(q, power - 1) * 2.0 * P * ds;
      }
      Vec g0;
      const double V0 = EvaluateV(without, S.col(c), &g0);
      EXPECT_NEAR(V[c], V0 + W, 1e-12 * (1.0 + V[c]));
      EXPECT_NEAR((G.col(c) - g0 - grad_W).norm(), 0.0, 1e-11 * (1.0 + G.col(c).norm()));
      Vec g;
      EXPECT_NEAR(EvaluateV(with, S.col(c), &g), V[c], 1e-12 * (1.0 + V[c]));
      EXPECT_NEAR((g - G.col(c)).norm(), 0.0, 1e-12 * (1.0 + g.norm()));
      EXPECT_GE(V[c], ds.dot(with.QuadraticMinorant()->P() * ds));
      auto value = [&](const Vec& x) { return EvaluateV(with, x); };
      // The powers make V large at the box's corners (up to ~1e4): the differences' rounding,
      // about 1e-16 V / h, is allowed for.
      for (int j = 0; j < kN; ++j) {
        const double h = 1e-5;
        EXPECT_NEAR(g[j], CentralDifference(value, S.col(c), j, h),
                    1e-6 * (1.0 + std::abs(g[j])) + 1e-10 * V[c])
            << "power " << power << " component " << j;
      }
    }
    Vec grad;
    EXPECT_EQ(EvaluateV(with, with.s_star(), &grad), 0.0);
    EXPECT_LT(grad.norm(), 1e-15);
  }
}

// Over random boxes the interval and jet enclosures hold V, grad V and the Hessian (forward AD
// of the exact gradient) at points of the box.
TEST(PowerTermsTest, BoxAndJetEnclosuresHoldThePointValues) {
  const SosClf clf = MakeClf(4);
  std::mt19937_64 rng(8);
  const Box domain{Vec::Constant(kN, -0.8), Vec::Constant(kN, 0.8)};
  int checked = 0;
  for (double half : {0.3, 1e-2, 1e-5}) {
    for (int trial = 0; trial < 20; ++trial) {
      const Vec c = testing::RandomPoint(domain, rng);
      Interval box[kN], V, grad_V[kN];
      IntervalJet jets[kN], jV, jgrad[kN];
      for (int j = 0; j < kN; ++j) {
        box[j] = Interval(c[j] - half, c[j] + half);
        jets[j] = IntervalJet::Variable(box[j], kN, j);
      }
      clf.EvaluateBox(box, V, grad_V);
      ASSERT_TRUE(clf.EvaluateBoxJet(jets, jV, jgrad));
      for (int k = 0; k < 6; ++k) {
        Vec s(kN);
        for (int j = 0; j < kN; ++j)
          s[j] = std::uniform_real_distribution<double>(box[j].lo, box[j].hi)(rng);
        ADScalar sa[kN], Va, ga[kN];
        for (int j = 0; j < kN; ++j) sa[j] = Independent(s[j], kN, j);
        clf.EvaluatePointAD(sa, Va, ga);
        auto holds = [](const Interval& x, double v) {
          const double slack = 1e-11 * (1.0 + std::abs(v));
          return x.lo - slack <= v && v <= x.hi + slack;
        };
        EXPECT_TRUE(holds(V, Va.value()) && holds(jV.v, Va.value())) << "half " << half;
        for (int i = 0; i < kN; ++i) {
          EXPECT_TRUE(holds(grad_V[i], ga[i].value()) && holds(jgrad[i].v, ga[i].value()));
          for (int j = 0; j < kN; ++j) {
            EXPECT_TRUE(holds(jgrad[i].Derivative(j), Derivative(ga[i], j)))
                << "H" << i << j << " half " << half;
            ++checked;
          }
        }
      }
      // Tight on small boxes: within a fixed factor of the first-order width 2 half |grad V|_1
      // (the natural extension overestimates sums with cancelling terms, a factor ~6 here).
      if (half == 1e-5) {
        Vec g;
        EvaluateV(clf, c, &g);
        EXPECT_LT(V.width(), 20.0 * half * g.lpNorm<1>() + 1e-12 * (1.0 + std::abs(V.mid())));
      }
    }
  }
  EXPECT_EQ(checked, 3 * 20 * 6 * kN * kN);
}

// The AD Hessian (derivatives of the exact grad V) matches central differences of grad V.
TEST(PowerTermsTest, HessianMatchesFiniteDifferencesOfTheGradient) {
  const SosClf clf = MakeClf(4);
  std::mt19937_64 rng(10);
  const Box box{Vec::Constant(kN, -0.6), Vec::Constant(kN, 0.6)};
  for (int trial = 0; trial < 10; ++trial) {
    const Vec s = testing::RandomPoint(box, rng);
    ADScalar sa[kN], Va, ga[kN];
    for (int j = 0; j < kN; ++j) sa[j] = Independent(s[j], kN, j);
    clf.EvaluatePointAD(sa, Va, ga);
    for (int i = 0; i < kN; ++i) {
      auto gradient_i = [&](const Vec& x) {
        Vec g;
        EvaluateV(clf, x, &g);
        return g[i];
      };
      for (int j = 0; j < kN; ++j) {
        const double h = Derivative(ga[i], j);
        EXPECT_NEAR(h, CentralDifference(gradient_i, s, j, 1e-6), 1e-5 * (1.0 + std::abs(h)));
      }
    }
  }
}

TEST(PowerTermsTest, BadTermsAreRefused) {
  const Vec s_star = Vec::Zero(kN);
  const std::vector<Mat> forms = QuadrotorLikeForms(3);
  auto refused = [&](std::vector<Mat> f, int power, double weight, const std::string& needle) {
    try {
      PowerTerms(std::move(f), power, weight, s_star);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  refused({}, 4, 1.0, "at least one form");
  refused(forms, 1, 1.0, "power 1");
  refused(forms, 17, 1.0, "power 17");
  refused(forms, 4, 0.0, "weight");
  refused(forms, 4, std::nan(""), "weight");
  refused(forms, 4, -1.0, "weight");
  Mat indefinite = forms[0];
  indefinite(0, 0) = -1.0;
  refused({forms[1], indefinite}, 4, 1.0, "form 1 must be positive semidefinite");
  Mat asymmetric = forms[0];
  asymmetric(1, 4) += 1.0;
  refused({asymmetric}, 4, 1.0, "symmetric");
  refused({Mat::Identity(4, 4)}, 4, 1.0, "6 x 6");
  Mat non_finite = forms[0];
  non_finite(1, 1) = std::numeric_limits<double>::infinity();
  refused({non_finite}, 4, 1.0, "non-finite");

  // The SOS CLF takes them only beside a fixed quadratic prior at the same s*.
  SosClfOptions o;
  o.hidden = {4};
  o.output_dim = 2;
  const PowerTerms terms(forms, 4, 1.0, s_star);
  SosClf no_prior = SosClf::Random(o, s_star, 1);
  EXPECT_THROW(no_prior.SetPriorPowers(terms), InputError);
  SosClf trainable(no_prior.phi(), 0.0, s_star, Mat::Identity(kN, kN));
  trainable.MakePriorTrainable();
  EXPECT_THROW(trainable.SetPriorPowers(terms), InputError);
  SosClf with(no_prior.phi(), 0.0, s_star, Mat::Identity(kN, kN));
  with.SetPriorPowers(terms);
  EXPECT_THROW(with.MakePriorTrainable(), InputError);
  SosClf elsewhere(no_prior.phi(), 0.0, Vec::Constant(kN, 0.1), Mat::Identity(kN, kN));
  EXPECT_THROW(elsewhere.SetPriorPowers(terms), InputError);
}

}  // namespace
}  // namespace lyap
