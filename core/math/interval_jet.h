#pragma once
// First-order forward-mode jets over intervals: a value enclosure and enclosures of its
// partial derivatives with respect to up to kJetMaxDim states, valid over a whole box. The
// sound verifier's mean-value form needs them (docs/verification.md, sound verification): run V's
// gradient code on jets and its derivatives enclose the Hessian of V over the box; run a
// system's Dynamics on jets and they enclose Df. So the one templated code that defines V
// and f also gives their enclosures, as it gives AD Jacobians.
//
// Non-smooth functions (abs, ReLU) get their Clarke generalised derivative, which keeps the
// mean-value inclusion valid for Lipschitz functions; a derivative that is not even bounded
// (the slope of ReLU straddling its kink) is the whole line, so the mean-value form gives
// nothing there and the natural enclosure decides.
#include "core/math/interval.h"

namespace lyap {

inline constexpr int kJetMaxDim = 6;

struct IntervalJet {
  Interval v;
  Interval d[kJetMaxDim];
  int n = 0;  // derivative entries in use; a constant has none (all zero)

  IntervalJet() = default;
  IntervalJet(double x) : v(x) {}           // NOLINT: constants in templated code
  IntervalJet(const Interval& x) : v(x) {}  // NOLINT
  // The independent variable j of n over the interval x.
  static IntervalJet Variable(const Interval& x, int n, int j) {
    IntervalJet r(x);
    r.n = n;
    r.d[j] = Interval(1.0);
    return r;
  }
  Interval Derivative(int j) const { return j < n ? d[j] : Interval(0.0); }
  IntervalJet& operator+=(const IntervalJet& o);
  IntervalJet& operator-=(const IntervalJet& o);
  IntervalJet& operator*=(const IntervalJet& o);
};

// Derivative entries of a result (at most kJetMaxDim, which also tells the compiler so).
inline int JetDims(int a, int b) { return std::min(std::max(a, b), kJetMaxDim); }

// r = value with derivative scale * x.d (the chain rule for a function of one argument).
inline IntervalJet ChainRule(const Interval& value, const Interval& scale, const IntervalJet& x) {
  IntervalJet r(value);
  r.n = JetDims(x.n, 0);
  for (int j = 0; j < r.n; ++j) r.d[j] = scale * x.d[j];
  return r;
}

inline IntervalJet operator+(const IntervalJet& a, const IntervalJet& b) {
  IntervalJet r(a.v + b.v);
  r.n = JetDims(a.n, b.n);
  for (int j = 0; j < r.n; ++j) r.d[j] = j >= a.n ? b.d[j] : j >= b.n ? a.d[j] : a.d[j] + b.d[j];
  return r;
}
inline IntervalJet operator-(const IntervalJet& a) {
  IntervalJet r(-a.v);
  r.n = JetDims(a.n, 0);
  for (int j = 0; j < r.n; ++j) r.d[j] = -a.d[j];
  return r;
}
inline IntervalJet operator-(const IntervalJet& a, const IntervalJet& b) { return a + (-b); }
inline IntervalJet operator*(const IntervalJet& a, const IntervalJet& b) {
  IntervalJet r(a.v * b.v);
  r.n = JetDims(a.n, b.n);
  for (int j = 0; j < r.n; ++j)
    r.d[j] = j >= a.n ? a.v * b.d[j] : j >= b.n ? b.v * a.d[j] : a.v * b.d[j] + b.v * a.d[j];
  return r;
}
// A point times a jet: the point-times-interval product (two products, not four) per entry;
// the network's layers are made of these.
inline IntervalJet operator*(double w, const IntervalJet& x) {
  IntervalJet r(w * x.v);
  r.n = JetDims(x.n, 0);
  for (int j = 0; j < r.n; ++j) r.d[j] = w * x.d[j];
  return r;
}
inline IntervalJet operator*(const IntervalJet& x, double w) { return w * x; }
inline IntervalJet operator/(const IntervalJet& a, const IntervalJet& b) {
  const Interval q = a.v / b.v;
  IntervalJet r(q);
  r.n = JetDims(a.n, b.n);
  // (a/b)' = (a' - q b') / b
  for (int j = 0; j < r.n; ++j) r.d[j] = (a.Derivative(j) - q * b.Derivative(j)) / b.v;
  return r;
}
inline IntervalJet& IntervalJet::operator+=(const IntervalJet& o) { return *this = *this + o; }
inline IntervalJet& IntervalJet::operator-=(const IntervalJet& o) { return *this = *this - o; }
inline IntervalJet& IntervalJet::operator*=(const IntervalJet& o) { return *this = *this * o; }

inline IntervalJet Square(const IntervalJet& x) { return ChainRule(Square(x.v), 2.0 * x.v, x); }
inline IntervalJet sin(const IntervalJet& x) { return ChainRule(sin(x.v), cos(x.v), x); }
inline IntervalJet cos(const IntervalJet& x) { return ChainRule(cos(x.v), -sin(x.v), x); }
inline IntervalJet exp(const IntervalJet& x) {
  const Interval y = exp(x.v);
  return ChainRule(y, y, x);
}
inline IntervalJet log(const IntervalJet& x) { return ChainRule(log(x.v), Interval(1.0) / x.v, x); }
inline IntervalJet log1p(const IntervalJet& x) {
  return ChainRule(log1p(x.v), Interval(1.0) / (1.0 + x.v), x);
}
inline IntervalJet sqrt(const IntervalJet& x) {
  const Interval y = sqrt(x.v);
  return ChainRule(y, Interval(1.0) / (2.0 * y), x);
}
// tanh' = 1 - tanh^2, enclosed in [0, 1].
inline Interval TanhSlope(const Interval& y) {
  const Interval y2 = Square(y);
  const Interval s = Outward(1.0 - y2.hi, 1.0 - y2.lo);
  return {std::max(s.lo, 0.0), std::min(s.hi, 1.0)};
}
inline IntervalJet tanh(const IntervalJet& x) {
  const Interval y = tanh(x.v);
  return ChainRule(y, TanhSlope(y), x);
}
// |x|: Clarke's derivative sign(x), [-1, 1] where the box holds 0.
inline IntervalJet abs(const IntervalJet& x) {
  const Interval sign = x.v.lo >= 0.0   ? Interval(1.0)
                        : x.v.hi <= 0.0 ? Interval(-1.0)
                                        : Interval(-1.0, 1.0);
  return ChainRule(abs(x.v), sign, x);
}

inline IntervalJet ConstantLike(const IntervalJet&, double value) { return IntervalJet(value); }
inline const Interval& IntervalValue(const IntervalJet& x) { return x.v; }
// clip(x, lo, hi): where the box may cross a bound, the value is clipped and the derivative
// is Clarke's [0, 1] times x's.
inline IntervalJet Clip(const IntervalJet& x, double lo, double hi) {
  if (x.v.lo >= lo && x.v.hi <= hi) return x;
  if (x.v.hi <= lo) return IntervalJet(lo);
  if (x.v.lo >= hi) return IntervalJet(hi);
  return ChainRule(Interval(std::max(x.v.lo, lo), std::min(x.v.hi, hi)), Interval(0.0, 1.0), x);
}
// Narrows the value to [lo, hi], a range known from the math (the derivatives stay).
inline void NarrowTo(IntervalJet& x, double lo, double hi) {
  x.v = Intersect(x.v, Interval(lo, hi));
}

// sigma and sigma' as jets (Mlp::PointForward on jets: its tangents' derivatives are the
// network's second derivatives over the box).
inline void ActivationAt(Activation a, const IntervalJet& z, IntervalJet& y, IntervalJet& slope) {
  Interval yv, sv;
  ActivationAt(a, z.v, yv, sv);
  y = ChainRule(yv, sv, z);
  switch (a) {
    case Activation::kTanh:
      slope = ChainRule(sv, -2.0 * yv * sv, z);  // sigma'' = -2 tanh tanh'
      return;
    case Activation::kRelu:
    case Activation::kLeakyRelu: {
      const bool smooth = z.v.lo > 0.0 || z.v.hi < 0.0;
      const double inf = std::numeric_limits<double>::infinity();
      slope = ChainRule(sv, smooth ? Interval(0.0) : Interval(-inf, inf), z);
      return;
    }
    case Activation::kSoftplus:
      slope = ChainRule(sv, sv * (1.0 - sv), z);  // sigmoid' = sigmoid (1 - sigmoid)
      return;
    case Activation::kIdentity:
      slope = IntervalJet(1.0);
      return;
  }
}

}  // namespace lyap
