#pragma once
// Elementwise activations with their first and second derivatives (the training gradient
// differentiates the network's Jacobian, so sigma'' is needed).
#include <string>

#include "core/types.h"

namespace lyap {

enum class Activation { kTanh, kRelu, kSoftplus, kIdentity };

std::string ToString(Activation a);
// Throws InputError listing the valid names.
Activation ActivationFromString(const std::string& name);

// y = sigma(z) and d1 = sigma'(z), elementwise; all blocks of equal shape.
// tanh is evaluated as 1 - 2/(exp(2z)+1): Eigen's double tanh is scalar, its exp is
// vectorised (deps.md §2); absolute error ~1e-16.
void ApplyActivation(Activation a, const Eigen::Ref<const Mat>& z, Eigen::Ref<Mat> y,
                     Eigen::Ref<Mat> d1);
// d2 = sigma''(z) from z, y = sigma(z) and d1 = sigma'(z) (only training needs it).
void ActivationSecondDerivative(Activation a, const Eigen::Ref<const Mat>& z,
                                const Eigen::Ref<const Mat>& y, const Eigen::Ref<const Mat>& d1,
                                Eigen::Ref<Mat> d2);
// y = sigma(z) only.
void ApplyActivation(Activation a, const Eigen::Ref<const Mat>& z, Eigen::Ref<Mat> y);

}  // namespace lyap
