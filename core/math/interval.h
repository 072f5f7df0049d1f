#pragma once
// Closed intervals of doubles with outward rounding, for the sound verifier's box enclosures
//. Every bound is computed in the default round-to-nearest mode and then moved
// outward: IEEE 754 round-to-nearest errs by at most half an ulp on +, -, *, / and sqrt, so
// a step of one ulp outward contains the exact result; Up and Down step twice what they are
// asked (slack at binade crossings), so + - * / move by 2 ulps. No bound is ever the
// result of two roundings: each operation widens its own result. libm's exp, log, log1p, sin,
// cos and tanh are not correctly rounded; glibc documents at most 2-3 ulp on x86-64 for
// them, and lyap asks for kLibmUlps = 8 (a 16-ulp step) each way.
//
// The type models a scalar, so templated code (a system's Dynamics<T>, Mlp::PointForward)
// runs on it unchanged and yields the natural interval extension.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/nn/activation.h"

namespace lyap {

struct Interval {
  double lo = 0.0, hi = 0.0;
  Interval() = default;
  Interval(double x) : lo(x), hi(x) {}  // NOLINT: a point, implicitly (templated code)
  Interval(double l, double h) : lo(l), hi(h) {}
  double mid() const { return 0.5 * (lo + hi); }
  double rad() const { return 0.5 * (hi - lo); }
  double mag() const { return std::max(std::abs(lo), std::abs(hi)); }  // the largest |x|
  double width() const { return hi - lo; }
  bool contains(double x) const { return lo <= x && x <= hi; }
  Interval& operator+=(const Interval& o);
  Interval& operator-=(const Interval& o);
  Interval& operator*=(const Interval& o);
};

inline constexpr int kLibmUlps = 8;

// Outward steps without nextafter (a libm call, most of the prover's time when it was used):
// for a double x computed to nearest, x + (2k)(|x| 2^-52 + 2^-1022) rounded to nearest is at
// least k ulps above x (the scaling by 2^-52 is exact above the subnormals, where the
// 2^-1022 term exceeds the spacing 2^-1074; rounding is monotone), so it bounds a result
// that lies within k ulps of x. Twice the needed step: slack for a step that crosses a
// binade. The floor is the smallest normal double, not the smallest subnormal: a subnormal
// operand costs this CPU a microcode assist on every step (measured: one enclosure of a
// 2-32-32-16 network with its jets, 1.26 ms with 2^-1074, 0.11 ms without), and a larger
// step is still outward.
// A template so that the enclosed matrix products (core/math/interval_product.cc) take the
// same step on whole Eigen arrays of finite values.
template <typename T>
auto OutwardStep(const T& x, int ulps) {
  using std::abs;
  return (2.0 * ulps) * (abs(x) * 0x1p-52 + 0x1p-1022);
}
// An overflowed bound (+-inf) on the inner side moves to the largest finite double.
inline double Down(double x, int ulps = 1) {
  return x == std::numeric_limits<double>::infinity() ? std::numeric_limits<double>::max()
                                                      : x - OutwardStep(x, ulps);
}
inline double Up(double x, int ulps = 1) {
  return x == -std::numeric_limits<double>::infinity() ? -std::numeric_limits<double>::max()
                                                       : x + OutwardStep(x, ulps);
}
// [lo, hi] computed to nearest, widened by `ulps` each way.
inline Interval Outward(double lo, double hi, int ulps = 1) {
  return {Down(lo, ulps), Up(hi, ulps)};
}

// Exact results stay exact, so that an equilibrium's f(s*) = 0 can be shown as [0, 0]:
// - a sum computed to nearest is exact when it rounds to a subnormal or to 0 (gradual
//   underflow), so its bound moves by a relative step only, and 0 stays 0; a sum of two
//   points is also exact when its TwoSum error term is 0;
// - a product or quotient is exact when its error term fma(x, y, -p) (or fma(q, b, -a)) is 0
//   and it is far from the underflow range; otherwise it moves outward (Up, Down).
template <typename T>
auto SumStep(const T& x) {  // a double or an Eigen array of finite values, as OutwardStep
  using std::abs;
  return 0x1p-51 * abs(x);
}
inline double SumDown(double x) {
  return x == std::numeric_limits<double>::infinity() ? std::numeric_limits<double>::max()
                                                      : x - SumStep(x);
}
inline double SumUp(double x) {
  return x == -std::numeric_limits<double>::infinity() ? -std::numeric_limits<double>::max()
                                                       : x + SumStep(x);
}
inline constexpr double kExactFloor = 0x1p-960;  // above it an fma error term of 0 means exact
inline bool ExactProduct(double x, double y, double p) {
  return x == 0.0 || y == 0.0 || (std::abs(p) > kExactFloor && std::fma(x, y, -p) == 0.0);
}
inline double MulDown(double x, double y) {
  if (x == 0.0 || y == 0.0) return 0.0;  // also 0 times an unbounded end (the set convention)
  const double p = x * y;
  return ExactProduct(x, y, p) ? p : Down(p);
}
inline double MulUp(double x, double y) {
  if (x == 0.0 || y == 0.0) return 0.0;
  const double p = x * y;
  return ExactProduct(x, y, p) ? p : Up(p);
}
inline double DivDown(double a, double b) {
  const double q = a / b;
  return a == 0.0 || (std::abs(q) > kExactFloor && std::isfinite(q) && std::fma(q, b, -a) == 0.0)
             ? q
             : Down(q);
}
inline double DivUp(double a, double b) {
  const double q = a / b;
  return a == 0.0 || (std::abs(q) > kExactFloor && std::isfinite(q) && std::fma(q, b, -a) == 0.0)
             ? q
             : Up(q);
}

// x + y is exact when Knuth's TwoSum error term is 0 (finite operands).
inline bool ExactSum(double x, double y, double s) {
  const double yy = s - x;
  return std::isfinite(s) && (x - (s - yy)) + (y - yy) == 0.0;
}
inline Interval PointSum(double x, double y) {
  const double s = x + y;
  return ExactSum(x, y, s) ? Interval(s) : Interval(SumDown(s), SumUp(s));
}
inline Interval operator+(const Interval& a, const Interval& b) {
  if (a.lo == a.hi && b.lo == b.hi) return PointSum(a.lo, b.lo);
  return {SumDown(a.lo + b.lo), SumUp(a.hi + b.hi)};
}
inline Interval operator-(const Interval& a, const Interval& b) {
  if (a.lo == a.hi && b.lo == b.hi) return PointSum(a.lo, -b.lo);
  return {SumDown(a.lo - b.hi), SumUp(a.hi - b.lo)};
}
inline Interval operator-(const Interval& a) { return {-a.hi, -a.lo}; }
// The exactness tests cost an fma per bound, so they run only where exactness can matter:
// on point operands (an equilibrium's f(s*)), never on the boxes' wide intervals.
inline Interval operator*(const Interval& a, const Interval& b) {
  if (a.lo == a.hi && b.lo == b.hi) return {MulDown(a.lo, b.lo), MulUp(a.lo, b.lo)};
  double p[4] = {a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi};
  if (std::isnan(p[0] + p[1] + p[2] + p[3]))  // 0 times an unbounded end is 0 (the set convention)
    p[0] = MulDown(a.lo, b.lo), p[1] = MulDown(a.lo, b.hi), p[2] = MulDown(a.hi, b.lo),
    p[3] = MulDown(a.hi, b.hi);
  return Outward(std::min(std::min(p[0], p[1]), std::min(p[2], p[3])),
                 std::max(std::max(p[0], p[1]), std::max(p[2], p[3])));
}
// A point times an interval: two products instead of four.
inline Interval operator*(double w, const Interval& x) {
  if (w == 0.0) return Interval(0.0);
  if (x.lo == x.hi) return {MulDown(w, x.lo), MulUp(w, x.lo)};
  return w > 0.0 ? Outward(w * x.lo, w * x.hi) : Outward(w * x.hi, w * x.lo);
}
inline Interval operator*(const Interval& x, double w) { return w * x; }
// Division by an interval holding 0 gives the whole line (a valid, useless enclosure).
inline Interval operator/(const Interval& a, const Interval& b) {
  if (b.lo <= 0.0 && 0.0 <= b.hi) {
    const double inf = std::numeric_limits<double>::infinity();
    return {-inf, inf};
  }
  if (a.lo == 0.0 && a.hi == 0.0) return Interval(0.0);  // 0 / b = 0 exactly (b excludes 0)
  if (a.lo == a.hi && b.lo == b.hi) return {DivDown(a.lo, b.lo), DivUp(a.lo, b.lo)};
  const double p[4] = {a.lo / b.lo, a.lo / b.hi, a.hi / b.lo, a.hi / b.hi};
  return Outward(std::min(std::min(p[0], p[1]), std::min(p[2], p[3])),
                 std::max(std::max(p[0], p[1]), std::max(p[2], p[3])));
}
inline Interval& Interval::operator+=(const Interval& o) { return *this = *this + o; }
inline Interval& Interval::operator-=(const Interval& o) { return *this = *this - o; }
inline Interval& Interval::operator*=(const Interval& o) { return *this = *this * o; }

// x^2, tight when x holds 0.
inline Interval Square(const Interval& x) {
  const double a = std::abs(x.lo), b = std::abs(x.hi);
  const double lo = x.contains(0.0) ? 0.0 : std::min(a, b);
  const double big = std::max(a, b);
  return {x.contains(0.0) ? 0.0 : MulDown(lo, lo), MulUp(big, big)};
}
inline Interval abs(const Interval& x) {
  if (x.lo >= 0.0) return x;
  if (x.hi <= 0.0) return -x;
  return {0.0, std::max(-x.lo, x.hi)};
}
inline Interval Hull(const Interval& a, const Interval& b) {
  return {std::min(a.lo, b.lo), std::max(a.hi, b.hi)};
}
// Bounds of a monotone nondecreasing libm function. At an end that is exactly 0 the value
// is taken as exact: C's Annex F fixes exp(0) = 1 and sin, tanh, log1p, sqrt of +-0 = +-0.
// (Only callers whose function has such a value pass exact_at_zero.)
template <typename F>
Interval Monotone(const Interval& x, F f, bool exact_at_zero = false) {
  const double lo = f(x.lo), hi = f(x.hi);
  return {exact_at_zero && x.lo == 0.0 ? lo : Down(lo, kLibmUlps),
          exact_at_zero && x.hi == 0.0 ? hi : Up(hi, kLibmUlps)};
}
inline Interval exp(const Interval& x) {
  Interval r = Monotone(
      x, [](double t) { return std::exp(t); }, true);
  r.lo = std::max(r.lo, 0.0);
  return r;
}
inline Interval log(const Interval& x) {
  return Monotone(x, [](double t) { return std::log(t); });
}
inline Interval log1p(const Interval& x) {
  return Monotone(
      x, [](double t) { return std::log1p(t); }, true);
}
inline Interval sqrt(const Interval& x) {  // correctly rounded (IEEE 754): one step, exact at 0
  const double lo = std::sqrt(std::max(x.lo, 0.0)), hi = std::sqrt(std::max(x.hi, 0.0));
  return {lo == 0.0 ? 0.0 : Down(lo), hi == 0.0 ? 0.0 : Up(hi)};
}
inline Interval tanh(const Interval& x) {
  Interval r = Monotone(
      x, [](double t) { return std::tanh(t); }, true);
  return {std::max(r.lo, -1.0), std::min(r.hi, 1.0)};
}
// sin over [lo, hi]: the endpoint values, and +-1 where a maximum (pi/2 + 2 pi k) or a
// minimum (-pi/2 + 2 pi k) lies inside; the critical points are located conservatively.
inline Interval sin(const Interval& x) {
  // Wide or far from 0 (where the critical points' rounding would matter): the full range.
  if (!(x.width() < 6.0) || !(std::abs(x.lo) < 1e6 && std::abs(x.hi) < 1e6)) return {-1.0, 1.0};
  if (x.lo == 0.0 && x.hi == 0.0) return Interval(0.0);  // sin(+-0) = +-0 exactly (Annex F)
  const double a = std::sin(x.lo), b = std::sin(x.hi);
  Interval r = Outward(std::min(a, b), std::max(a, b), kLibmUlps);
  constexpr double kTwoPi = 6.283185307179586, kHalfPi = 1.5707963267948966;
  // k range of critical points c_k = kHalfPi + pi k that may lie in [lo, hi], widened.
  const double k_lo = std::floor((x.lo - kHalfPi) / (0.5 * kTwoPi)) - 1,
               k_hi = std::ceil((x.hi - kHalfPi) / (0.5 * kTwoPi)) + 1;
  for (double k = k_lo; k <= k_hi; ++k) {
    const double c = kHalfPi + 0.5 * kTwoPi * k;
    // A critical point within 1e-12 of the interval counts as inside (rounding of c).
    if (c >= x.lo - 1e-12 && c <= x.hi + 1e-12) {
      if (std::fmod(std::abs(k), 2.0) == 0.0)
        r.hi = 1.0;  // sin = +1 at pi/2 + 2 pi j
      else
        r.lo = -1.0;
    }
  }
  return {std::max(r.lo, -1.0), std::min(r.hi, 1.0)};
}
inline Interval cos(const Interval& x) {
  // cos(x) = sin(x + pi/2), with pi/2 itself enclosed: the double nearest it and the next.
  constexpr double kHalfPi = 1.5707963267948966;
  if (x.lo == 0.0 && x.hi == 0.0) return Interval(1.0);  // cos(+-0) = 1 exactly (Annex F)
  return sin(x + Interval(Down(kHalfPi), Up(kHalfPi)));
}

// Intersection (callers guarantee overlap: both enclose the same quantity).
inline Interval Intersect(const Interval& a, const Interval& b) {
  return {std::max(a.lo, b.lo), std::min(a.hi, b.hi)};
}

inline Interval ConstantLike(const Interval&, double value) { return Interval(value); }
// The enclosure of a box scalar's value (a jet's is its .v).
inline const Interval& IntervalValue(const Interval& x) { return x; }
// Narrows x to [lo, hi], a range known from the math (e.g. of 2 k s / (1 + s^2)).
inline void NarrowTo(Interval& x, double lo, double hi) { x = Intersect(x, Interval(lo, hi)); }

// sigma([z]) and sigma'([z]) (the Mlp's forward-tangent recursion picks this overload for
// intervals; ReLU's slope at its kink is the Clarke range [0, 1]).
inline void ActivationAt(Activation a, const Interval& z, Interval& y, Interval& slope) {
  switch (a) {
    case Activation::kTanh: {
      y = tanh(z);
      const Interval y2 = Square(y);
      slope = Outward(1.0 - y2.hi, 1.0 - y2.lo);
      slope.lo = std::max(slope.lo, 0.0);
      slope.hi = std::min(slope.hi, 1.0);
      return;
    }
    case Activation::kRelu:
      y = {std::max(z.lo, 0.0), std::max(z.hi, 0.0)};
      slope = z.lo > 0.0 ? Interval(1.0) : z.hi < 0.0 ? Interval(0.0) : Interval(0.0, 1.0);
      return;
    case Activation::kLeakyRelu: {
      // Monotone: the ends map to the ends; kLeakySlope z is rounded outward.
      auto leaky = [](double t, bool up) {
        if (t >= 0.0) return t;
        return up ? Up(kLeakySlope * t) : Down(kLeakySlope * t);
      };
      y = {leaky(z.lo, false), leaky(z.hi, true)};
      slope = z.lo > 0.0   ? Interval(1.0)
              : z.hi < 0.0 ? Interval(kLeakySlope)
                           : Interval(kLeakySlope, 1.0);
      return;
    }
    case Activation::kSoftplus:
      y = Monotone(z, [](double t) {
        return t > 0.0 ? t + std::log1p(std::exp(-t)) : std::log1p(std::exp(t));
      });
      y.lo = std::max(y.lo, 0.0);
      slope = Monotone(z, [](double t) { return 1.0 / (1.0 + std::exp(-t)); });
      slope = {std::max(slope.lo, 0.0), std::min(slope.hi, 1.0)};
      return;
    case Activation::kIdentity:
      y = z;
      slope = Interval(1.0);
      return;
  }
}

}  // namespace lyap
