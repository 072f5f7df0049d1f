#pragma once
// Training settings that follow from a problem's shape alone, for a system whose entry does
// not set them (docs/adding-a-system.md): its entry's training defaults, the method, a config
// file and flags all come after and win.
#include <string>
#include <utility>
#include <vector>

#include "core/systems/problem.h"

namespace lyap {

// - q1 = min(q1's built-in 2, h / 2), h the smallest distance from u* to an input bound: the
//   CLF controller needs q1 < h, and h / 2 leaves half of each range to the clipped
//   cancellation (hcw's 0.5 of |u| <= 1). Listed only where it differs from the built-in.
// - Beyond two states, the settings hcw was measured with (docs/systems.md, "Beyond two
//   states"): the quadratic prior designed for the CLF law's volume, the shaping kept on,
//   k = 0.1, minibatches of 4096. Without them phase 1 starts from V's random network, which
//   on a 3-state, 2-input test system gave a set 9 times smaller (docs/adding-a-system.md).
std::vector<std::pair<std::string, std::string>> ProblemTrainingDefaults(const Problem& problem);

}  // namespace lyap
