#pragma once
// Second-order forward-mode jets over intervals: enclosures of a value, its gradient and its
// Hessian with respect to up to kJetMaxDim states, valid over a whole box. The sound
// verifier's second-order (Taylor) form needs them (docs/verification.md, sound
// verification): run V's gradient code on these jets and the Hessians of grad V enclose V's
// third derivatives over the box; then a = grad V . f_tilde and c = g^T grad V come with
// their Hessians, and q(m) + grad q(m) . h + h^T [H q](box) h / 2 encloses q over the box.
// Its excess over q's range is the interval products of the quadratic terms plus the
// Hessian's spread times h^2; the mean-value form's is the slopes' spread times h, of the
// same order in the width but with a larger constant.
//
// The one templated code that defines V and f gives these, as it gives the first-order jets
// (core/math/interval_jet.h). Non-smooth functions (abs, ReLU, a clip) have no second
// derivative at their kink: a box that holds it gets the whole line as its Hessian, so the
// Taylor form gives nothing there and the other enclosures decide.
#include <limits>

#include "core/math/interval_jet.h"

namespace lyap {

// The Hessian's lower triangle, row by row: entry (i, j), j <= i, at i (i + 1) / 2 + j. The
// entries of the first `dims` variables come first, so a jet of fewer variables is a prefix.
inline constexpr int kHessianEntries = kJetMaxDim * (kJetMaxDim + 1) / 2;
inline constexpr int HessianIndex(int i, int j) {
  return i >= j ? i * (i + 1) / 2 + j : j * (j + 1) / 2 + i;
}

// Entries at or beyond n are [0, 0] (the arrays start so and no operation writes there), so
// jets of different n meet without special cases.
struct IntervalHessianJet {
  Interval v;
  Interval d[kJetMaxDim];
  Interval h[kHessianEntries];
  int n = 0;

  IntervalHessianJet() = default;
  IntervalHessianJet(double x) : v(x) {}           // NOLINT: constants in templated code
  IntervalHessianJet(const Interval& x) : v(x) {}  // NOLINT
  // The independent variable j of n over the interval x.
  static IntervalHessianJet Variable(const Interval& x, int n, int j) {
    IntervalHessianJet r(x);
    r.n = n;
    r.d[j] = Interval(1.0);
    return r;
  }
  Interval Derivative(int j) const { return d[j]; }
  Interval Hessian(int i, int j) const { return h[HessianIndex(i, j)]; }
  IntervalHessianJet& operator+=(const IntervalHessianJet& o);
  IntervalHessianJet& operator-=(const IntervalHessianJet& o);
  IntervalHessianJet& operator*=(const IntervalHessianJet& o);
};

inline int HessianEntries(int n) { return n * (n + 1) / 2; }

// f(x) given enclosures of f, f' and f'' over x's value: the second-order chain rule
// d(f o x) = f' dx, H(f o x) = f' H x + f'' dx dx^T (the diagonal's dx_i^2 as squares, >= 0).
inline IntervalHessianJet ChainRule2(const Interval& f, const Interval& f1, const Interval& f2,
                                     const IntervalHessianJet& x) {
  IntervalHessianJet r(f);
  r.n = x.n;
  for (int j = 0; j < x.n; ++j) r.d[j] = f1 * x.d[j];
  for (int i = 0, k = 0; i < x.n; ++i) {
    for (int j = 0; j < i; ++j, ++k) r.h[k] = f1 * x.h[k] + f2 * (x.d[i] * x.d[j]);
    r.h[k] = f1 * x.h[k] + f2 * Square(x.d[i]);
    ++k;
  }
  return r;
}

inline IntervalHessianJet operator+(const IntervalHessianJet& a, const IntervalHessianJet& b) {
  IntervalHessianJet r(a.v + b.v);
  r.n = JetDims(a.n, b.n);
  for (int j = 0; j < r.n; ++j) r.d[j] = a.d[j] + b.d[j];
  for (int k = 0; k < HessianEntries(r.n); ++k) r.h[k] = a.h[k] + b.h[k];
  return r;
}
inline IntervalHessianJet operator-(const IntervalHessianJet& a) {
  IntervalHessianJet r(-a.v);
  r.n = a.n;
  for (int j = 0; j < r.n; ++j) r.d[j] = -a.d[j];
  for (int k = 0; k < HessianEntries(r.n); ++k) r.h[k] = -a.h[k];
  return r;
}
inline IntervalHessianJet operator-(const IntervalHessianJet& a, const IntervalHessianJet& b) {
  return a + (-b);
}
// A point times a jet: the network's layers and the systems' coefficients.
inline IntervalHessianJet operator*(double w, const IntervalHessianJet& x) {
  IntervalHessianJet r(w * x.v);
  r.n = x.n;
  for (int j = 0; j < r.n; ++j) r.d[j] = w * x.d[j];
  for (int k = 0; k < HessianEntries(r.n); ++k) r.h[k] = w * x.h[k];
  return r;
}
inline IntervalHessianJet operator*(const IntervalHessianJet& x, double w) { return w * x; }
// A constant (an enclosure without derivatives) times a jet: each entry scaled.
inline IntervalHessianJet Scaled(const Interval& s, const IntervalHessianJet& x) {
  IntervalHessianJet r(s * x.v);
  r.n = x.n;
  for (int j = 0; j < r.n; ++j) r.d[j] = s * x.d[j];
  for (int k = 0; k < HessianEntries(r.n); ++k) r.h[k] = s * x.h[k];
  return r;
}
inline IntervalHessianJet operator*(const IntervalHessianJet& a, const IntervalHessianJet& b) {
  if (a.n == 0) return Scaled(a.v, b);
  if (b.n == 0) return Scaled(b.v, a);
  IntervalHessianJet r(a.v * b.v);
  r.n = JetDims(a.n, b.n);
  for (int j = 0; j < r.n; ++j) r.d[j] = a.v * b.d[j] + b.v * a.d[j];
  for (int i = 0, k = 0; i < r.n; ++i)
    for (int j = 0; j <= i; ++j, ++k)
      r.h[k] = a.v * b.h[k] + b.v * a.h[k] + a.d[i] * b.d[j] + a.d[j] * b.d[i];
  return r;
}
// 1/b: f' = -1/b^2, f'' = 2/b^3.
inline IntervalHessianJet Reciprocal(const IntervalHessianJet& b) {
  const Interval inv = Interval(1.0) / b.v;
  const Interval inv2 = Square(inv);
  return ChainRule2(inv, -inv2, 2.0 * (inv2 * inv), b);
}
inline IntervalHessianJet operator/(const IntervalHessianJet& a, const IntervalHessianJet& b) {
  if (b.n == 0) {  // a constant divisor (a system's parameter): each entry divided
    IntervalHessianJet r(a.v / b.v);
    r.n = a.n;
    for (int j = 0; j < r.n; ++j) r.d[j] = a.d[j] / b.v;
    for (int k = 0; k < HessianEntries(r.n); ++k) r.h[k] = a.h[k] / b.v;
    return r;
  }
  return a * Reciprocal(b);
}
inline IntervalHessianJet& IntervalHessianJet::operator+=(const IntervalHessianJet& o) {
  return *this = *this + o;
}
inline IntervalHessianJet& IntervalHessianJet::operator-=(const IntervalHessianJet& o) {
  return *this = *this - o;
}
inline IntervalHessianJet& IntervalHessianJet::operator*=(const IntervalHessianJet& o) {
  return *this = *this * o;
}

inline IntervalHessianJet Square(const IntervalHessianJet& x) {
  return ChainRule2(Square(x.v), 2.0 * x.v, Interval(2.0), x);
}
inline IntervalHessianJet sin(const IntervalHessianJet& x) {
  const Interval s = sin(x.v);
  return ChainRule2(s, cos(x.v), -s, x);
}
inline IntervalHessianJet cos(const IntervalHessianJet& x) {
  const Interval c = cos(x.v);
  return ChainRule2(c, -sin(x.v), -c, x);
}
inline IntervalHessianJet exp(const IntervalHessianJet& x) {
  const Interval y = exp(x.v);
  return ChainRule2(y, y, y, x);
}
inline IntervalHessianJet log(const IntervalHessianJet& x) {
  const Interval inv = Interval(1.0) / x.v;
  return ChainRule2(log(x.v), inv, -Square(inv), x);
}
inline IntervalHessianJet log1p(const IntervalHessianJet& x) {
  const Interval inv = Interval(1.0) / (1.0 + x.v);
  return ChainRule2(log1p(x.v), inv, -Square(inv), x);
}
inline IntervalHessianJet sqrt(const IntervalHessianJet& x) {
  const Interval y = sqrt(x.v);
  const Interval slope = Interval(1.0) / (2.0 * y);  // f'' = -1 / (4 y^3) = -2 slope^3
  return ChainRule2(y, slope, -2.0 * (Square(slope) * slope), x);
}
// tanh' = 1 - tanh^2 in [0, 1], tanh'' = -2 tanh tanh'.
inline IntervalHessianJet tanh(const IntervalHessianJet& x) {
  const Interval y = tanh(x.v), s = TanhSlope(y);
  return ChainRule2(y, s, -2.0 * (y * s), x);
}
// Where the value may cross a kink: Clarke's derivative range and no bounded Hessian.
inline IntervalHessianJet AcrossKink(const Interval& value, const Interval& slope,
                                     const IntervalHessianJet& x) {
  const double inf = std::numeric_limits<double>::infinity();
  return ChainRule2(value, slope, Interval(-inf, inf), x);
}
inline IntervalHessianJet abs(const IntervalHessianJet& x) {
  if (x.v.lo >= 0.0) return x;
  if (x.v.hi <= 0.0) return -x;
  return AcrossKink(abs(x.v), Interval(-1.0, 1.0), x);
}

inline IntervalHessianJet ConstantLike(const IntervalHessianJet&, double value) {
  return IntervalHessianJet(value);
}
inline const Interval& IntervalValue(const IntervalHessianJet& x) { return x.v; }
inline IntervalHessianJet Clip(const IntervalHessianJet& x, double lo, double hi) {
  if (x.v.lo >= lo && x.v.hi <= hi) return x;
  if (x.v.hi <= lo) return IntervalHessianJet(lo);
  if (x.v.lo >= hi) return IntervalHessianJet(hi);
  return AcrossKink(Interval(std::max(x.v.lo, lo), std::min(x.v.hi, hi)), Interval(0.0, 1.0), x);
}
inline void NarrowTo(IntervalHessianJet& x, double lo, double hi) {
  x.v = Intersect(x.v, Interval(lo, hi));
}

// sigma and sigma' as second-order jets (Mlp::PointForward: the tangents' Hessians are the
// network's third derivatives over the box).
inline void ActivationAt(Activation a, const IntervalHessianJet& z, IntervalHessianJet& y,
                         IntervalHessianJet& slope) {
  Interval yv, sv;
  ActivationAt(a, z.v, yv, sv);
  switch (a) {
    case Activation::kTanh: {
      const Interval s2 = -2.0 * (yv * sv);                             // sigma''
      const Interval s3 = -2.0 * Square(sv) + 4.0 * (Square(yv) * sv);  // sigma'''
      y = ChainRule2(yv, sv, s2, z);
      slope = ChainRule2(sv, s2, s3, z);
      return;
    }
    case Activation::kRelu:
    case Activation::kLeakyRelu:
      if (z.v.lo > 0.0 || z.v.hi < 0.0) {
        y = ChainRule2(yv, sv, Interval(0.0), z);
        slope = IntervalHessianJet(sv);
      } else {
        const double inf = std::numeric_limits<double>::infinity();
        y = AcrossKink(yv, sv, z);
        slope = AcrossKink(sv, Interval(-inf, inf), z);
      }
      return;
    case Activation::kSoftplus: {
      const Interval s2 = sv * (1.0 - sv);        // sigmoid' = sigmoid (1 - sigmoid)
      const Interval s3 = s2 * (1.0 - 2.0 * sv);  // sigmoid''
      y = ChainRule2(yv, sv, s2, z);
      slope = ChainRule2(sv, s2, s3, z);
      return;
    }
    case Activation::kIdentity:
      y = z;
      slope = IntervalHessianJet(1.0);
      return;
  }
}

// The largest value of b t + A t^2 / 2 over t in [0, r] (r >= 0), rounded up: at an end where
// the parabola is convex or monotone on [0, r], else its vertex value b^2 / (2 |A|).
inline double ParabolaMaxUp(double b, double A, double r) {
  if (r == 0.0) return 0.0;  // (and no 0 times an unbounded coefficient below)
  const Interval R(r);
  const double at_r = (Interval(b) * R + 0.5 * (Interval(A) * Square(R))).hi;
  if (A >= 0.0) return std::max(0.0, at_r);
  if (b <= 0.0) return 0.0;              // concave and decreasing from t = 0
  if (DivDown(b, -A) >= r) return at_r;  // the vertex b / |A| lies beyond r: increasing
  return (Square(Interval(b)) / (2.0 * Interval(-A))).hi;
}

// The range of g t + H t^2 / 2 over t in [-r, r], g in [g] and H in [H], rounded outward:
// one coordinate's linear and diagonal terms of the second-order form together, which is
// tighter than their two ranges summed where the parabola turns inside [-r, r].
inline Interval OneVariableQuadraticRange(const Interval& g, const Interval& H, double r) {
  const double hi = std::max(ParabolaMaxUp(g.hi, H.hi, r), ParabolaMaxUp(-g.lo, H.hi, r));
  const double lo = -std::max(ParabolaMaxUp(-g.lo, -H.lo, r), ParabolaMaxUp(g.hi, -H.lo, r));
  return {lo, hi};
}

// The second-order (Taylor) form of q over the box m + offset: q(m) + sum_j q_j(m) offset_j
// + sum_j H_jj offset_j^2 / 2 + sum_{i > j} H_ij offset_i offset_j, with q(m) and its
// gradient at the centre enclosed and H enclosing q's Hessian over the box. Each
// coordinate's linear and diagonal terms are bounded together over [-|offset_j|, |offset_j|]
// (OneVariableQuadraticRange).
inline Interval TaylorForm(const Interval& at_centre, const Interval* gradient_at_centre,
                           const Interval* hessian, const Interval* offset, int n) {
  Interval r = at_centre;
  for (int i = 0, k = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j, ++k) r += hessian[k] * (offset[i] * offset[j]);
    r += OneVariableQuadraticRange(gradient_at_centre[i], hessian[k], offset[i].mag());
    ++k;
  }
  return r;
}

}  // namespace lyap
