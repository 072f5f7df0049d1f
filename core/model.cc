#include "core/model.h"

namespace lyap {

Model::Model(const Model& other)
    : problem(other.problem),
      clf(other.clf ? other.clf->Clone() : nullptr),
      controller(other.controller ? other.controller->Clone() : nullptr) {}

Model& Model::operator=(const Model& other) {
  if (this != &other) *this = Model(other);
  return *this;
}

}  // namespace lyap
