#pragma once
// The LSNNC baseline (Dai et al. 2021), run by lyap's baseline loop (train/loop/baseline_loop.h):
// ReLU networks for V and the controller (train/losses/lsnnc_loss.h), the grid verifier (and Ipopt,
// by `lyap verify --verifier both`) in place of the original's mixed-integer program.
#include <atomic>
#include <functional>

#include "train/loop/trainer.h"

namespace lyap {

TrainResult TrainLsnnc(const Problem& problem, const TrainerOptions& options,
                       const std::function<void(const EpochRecord&)>& progress = nullptr,
                       const std::atomic<bool>* cancel = nullptr);

}  // namespace lyap
