#pragma once
// Adam (Kingma & Ba) on a flat parameter vector, with bias correction.
#include "core/base/types.h"

namespace lyap {

struct AdamOptions {
  double learning_rate = 1e-2;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
};

class Adam {
 public:
  Adam(AdamOptions options, int num_parameters);
  // theta -= lr * m_hat / (sqrt(v_hat) + eps).
  void Step(const Vec& gradient, Vec& theta);
  void set_learning_rate(double lr) { options_.learning_rate = lr; }
  void Reset();

 private:
  AdamOptions options_;
  Vec m_, v_;
  long t_ = 0;
};

}  // namespace lyap
