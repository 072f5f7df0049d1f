#include "train/optim/adam.h"

#include <cmath>

namespace lyap {

Adam::Adam(AdamOptions options, int num_parameters)
    : options_(options), m_(Vec::Zero(num_parameters)), v_(Vec::Zero(num_parameters)) {}

void Adam::Reset() {
  m_.setZero();
  v_.setZero();
  t_ = 0;
}

void Adam::Step(const Vec& gradient, Vec& theta) {
  ++t_;
  m_ = options_.beta1 * m_ + (1.0 - options_.beta1) * gradient;
  v_ = options_.beta2 * v_ + (1.0 - options_.beta2) * gradient.cwiseAbs2();
  const double c1 = 1.0 - std::pow(options_.beta1, static_cast<double>(t_));
  const double c2 = 1.0 - std::pow(options_.beta2, static_cast<double>(t_));
  theta.array() -=
      options_.learning_rate * (m_.array() / c1) / ((v_.array() / c2).sqrt() + options_.epsilon);
}

}  // namespace lyap
