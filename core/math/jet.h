#pragma once
// A forward-mode automatic-differentiation scalar with its derivatives on the stack: a value
// and the partials with respect to up to kMaxStateDim variables. Nothing allocates, so the
// per-point code that runs it (the solver verifier's callbacks, the integrator's Jacobians)
// costs arithmetic only. Derivatives beyond `n` are zero, so a constant (n = 0) meets a
// variable without any special case.
#include <algorithm>
#include <cmath>

#include "core/base/types.h"

namespace lyap {

class Jet {
 public:
  Jet() = default;
  Jet(double value) : v_(value) {}  // NOLINT(google-explicit-constructor): constants mix in
  // The independent variable j of n, with value x.
  Jet(double x, int n, int j) : v_(x), n_(n) { d_[j] = 1.0; }

  double value() const { return v_; }
  // d/ds_j (0 for j >= n).
  double derivative(int j) const { return d_[j]; }
  int size() const { return n_; }  // the variables it carries

  Jet& operator+=(const Jet& b) {
    v_ += b.v_;
    Widen(b.n_);
    for (int j = 0; j < b.n_; ++j) d_[j] += b.d_[j];
    return *this;
  }
  Jet& operator-=(const Jet& b) {
    v_ -= b.v_;
    Widen(b.n_);
    for (int j = 0; j < b.n_; ++j) d_[j] -= b.d_[j];
    return *this;
  }
  Jet& operator*=(const Jet& b) { return *this = *this * b; }
  Jet& operator/=(const Jet& b) { return *this = *this / b; }

  friend Jet operator-(const Jet& a) {
    Jet r = a;
    r.v_ = -a.v_;
    for (int j = 0; j < a.n_; ++j) r.d_[j] = -a.d_[j];
    return r;
  }
  friend Jet operator+(Jet a, const Jet& b) { return a += b; }
  friend Jet operator-(Jet a, const Jet& b) { return a -= b; }
  friend Jet operator*(const Jet& a, const Jet& b) {
    Jet r;
    r.v_ = a.v_ * b.v_;
    r.n_ = std::max(a.n_, b.n_);
    for (int j = 0; j < r.n_; ++j) r.d_[j] = a.d_[j] * b.v_ + a.v_ * b.d_[j];
    return r;
  }
  friend Jet operator/(const Jet& a, const Jet& b) {
    Jet r;
    r.v_ = a.v_ / b.v_;
    r.n_ = std::max(a.n_, b.n_);
    const double inv = 1.0 / b.v_;
    for (int j = 0; j < r.n_; ++j) r.d_[j] = (a.d_[j] - r.v_ * b.d_[j]) * inv;
    return r;
  }

  // Comparisons follow the value (branches of piecewise code).
  friend bool operator<(const Jet& a, const Jet& b) { return a.v_ < b.v_; }
  friend bool operator>(const Jet& a, const Jet& b) { return a.v_ > b.v_; }
  friend bool operator<=(const Jet& a, const Jet& b) { return a.v_ <= b.v_; }
  friend bool operator>=(const Jet& a, const Jet& b) { return a.v_ >= b.v_; }

  // f(a) with f(a.value()) = fv and f'(a.value()) = slope: the chain rule.
  friend Jet Chain(const Jet& a, double fv, double slope) {
    Jet r;
    r.v_ = fv;
    r.n_ = a.n_;
    for (int j = 0; j < a.n_; ++j) r.d_[j] = slope * a.d_[j];
    return r;
  }

 private:
  void Widen(int n) {
    n_ = std::max(n_, n);  // the entries beyond the old n_ are zero already
  }

  double v_ = 0.0;
  int n_ = 0;
  double d_[kMaxStateDim] = {};
};

inline Jet sin(const Jet& a) { return Chain(a, std::sin(a.value()), std::cos(a.value())); }
inline Jet cos(const Jet& a) { return Chain(a, std::cos(a.value()), -std::sin(a.value())); }
inline Jet exp(const Jet& a) {
  const double e = std::exp(a.value());
  return Chain(a, e, e);
}
inline Jet log(const Jet& a) { return Chain(a, std::log(a.value()), 1.0 / a.value()); }
inline Jet log1p(const Jet& a) { return Chain(a, std::log1p(a.value()), 1.0 / (1.0 + a.value())); }
inline Jet sqrt(const Jet& a) {
  const double r = std::sqrt(a.value());
  return Chain(a, r, 0.5 / r);
}
inline Jet tanh(const Jet& a) {
  const double t = std::tanh(a.value());
  return Chain(a, t, 1.0 - t * t);
}
// |a|: at 0 the slope of the side the value is on (0 itself: the + side).
inline Jet abs(const Jet& a) { return a.value() < 0.0 ? -a : a; }
inline Jet pow(const Jet& a, double p) {
  const double ap = std::pow(a.value(), p);
  return Chain(a, ap, p * std::pow(a.value(), p - 1.0));
}

}  // namespace lyap
