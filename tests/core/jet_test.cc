// The stack-allocated AD scalar against central differences, with constants mixed in.
#include "core/math/jet.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace lyap {
namespace {

// f(x, y) in Jets and in doubles: the Jet's partials against central differences.
void ExpectPartials(const std::function<Jet(const Jet&, const Jet&)>& f_jet,
                    const std::function<double(double, double)>& f, double x, double y) {
  const Jet r = f_jet(Jet(x, 2, 0), Jet(y, 2, 1));
  EXPECT_DOUBLE_EQ(r.value(), f(x, y));
  const double h = 1e-6;
  const double dx = (f(x + h, y) - f(x - h, y)) / (2 * h);
  const double dy = (f(x, y + h) - f(x, y - h)) / (2 * h);
  EXPECT_NEAR(r.derivative(0), dx, 1e-6 * (1.0 + std::abs(dx)));
  EXPECT_NEAR(r.derivative(1), dy, 1e-6 * (1.0 + std::abs(dy)));
  EXPECT_EQ(r.derivative(2), 0.0);  // beyond the variables
}

TEST(JetTest, PartialsMatchCentralDifferences) {
  for (const auto& [x, y] : {std::pair{0.3, 1.7}, std::pair{-1.2, 0.4}, std::pair{2.5, -0.8}}) {
    ExpectPartials([](const Jet& a, const Jet& b) { return a * b + 2.0 * a - b / 3.0 + 1.0; },
                   [](double a, double b) { return a * b + 2.0 * a - b / 3.0 + 1.0; }, x, y);
    ExpectPartials([](const Jet& a, const Jet& b) { return sin(a) * cos(b) / (2.0 + a * a); },
                   [](double a, double b) { return std::sin(a) * std::cos(b) / (2.0 + a * a); }, x,
                   y);
    ExpectPartials([](const Jet& a, const Jet& b) { return exp(a - b) + tanh(3.0 * a * b); },
                   [](double a, double b) { return std::exp(a - b) + std::tanh(3.0 * a * b); }, x,
                   y);
    ExpectPartials(
        [](const Jet& a, const Jet& b) { return log(1.0 + a * a) + sqrt(2.0 + b) + abs(a); },
        [](double a, double b) { return std::log(1.0 + a * a) + std::sqrt(2.0 + b) + std::abs(a); },
        x, y);
    ExpectPartials(
        [](const Jet& a, const Jet& b) { return pow(1.0 + b * b, 1.5) + log1p(a * a); },
        [](double a, double b) { return std::pow(1.0 + b * b, 1.5) + std::log1p(a * a); }, x, y);
    ExpectPartials(
        [](const Jet& a, const Jet& b) {
          Jet r = 1.0;  // a constant that becomes a variable
          r *= a;
          r -= b;
          r /= 2.0 + b * b;
          r += -a;
          return r;
        },
        [](double a, double b) { return (a - b) / (2.0 + b * b) - a; }, x, y);
  }
  // Comparisons follow the value.
  EXPECT_TRUE(Jet(1.0, 2, 0) < 2.0);
  EXPECT_TRUE(Jet(3.0) >= Jet(1.0, 2, 1));
}

}  // namespace
}  // namespace lyap
