#pragma once
// Elementwise activations with their first and second derivatives (the training gradient
// differentiates the network's Jacobian, so sigma'' is needed).
#include <string>

#include "core/base/types.h"
#include "core/math/autodiff.h"

namespace lyap {

enum class Activation { kTanh, kRelu, kLeakyRelu, kSoftplus, kIdentity };

// The negative-side slope of kLeakyRelu, sigma(z) = max(z, kLeakySlope z): 0.1, the value of
// LSNNC's Lyapunov networks (docs/methods.md).
inline constexpr double kLeakySlope = 0.1;

std::string ToString(Activation a);
// Throws InputError listing the valid names.
Activation ActivationFromString(const std::string& name);

// y = sigma(z) and d1 = sigma'(z), elementwise; all blocks of equal shape; in double or
// float (the training passes, core/nn/mlp.h).
// tanh is evaluated as 1 - 2/(exp(2z)+1): Eigen's double tanh is scalar, its exp is
// vectorised (docs/design.md, dependencies); absolute error ~1e-16 in double.
void ApplyActivation(Activation a, const Eigen::Ref<const Mat>& z, Eigen::Ref<Mat> y,
                     Eigen::Ref<Mat> d1);
void ApplyActivation(Activation a, const Eigen::Ref<const MatF>& z, Eigen::Ref<MatF> y,
                     Eigen::Ref<MatF> d1);
// d2 = sigma''(z) from z, y = sigma(z) and d1 = sigma'(z) (only training needs it).
void ActivationSecondDerivative(Activation a, const Eigen::Ref<const Mat>& z,
                                const Eigen::Ref<const Mat>& y, const Eigen::Ref<const Mat>& d1,
                                Eigen::Ref<Mat> d2);
void ActivationSecondDerivative(Activation a, const Eigen::Ref<const MatF>& z,
                                const Eigen::Ref<const MatF>& y, const Eigen::Ref<const MatF>& d1,
                                Eigen::Ref<MatF> d2);
// y = sigma(z) only.
void ApplyActivation(Activation a, const Eigen::Ref<const Mat>& z, Eigen::Ref<Mat> y);
void ApplyActivation(Activation a, const Eigen::Ref<const MatF>& z, Eigen::Ref<MatF> y);

// sigma(z) and sigma'(z) at one value, for double or ADScalar (per-point evaluation, e.g.
// the solver verifier's exact gradients). Same formulas as the block versions.
template <typename T>
void ActivationAt(Activation a, const T& z, T& y, T& slope) {
  using std::abs;
  using std::exp;
  using std::log;
  switch (a) {
    case Activation::kTanh:
      y = 1.0 - 2.0 / (exp(2.0 * z) + 1.0);
      slope = 1.0 - y * y;
      return;
    case Activation::kRelu:
      y = ValueOf(z) > 0.0 ? z : ConstantLike(z, 0.0);
      slope = ConstantLike(z, ValueOf(z) > 0.0 ? 1.0 : 0.0);
      return;
    case Activation::kLeakyRelu:
      y = ValueOf(z) > 0.0 ? z : kLeakySlope * z;
      slope = ConstantLike(z, ValueOf(z) > 0.0 ? 1.0 : kLeakySlope);
      return;
    case Activation::kSoftplus:
      y = (ValueOf(z) > 0.0 ? z : ConstantLike(z, 0.0)) + log(1.0 + exp(-abs(z)));
      slope = 1.0 / (1.0 + exp(-z));
      return;
    case Activation::kIdentity:
      y = z;
      slope = ConstantLike(z, 1.0);
      return;
  }
}

}  // namespace lyap
