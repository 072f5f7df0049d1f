#pragma once
// The exact supremum of the CLF controller's V' over a rectangle [a] x [b] of a = grad V .
// f_tilde and b = g^T grad V (one input; docs/verification.md, sound verification): the sound
// verifier's box test, which never puts an interval through u1's division or tanh(q2 b).
//
// With L = u1_lo < 0 < H = u1_hi, V' = F(a, b) = a + b clip(-a b/(b^2 + eps), L, H)
// - q1 b tanh(q2 b). F is nondecreasing in a; a < 0 gives F <= a eps/(b^2 + eps) < 0; for
// a >= 0, F = max(a eps/(b^2+eps), a - |b| C) - q1 |b| tanh(q2 |b|) with C = |L| (b > 0) or
// H (b < 0), nonincreasing in |b| on each side of 0. So the supremum is attained at a_hi and
// the end of [b] nearest 0 (it is a_hi itself when [b] holds 0).
#include "core/control/closed_loop.h"
#include "core/control/controller.h"
#include "core/math/interval.h"

namespace lyap {

// An upper bound of sup F over [a] x [b], rigorous (outward rounding): exact up to rounding
// when a_hi >= 0; when a_hi < 0 a negative bound that is within one of 40 geometric pieces
// of |[b]| of the supremum (the cancellation capped by the clip, the damping; never above
// a_hi eps/(B^2 + eps), B = max |b|), so the sign decides the box either way and proven
// boxes carry their real margin. Requires a one-input controller.
double ClfVdotUpperBound(const Interval& a, const Interval& b,
                         const ClfBoundedController& controller);

// m inputs: an upper bound of V' = a + sum_i c_i (clip(-a c_i / D, L_i, H_i) - q1_i tanh(q2_i
// c_i)), D = |c|^2 + eps, over [a] x [c_1] x ... x [c_m], rigorous (outward rounding); the
// one-input bound above when m = 1. For a < 0 every term of the cancellation is at most
// |a| c_i^2 / D, so V' <= a eps / D - damping < 0. For a >= 0, V' is increasing in a (the
// unclipped part removes at most |c|^2/D < 1 of it), and at a = a_hi each clipped or unclipped
// cancellation c_i u1_i = -min(a c_i^2 / D, |c_i| C_i) (C_i = |L_i| for c_i > 0, H_i for
// c_i < 0): all together the smallest over the sets T of clipped components (only those that
// can clip) of a_hi S_T' / (S_T' + S_T + eps) + sum_{i in T} beta_i C_i, with S_T' the sum of
// beta_i^2 outside T, S_T that of B_i^2 inside, beta_i and B_i the smallest and largest |c_i|
// in the box; the damping removes at least q1_i beta_i tanh(q2_i beta_i). Not the exact
// supremum (the bounds of the terms are taken apart), so boxes near c = 0 split more than
// with one input.
double ClfVdotUpperBound(const Interval& a, const Interval* c, const ClfBoundedController& u);

// m >= 2 inputs: a lower bound of |c| (2-norm) over a box with mean-value slopes: the largest
// distance from 0, over a few unit directions mu, of the enclosure of mu . c by its own
// mean-value (and, with the Hessian fields, second-order) form. 0 when none excludes 0, with
// one input or without slopes. The rectangle of [c] loses this where the components straddle
// 0 apart but not together: on the quadrotor c_1 and c_2 each sweep +-10 over a small box
// through the torque lever l / I, while c_1 + c_2 stays away from 0.
double ClfNormLowerBound(const ClosedLoop::BoxTerms& t, int n, int m);

// An upper bound of V' over points with a <= a_hi and |c| >= norm_lo > 0, rigorous: with C the
// smallest clip limit min_i min(|L_i|, H_i), each term of the cancellation removes at least
// c_i^2 min(a / D, C / |c|), so V' <= max(a eps / D, a - C |c|) - damping, decreasing in |c|;
// the damping is at least min_i q1_i b tanh(min_i q2_i b) with b = |c|_inf >= |c| / sqrt(m).
// Returns max(a_hi, 0) (undecided) for a_hi < 0, where the rectangle's bound decides, or
// norm_lo = 0.
double ClfVdotUpperBoundByNorm(const Interval& a, double norm_lo, const ClfBoundedController& u);

// The sound verifier's box test: the bound above over the box's rectangle [a] x [c], and,
// where that is not negative and the box has mean-value slopes (ClosedLoop::EncloseBox), the
// same bound on slices of [c]. a and c are correlated: a box across the switching set c = 0
// holds in [a] values that a takes only away from it, where the damping acts. With phi =
// a - lambda . c enclosed over the box by its own mean-value form e, every point of the box
// has a <= e_hi + lambda . c; so on a piece Q of the box [c], a <= min(a_hi, e_hi + max over
// Q of lambda . c), and the largest bound over pieces that cover [c] bounds V' on the box.
// lambda minimises the width of e (weighted medians of the slopes' ratios); the pieces grow
// geometrically away from c = 0 on the side where lambda_k c_k > 0, at most
// kMaxSlicesPerInput per input for one input and fewer for several (their product is
// evaluated). With several inputs, first the bound from |c|'s lower bound above (it needs no
// slices). Rigorous, never above the rectangle's bound; on pieces where a < 0 a cheaper
// negative bound stands in, so a box's recorded margin may be smaller than the rectangle's.
inline constexpr int kMaxSlicesPerInput = 12;
double ClfVdotUpperBoundOnBox(const ClosedLoop::BoxTerms& box, int n,
                              const ClfBoundedController& u);

// Per dimension, how much of the box's V' bound its width carries: the sound verifier splits
// the largest. widths[j] * (|da/ds_j| + sum_k |dc_k/ds_j| (the reach of u_tilde_k)), V''s
// slope; with several inputs, where no enclosure of a direction of c excludes 0
// (ClfNormLowerBound is 0) the box likely holds the switching set c = 0, on which V' = a, and
// the measure is widths[j] |d(a - lambda . c)/ds_j| (lambda as for the slices): a's variation
// along that set, which the bound cannot resolve, whereas splitting across it leaves one child
// on it with a as wide as before. Needs the box's slopes.
void ClfSplitMeasure(const ClosedLoop::BoxTerms& t, int n, const ClfBoundedController& u,
                     const double* widths, double* smear);

// The law as the CLF controller (any number of inputs: the bounds above and the local sector
// test apply), else null.
inline const ClfBoundedController* ClfLaw(const Controller& controller) {
  return dynamic_cast<const ClfBoundedController*>(&controller);
}

}  // namespace lyap
