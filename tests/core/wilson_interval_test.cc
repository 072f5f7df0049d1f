// The 95 % Wilson interval against values worked by hand from its formula, and its range.
#include <gtest/gtest.h>

#include "core/math/wilson_interval.h"

namespace lyap {
namespace {

TEST(WilsonIntervalTest, MatchesTheFormulaWorkedByHand) {
  // p = 1/2, N = 100: centre 1/2, half-width 1.96 sqrt(0.0025 + 1.96^2 / 40000) / (1 + 1.96^2 /
  // 100) = 0.0961696.
  const ProportionInterval half = WilsonInterval95(50, 100);
  EXPECT_NEAR(half.lo, 0.5 - 0.0961696, 1e-6);
  EXPECT_NEAR(half.hi, 0.5 + 0.0961696, 1e-6);
  // None of 100: [0, (1.96^2 / 100) / (1 + 1.96^2 / 100)] = [0, 0.0369948], not empty.
  const ProportionInterval none = WilsonInterval95(0, 100);
  EXPECT_EQ(none.lo, 0.0);
  EXPECT_NEAR(none.hi, 0.0369948, 1e-6);
  const ProportionInterval all = WilsonInterval95(100, 100);
  EXPECT_NEAR(all.lo, 1.0 - 0.0369948, 1e-6);
  EXPECT_EQ(all.hi, 1.0);
}

TEST(WilsonIntervalTest, HoldsTheShareAndNarrowsWithTrials) {
  for (int64_t trials : {1, 7, 100, 10'000'000}) {
    for (int64_t k : {int64_t(0), trials / 3, trials}) {
      const ProportionInterval i = WilsonInterval95(k, trials);
      const double p = static_cast<double>(k) / static_cast<double>(trials);
      EXPECT_LE(0.0, i.lo);
      EXPECT_LE(i.lo, p);
      EXPECT_LE(p, i.hi);
      EXPECT_LE(i.hi, 1.0);
    }
  }
  EXPECT_LT(WilsonInterval95(3000, 10000).hi - WilsonInterval95(3000, 10000).lo,
            WilsonInterval95(30, 100).hi - WilsonInterval95(30, 100).lo);
}

}  // namespace
}  // namespace lyap
