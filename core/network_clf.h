#pragma once
// A plain neural CLF candidate V(s) = phi(s), phi: R^n -> R a multilayer perceptron (NLC's
// and ULC's: one hidden layer of 6 tanh units and a tanh output). Nothing makes V(s*) = 0 or
// V > 0: the baselines' losses ask for it and the verifiers check it.
#include "core/clf.h"
#include "core/mlp.h"

namespace lyap {

class NetworkClf final : public Clf {
 public:
  // Throws InputError unless phi has one output.
  explicit NetworkClf(Mlp phi);
  std::string kind() const override { return "mlp"; }
  int state_dim() const override { return phi_.input_dim(); }
  const Mlp& phi() const { return phi_; }
  int num_parameters() const { return phi_.num_parameters(); }
  Vec parameters() const { return phi_.parameters(); }
  void set_parameters(const Vec& theta) { phi_.set_parameters(theta); }

  struct Workspace final : ClfWorkspace {
    Mlp::Workspace net;
    Mat A_bar;  // adjoint of the network output stack, 1 x (n+1)B
  };
  std::unique_ptr<ClfWorkspace> CreateWorkspace(int max_block) const override;
  void Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                ClfWorkspace& ws) const override;
  void EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const override;
  std::unique_ptr<Clf> Clone() const override { return std::make_unique<NetworkClf>(*this); }
  // Reverse mode for training: after Evaluate on a block, adds d(loss)/d(theta) to grad given
  // the adjoints V_bar (B) and grad_V_bar (n x B).
  void Backward(const Eigen::Ref<const Vec>& V_bar, const Eigen::Ref<const Mat>& grad_V_bar,
                ClfWorkspace& ws, Eigen::Ref<Vec> grad) const;

 private:
  Mlp phi_;
};

}  // namespace lyap
