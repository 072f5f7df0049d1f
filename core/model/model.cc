#include "core/model/model.h"

namespace lyap {

Model::Model(const Model& other)
    : problem(other.problem),
      clf(other.clf ? other.clf->Clone() : nullptr),
      controller(other.controller ? other.controller->Clone() : nullptr),
      method(other.method),
      overlooked_radius(other.overlooked_radius),
      disc_outer_radius(other.disc_outer_radius),
      step_dt(other.step_dt),
      step_rate(other.step_rate) {}

Model& Model::operator=(const Model& other) {
  if (this != &other) *this = Model(other);
  return *this;
}

}  // namespace lyap
