#include "core/nn/activation.h"

#include "core/base/error.h"

namespace lyap {

std::string ToString(Activation a) {
  switch (a) {
    case Activation::kTanh:
      return "tanh";
    case Activation::kRelu:
      return "relu";
    case Activation::kSoftplus:
      return "softplus";
    case Activation::kIdentity:
      return "identity";
  }
  return "?";
}

Activation ActivationFromString(const std::string& name) {
  for (Activation a :
       {Activation::kTanh, Activation::kRelu, Activation::kSoftplus, Activation::kIdentity})
    if (ToString(a) == name) return a;
  throw InputError("unknown activation '" + name + "'; valid: tanh, relu, softplus, identity");
}

void ApplyActivation(Activation a, const Eigen::Ref<const Mat>& z, Eigen::Ref<Mat> y) {
  auto Z = z.array();
  switch (a) {
    case Activation::kTanh:
      y.array() = 1.0 - 2.0 / ((2.0 * Z).exp() + 1.0);
      break;
    case Activation::kRelu:
      y.array() = Z.max(0.0);
      break;
    // log(1 + e^z) = max(z,0) + log1p(e^-|z|), stable for large |z|.
    case Activation::kSoftplus:
      y.array() = Z.max(0.0) + (-Z.abs()).exp().log1p();
      break;
    case Activation::kIdentity:
      y = z;
      break;
  }
}

void ApplyActivation(Activation a, const Eigen::Ref<const Mat>& z, Eigen::Ref<Mat> y,
                     Eigen::Ref<Mat> d1) {
  ApplyActivation(a, z, y);
  switch (a) {
    case Activation::kTanh:
      d1.array() = 1.0 - y.array().square();
      break;
    case Activation::kRelu:
      d1.array() = (z.array() > 0.0).cast<double>();
      break;
    case Activation::kSoftplus:
      d1.array() = 1.0 / (1.0 + (-z.array()).exp());
      break;
    case Activation::kIdentity:
      d1.setOnes();
      break;
  }
}

void ActivationSecondDerivative(Activation a, const Eigen::Ref<const Mat>& /*z*/,
                                const Eigen::Ref<const Mat>& y, const Eigen::Ref<const Mat>& d1,
                                Eigen::Ref<Mat> d2) {
  switch (a) {
    case Activation::kTanh:
      d2.array() = -2.0 * y.array() * d1.array();
      break;
    case Activation::kSoftplus:
      d2.array() = d1.array() * (1.0 - d1.array());
      break;
    case Activation::kRelu:
    case Activation::kIdentity:
      d2.setZero();
      break;
  }
}

}  // namespace lyap
