#pragma once
// The sum-of-squares neural CLF of docs/training.md:
//   V(s) = ||phi(s) - phi(s*)||^2 + k log(1 + sigma^2) [+ ds^T P ds [+ W(s)]],
//   grad V = 2 (d phi/ds)^T (phi(s) - phi(s*)) + 2 k sigma / (1 + sigma^2) * 1 [+ 2 P ds
//            [+ grad W]],
// sigma = sum_i ds_i, ds = s - s*. The quadratic prior P (optional, symmetric positive
// semidefinite) lets the network learn a correction to a known local CLF (docs/training.md).
// It is fixed unless MakePriorTrainable: then P = L L^T with L lower triangular, and L's
// entries follow phi's among the parameters. W, optional and fixed, is a sum of powers of
// quadratic forms (core/clf/power_terms.h), whose level sets can fill more of Omega than an
// ellipsoid.
// V(s*) = 0 and V >= 0 by construction; V > 0 away from s* is NOT guaranteed (phi need not
// be injective and the log term vanishes on sigma = 0), so verifiers check it.
#include <optional>

#include "core/clf/clf.h"
#include "core/clf/power_terms.h"
#include "core/clf/quadratic_clf.h"
#include "core/nn/mlp.h"

namespace lyap {

struct SosClfOptions {
  // Hidden layer widths of phi. 2 x 32 is ample for the 2-D systems and keeps one dense IP
  // grid verdict (16 M points) to a few seconds in double precision (docs/timings.md).
  std::vector<int> hidden = {32, 32};
  // Output dimension l of phi.
  int output_dim = 16;
  Activation hidden_activation = Activation::kTanh;
  Activation output_activation = Activation::kIdentity;
  // Weight of the log term; the paper uses 6 for IP and PF.
  double k = 6.0;
};

class SosClf final : public Clf {
 public:
  // Throws InputError if k < 0 or not finite, phi's input size differs from s*'s, or `prior`
  // is neither empty (no prior) nor a finite symmetric positive semidefinite n x n matrix
  // (symmetric as QuadraticClf asks). V's prior term is that QuadraticClf's V.
  SosClf(Mlp phi, double k, Vec s_star, Mat prior = Mat());
  static SosClf Random(const SosClfOptions& options, const Vec& s_star, uint64_t seed);

  std::string kind() const override { return "sos"; }
  int state_dim() const override { return static_cast<int>(s_star_.size()); }
  const Mlp& phi() const { return phi_; }
  double k() const { return k_; }
  const Vec& s_star() const { return s_star_; }
  const Vec& phi_star() const { return phi_star_; }
  const Mat& prior() const;  // empty: none
  // Scales phi's output layer (weights and bias) by `factor`: phi - phi* scales by it, so the
  // network's part of V by factor^2 (a CLF that starts close to its prior).
  void ScaleOutputLayer(double factor);

  // The prior becomes trainable (above): InputError unless it exists and is positive
  // definite (its Cholesky factor starts L), and there are no power terms.
  void MakePriorTrainable();
  // Adds the fixed power terms W to the prior: InputError without a quadratic prior (the
  // verifiers' minorant of V, which W keeps), with a trainable one, or when W's forms are not
  // centred at s*. Call before any workspace is created.
  void SetPriorPowers(PowerTerms powers);
  const PowerTerms* prior_powers() const { return powers_ ? &*powers_ : nullptr; }
  bool prior_trainable() const { return prior_trainable_; }

  int num_parameters() const;
  Vec parameters() const;
  // Also recomputes phi(s*) (and P from L). Throws InputError on non-finite values.
  void set_parameters(const Vec& theta);
  // phi's output weights are all exactly zero: phi is constant, phi(s) - phi(s*) = 0 and V is
  // the prior and the log term alone (the trainer's "prior alone" candidate). The point, AD,
  // box and jet evaluations then skip the network, exactly.
  bool network_constant() const { return network_constant_; }

  struct Workspace final : ClfWorkspace {
    BlockPrecision precision = BlockPrecision::kDouble;
    Mlp::Workspace net;                // kDouble
    Mlp::BlockWorkspace<float> net_f;  // kFloat
    Mat out_f;                         // kFloat: the network's output stack in double
    MatF A_bar_f;                      // kFloat: A_bar in float
    Mat d;                             // phi - phi*, l x B
    Vec sigma;                         // sum_i (s_i - s*_i), B
    Vec prior_V;                       // with a prior: its V (B) and grad V (n x B)
    Mat prior_grad_V;
    PowerTerms::Workspace powers;  // with power terms
    Mat ds;                        // with a trainable prior: s - s* (n x B)
    ClfWorkspace prior_ws;
    Mat A_bar;  // adjoint of the network output stack
  };
  std::unique_ptr<ClfWorkspace> CreateWorkspace(int max_block) const override {
    return CreateWorkspace(max_block, BlockPrecision::kDouble);
  }
  // kFloat runs the network's passes in float (training only: V, grad V and the gradient
  // then carry float rounding, ~1e-7 relative); the rest of Evaluate and Backward is double.
  std::unique_ptr<ClfWorkspace> CreateWorkspace(int max_block, BlockPrecision precision) const;
  void Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                ClfWorkspace& ws) const override;
  std::unique_ptr<Clf> Clone() const override { return std::make_unique<SosClf>(*this); }
  void EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const override;
  void EvaluateBox(const Interval* s, Interval& V, Interval* grad_V) const override;
  bool EvaluateBoxJet(const IntervalJet* s, IntervalJet& V, IntervalJet* grad_V) const override;
  bool EvaluateBoxHessianJet(const IntervalHessianJet* s, IntervalHessianJet& V,
                             IntervalHessianJet* grad_V) const override;
  // V >= 0 = V(s*) and V is smooth, so s* is a minimum with grad V(s*) = 0.
  bool GradientVanishesAtEquilibrium() const override { return true; }
  // The prior: the network's terms and W are >= 0 (k >= 0), so V >= ds^T P ds.
  const QuadraticClf* QuadraticMinorant() const override { return prior_ ? &*prior_ : nullptr; }

  // Reverse mode for training. After Evaluate on a block, given the adjoints V_bar (B) and
  // grad_V_bar (n x B) of some loss, adds d(loss)/d(theta) along the path through phi(s) to
  // `grad`, and d(loss)/d(phi*) to `phi_star_bar`: phi* depends on theta too, and its
  // contribution is added once per batch by BackwardThroughPhiStar.
  void Backward(const Eigen::Ref<const Vec>& V_bar, const Eigen::Ref<const Mat>& grad_V_bar,
                ClfWorkspace& ws, Eigen::Ref<Vec> grad, Eigen::Ref<Vec> phi_star_bar) const;
  void BackwardThroughPhiStar(const Eigen::Ref<const Vec>& phi_star_bar,
                              Eigen::Ref<Vec> grad) const;

 private:
  Mlp phi_;
  double k_;
  Vec s_star_;
  std::optional<QuadraticClf> prior_;
  std::optional<PowerTerms> powers_;
  bool prior_trainable_ = false;
  bool network_constant_ = false;
  Mat prior_factor_;  // L, with a trainable prior
  Vec phi_star_;
  std::vector<Interval> phi_star_box_;  // phi(s*) enclosed (the exact value the weights define)

  // The network's output stack of the last Forward, in double.
  Eigen::Ref<const Mat> NetworkOutput(Workspace& ws) const;

  template <typename T, typename Star>
  void EvaluateAt(const T* s, const Star* phi_star, T& V, T* grad_V) const;
};

}  // namespace lyap
