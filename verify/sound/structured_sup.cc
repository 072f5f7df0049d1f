#include "verify/sound/structured_sup.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/base/error.h"

namespace lyap {

namespace {

// a_hi < 0. F is nondecreasing in a, so take a = a_hi; with beta = |b| the cancellation adds
// b u1 = beta min(|a| beta/(beta^2 + eps), C') >= 0 (the clip caps it at C' = H for b > 0,
// |L| for b < 0) and the damping removes q1 beta tanh(q2 beta), both nondecreasing in beta.
// So on a piece [beta1, beta2] of |[b]|, F <= a + min(|a| beta2^2/(beta2^2 + eps), beta2 C')
// - q1 beta1 tanh(q2 beta1); the bound is the largest over geometric pieces. Near b = 0 it
// is a eps/(beta^2 + eps) < 0 (Sontag's condition), further out the damping's real margin.
double NegativeDriftBound(double a_hi, const Interval& b, const ClfBoundedController& u) {
  const double eps = u.epsilon(), q1 = u.q1()[0], q2 = u.q2()[0];
  const double B = b.mag();
  const double beta_lo = b.contains(0.0) ? 0.0 : std::min(std::abs(b.lo), std::abs(b.hi));
  const double C = b.lo >= 0.0   ? u.u1_hi()[0]
                   : b.hi <= 0.0 ? -u.u1_lo()[0]
                                 : std::max(u.u1_hi()[0], -u.u1_lo()[0]);
  const Interval A(a_hi), minus_a(-a_hi);
  auto piece = [&](double beta1, double beta2) {
    const Interval b2(beta2), b1(beta1);
    const Interval cancel = minus_a * Square(b2) / (Square(b2) + eps);
    const double gain = std::min(cancel.hi, (b2 * C).hi);
    return (A + Interval(gain) - q1 * b1 * tanh(q2 * b1)).hi;
  };
  constexpr int kPieces = 40;
  const double start = std::max(beta_lo, 1e-9 * B);
  double bound = start > beta_lo ? piece(beta_lo, start) : -std::numeric_limits<double>::infinity();
  if (B > start) {
    const double ratio = std::pow(B / start, 1.0 / kPieces);
    double beta1 = start;
    for (int i = 1; i <= kPieces; ++i) {
      const double beta2 = i == kPieces ? B : beta1 * ratio;
      bound = std::max(bound, piece(beta1, beta2));
      beta1 = beta2;
    }
  } else {
    bound = std::max(bound, piece(start, B));
  }
  // Never above a eps/(B^2 + eps) < 0, which holds for every beta <= B.
  return std::min(bound, (A * eps / (Square(Interval(B)) + eps)).hi);
}

}  // namespace

double ClfVdotUpperBound(const Interval& a, const Interval& b, const ClfBoundedController& u) {
  if (u.input_dim() != 1) throw InputError("the structured V' bound is for one input");
  if (a.hi < 0.0) return NegativeDriftBound(a.hi, b, u);
  const double eps = u.epsilon(), q1 = u.q1()[0], q2 = u.q2()[0];
  if (b.lo <= 0.0 && 0.0 <= b.hi) return a.hi;    // F(a_hi, 0) = a_hi, and F <= a everywhere
  const double beta = b.lo > 0.0 ? b.lo : -b.hi;  // |b| at the end nearest 0
  const double C = b.lo > 0.0 ? -u.u1_lo()[0] : u.u1_hi()[0];
  const Interval A(a.hi), beta_i(beta);
  const Interval unclipped = A * eps / (Square(beta_i) + eps);
  const Interval clipped = A - beta_i * C;
  const Interval damping = q1 * beta_i * tanh(q2 * beta_i);
  return (Interval(std::max(unclipped.hi, clipped.hi)) - damping).hi;
}

double ClfVdotUpperBound(const Interval& a, const Interval* c, const ClfBoundedController& u) {
  const int m = u.input_dim();
  if (m == 1) return ClfVdotUpperBound(a, c[0], u);
  const double eps = u.epsilon();
  Interval D_max(eps);
  double damping = 0.0;  // a lower bound of sum_i q1_i |c_i| tanh(q2_i |c_i|)
  double beta[kMaxInputDim];
  for (int i = 0; i < m; ++i) {
    const double B = c[i].mag();
    beta[i] = c[i].contains(0.0) ? 0.0 : std::min(std::abs(c[i].lo), std::abs(c[i].hi));
    D_max = D_max + Square(Interval(B));
    const Interval b(beta[i]);
    damping += (u.q1()[i] * b * tanh(u.q2()[i] * b)).lo;
  }
  const Interval D(D_max.hi);
  if (a.hi < 0.0) return (Interval(a.hi) * eps / D - Interval(damping)).hi;
  // At a = a_hi the cancellation removes sum_i min(x_i, y_i), x_i = a_hi c_i^2 / D (unclipped)
  // and y_i = |c_i| C_i (clipped): the smallest over the sets T of clipped components of
  // sum_{i not in T} x_i + sum_{i in T} y_i. For a fixed T the first sum, a_hi S_T' / (S_T' +
  // S_T + eps) with S_T' and S_T the sums of c_i^2 outside and inside T, grows with the c_i
  // outside T and falls with those inside, so it is at least its value at the smallest |c_i|
  // outside (beta_i) and the largest inside (B_i); y_i >= beta_i C_i. Only components that can
  // clip belong to T: i cannot where a_hi B_i / D_min <= min(|L_i|, H_i), D_min the smallest D.
  // (Sums of lower bounds are interval sums, so that their .lo stays below the real sum.)
  const Interval A(a.hi);
  Interval S_min(eps);
  for (int i = 0; i < m; ++i) S_min = S_min + Square(Interval(beta[i]));
  const Interval D_min(S_min.lo);
  int clippable[kMaxInputDim], k = 0;
  for (int i = 0; i < m; ++i)
    if (!((A * Interval(c[i].mag()) / D_min).hi <= std::min(-u.u1_lo()[i], u.u1_hi()[i])))
      clippable[k++] = i;
  double removed = std::numeric_limits<double>::infinity();
  for (int set = 0; set < (1 << k); ++set) {
    bool in_T[kMaxInputDim] = {};
    for (int q = 0; q < k; ++q) in_T[clippable[q]] = (set >> q) & 1;
    Interval outside(0.0), inside(eps), clipped(0.0);
    for (int i = 0; i < m; ++i) {
      if (!in_T[i]) {
        outside = outside + Square(Interval(beta[i]));
        continue;
      }
      inside = inside + Square(Interval(c[i].mag()));
      const double C = c[i].lo > 0.0 ? -u.u1_lo()[i] : u.u1_hi()[i];  // beta_i = 0 across 0
      clipped = clipped + Interval(beta[i]) * Interval(C);
    }
    const Interval lo(outside.lo);
    const Interval unclipped = A * lo / (lo + Interval(inside.hi));
    removed = std::min(removed, (Interval(unclipped.lo) + Interval(clipped.lo)).lo);
  }
  removed = std::max(removed, 0.0);
  return (A - Interval(damping) - Interval(removed)).hi;
}

}  // namespace lyap
