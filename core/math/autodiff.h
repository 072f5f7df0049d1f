#pragma once
// The one forward-mode automatic-differentiation scalar of lyap: Jet (core/math/jet.h), the
// value and up to kMaxStateDim partials on the stack. Used per point, off the batched hot
// paths: the systems' Jacobians and exact gradients of V' with respect to s (the solver
// verifier's callbacks, the integrator's Jacobian), with no allocation.
#include "core/base/types.h"
#include "core/math/jet.h"

namespace lyap {

using ADScalar = Jet;

// The independent variable j of n, with value x.
inline ADScalar Independent(double x, int n, int j) { return ADScalar(x, n, j); }
// d x / d s_j; constants have none.
inline double Derivative(const ADScalar& x, int j) { return x.derivative(j); }

// A constant of the scalar type of `like` (templated code mixes double, ADScalar and
// intervals).
inline double ConstantLike(double /*like*/, double value) { return value; }
inline ADScalar ConstantLike(const ADScalar& /*like*/, double value) { return ADScalar(value); }
// The value of a double or an AD scalar (for branches that follow the value).
inline double ValueOf(double x) { return x; }
inline double ValueOf(const ADScalar& x) { return x.value(); }

// x^2 and range narrowing for code templated over double, ADScalar and the interval types
// (core/math/interval.h); narrowing only tightens enclosures, so it is a no-op here.
inline double Square(double x) { return x * x; }
inline ADScalar Square(const ADScalar& x) { return x * x; }
inline void NarrowTo(double&, double, double) {}
inline void NarrowTo(ADScalar&, double, double) {}

}  // namespace lyap
