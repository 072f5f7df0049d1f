#include "verify/structured_sup.h"

#include <cmath>

#include "core/error.h"

namespace lyap {

double ClfVdotUpperBound(const Interval& a, const Interval& b, const ClfBoundedController& u) {
  if (u.input_dim() != 1) throw InputError("the structured V' bound is for one input");
  const double eps = u.epsilon(), q1 = u.q1()[0], q2 = u.q2()[0];
  const double B = std::max(std::abs(b.lo), std::abs(b.hi));
  if (a.hi < 0.0) {
    // F <= a_hi eps/(b^2 + eps) <= a_hi eps/(B^2 + eps): negative.
    return (Interval(a.hi) * eps / (Square(Interval(B)) + eps)).hi;
  }
  if (b.lo <= 0.0 && 0.0 <= b.hi) return a.hi;  // F(a_hi, 0) = a_hi, and F <= a everywhere
  const double beta = b.lo > 0.0 ? b.lo : -b.hi;  // |b| at the end nearest 0
  const double C = b.lo > 0.0 ? -u.u1_lo()[0] : u.u1_hi()[0];
  const Interval A(a.hi), beta_i(beta);
  const Interval unclipped = A * eps / (Square(beta_i) + eps);
  const Interval clipped = A - beta_i * C;
  const Interval damping = q1 * beta_i * tanh(q2 * beta_i);
  return (Interval(std::max(unclipped.hi, clipped.hi)) - damping).hi;
}

}  // namespace lyap
