#pragma once
// A neural CLF candidate built from one network phi: R^n -> R,
//   V(s) = phi(s) [- phi(s*)] + lambda |s - s*|_1,
// NLC's and ULC's plain V = phi(s) (one hidden layer of 6 tanh units, a tanh output), or
// LSNNC's phi(s) - phi(s*) + lambda |R (s - s*)|_1 with a (leaky) ReLU phi, R a k x n matrix
// (empty: R = I, fixed). Nothing makes V > 0 away from s*: the baselines' losses ask for it and
// the verifiers check it.
#include "core/clf/clf.h"
#include "core/nn/mlp.h"

namespace lyap {

class NetworkClf final : public Clf {
 public:
  // Throws InputError unless phi has one output, s* has its input size (or is empty, for the
  // plain form), lambda >= 0 and l1_matrix is empty or finite with n columns.
  explicit NetworkClf(Mlp phi, bool subtract_at_equilibrium = false, double l1_weight = 0.0,
                      Vec s_star = Vec(), Mat l1_matrix = Mat());
  bool subtract_at_equilibrium() const { return subtract_; }
  double l1_weight() const { return lambda_; }
  // R of the l1 term; empty for R = I.
  const Mat& l1_matrix() const { return R_; }
  int l1_rows() const { return R_.size() > 0 ? static_cast<int>(R_.rows()) : state_dim(); }
  // |R ds|_1 and sign(R ds) (l1_rows() entries, 0 at 0), for ds = s - s*.
  double L1Norm(const double* ds, double* sign) const;
  std::string kind() const override { return "mlp"; }
  int state_dim() const override { return phi_.input_dim(); }
  const Mlp& phi() const { return phi_; }
  // phi's parameters, then R's entries (column-major) when R is given: both are trained.
  int num_parameters() const { return phi_.num_parameters() + static_cast<int>(R_.size()); }
  Vec parameters() const;
  void set_parameters(const Vec& theta);

  struct Workspace final : ClfWorkspace {
    Mlp::Workspace net;
    Mat A_bar;  // adjoint of the network output stack, 1 x (n+1)B
    // With R: s - s* and sign(R (s - s*)) of the last block, for R's gradient.
    Mat ds, sign;
  };
  std::unique_ptr<ClfWorkspace> CreateWorkspace(int max_block) const override;
  void Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                ClfWorkspace& ws) const override;
  void EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const override;
  void EvaluateBox(const Interval* s, Interval& V, Interval* grad_V) const override;
  std::unique_ptr<Clf> Clone() const override { return std::make_unique<NetworkClf>(*this); }
  // Reverse mode for training: after Evaluate on a block, adds d(loss)/d(theta) to grad given
  // the adjoints V_bar (B) and grad_V_bar (n x B).
  // The phi(s*) term's part is added by BackwardThroughEquilibrium, once per batch, with
  // the sum of the V_bar of every block.
  void Backward(const Eigen::Ref<const Vec>& V_bar, const Eigen::Ref<const Mat>& grad_V_bar,
                ClfWorkspace& ws, Eigen::Ref<Vec> grad) const;
  void BackwardThroughEquilibrium(double V_bar_sum, Eigen::Ref<Vec> grad) const;

 private:
  Mlp phi_;
  bool subtract_;
  double lambda_;
  Vec s_star_;
  Mat R_;
  double phi_star_ = 0.0;
};

}  // namespace lyap
