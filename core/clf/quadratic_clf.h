#pragma once
// V(s) = (s - s*)^T P (s - s*), grad V = 2 P (s - s*), P symmetric (the LQR CLF, and the
// known-good CLF of linear test systems).
#include <optional>
#include <vector>

#include "core/clf/clf.h"
#include "core/math/interval.h"
#include "core/math/quadratic_range.h"

namespace lyap {

class QuadraticClf final : public Clf {
 public:
  // Throws InputError unless P is square, matches s*, finite and symmetric (to 1e-9 rel).
  QuadraticClf(Mat P, Vec s_star);
  std::string kind() const override { return "quadratic"; }
  int state_dim() const override { return static_cast<int>(s_star_.size()); }
  const Mat& P() const { return P_; }
  const Vec& s_star() const { return s_star_; }
  std::unique_ptr<ClfWorkspace> CreateWorkspace(int) const override {
    return std::make_unique<ClfWorkspace>();
  }
  void Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                ClfWorkspace& ws) const override;
  std::unique_ptr<Clf> Clone() const override { return std::make_unique<QuadraticClf>(*this); }
  void EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const override;
  void EvaluateBox(const Interval* s, Interval& V, Interval* grad_V) const override;
  bool EvaluateBoxJet(const IntervalJet* s, IntervalJet& V, IntervalJet* grad_V) const override;
  bool EvaluateBoxHessianJet(const IntervalHessianJet* s, IntervalHessianJet& V,
                             IntervalHessianJet* grad_V) const override;
  // The point (AD), box and jet evaluations under one name, for callers templated on the
  // scalar (the SOS CLF's prior and its power terms).
  void EvaluateIn(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const {
    EvaluatePointAD(s, V, grad_V);
  }
  void EvaluateIn(const Interval* s, Interval& V, Interval* grad_V) const {
    EvaluateBox(s, V, grad_V);
  }
  void EvaluateIn(const IntervalJet* s, IntervalJet& V, IntervalJet* grad_V) const {
    EvaluateBoxJet(s, V, grad_V);
  }
  void EvaluateIn(const IntervalHessianJet* s, IntervalHessianJet& V,
                  IntervalHessianJet* grad_V) const {
    EvaluateBoxHessianJet(s, V, grad_V);
  }
  bool GradientVanishesAtEquilibrium() const override { return true; }  // (P + P^T) 0 = 0
  const QuadraticClf* QuadraticMinorant() const override { return this; }
  // A rigorous lower bound of V over the box s (n intervals) by Cauchy-Schwarz along one
  // coordinate: with z ~ P^-1 e_direction and r = P z, (r . ds)^2 <= (z^T P z) V for positive
  // definite P, so V >= min over the box of (r . ds)^2 / (z^T P z); for a box on the face
  // s_direction = const this is near the face's minimum, h^2 / (P^-1)_ii on the whole face.
  // -inf when P is not shown positive definite (core/math/definite_form.h).
  double LowerBoundAlong(const Interval* s, int direction) const;

 private:
  template <typename T>
  void EvaluateAt(const T* s, T& V, T* grad_V) const;
  Mat P_;
  Vec s_star_;
  // LowerBoundAlong's data, per direction i, set only when Sym(P) is shown positive definite
  // (else empty): r = Sym(P) z enclosed (n intervals from images_[i n]) and an upper bound of
  // z^T Sym(P) z, for z ~ P^-1 e_i (any z keeps the bound rigorous).
  std::vector<Interval> images_;
  std::vector<double> dual_norms_;
  // Set when P is shown convex (up to a slack far below its scale): then the box and jet
  // evaluations narrow V to its near-exact range over the box (core/math/quadratic_range.h).
  std::optional<ConvexForm> convex_;
};

}  // namespace lyap
