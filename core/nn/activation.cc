#include "core/nn/activation.h"

#include <type_traits>

#include "core/base/error.h"

namespace lyap {

std::string ToString(Activation a) {
  switch (a) {
    case Activation::kTanh:
      return "tanh";
    case Activation::kRelu:
      return "relu";
    case Activation::kLeakyRelu:
      return "leaky_relu";
    case Activation::kSoftplus:
      return "softplus";
    case Activation::kIdentity:
      return "identity";
  }
  return "?";
}

Activation ActivationFromString(const std::string& name) {
  for (Activation a : {Activation::kTanh, Activation::kRelu, Activation::kLeakyRelu,
                       Activation::kSoftplus, Activation::kIdentity})
    if (ToString(a) == name) return a;
  throw InputError("unknown activation '" + name +
                   "'; valid: tanh, relu, leaky_relu, softplus, identity");
}

namespace {

template <typename M>
void ApplyActivationT(Activation a, const Eigen::Ref<const M>& z, Eigen::Ref<M> y) {
  using S = typename M::Scalar;
  auto Z = z.array();
  switch (a) {
    case Activation::kTanh:
      // Eigen's float tanh is vectorised (a rational approximation, a few ulp).
      if constexpr (std::is_same_v<S, float>)
        y.array() = Z.tanh();
      else
        y.array() = S(1) - S(2) / ((S(2) * Z).exp() + S(1));
      break;
    case Activation::kRelu:
      y.array() = Z.max(S(0));
      break;
    case Activation::kLeakyRelu:
      y.array() = Z.max(S(kLeakySlope) * Z);
      break;
    // log(1 + e^z) = max(z,0) + log1p(e^-|z|), stable for large |z|.
    case Activation::kSoftplus:
      y.array() = Z.max(S(0)) + (-Z.abs()).exp().log1p();
      break;
    case Activation::kIdentity:
      y = z;
      break;
  }
}

template <typename M>
void ApplyActivationT(Activation a, const Eigen::Ref<const M>& z, Eigen::Ref<M> y,
                      Eigen::Ref<M> d1) {
  using S = typename M::Scalar;
  ApplyActivationT<M>(a, z, y);
  switch (a) {
    case Activation::kTanh:
      d1.array() = S(1) - y.array().square();
      break;
    case Activation::kRelu:
      d1.array() = (z.array() > S(0)).template cast<S>();
      break;
    case Activation::kLeakyRelu:
      // 1 above 0, kLeakySlope below: slope + (1 - slope) [z > 0].
      d1.array() = S(kLeakySlope) + S(1.0 - kLeakySlope) * (z.array() > S(0)).template cast<S>();
      break;
    case Activation::kSoftplus:
      d1.array() = S(1) / (S(1) + (-z.array()).exp());
      break;
    case Activation::kIdentity:
      d1.setOnes();
      break;
  }
}

template <typename M>
void ActivationSecondDerivativeT(Activation a, const Eigen::Ref<const M>& y,
                                 const Eigen::Ref<const M>& d1, Eigen::Ref<M> d2) {
  using S = typename M::Scalar;
  switch (a) {
    case Activation::kTanh:
      d2.array() = S(-2) * y.array() * d1.array();
      break;
    case Activation::kSoftplus:
      d2.array() = d1.array() * (S(1) - d1.array());
      break;
    case Activation::kRelu:
    case Activation::kLeakyRelu:
    case Activation::kIdentity:
      d2.setZero();
      break;
  }
}

}  // namespace

void ApplyActivation(Activation a, const Eigen::Ref<const Mat>& z, Eigen::Ref<Mat> y) {
  ApplyActivationT<Mat>(a, z, y);
}
void ApplyActivation(Activation a, const Eigen::Ref<const MatF>& z, Eigen::Ref<MatF> y) {
  ApplyActivationT<MatF>(a, z, y);
}
void ApplyActivation(Activation a, const Eigen::Ref<const Mat>& z, Eigen::Ref<Mat> y,
                     Eigen::Ref<Mat> d1) {
  ApplyActivationT<Mat>(a, z, y, d1);
}
void ApplyActivation(Activation a, const Eigen::Ref<const MatF>& z, Eigen::Ref<MatF> y,
                     Eigen::Ref<MatF> d1) {
  ApplyActivationT<MatF>(a, z, y, d1);
}
void ActivationSecondDerivative(Activation a, const Eigen::Ref<const Mat>& /*z*/,
                                const Eigen::Ref<const Mat>& y, const Eigen::Ref<const Mat>& d1,
                                Eigen::Ref<Mat> d2) {
  ActivationSecondDerivativeT<Mat>(a, y, d1, d2);
}
void ActivationSecondDerivative(Activation a, const Eigen::Ref<const MatF>& /*z*/,
                                const Eigen::Ref<const MatF>& y, const Eigen::Ref<const MatF>& d1,
                                Eigen::Ref<MatF> d2) {
  ActivationSecondDerivativeT<MatF>(a, y, d1, d2);
}

}  // namespace lyap
