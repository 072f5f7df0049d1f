#pragma once
// Per-thread reusable buffers for the per-point code that is templated on the scalar (the
// MLP's forward tangents, the CLFs' and network controller's point evaluations on intervals,
// jets and AD scalars): after a thread's first call nothing is allocated for double-based
// scalars (Interval, IntervalJet), which the sound prover evaluates on every box.
// tests/core/allocation_test.cc checks it.
//
// Each call site names its own Tag, so nested users never share a buffer; a buffer is only
// valid until the next call from the same site on the same thread (not re-entrant).
#include <vector>

namespace lyap {

template <typename T, typename Tag>
std::vector<T>& ThreadScratch() {
  thread_local std::vector<T> buffer;
  return buffer;
}

}  // namespace lyap
