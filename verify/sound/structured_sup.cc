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

// a_hi < 0, m inputs: every term of the cancellation is at most |a| c_i^2 / D, D = |c|^2 +
// eps, so V' <= a_hi eps / D_max - damping < 0 (D_max, the damping: at the largest and the
// smallest |c_i| of the box). Cheaper than the one-input bound and not as close to the
// supremum, but negative all the same.
double NegativeDriftBound(double a_hi, const Interval* c, int m, const ClfBoundedController& u) {
  const double eps = u.epsilon();
  Interval D_max(eps);
  double damping = 0.0;
  for (int i = 0; i < m; ++i) {
    D_max = D_max + Square(Interval(c[i].mag()));
    const Interval b(c[i].contains(0.0) ? 0.0 : std::min(std::abs(c[i].lo), std::abs(c[i].hi)));
    damping += (u.q1()[i] * b * tanh(u.q2()[i] * b)).lo;
  }
  return (Interval(a_hi) * eps / Interval(D_max.hi) - Interval(damping)).hi;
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
  if (a.hi < 0.0) return NegativeDriftBound(a.hi, c, m, u);
  double damping = 0.0;  // a lower bound of sum_i q1_i |c_i| tanh(q2_i |c_i|)
  double beta[kMaxInputDim];
  for (int i = 0; i < m; ++i) {
    beta[i] = c[i].contains(0.0) ? 0.0 : std::min(std::abs(c[i].lo), std::abs(c[i].hi));
    const Interval b(beta[i]);
    damping += (u.q1()[i] * b * tanh(u.q2()[i] * b)).lo;
  }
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

namespace {

// lambda_k minimising sum_j w_j |alpha_j - sum_k lambda_k gamma_kj| (w_j the box's half-widths,
// alpha and gamma the slopes' midpoints): per input a weighted median of alpha_j / gamma_kj,
// in a few sweeps for several inputs. Only the width of the enclosure depends on it.
void SliceDirection(const ClosedLoop::BoxTerms& t, int n, int m, double* lambda) {
  double alpha[kMaxStateDim], gamma[kMaxInputDim][kMaxStateDim], w[kMaxStateDim];
  for (int j = 0; j < n; ++j) {
    alpha[j] = t.a_slope[j].mid();
    w[j] = t.offset[j].mag();
    for (int k = 0; k < m; ++k) gamma[k][j] = t.c_slope[k][j].mid();
  }
  for (int k = 0; k < m; ++k) lambda[k] = 0.0;
  auto width = [&](int k, double value) {
    double sum = 0.0;
    for (int j = 0; j < n; ++j) {
      double r = alpha[j];
      for (int l = 0; l < m; ++l) r -= (l == k ? value : lambda[l]) * gamma[l][j];
      sum += w[j] * std::abs(r);
    }
    return sum;
  };
  for (int sweep = 0; sweep < (m == 1 ? 1 : 3); ++sweep)
    for (int k = 0; k < m; ++k) {
      double best = lambda[k], best_width = width(k, best);
      for (int j = 0; j < n; ++j) {
        if (!(std::abs(gamma[k][j]) > 0.0)) continue;
        double r = alpha[j];
        for (int l = 0; l < m; ++l)
          if (l != k) r -= lambda[l] * gamma[l][j];
        const double candidate = r / gamma[k][j];
        const double cw = width(k, candidate);
        if (std::isfinite(candidate) && cw < best_width) best = candidate, best_width = cw;
      }
      lambda[k] = best;
    }
}

// The pieces of [c_k], at most `cap`: one for the side where lambda c <= 0 (0 included), and
// on the other side [0, first] (where lambda c stays small against |e_hi|), then pieces
// growing geometrically out to the end. Neighbours share their ends exactly.
int SlicesOfInput(const Interval& c, double lambda, double first, int cap, Interval* pieces) {
  const double sgn = lambda > 0.0 ? 1.0 : -1.0;
  const double beta_lo = sgn > 0.0 ? c.lo : -c.hi, beta_hi = sgn > 0.0 ? c.hi : -c.lo;
  if (lambda == 0.0 || !(first > 0.0) || !(beta_hi > 0.0) || cap < 3) {
    pieces[0] = c;
    return 1;
  }
  auto to_c = [&](double b1, double b2) {
    return sgn > 0.0 ? Interval(b1, b2) : Interval(-b2, -b1);
  };
  int count = 0;
  if (beta_lo < 0.0) pieces[count++] = to_c(beta_lo, 0.0);
  double b1 = std::max(beta_lo, 0.0);
  if (b1 < first) {
    const double b2 = std::min(first, beta_hi);
    pieces[count++] = to_c(b1, b2);
    b1 = b2;
  }
  if (b1 < beta_hi) {
    const double ratio = std::max(2.0, std::pow(beta_hi / b1, 1.0 / (cap - count)));
    while (count < cap - 1 && b1 * ratio < beta_hi) {
      pieces[count++] = to_c(b1, b1 * ratio);
      b1 *= ratio;
    }
    pieces[count++] = to_c(b1, beta_hi);
  }
  return count;
}

}  // namespace

double ClfVdotUpperBoundOnBox(const ClosedLoop::BoxTerms& t, int n, const ClfBoundedController& u) {
  const int m = u.input_dim();
  const double rectangle = ClfVdotUpperBound(t.a, t.c, u);
  if (rectangle < 0.0 || !t.has_slopes) return rectangle;
  double lambda[kMaxInputDim];
  SliceDirection(t, n, m, lambda);
  // e encloses phi = a - lambda . c over the box: phi(centre) + sum_j phi_j' (s_j - centre_j)
  // with phi_j' in [a_slope_j] - sum_k lambda_k [c_slope_kj] (the mean-value theorem for phi).
  Interval e = t.a_centre;
  for (int k = 0; k < m; ++k) e -= lambda[k] * t.c_centre[k];
  for (int j = 0; j < n; ++j) {
    Interval slope = t.a_slope[j];
    for (int k = 0; k < m; ++k) slope -= lambda[k] * t.c_slope[k][j];
    e += slope * t.offset[j];
  }
  if (t.has_hessians) {  // and phi's second-order form, from those of a and c
    Interval gradient[kJetMaxDim], hessian[kHessianEntries];
    Interval at_centre = t.a_centre;
    for (int k = 0; k < m; ++k) at_centre -= lambda[k] * t.c_centre[k];
    for (int j = 0; j < n; ++j) {
      gradient[j] = t.a_gradient_centre[j];
      for (int k = 0; k < m; ++k) gradient[j] -= lambda[k] * t.c_gradient_centre[k][j];
    }
    for (int q = 0; q < HessianEntries(n); ++q) {
      hessian[q] = t.a_hessian[q];
      for (int k = 0; k < m; ++k) hessian[q] -= lambda[k] * t.c_hessian[k][q];
    }
    e = Intersect(e, TaylorForm(at_centre, gradient, hessian, t.offset, n));
  }
  if (!(e.hi < 0.0)) return rectangle;  // the slice through c = 0 already allows a >= 0
  // At most kMaxSlicesPerInput pieces per input for one input, fewer for several (6 each for
  // two, 3 each beyond), since the pieces of the inputs multiply.
  const int cap = m == 1 ? kMaxSlicesPerInput : m == 2 ? kMaxSlicesPerInput / 2 : 3;
  Interval pieces[kMaxInputDim][kMaxSlicesPerInput];
  int counts[kMaxInputDim], total = 1;
  for (int k = 0; k < m; ++k) {
    // Within the first piece lambda_k c_k <= |e_hi| / (2 m): together under half of |e_hi|.
    const double first = std::abs(lambda[k]) > 0.0 ? -e.hi / (2.0 * m * std::abs(lambda[k])) : 0.0;
    counts[k] = SlicesOfInput(t.c[k], lambda[k], first, cap, pieces[k]);
    total *= counts[k];
  }
  double bound = -std::numeric_limits<double>::infinity();
  Interval c[kMaxInputDim];
  for (int index = 0; index < total; ++index) {
    int rest = index;
    Interval a_hi = Interval(e.hi);  // e_hi + max over the piece of lambda . c, rounded up
    for (int k = 0; k < m; ++k) {
      c[k] = pieces[k][rest % counts[k]];
      rest /= counts[k];
      a_hi += Interval(
          std::max((lambda[k] * Interval(c[k].lo)).hi, (lambda[k] * Interval(c[k].hi)).hi));
    }
    const Interval a(std::min(t.a.lo, a_hi.hi), std::min(t.a.hi, a_hi.hi));
    // Where a < 0 on the piece any bound is negative: the cheap one serves.
    bound = std::max(bound,
                     a.hi < 0.0 ? NegativeDriftBound(a.hi, c, m, u) : ClfVdotUpperBound(a, c, u));
    if (bound >= rectangle) return rectangle;
  }
  return std::min(bound, rectangle);
}

}  // namespace lyap
