#pragma once
// Closed intervals of doubles with outward rounding, for the sound verifier's box enclosures
// (issue 6). Every bound is computed in the default round-to-nearest mode and then moved
// outward: IEEE 754 round-to-nearest errs by at most half an ulp on +, -, *, / and sqrt, so
// a step of one ulp outward (Up, Down) contains the exact result. No bound is ever the
// result of two roundings: each operation widens its own result. libm's exp, log, log1p, sin,
// cos and tanh are not correctly rounded; glibc documents at most 2-3 ulp on x86-64 for
// them, and lyap widens their results by kLibmUlps = 8 ulps each way.
//
// The type models a scalar, so templated code (a system's Dynamics<T>, Mlp::PointForward)
// runs on it unchanged and yields the natural interval extension.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/activation.h"

namespace lyap {

struct Interval {
  double lo = 0.0, hi = 0.0;
  Interval() = default;
  Interval(double x) : lo(x), hi(x) {}  // NOLINT: a point, implicitly (templated code)
  Interval(double l, double h) : lo(l), hi(h) {}
  double mid() const { return 0.5 * (lo + hi); }
  double rad() const { return 0.5 * (hi - lo); }
  double width() const { return hi - lo; }
  bool contains(double x) const { return lo <= x && x <= hi; }
  Interval& operator+=(const Interval& o);
  Interval& operator-=(const Interval& o);
  Interval& operator*=(const Interval& o);
};

inline constexpr int kLibmUlps = 8;

// Outward steps without nextafter (a libm call, most of the prover's time when it was used):
// for a double x computed to nearest, x + (2k)(|x| 2^-52 + 2^-1074) rounded to nearest is at
// least k ulps above x (the scaling by 2^-52 is exact above the subnormals, where the
// 2^-1074 term covers the spacing; rounding is monotone), so it bounds a result that lies
// within k ulps of x. Twice the needed step: slack for a step that crosses a binade.
inline double OutwardStep(double x, int ulps) {
  return (2.0 * ulps) * (std::abs(x) * 0x1p-52 + 0x1p-1074);
}
// An overflowed bound (+-inf) on the inner side moves to the largest finite double.
inline double Down(double x, int ulps = 1) {
  return x == std::numeric_limits<double>::infinity() ? std::numeric_limits<double>::max() : x - OutwardStep(x, ulps);
}
inline double Up(double x, int ulps = 1) {
  return x == -std::numeric_limits<double>::infinity() ? -std::numeric_limits<double>::max() : x + OutwardStep(x, ulps);
}
// [lo, hi] computed to nearest, widened by `ulps` each way.
inline Interval Outward(double lo, double hi, int ulps = 1) { return {Down(lo, ulps), Up(hi, ulps)}; }

inline Interval operator+(const Interval& a, const Interval& b) { return Outward(a.lo + b.lo, a.hi + b.hi); }
inline Interval operator-(const Interval& a, const Interval& b) { return Outward(a.lo - b.hi, a.hi - b.lo); }
inline Interval operator-(const Interval& a) { return {-a.hi, -a.lo}; }
// 0 times an unbounded end is 0 (the set convention; IEEE gives NaN).
inline double ProductOrZero(double x, double y) { return x == 0.0 || y == 0.0 ? 0.0 : x * y; }
inline Interval operator*(const Interval& a, const Interval& b) {
  double p[4] = {a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi};
  if (std::isnan(p[0] + p[1] + p[2] + p[3]))
    p[0] = ProductOrZero(a.lo, b.lo), p[1] = ProductOrZero(a.lo, b.hi), p[2] = ProductOrZero(a.hi, b.lo),
    p[3] = ProductOrZero(a.hi, b.hi);
  return Outward(std::min(std::min(p[0], p[1]), std::min(p[2], p[3])), std::max(std::max(p[0], p[1]), std::max(p[2], p[3])));
}
// A point times an interval: two products instead of four.
inline Interval operator*(double w, const Interval& x) {
  if (w == 0.0) return Interval(0.0);
  return w > 0.0 ? Outward(w * x.lo, w * x.hi) : Outward(w * x.hi, w * x.lo);
}
inline Interval operator*(const Interval& x, double w) { return w * x; }
// Division by an interval holding 0 gives the whole line (a valid, useless enclosure).
inline Interval operator/(const Interval& a, const Interval& b) {
  if (b.lo <= 0.0 && 0.0 <= b.hi) {
    const double inf = std::numeric_limits<double>::infinity();
    return {-inf, inf};
  }
  const double p[4] = {a.lo / b.lo, a.lo / b.hi, a.hi / b.lo, a.hi / b.hi};
  return Outward(*std::min_element(p, p + 4), *std::max_element(p, p + 4));
}
inline Interval& Interval::operator+=(const Interval& o) { return *this = *this + o; }
inline Interval& Interval::operator-=(const Interval& o) { return *this = *this - o; }
inline Interval& Interval::operator*=(const Interval& o) { return *this = *this * o; }

// x^2, tight when x holds 0.
inline Interval Square(const Interval& x) {
  const double a = std::abs(x.lo), b = std::abs(x.hi);
  const double lo = x.contains(0.0) ? 0.0 : std::min(a, b);
  return {x.contains(0.0) ? 0.0 : Down(lo * lo), Up(std::max(a, b) * std::max(a, b))};
}
inline Interval abs(const Interval& x) {
  if (x.lo >= 0.0) return x;
  if (x.hi <= 0.0) return -x;
  return {0.0, std::max(-x.lo, x.hi)};
}
inline Interval Hull(const Interval& a, const Interval& b) { return {std::min(a.lo, b.lo), std::max(a.hi, b.hi)}; }
// Bounds of a monotone nondecreasing libm function.
template <typename F>
Interval Monotone(const Interval& x, F f) {
  return Outward(f(x.lo), f(x.hi), kLibmUlps);
}
inline Interval exp(const Interval& x) {
  Interval r = Monotone(x, [](double t) { return std::exp(t); });
  r.lo = std::max(r.lo, 0.0);
  return r;
}
inline Interval log(const Interval& x) { return Monotone(x, [](double t) { return std::log(t); }); }
inline Interval log1p(const Interval& x) { return Monotone(x, [](double t) { return std::log1p(t); }); }
inline Interval sqrt(const Interval& x) {
  return Outward(std::sqrt(std::max(x.lo, 0.0)), std::sqrt(std::max(x.hi, 0.0)));
}
inline Interval tanh(const Interval& x) {
  Interval r = Monotone(x, [](double t) { return std::tanh(t); });
  return {std::max(r.lo, -1.0), std::min(r.hi, 1.0)};
}
// sin over [lo, hi]: the endpoint values, and +-1 where a maximum (pi/2 + 2 pi k) or a
// minimum (-pi/2 + 2 pi k) lies inside; the critical points are located conservatively.
inline Interval sin(const Interval& x) {
  // Wide or far from 0 (where the critical points' rounding would matter): the full range.
  if (!(x.width() < 6.0) || !(std::abs(x.lo) < 1e6 && std::abs(x.hi) < 1e6)) return {-1.0, 1.0};
  const double a = std::sin(x.lo), b = std::sin(x.hi);
  Interval r = Outward(std::min(a, b), std::max(a, b), kLibmUlps);
  constexpr double kTwoPi = 6.283185307179586, kHalfPi = 1.5707963267948966;
  // k range of critical points c_k = kHalfPi + pi k that may lie in [lo, hi], widened.
  const double k_lo = std::floor((x.lo - kHalfPi) / (0.5 * kTwoPi)) - 1, k_hi = std::ceil((x.hi - kHalfPi) / (0.5 * kTwoPi)) + 1;
  for (double k = k_lo; k <= k_hi; ++k) {
    const double c = kHalfPi + 0.5 * kTwoPi * k;
    // A critical point within 1e-12 of the interval counts as inside (rounding of c).
    if (c >= x.lo - 1e-12 && c <= x.hi + 1e-12) {
      if (std::fmod(std::abs(k), 2.0) == 0.0) r.hi = 1.0;  // sin = +1 at pi/2 + 2 pi j
      else r.lo = -1.0;
    }
  }
  return {std::max(r.lo, -1.0), std::min(r.hi, 1.0)};
}
inline Interval cos(const Interval& x) {
  // cos(x) = sin(x + pi/2), with pi/2 itself enclosed: the double nearest it and the next.
  constexpr double kHalfPi = 1.5707963267948966;
  return sin(x + Interval(Down(kHalfPi), Up(kHalfPi)));
}

// Intersection (callers guarantee overlap: both enclose the same quantity).
inline Interval Intersect(const Interval& a, const Interval& b) {
  return {std::max(a.lo, b.lo), std::min(a.hi, b.hi)};
}

inline Interval ConstantLike(const Interval&, double value) { return Interval(value); }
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
    case Activation::kSoftplus:
      y = Monotone(z, [](double t) { return t > 0.0 ? t + std::log1p(std::exp(-t)) : std::log1p(std::exp(t)); });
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
