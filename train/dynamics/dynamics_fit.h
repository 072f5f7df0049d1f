#pragma once
// Learned dynamics (docs/learned-dynamics.md): sampled transitions (s, u, s') of a problem's
// system, and the regression that fits the learned model of core/systems/learned_system.h to
// them, as the seed paper's pretraining and ULC's code do: L = mean_i |s'_hat_i - s'_i|^2,
// full-batch Adam. Its error is measured on held-out samples; the margin b of the training
// risk (V' < -b) is what is meant to absorb it.
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/nn/mlp.h"
#include "core/systems/learned_system.h"
#include "core/systems/problem.h"

namespace lyap {

struct DynamicsFitOptions {
  // Hidden widths of each of the two networks (A and G); ULC's dynamics network has one
  // hidden layer of 200 tanh units.
  std::vector<int> hidden = {200};
  // Training samples: Halton points of the sample box x the widened input box (ULC's code
  // uses a dense grid of ~3-6 million states with uniform inputs; 4096 quasi-random samples
  // fit these smooth 2-D models to the error docs/learned-dynamics.md reports).
  int64_t samples = 4096;
  // Held-out samples for the reported errors: uniform in Omega x the input box, their own
  // random stream.
  int64_t test_samples = 20000;
  // Full-batch Adam steps and learning rate (ULC: 1000 steps at 0.05), then fine_iterations
  // more at fine_lr (ULC's path following: "train more epochs", 1000 at 0.001).
  int iterations = 1000;
  double lr = 0.05;
  int fine_iterations = 1000;
  double fine_lr = 1e-3;
  // The sample box is Omega and the input box widened by this share of their half-widths
  // (ULC's path following samples [-0.9, 0.9]^2 for the domain [-0.8, 0.8]^2 and inputs up to
  // 5.625 for the bound 5: 0.125), or Omega itself where the widened box leaves the model's
  // domain of definition (path following's 1 - kappa d_e > 0).
  double margin = 0.125;
  // Standard deviation of Gaussian noise added to every measured s' component (0: exact).
  double noise = 0.0;
  // Precision of the networks' block passes during the fit (the model is kept in double).
  BlockPrecision precision = BlockPrecision::kFloat;

  void Validate() const;  // InputError naming the field
};

struct DynamicsFitReport {
  int64_t samples = 0, test_samples = 0;
  int iterations = 0;
  Box sample_domain, sample_inputs;  // where the training samples were drawn
  double final_loss = 0.0;           // the regression loss after the last step
  // Over the held-out samples (Omega x the input box): sqrt(mean |s'_hat - s'|^2), the
  // largest |s'_hat - s'|_2 (ULC's alpha), and the largest |f_hat - f|_2 and
  // max_k |g_hat_k - g_k|_2 (column norms), the parts the margin must absorb.
  double test_rms_error = 0.0;
  double test_max_error = 0.0;
  double test_max_drift_error = 0.0;
  double test_max_input_error = 0.0;
  double seconds = 0.0;
};
nlohmann::json ToJson(const DynamicsFitReport& report);

struct LearnedDynamics {
  std::shared_ptr<const LearnedSystem> system;
  DynamicsFitReport report;
};

// Samples problem.system, fits the learned model (networks initialised from `seed`) and
// measures it. Throws Cancelled when `cancel` is set; InputError for bad options.
LearnedDynamics FitDynamics(const Problem& problem, const DynamicsFitOptions& options,
                            uint64_t seed, int threads = 0,
                            const std::atomic<bool>* cancel = nullptr);

// The regression loss of the model (A, G about s*, u*) on the samples (columns of S, U and
// Sdot), and its exact gradient with respect to the flat parameters [A's, G's] when
// `gradient` is not null. Blocks are summed in a fixed order (deterministic for any thread
// count).
double DynamicsFitLoss(const Mlp& A, const Mlp& G, const Vec& s_star, const Vec& u_star,
                       const Mat& S, const Mat& U, const Mat& Sdot, BlockPrecision precision,
                       Vec* gradient, int threads = 0);

}  // namespace lyap
