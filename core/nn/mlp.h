#pragma once
// A multilayer perceptron phi: R^n -> R^l evaluated on blocks of points (columns) together
// with its input Jacobian, in forward tangent mode, and the exact reverse-mode gradient of
// any function of (phi, d phi/ds) with respect to every weight and bias.
//
// Forward, per layer l (A_0 = [X | E_1 | ... | E_n], E_j = unit vector e_j in every column):
//   P_l = W_l A_{l-1};  P_l[:, value] += b_l;
//   A_l[:, value] = sigma(P_l[:, value]);  A_l[:, tangent j] = sigma'(.) .* P_l[:, tangent j].
// So A_L = [phi | d phi/ds_1 | ... | d phi/ds_n]: one GEMM per layer serves value and
// Jacobian, and the backward pass mirrors it with sigma'' for the tangent terms.
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/base/thread_scratch.h"

#include "core/base/types.h"
#include "core/math/autodiff.h"
#include "core/nn/activation.h"

namespace lyap {

// "float64" / "float32" (config files); FromString throws InputError for anything else.
std::string ToString(BlockPrecision p);
BlockPrecision BlockPrecisionFromString(const std::string& name);

struct DenseLayer {
  Mat W;  // out x in
  Vec b;  // out
  Activation activation = Activation::kTanh;
};

// The affine part of a layer in PointForward: z = W h + b (w entries) and dz = W t (w x n,
// column-major, t is in x n). Scalars and AD types sum in order; intervals and interval jets
// (core/nn/interval_layer.cc) enclose both products at once with two matrix products
// (core/math/interval_product.h).
template <typename T>
void AffineLayer(const DenseLayer& L, int n, const T* h, const T* t, T* z, T* dz) {
  const int w = static_cast<int>(L.W.rows()), in = static_cast<int>(L.W.cols());
  for (int i = 0; i < w; ++i) {
    T zi = ConstantLike(h[0], L.b[i]);
    for (int k = 0; k < in; ++k) zi += L.W(i, k) * h[k];
    z[i] = zi;
    for (int j = 0; j < n; ++j) {
      T d = ConstantLike(h[0], 0.0);
      for (int k = 0; k < in; ++k) d += L.W(i, k) * t[k + j * in];
      dz[i + j * w] = d;
    }
  }
}
struct Interval;
struct IntervalJet;
struct IntervalHessianJet;
void AffineLayer(const DenseLayer& L, int n, const Interval* h, const Interval* t, Interval* z,
                 Interval* dz);
void AffineLayer(const DenseLayer& L, int n, const IntervalJet* h, const IntervalJet* t,
                 IntervalJet* z, IntervalJet* dz);
void AffineLayer(const DenseLayer& L, int n, const IntervalHessianJet* h,
                 const IntervalHessianJet* t, IntervalHessianJet* z, IntervalHessianJet* dz);

class Mlp {
 public:
  Mlp() = default;
  // Throws InputError if consecutive layer sizes disagree or any weight is not finite.
  explicit Mlp(std::vector<DenseLayer> layers);
  // Hidden layers use `hidden_activation`, the last layer `output_activation`; weights and
  // biases ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)) (PyTorch's default), from `seed`.
  static Mlp Random(int input_dim, const std::vector<int>& hidden, int output_dim,
                    Activation hidden_activation, Activation output_activation, uint64_t seed);

  int input_dim() const { return static_cast<int>(layers_.front().W.cols()); }
  int output_dim() const { return static_cast<int>(layers_.back().W.rows()); }
  int max_width() const;
  const std::vector<DenseLayer>& layers() const { return layers_; }

  // Flat parameters: per layer, W (column-major) then b.
  int num_parameters() const;
  Vec parameters() const;
  void set_parameters(const Vec& theta);

  // Buffers for blocks of up to max_block points; one per thread. Scalar is the precision
  // of the block passes: double, or float where speed matters more than the last digits
  // (training: the double GEMM runs at about half the float one on this machine,
  // docs/training.md); parameters and gradients stay double either way.
  template <typename Scalar>
  struct BlockWorkspace {
    using MatS = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
    using VecS = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
    int block = 0;             // points in the current block
    int tangents = 0;          // input tangents carried with it: n, or 0 (values only)
    std::vector<MatS> A;       // A_0..A_L, each dim x (n+1)*max_block (A_0: values only)
    std::vector<MatS> P;       // P_1..P_L (index 0 unused)
    std::vector<MatS> D1, D2;  // sigma' (Forward), sigma'' (Backward), width x max_block
    MatS A_bar, P_bar;         // backward scratch, max_width x (n+1)*max_block
    // Below double only: the weights in Scalar (copied at each Forward, so a workspace never
    // sees stale weights) and the gradient of one Backward before it is added in double.
    std::vector<MatS> W;
    std::vector<VecS> b;
    VecS grad;
  };
  using Workspace = BlockWorkspace<double>;
  template <typename Scalar = double>
  BlockWorkspace<Scalar> CreateWorkspace(int max_block) const;

  // Forward pass on X (n x B, B <= max_block). Afterwards output(ws) is l x (n+1)B:
  // columns [0, B) hold phi, columns [jB, (j+1)B) hold d phi / d s_j (j = 1..n). With
  // `with_jacobian` false only phi is computed and output(ws) is l x B (a regression such as
  // the learned dynamics needs no input derivatives: (n+1) times less work).
  template <typename Scalar>
  void Forward(const Eigen::Ref<const Mat>& X, BlockWorkspace<Scalar>& ws,
               bool with_jacobian = true) const;
  template <typename Scalar>
  auto output(BlockWorkspace<Scalar>& ws) const {
    return ws.A.back().leftCols((ws.tangents + 1) * ws.block);
  }
  // Given the adjoint of output(ws)'s columns, adds d(loss)/d(theta) to grad (flat layout).
  // Uses the buffers Forward filled; A_bar_out may alias ws.A_bar.
  template <typename Scalar>
  void Backward(const std::type_identity_t<Eigen::Ref<const typename BlockWorkspace<Scalar>::MatS>>&
                    A_bar_out,
                BlockWorkspace<Scalar>& ws, Eigen::Ref<Vec> grad) const;

  // One point, any scalar type: phi (l entries) and J = d phi / dx (l x n, column-major),
  // by the same forward-tangent recursion as Forward. With T = ADScalar the derivatives of
  // J give phi's second derivatives, exactly.
  template <typename T>
  void PointForward(const T* x, T* phi, T* J) const;
  // phi alone (J = nullptr in the same recursion, no tangents carried).
  template <typename T>
  void PointValue(const T* x, T* phi) const {
    PointForward(x, phi, static_cast<T*>(nullptr));
  }

 private:
  // A layer's weights and bias in the workspace's precision: the network's own in double,
  // the copies Forward made otherwise.
  template <typename Scalar>
  using LayerRefs = std::pair<const typename BlockWorkspace<Scalar>::MatS&,
                              const typename BlockWorkspace<Scalar>::VecS&>;
  template <typename Scalar>
  LayerRefs<Scalar> LayerOf(const BlockWorkspace<Scalar>& ws, size_t l) const {
    if constexpr (std::is_same_v<Scalar, double>)
      return {layers_[l].W, layers_[l].b};
    else
      return {ws.W[l], ws.b[l]};
  }

  std::vector<DenseLayer> layers_;
  std::vector<int> offsets_;  // start of each layer's parameters in the flat vector
};

template <typename T>
void Mlp::PointForward(const T* x, T* phi, T* J) const {
  const int n = J == nullptr ? 0 : input_dim();  // tangents carried
  // Values and tangents of the current layer: h (w), t (w x n, column-major).
  const T zero = ConstantLike(x[0], 0.0);
  struct H;
  struct Tangent;
  struct HNext;
  struct TangentNext;
  struct Z;
  struct DZ;
  std::vector<T>& h = ThreadScratch<T, H>();
  std::vector<T>& t = ThreadScratch<T, Tangent>();
  std::vector<T>& h_next = ThreadScratch<T, HNext>();
  std::vector<T>& t_next = ThreadScratch<T, TangentNext>();
  std::vector<T>& z = ThreadScratch<T, Z>();
  std::vector<T>& dz = ThreadScratch<T, DZ>();
  h.assign(x, x + input_dim());
  t.assign(n * n, zero);
  for (int j = 0; j < n; ++j) t[j + j * n] = ConstantLike(x[0], 1.0);
  for (const DenseLayer& L : layers_) {
    const int w = static_cast<int>(L.W.rows());
    h_next.assign(w, zero);
    t_next.assign(w * n, zero);
    z.assign(w, zero);
    dz.assign(w * n, zero);
    AffineLayer(L, n, h.data(), t.data(), z.data(), dz.data());
    for (int i = 0; i < w; ++i) {
      T slope = zero;
      ActivationAt(L.activation, z[i], h_next[i], slope);
      for (int j = 0; j < n; ++j) t_next[i + j * w] = slope * dz[i + j * w];
    }
    h.swap(h_next);
    t.swap(t_next);
  }
  const int l = output_dim();
  for (int i = 0; i < l; ++i) phi[i] = h[i];
  if (J != nullptr)
    for (int k = 0; k < l * n; ++k) J[k] = t[k];
}

}  // namespace lyap
