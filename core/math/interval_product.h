#pragma once
// A rigorous enclosure of W X for a point matrix W and an interval matrix X through two
// ordinary matrix products, in midpoint-radius form (the error bounds are derived in
// core/math/interval_product.cc): the sound verifier spends most of its time pushing interval
// vectors and their jets through a network's layers, and a product that a GEMM does runs
// an order of magnitude faster than one outward-rounded scalar operation after another.
//
// Rounding to nearest only (no change of rounding mode); any summation order and fused
// multiply-adds are allowed, since the bounds hold for every order.
#include "core/base/types.h"
#include "core/math/interval.h"

namespace lyap {

// Z = W X enclosed: X is K x c intervals, column-major (entry (k, j) at x[k + j K]), Z is
// rows(W) x c, column-major. W must be finite; an X entry that is not finite, or a result
// that overflows, gives the whole line for the entries it touches.
void EnclosePointTimesInterval(const Mat& W, const Interval* x, int columns, Interval* z);

}  // namespace lyap
