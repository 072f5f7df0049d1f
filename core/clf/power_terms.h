#pragma once
// Powers of quadratic forms, a term of the SOS CLF's prior (core/clf/sos_clf.h):
//   W(s) = weight * sum_k q_k(s)^p,   q_k(s) = ds^T P_k ds,   ds = s - s*,
//   grad W = weight * p * sum_k q_k^(p-1) grad q_k.
// With each P_k the quadratic of one decoupled block of the state, scaled to touch that
// block's faces of Omega, the sublevel sets of q + W approach the product of the blocks'
// sets as p and the weight grow, where a single quadratic's sublevel set is one ellipsoid:
// in six dimensions an ellipsoid fills at most 8.07 % of a box (docs/training.md, "Block
// powers"). W >= 0 and W, grad W vanish at s* (p >= 2), so V's properties are kept.
#include <vector>

#include "core/clf/quadratic_clf.h"

namespace lyap {

// x^p for an integer p >= 1 by squaring: in interval arithmetic the even powers come out
// >= 0, which repeated multiplication of an interval that holds 0 does not give.
template <typename T>
T IntegerPower(const T& x, int p) {
  if (p == 1) return x;
  const T half = IntegerPower(x, p / 2);
  return p % 2 == 0 ? Square(half) : Square(half) * x;
}

class PowerTerms {
 public:
  // Throws InputError unless there is at least one form, each n x n (n = s*'s size), finite,
  // symmetric and positive semidefinite (as SosClf asks of its prior), the power is an
  // integer in [2, 16] and the weight is finite and > 0.
  PowerTerms(std::vector<Mat> forms, int power, double weight, const Vec& s_star);

  const std::vector<QuadraticClf>& forms() const { return forms_; }
  int power() const { return power_; }
  double weight() const { return weight_; }

  // Per-thread scratch of the block evaluation: q_k (B) and grad q_k (n x B).
  struct Workspace {
    Vec q;
    Mat grad_q;
    ClfWorkspace form_ws;
  };
  Workspace CreateWorkspace(int n, int max_block) const;
  // Adds W and grad W at the columns of S to V and grad_V.
  void Add(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
           Workspace& ws) const;
  // The same at one point in the scalars of the per-point and box code (ADScalar, Interval,
  // IntervalJet, IntervalHessianJet): the forms' own enclosures, raised by IntegerPower.
  template <typename T>
  void AddAt(const T* s, T& V, T* grad_V) const;
  // W alone at one point (the training's shaping target); allocates nothing.
  double ValueAt(const double* s) const;

 private:
  std::vector<QuadraticClf> forms_;
  int power_;
  double weight_;
};

}  // namespace lyap
