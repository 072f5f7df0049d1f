#pragma once
// The one forward-mode automatic-differentiation scalar of lyap: Eigen's AutoDiffScalar with
// a dynamic derivative vector. Used per point, off the batched hot paths: the systems'
// Jacobians and exact gradients of V' with respect to s. (A stack-allocated derivative type,
// Matrix<double, Dynamic, 1, 0, 16, 1>, trips Eigen 3.4's make_coherent on constants.)
#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "core/base/types.h"

namespace lyap {

using ADScalar = Eigen::AutoDiffScalar<Eigen::VectorXd>;

// The independent variable j of n, with value x.
inline ADScalar Independent(double x, int n, int j) { return ADScalar(x, n, j); }
// d x / d s_j; constants carry an empty derivative vector.
inline double Derivative(const ADScalar& x, int j) {
  return x.derivatives().size() > j ? x.derivatives()[j] : 0.0;
}

// Eigen 3.4's AutoDiffScalar mis-handles a product of a constant (empty derivative vector)
// with a variable (it asserts in debug builds and reads garbage in release), so lyap never
// lets a constant meet a variable: constants are made with ConstantLike, and the outputs of
// user code (a system's Dynamics) are given full-size zero derivatives by Cohere.
inline double ConstantLike(double /*like*/, double value) { return value; }
inline ADScalar ConstantLike(const ADScalar& like, double value) {
  return ADScalar(value, Eigen::VectorXd::Zero(like.derivatives().size()));
}
// The value of a double or an AD scalar (for branches that follow the value).
inline double ValueOf(double x) { return x; }
inline double ValueOf(const ADScalar& x) { return x.value(); }

// x^2, log(1 + x) and range narrowing for code templated over double, ADScalar and the
// interval types (core/math/interval.h); narrowing only tightens enclosures, so it is a no-op here.
inline double Square(double x) { return x * x; }
inline ADScalar Square(const ADScalar& x) { return x * x; }
inline ADScalar log1p(const ADScalar& x) { return log(1.0 + x); }
inline void NarrowTo(double&, double, double) {}
inline void NarrowTo(ADScalar&, double, double) {}

inline void Cohere(ADScalar& x, int n) {
  if (x.derivatives().size() == 0) x.derivatives() = Eigen::VectorXd::Zero(n);
}

}  // namespace lyap
