#pragma once
// The LQR baseline (docs/methods.md): linearise at s*, solve the Riccati equation with Q and R,
// V = (s - s*)^T P (s - s*), the clipped LQR controller clip(u* + K (s - s*)); nothing is
// trained, the pair is certified on the dense grid like every trained model.
#include "train/loop/trainer.h"

namespace lyap {

// Uses options.verify_spacing, random_points, overlooked_radius and threads. Throws
// InputError when the Riccati equation has no stabilising solution.
TrainResult CertifyLqrBaseline(const Problem& problem, const TrainerOptions& options, const Mat& Q,
                               const Mat& R);

}  // namespace lyap
