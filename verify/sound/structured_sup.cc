#include "verify/sound/structured_sup.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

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

// Encloses w_a a + sum_k w_c[k] c_k over the box by its own mean-value form, phi(centre) + sum_j
// phi_j' (s_j - centre_j) with phi_j' in w_a [a_slope_j] + sum_k w_c[k] [c_slope_kj], and, with
// the Hessian fields, intersected with its second-order form. Needs t.has_slopes.
Interval EncloseCombination(const ClosedLoop::BoxTerms& t, int n, int m, double w_a,
                            const double* w_c) {
  Interval at_centre = w_a * t.a_centre;
  for (int k = 0; k < m; ++k) at_centre += w_c[k] * t.c_centre[k];
  Interval e = at_centre;
  for (int j = 0; j < n; ++j) {
    Interval slope = w_a * t.a_slope[j];
    for (int k = 0; k < m; ++k) slope += w_c[k] * t.c_slope[k][j];
    e += slope * t.offset[j];
  }
  if (!t.has_hessians) return e;
  Interval gradient[kJetMaxDim], hessian[kHessianEntries];
  for (int j = 0; j < n; ++j) {
    gradient[j] = w_a * t.a_gradient_centre[j];
    for (int k = 0; k < m; ++k) gradient[j] += w_c[k] * t.c_gradient_centre[k][j];
  }
  for (int q = 0; q < HessianEntries(n); ++q) {
    hessian[q] = w_a * t.a_hessian[q];
    for (int k = 0; k < m; ++k) hessian[q] += w_c[k] * t.c_hessian[k][q];
  }
  return Intersect(e, TaylorForm(at_centre, gradient, hessian, t.offset, n));
}

// The distance from 0 of the enclosure of mu . c over the box, for a unit vector mu (2-norm):
// a lower bound of |c| there, since |mu . c| <= |c|. Rounding: mu's norm is taken as computed
// and the distance is shrunk by a relative 1e-12, far above the error of normalising.
double NormLowerBoundAlong(const ClosedLoop::BoxTerms& t, int n, int m, const double* mu) {
  const Interval e = EncloseCombination(t, n, m, 0.0, mu);
  if (e.contains(0.0)) return 0.0;
  double norm = 0.0;
  for (int k = 0; k < m; ++k) norm += mu[k] * mu[k];
  return std::min(std::abs(e.lo), std::abs(e.hi)) / std::sqrt(norm) * (1.0 - 1e-12);
}

}  // namespace

double ClfNormLowerBound(const ClosedLoop::BoxTerms& t, int n, int m) {
  if (!t.has_slopes || m < 2) return 0.0;
  // Directions tried: c at the centre, the axes and, for each pair of inputs, their sum and
  // difference (the quadrotor's rotors: c_1 + c_2 carries the thrust, c_1 - c_2 the torque);
  // then a few halving steps of a pattern search about the best.
  double best = 0.0, mu[kMaxInputDim], best_mu[kMaxInputDim];
  auto consider = [&](const double* candidate) {
    const double beta = NormLowerBoundAlong(t, n, m, candidate);
    if (beta > best) {
      best = beta;
      std::copy(candidate, candidate + m, best_mu);
    }
  };
  for (int k = 0; k < m; ++k) mu[k] = t.c_centre[k].mid();
  consider(mu);
  for (int k = 0; k < m; ++k) {
    std::fill(mu, mu + m, 0.0);
    mu[k] = 1.0;
    consider(mu);
    for (int l = k + 1; l < m; ++l)
      for (double sign : {1.0, -1.0}) {
        std::fill(mu, mu + m, 0.0);
        mu[k] = 1.0, mu[l] = sign;
        consider(mu);
      }
  }
  if (!(best > 0.0)) return 0.0;
  double scale = 0.0;
  for (int k = 0; k < m; ++k) scale = std::max(scale, std::abs(best_mu[k]));
  for (double step = 0.25 * scale; step > 0.01 * scale; step *= 0.5)
    for (int k = 0; k < m; ++k)
      for (double sign : {1.0, -1.0}) {
        std::copy(best_mu, best_mu + m, mu);
        mu[k] += sign * step;
        consider(mu);
      }
  return best;
}

double ClfVdotUpperBoundByNorm(const Interval& a, double norm_lo, const ClfBoundedController& u) {
  const int m = u.input_dim();
  if (a.hi < 0.0 || !(norm_lo > 0.0)) return std::max(a.hi, 0.0);
  double C = std::numeric_limits<double>::infinity(), q1 = C, q2 = C;
  for (int i = 0; i < m; ++i) {
    C = std::min({C, -u.u1_lo()[i], u.u1_hi()[i]});
    q1 = std::min(q1, u.q1()[i]);
    q2 = std::min(q2, u.q2()[i]);
  }
  // |c|_inf >= |c| / sqrt(m), shrunk by a relative 1e-12 for the rounding of the division.
  const Interval A(a.hi), beta(norm_lo), beta_max(norm_lo / std::sqrt(m) * (1.0 - 1e-12));
  const Interval unclipped = A * u.epsilon() / (Square(beta) + u.epsilon());
  const Interval clipped = A - C * beta;
  const Interval damping = q1 * beta_max * tanh(q2 * beta_max);
  return (Interval(std::max(unclipped.hi, clipped.hi)) - Interval(damping.lo)).hi;
}

namespace {

// The kappa minimising sum_j w_j |r_j - kappa gamma_j| among 0 and the ratios r_j / gamma_j,
// where the minimum of this convex piecewise-linear function lies (a weighted median).
double BestCoefficient(const double* r, const double* gamma, const double* w, int n, double start) {
  auto width = [&](double kappa) {
    double sum = 0.0;
    for (int j = 0; j < n; ++j) sum += w[j] * std::abs(r[j] - kappa * gamma[j]);
    return sum;
  };
  double best = start, best_width = width(start);
  for (int j = 0; j < n; ++j) {
    if (!(std::abs(gamma[j]) > 0.0)) continue;
    const double candidate = r[j] / gamma[j];
    const double cw = width(candidate);
    if (std::isfinite(candidate) && cw < best_width) best = candidate, best_width = cw;
  }
  return best;
}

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
  for (int sweep = 0; sweep < (m == 1 ? 1 : 3); ++sweep)
    for (int k = 0; k < m; ++k) {
      double r[kMaxStateDim];  // alpha less the other inputs' part
      for (int j = 0; j < n; ++j) {
        r[j] = alpha[j];
        for (int l = 0; l < m; ++l)
          if (l != k) r[j] -= lambda[l] * gamma[l][j];
      }
      lambda[k] = BestCoefficient(r, gamma[k], w, n, lambda[k]);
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

// m >= 2 inputs: V' on slices of the box along nu = w . c, w the unit direction in which c
// spreads most over the box (the top eigenvector of sum_j d_j d_j^T, d_j the midpoints of
// dc/ds_j times the half-width). With v a unit vector orthogonal to w and beta_v the distance
// from 0 of the enclosure of v . c, every point of a piece nu in [t1, t2] has |c|^2 >=
// min nu^2 + beta_v^2; and with e enclosing a - lambda . c (lambda as for the slices of
// [c] below), a <= e_hi + lambda . c, where lambda . c = kappa nu + (lambda . v) (v . c) + a
// remainder bounded over [c] (kappa = lambda . w). So near the switching set c = 0, where
// a < 0, the pieces carry a's own sign, and away from it |c| bounds the cancellation: the
// largest ClfVdotUpperBoundByNorm over the pieces bounds V' on the box. Pieces grow
// geometrically away from nu = 0 on both sides, kNormSlices in all. Fixed-size storage only:
// no allocation per box.
double NormSliceBound(const ClosedLoop::BoxTerms& t, int n, const ClfBoundedController& u,
                      const double* lambda, const Interval& a_less_lambda_c) {
  const int m = u.input_dim();
  using Spread =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxInputDim, kMaxInputDim>;
  Spread spread = Spread::Zero(m, m);
  for (int j = 0; j < n; ++j) {
    double d[kMaxInputDim];
    for (int k = 0; k < m; ++k) d[k] = t.c_slope[k][j].mid() * t.offset[j].mag();
    for (int k = 0; k < m; ++k)
      for (int l = 0; l < m; ++l) spread(k, l) += d[k] * d[l];
  }
  Eigen::SelfAdjointEigenSolver<Spread> eig(spread);
  if (eig.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  double w[kMaxInputDim], v[kMaxInputDim];
  for (int k = 0; k < m; ++k) w[k] = eig.eigenvectors()(k, m - 1);
  // v: for m = 2 the one direction left; beyond, the centre's c less its part along w,
  // normalised.
  if (m == 2) {
    v[0] = -w[1], v[1] = w[0];
  } else {
    double along = 0.0;
    for (int k = 0; k < m; ++k) along += w[k] * t.c_centre[k].mid();
    for (int k = 0; k < m; ++k) v[k] = t.c_centre[k].mid() - along * w[k];
  }
  double v_norm = 0.0;
  for (int k = 0; k < m; ++k) v_norm += v[k] * v[k];
  double beta_v = 0.0;
  if (v_norm > 0.0) {
    for (int k = 0; k < m; ++k) v[k] /= std::sqrt(v_norm);
    // Any v serves: orthogonality is only needed up to rounding, which the shrink covers.
    beta_v = NormLowerBoundAlong(t, n, m, v) * (1.0 - 1e-9);
  }
  // nu's and v . c's ranges, and a <= e_hi + lambda . c with lambda as for the slices below:
  // lambda . c = (lambda . w) nu + (lambda . v) (v . c) for orthonormal w and v (m = 2; beyond,
  // lambda's part outside their span is bounded over [c] itself).
  Interval nu(0.0), along_v(0.0);
  for (int k = 0; k < m; ++k) nu += w[k] * t.c[k], along_v += v[k] * t.c[k];
  nu = Intersect(nu, EncloseCombination(t, n, m, 0.0, w));
  if (v_norm > 0.0) along_v = Intersect(along_v, EncloseCombination(t, n, m, 0.0, v));
  double kappa = 0.0, lambda_v = 0.0;
  for (int k = 0; k < m; ++k) kappa += lambda[k] * w[k], lambda_v += lambda[k] * v[k];
  Interval rest(0.0);  // lambda . c - kappa nu - lambda_v (v . c) over [c], its weights enclosed
  for (int k = 0; k < m; ++k)
    rest += (Interval(lambda[k]) - Interval(kappa) * w[k] - Interval(lambda_v) * v[k]) * t.c[k];
  const Interval e = a_less_lambda_c + rest +
                     Interval(std::max((lambda_v * Interval(along_v.lo)).hi,
                                       (lambda_v * Interval(along_v.hi)).hi));
  // |c|^2 >= (w . c)^2 + (v . c)^2 for orthonormal w and v; the relative 1e-9 covers
  // their rounding.
  auto piece_bound = [&](double t1, double t2) {
    const double nu_min = t1 <= 0.0 && 0.0 <= t2 ? 0.0 : std::min(std::abs(t1), std::abs(t2));
    const Interval reach =
        Interval(e.hi) + Interval(std::max((kappa * Interval(t1)).hi, (kappa * Interval(t2)).hi));
    const Interval a(std::min(t.a.lo, reach.hi), std::min(t.a.hi, reach.hi));
    if (a.hi < 0.0) return NegativeDriftBound(a.hi, t.c, m, u);
    const double norm_sq = (Square(Interval(nu_min)) + Square(Interval(beta_v))).lo;
    return ClfVdotUpperBoundByNorm(a, std::sqrt(norm_sq) * (1.0 - 1e-9), u);
  };
  // Pieces: [-first, first] about 0 (within it kappa nu moves a by at most |e_hi| / 2 when
  // e_hi < 0), then geometric pieces out to each end.
  constexpr int kNormSlices = 24;
  const double reach = std::max(std::abs(nu.lo), std::abs(nu.hi));
  if (!(reach > 0.0) || !std::isfinite(reach)) return piece_bound(nu.lo, nu.hi);
  double first = e.hi < 0.0 && kappa != 0.0 ? -e.hi / (2.0 * std::abs(kappa)) : 1e-3 * reach;
  first = std::clamp(first, 1e-6 * reach, reach);
  double bound = -std::numeric_limits<double>::infinity();
  const double lo_in = std::max(nu.lo, -first), hi_in = std::min(nu.hi, first);
  if (lo_in <= hi_in) bound = piece_bound(lo_in, hi_in);
  const double ratio = std::max(1.001, std::pow(reach / first, 2.0 / (kNormSlices - 1)));
  for (int side : {1, -1}) {
    const double end = side > 0 ? nu.hi : -nu.lo;  // the side's far end, as a distance
    double b1 = std::max(first, side > 0 ? nu.lo : -nu.hi);
    while (b1 < end) {
      const double b2 = std::min(end, b1 * ratio);
      bound = std::max(bound, side > 0 ? piece_bound(b1, b2) : piece_bound(-b2, -b1));
      if (bound >= 0.0) return bound;
      b1 = b2;
    }
  }
  return bound;
}

}  // namespace

double ClfVdotUpperBoundOnBox(const ClosedLoop::BoxTerms& t, int n, const ClfBoundedController& u) {
  const int m = u.input_dim();
  const double rectangle = ClfVdotUpperBound(t.a, t.c, u);
  if (rectangle < 0.0 || !t.has_slopes) return rectangle;
  // Several inputs: the bound from a lower bound of |c| over the box, which the rectangle of
  // [c] loses when the components straddle 0 apart but not together.
  if (m >= 2) {
    const double by_norm = ClfVdotUpperBoundByNorm(t.a, ClfNormLowerBound(t, n, m), u);
    if (by_norm < 0.0) return std::min(by_norm, rectangle);
  }
  double lambda[kMaxInputDim];
  SliceDirection(t, n, m, lambda);
  // e encloses phi = a - lambda . c over the box; both kinds of slices use it.
  double minus_lambda[kMaxInputDim];
  for (int k = 0; k < m; ++k) minus_lambda[k] = -lambda[k];
  const Interval e = EncloseCombination(t, n, m, 1.0, minus_lambda);
  if (m >= 2) {
    const double by_slices = NormSliceBound(t, n, u, lambda, e);
    if (by_slices < 0.0) return std::min(by_slices, rectangle);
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

void ClfSplitMeasure(const ClosedLoop::BoxTerms& t, int n, const ClfBoundedController& u,
                     const double* widths, double* smear) {
  const int m = u.input_dim();
  if (m >= 2 && !(ClfNormLowerBound(t, n, m) > 0.0)) {
    double lambda[kMaxInputDim];
    SliceDirection(t, n, m, lambda);
    for (int j = 0; j < n; ++j) {
      Interval slope = t.a_slope[j];
      for (int k = 0; k < m; ++k) slope -= lambda[k] * t.c_slope[k][j];
      smear[j] = widths[j] * slope.mag();
    }
    return;
  }
  for (int j = 0; j < n; ++j) {
    double slope = t.a_slope[j].mag();
    for (int k = 0; k < m; ++k)
      slope += t.c_slope[k][j].mag() * (std::max(-u.u1_lo()[k], u.u1_hi()[k]) + u.q1()[k]);
    smear[j] = widths[j] * slope;
  }
}

}  // namespace lyap
