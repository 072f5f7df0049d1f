#include "train/methods/problem_defaults.h"

#include <algorithm>
#include <limits>

#include "core/base/error.h"
#include "train/loop/trainer_options.h"

namespace lyap {

std::vector<std::pair<std::string, std::string>> ProblemTrainingDefaults(const Problem& problem) {
  std::vector<std::pair<std::string, std::string>> settings;
  double half_range = std::numeric_limits<double>::infinity();
  for (int i = 0; i < problem.m(); ++i)
    half_range = std::min({half_range, problem.u_star(i) - problem.input_bounds.lo(i),
                           problem.input_bounds.hi(i) - problem.u_star(i)});
  const double built_in_q1 = TrainerOptions{}.sos.q1;
  if (half_range / 2 < built_in_q1) settings.emplace_back("q1", FormatNumber(half_range / 2));
  if (problem.n() > 2) {
    const std::vector<std::pair<std::string, std::string>> beyond_two_states = {
        {"margin_b", "0.02"},           {"lr", "0.01"},       {"find_shaping_epochs", "300"},
        {"grow_lr", "0.001"},           {"k", "0.1"},         {"batch_size", "4096"},
        {"shape_target", "clf_volume"}, {"prior_weight", "1"}};
    settings.insert(settings.end(), beyond_two_states.begin(), beyond_two_states.end());
  }
  return settings;
}

}  // namespace lyap
