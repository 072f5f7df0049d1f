#include "core/nn/mlp.h"

#include <cmath>
#include <random>

#include "core/base/error.h"

namespace lyap {

std::string ToString(BlockPrecision p) {
  return p == BlockPrecision::kFloat ? "float32" : "float64";
}

BlockPrecision BlockPrecisionFromString(const std::string& name) {
  if (name == "float32") return BlockPrecision::kFloat;
  if (name == "float64") return BlockPrecision::kDouble;
  throw InputError("unknown precision '" + name + "'; valid: float32, float64");
}

Mlp::Mlp(std::vector<DenseLayer> layers) : layers_(std::move(layers)) {
  if (layers_.empty()) throw InputError("a network needs at least one layer");
  for (size_t l = 0; l < layers_.size(); ++l) {
    const DenseLayer& L = layers_[l];
    if (L.W.rows() < 1 || L.W.cols() < 1 || L.b.size() != L.W.rows())
      throw InputError(StrCat("layer ", l, ": weights are ", L.W.rows(), " x ", L.W.cols(),
                              " but the bias has ", L.b.size(), " entries"));
    if (l > 0 && L.W.cols() != layers_[l - 1].W.rows())
      throw InputError(StrCat("layer ", l, " takes ", L.W.cols(), " inputs but layer ", l - 1,
                              " gives ", layers_[l - 1].W.rows()));
    if (!L.W.allFinite() || !L.b.allFinite())
      throw InputError(StrCat("layer ", l, " has a non-finite weight or bias"));
  }
  offsets_.assign(layers_.size() + 1, 0);
  for (size_t l = 0; l < layers_.size(); ++l)
    offsets_[l + 1] = offsets_[l] + static_cast<int>(layers_[l].W.size() + layers_[l].b.size());
}

Mlp Mlp::Random(int input_dim, const std::vector<int>& hidden, int output_dim,
                Activation hidden_activation, Activation output_activation, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<int> sizes = {input_dim};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(output_dim);
  std::vector<DenseLayer> layers;
  for (size_t l = 1; l < sizes.size(); ++l) {
    if (sizes[l] < 1) throw InputError(StrCat("layer width ", sizes[l], " must be positive"));
    const double bound = 1.0 / std::sqrt(static_cast<double>(sizes[l - 1]));
    std::uniform_real_distribution<double> U(-bound, bound);
    DenseLayer L;
    L.W.resize(sizes[l], sizes[l - 1]);
    L.b.resize(sizes[l]);
    for (int j = 0; j < L.W.cols(); ++j)
      for (int i = 0; i < L.W.rows(); ++i) L.W(i, j) = U(rng);
    for (int i = 0; i < L.b.size(); ++i) L.b[i] = U(rng);
    L.activation = l + 1 == sizes.size() ? output_activation : hidden_activation;
    layers.push_back(std::move(L));
  }
  return Mlp(std::move(layers));
}

int Mlp::max_width() const {
  int w = input_dim();
  for (const auto& L : layers_) w = std::max(w, static_cast<int>(L.W.rows()));
  return w;
}

int Mlp::num_parameters() const { return offsets_.back(); }

Vec Mlp::parameters() const {
  Vec theta(num_parameters());
  int offset = 0;
  for (const auto& L : layers_) {
    theta.segment(offset, L.W.size()) = L.W.reshaped();
    offset += L.W.size();
    theta.segment(offset, L.b.size()) = L.b;
    offset += L.b.size();
  }
  return theta;
}

void Mlp::set_parameters(const Vec& theta) {
  LYAP_DEMAND(theta.size() == num_parameters());
  int offset = 0;
  for (auto& L : layers_) {
    L.W.reshaped() = theta.segment(offset, L.W.size());
    offset += L.W.size();
    L.b = theta.segment(offset, L.b.size());
    offset += L.b.size();
  }
}

template <typename Scalar>
Mlp::BlockWorkspace<Scalar> Mlp::CreateWorkspace(int max_block) const {
  const int n = input_dim(), S = (n + 1) * max_block;
  BlockWorkspace<Scalar> ws;
  ws.A.resize(layers_.size() + 1);
  ws.P.resize(layers_.size() + 1);
  ws.D1.resize(layers_.size() + 1);
  ws.D2.resize(layers_.size() + 1);
  ws.A[0].resize(n, S);
  for (size_t l = 1; l <= layers_.size(); ++l) {
    const int w = static_cast<int>(layers_[l - 1].W.rows());
    ws.A[l].resize(w, S);
    ws.P[l].resize(w, S);
    ws.D1[l].resize(w, max_block);
    ws.D2[l].resize(w, max_block);
  }
  ws.A_bar.resize(max_width(), S);
  ws.P_bar.resize(max_width(), S);
  if constexpr (!std::is_same_v<Scalar, double>) {
    for (const DenseLayer& L : layers_) {
      ws.W.emplace_back(L.W.rows(), L.W.cols());
      ws.b.emplace_back(L.b.size());
    }
    ws.grad.resize(num_parameters());
  }
  return ws;
}

template <typename Scalar>
void Mlp::Forward(const Eigen::Ref<const Mat>& X, BlockWorkspace<Scalar>& ws,
                  bool with_jacobian) const {
  const int n = with_jacobian ? input_dim() : 0, B = static_cast<int>(X.cols());
  LYAP_DEMAND(X.rows() == input_dim() && (input_dim() + 1) * B <= ws.A[0].cols());
  ws.block = B;
  ws.tangents = n;
  const int S = (n + 1) * B;
  ws.A[0].leftCols(B) = X.template cast<Scalar>();
  if constexpr (!std::is_same_v<Scalar, double>) {
    for (size_t l = 0; l < layers_.size(); ++l) {
      ws.W[l] = layers_[l].W.template cast<Scalar>();
      ws.b[l] = layers_[l].b.template cast<Scalar>();
    }
  }
  for (size_t l = 1; l <= layers_.size(); ++l) {
    const DenseLayer& L = layers_[l - 1];
    const auto [W, b] = LayerOf(ws, l - 1);
    auto P = ws.P[l].leftCols(S);
    // Start from the bias (value columns) and zero (tangents) and accumulate the product:
    // Eigen's "=" product would clear P first anyway.
    P.leftCols(B).colwise() = b;
    if (l == 1) {
      // The input tangents are unit vectors: W_1 E_j is column j of W_1, so only the value
      // columns need a product.
      P.leftCols(B).noalias() += W * ws.A[0].leftCols(B);
      for (int j = 0; j < n; ++j) P.middleCols((j + 1) * B, B).colwise() = W.col(j);
    } else {
      P.rightCols(n * B).setZero();
      P.noalias() += W * ws.A[l - 1].leftCols(S);
    }
    if (L.activation == Activation::kIdentity) {
      std::swap(ws.A[l], ws.P[l]);  // A_l = P_l; same shapes, so swapping costs nothing
      continue;
    }
    auto D1 = ws.D1[l].leftCols(B);
    ApplyActivation(L.activation, P.leftCols(B), ws.A[l].leftCols(B), D1);
    for (int j = 1; j <= n; ++j)
      ws.A[l].middleCols(j * B, B).array() = D1.array() * P.middleCols(j * B, B).array();
  }
}

template <typename Scalar>
void Mlp::Backward(
    const std::type_identity_t<Eigen::Ref<const typename BlockWorkspace<Scalar>::MatS>>& A_bar_out,
    BlockWorkspace<Scalar>& ws, Eigen::Ref<Vec> grad) const {
  const int n = ws.tangents, B = ws.block, S = (n + 1) * B;
  LYAP_DEMAND(grad.size() == num_parameters() && A_bar_out.cols() == S);
  constexpr bool kDouble = std::is_same_v<Scalar, double>;
  // In double the gradient accumulates in `grad` itself, else in ws.grad first.
  Scalar* grad_data = nullptr;
  if constexpr (kDouble) {
    grad_data = grad.data();
  } else {
    ws.grad.setZero();
    grad_data = ws.grad.data();
  }
  auto& A_bar = ws.A_bar;
  auto& P_bar = ws.P_bar;
  const int L_count = static_cast<int>(layers_.size());
  A_bar.topLeftCorner(output_dim(), S) = A_bar_out;
  for (int l = L_count; l >= 1; --l) {
    const DenseLayer& L = layers_[l - 1];
    const auto& W = LayerOf(ws, l - 1).first;
    const int w = static_cast<int>(L.W.rows()), in = static_cast<int>(L.W.cols());
    auto Ab = A_bar.topLeftCorner(w, S);
    auto Pb = P_bar.topLeftCorner(w, S);
    if (L.activation == Activation::kIdentity) {
      Pb = Ab;
    } else if (n == 0) {
      Pb.array() = ws.D1[l].leftCols(B).array() * Ab.array();
    } else {
      ActivationSecondDerivative(L.activation, ws.P[l].leftCols(B), ws.A[l].leftCols(B),
                                 ws.D1[l].leftCols(B), ws.D2[l].leftCols(B));
      const auto D1 = ws.D1[l].leftCols(B).array();
      const auto D2 = ws.D2[l].leftCols(B).array();
      Pb.leftCols(B).array() = D1 * Ab.leftCols(B).array();
      for (int j = 1; j <= n; ++j) {
        Pb.leftCols(B).array() +=
            D2 * ws.P[l].middleCols(j * B, B).array() * Ab.middleCols(j * B, B).array();
        Pb.middleCols(j * B, B).array() = D1 * Ab.middleCols(j * B, B).array();
      }
    }
    using MatS = typename BlockWorkspace<Scalar>::MatS;
    using VecS = typename BlockWorkspace<Scalar>::VecS;
    Eigen::Map<MatS> W_bar(grad_data + offsets_[l - 1], w, in);
    if (l == 1) {
      W_bar.noalias() += Pb.leftCols(B) * ws.A[0].leftCols(B).transpose();
      for (int j = 0; j < n; ++j) W_bar.col(j) += Pb.middleCols((j + 1) * B, B).rowwise().sum();
    } else {
      W_bar.noalias() += Pb * ws.A[l - 1].leftCols(S).transpose();
    }
    Eigen::Map<VecS>(grad_data + offsets_[l - 1] + w * in, w) += Pb.leftCols(B).rowwise().sum();
    if (l > 1) A_bar.topLeftCorner(in, S).noalias() = W.transpose() * Pb;
  }
  if constexpr (!kDouble) grad += ws.grad.template cast<double>();
}

template Mlp::BlockWorkspace<double> Mlp::CreateWorkspace<double>(int) const;
template Mlp::BlockWorkspace<float> Mlp::CreateWorkspace<float>(int) const;
template void Mlp::Forward<double>(const Eigen::Ref<const Mat>&, BlockWorkspace<double>&,
                                   bool) const;
template void Mlp::Forward<float>(const Eigen::Ref<const Mat>&, BlockWorkspace<float>&, bool) const;
template void Mlp::Backward<double>(const Eigen::Ref<const Mat>&, BlockWorkspace<double>&,
                                    Eigen::Ref<Vec>) const;
template void Mlp::Backward<float>(const Eigen::Ref<const MatF>&, BlockWorkspace<float>&,
                                   Eigen::Ref<Vec>) const;

}  // namespace lyap
