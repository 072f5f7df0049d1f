#pragma once
// A neural feedback law, LSNNC's (Dai et al. 2021):
//   u = clip(psi(s) - psi(s*) + u*, u_min, u_max),
// psi: R^n -> R^m a multilayer perceptron (ReLU in LSNNC), so u(s*) = u* exactly. It ignores
// (a, c) like the LQR laws; its weights are trained by the LSNNC baseline.
#include "core/control/controller.h"
#include "core/math/box.h"
#include "core/nn/mlp.h"

namespace lyap {

class NetworkController final : public Controller {
 public:
  // Throws InputError unless psi maps n states to the m inputs, with layers at most
  // kMaxWidth wide (Compute runs on the stack).
  NetworkController(Mlp psi, const Box& input_bounds, const Vec& s_star, const Vec& u_star);
  static constexpr int kMaxWidth = 256;
  std::string kind() const override { return "network"; }
  int input_dim() const override { return psi_.output_dim(); }
  void Compute(const double* ds, double a, const double* c, double* u_tilde,
               ControlPartials* partials) const override;
  void ComputeAD(const ADScalar* ds, const ADScalar& a, const ADScalar* c,
                 ADScalar* u_tilde) const override;
  std::unique_ptr<Controller> Clone() const override {
    return std::make_unique<NetworkController>(*this);
  }
  // psi(s) - psi(s*) with psi(s*) enclosed (the exact function the weights define), clipped.
  bool ComputeBox(const IntervalJet* ds, IntervalJet* u_tilde) const override;
  const Mlp& psi() const { return psi_; }
  int num_parameters() const { return psi_.num_parameters(); }
  Vec parameters() const { return psi_.parameters(); }
  void set_parameters(const Vec& theta);
  // psi(s) - psi(s*) before the clip, and whether input k is inside its bounds there (the
  // training gradient flows only through unclipped inputs).
  void Unclipped(const double* ds, double* v, bool* inside) const;

 private:
  void PsiAt(const double* s, double* out) const;  // psi(s), on the stack
  Mlp psi_;
  Vec s_star_, lo_, hi_;  // lo, hi: the bounds shifted by u*
  Vec psi_star_;
  std::vector<Interval> psi_star_box_;
};

}  // namespace lyap
