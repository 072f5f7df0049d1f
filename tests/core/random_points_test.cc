// The independent uniform points: no point repeats its neighbour's coordinates (the defect of a
// start linear in the index, which seed 0 hit on every point), and shares inside a set scatter
// across blocks as independent draws do, at the expected mean.
#include <gtest/gtest.h>

#include <cmath>

#include "core/math/random_points.h"

namespace lyap {
namespace {

const Box kCube(Vec::Constant(4, -1.0), Vec::Constant(4, 1.0));

TEST(RandomPointsTest, NoPointRepeatsItsNeighboursCoordinates) {
  for (uint64_t seed = 0; seed < 32; ++seed) {
    SCOPED_TRACE(seed);
    int repeats = 0;
    double a[4], b[4];
    for (int64_t j = 0; j < 2000; ++j) {
      UniformPointInBox(kCube, seed, j, a);
      UniformPointInBox(kCube, seed, j + 1, b);
      for (int i = 0; i + 1 < 4; ++i) repeats += (b[i] == a[i + 1]) + (b[i] == a[i]);
    }
    EXPECT_EQ(repeats, 0);
  }
}

// The share of [-1, 1]^4 in the unit ball is pi^2 / 32. Over 200 blocks of 500 points the
// blocks' counts have the binomial variance N p (1 - p) when the points are independent; shifted
// copies of neighbours (seed 0 before the fix) share three coordinates of four and inflate it.
TEST(RandomPointsTest, BallSharesScatterAsIndependentDraws) {
  const double p = M_PI * M_PI / 32.0;
  const int blocks = 200, per_block = 500;
  for (uint64_t seed : {0ull, 1ull, 2ull, 10ull, 1010ull}) {
    SCOPED_TRACE(seed);
    double sum = 0.0, sum_sq = 0.0;
    for (int k = 0; k < blocks; ++k) {
      int inside = 0;
      for (int j = 0; j < per_block; ++j) {
        double s[4];
        UniformPointInBox(kCube, seed, int64_t(k) * per_block + j, s);
        inside += s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + s[3] * s[3] <= 1.0;
      }
      sum += inside;
      sum_sq += double(inside) * inside;
    }
    const double mean = sum / blocks, variance = (sum_sq - blocks * mean * mean) / (blocks - 1);
    const double binomial = per_block * p * (1 - p);
    // The mean within 4 standard errors; the variance within the chi-square spread of 199
    // degrees of freedom (about +-30 % at 3 sigma), here +-40 %.
    EXPECT_NEAR(mean, per_block * p, 4.0 * std::sqrt(binomial / blocks));
    EXPECT_GT(variance, 0.6 * binomial);
    EXPECT_LT(variance, 1.4 * binomial);
  }
}

}  // namespace
}  // namespace lyap
