#pragma once
// Shared numeric aliases. Points are stored in columns (samples in columns, as Drake's MLP).
#include <Eigen/Dense>

namespace lyap {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Array = Eigen::ArrayXXd;
// Single precision, for the training passes only (core/nn/mlp.h).
using VecF = Eigen::VectorXf;
using MatF = Eigen::MatrixXf;
// The precision of a network's block passes: double everywhere a verdict depends on them,
// float where only training does (core/nn/mlp.h).
enum class BlockPrecision { kDouble, kFloat };

// Upper bounds on state and input dimension for stack-allocated per-point buffers, so the
// hot loops never touch the heap.
inline constexpr int kMaxStateDim = 16;
inline constexpr int kMaxInputDim = 8;
using StateBuffer = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxStateDim, 1>;
using InputBuffer = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxInputDim, 1>;
using InputMatrixBuffer =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxStateDim, kMaxInputDim>;
using InputSquareBuffer =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxInputDim, kMaxInputDim>;

}  // namespace lyap
