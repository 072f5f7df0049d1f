#include "verify/structured_sup.h"

#include <cmath>

#include "core/error.h"

namespace lyap {

double ClfVdotUpperBound(const Interval& a, const Interval& b, const ClfBoundedController& u) {
  if (u.input_dim() != 1) throw InputError("the structured V' bound is for one input");
  const double eps = u.epsilon(), q1 = u.q1()[0], q2 = u.q2()[0];
  const double B = std::max(std::abs(b.lo), std::abs(b.hi));
  if (a.hi < 0.0) {
    // F is nondecreasing in a, so take a = a_hi < 0; with beta = |b|, b u1 = |a| beta^2/(beta^2 + eps)
    // >= 0 is capped by the clip at beta C' (C' = H for b > 0, |L| for b < 0), and the damping
    // is at least q1 beta_lo tanh(q2 beta_lo): F <= a + min(|a| B^2/(B^2 + eps), B C') - damping,
    // which is <= a eps/(B^2 + eps) < 0.
    const double beta_lo = b.contains(0.0) ? 0.0 : std::min(std::abs(b.lo), std::abs(b.hi));
    const double C = b.lo >= 0.0 ? u.u1_hi()[0] : b.hi <= 0.0 ? -u.u1_lo()[0] : std::max(u.u1_hi()[0], -u.u1_lo()[0]);
    const Interval A(a.hi), Bi(B), lo_i(beta_lo);
    const Interval cancel = Interval(-a.hi) * Square(Bi) / (Square(Bi) + eps);
    const Interval capped = Bi * C;
    const Interval damping = q1 * lo_i * tanh(q2 * lo_i);
    const double gain = std::min(cancel.hi, capped.hi);
    const double bound = (A + Interval(gain) - damping).hi;
    return std::min(bound, (A * eps / (Square(Bi) + eps)).hi);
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
