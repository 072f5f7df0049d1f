#include "train/methods/methods.h"

#include "core/base/error.h"
#include "train/methods/lqr_baseline.h"
#include "train/methods/lsnnc.h"
#include "train/methods/nlc_trainer.h"

namespace lyap {

namespace {

TrainResult RunSosClfTrainer(const Problem& problem, const TrainerOptions& options,
                             const std::function<void(const EpochRecord&)>& progress,
                             const std::atomic<bool>* cancel) {
  return Trainer(options).Train(problem, progress, cancel);
}

TrainResult RunLqr(const Problem& problem, const TrainerOptions& options,
                   const std::function<void(const EpochRecord&)>&, const std::atomic<bool>*) {
  return CertifyLqrBaseline(problem, options, Mat::Identity(problem.n(), problem.n()),
                            Mat::Identity(problem.m(), problem.m()));
}

}  // namespace

const std::vector<MethodEntry>& Methods() {
  static const std::vector<MethodEntry> methods = {
      {"ours",
       "SOS neural CLF + CLF-based bounded controller (the paper's method)",
       {},
       RunSosClfTrainer},
      {"ours-t",
       "SOS neural CLF + tanh-LQR controller u* + u_amp tanh(K ds)",
       {{"controller", "tanh_lqr"}},
       RunSosClfTrainer},
      {"ours-l",
       "SOS neural CLF + clipped LQR controller clip(u* + K ds)",
       {{"controller", "lqr"}},
       RunSosClfTrainer},
      {"lqr",
       "quadratic Riccati CLF (Q = I, R = I) + clipped LQR controller, certified, no training",
       {},
       RunLqr,
       /*trains=*/false,
       /*has_shaping_term=*/false},
      {"nlc",
       "neural Lyapunov control (Chang et al. 2019): tanh MLP V, trained (clipped) LQR controller",
       {{"controller", "lqr"}},
       TrainNlc,
       /*trains=*/true,
       /*has_shaping_term=*/false},
      {"ulc",
       "unknown Lyapunov control (Zhou et al. 2022): as nlc with a trained tanh-LQR controller",
       {{"controller", "tanh_lqr"}},
       TrainNlc,
       /*trains=*/true,
       /*has_shaping_term=*/false},
      {"lsnnc",
       "Lyapunov-stable neural network control (Dai et al. 2021): ReLU networks for V and u",
       {},
       TrainLsnnc,
       /*trains=*/true,
       /*has_shaping_term=*/false},
  };
  return methods;
}

const MethodEntry& FindMethod(const std::string& name) {
  std::string known;
  for (const MethodEntry& m : Methods()) {
    if (m.name == name) return m;
    known += (known.empty() ? "" : ", ") + m.name;
  }
  throw InputError("unknown method '" + name + "'; known: " + known);
}

double OverlookedRadius(const SystemEntry& system, const std::string& method) {
  for (const auto& [name, radius] : system.overlooked_radius)
    if (name == method) return radius;
  return 0.0;
}

TrainerOptions MethodTrainerOptions(const SystemEntry& system, const MethodEntry& method) {
  TrainerOptions options;
  for (const auto& [k, v] : system.training_defaults) SetTrainerOption(options, k, StrCat(v));
  for (const auto& [k, v] : method.options) SetTrainerOption(options, k, v);
  options.overlooked_radius = OverlookedRadius(system, method.name);
  return options;
}

TrainResult RunMethod(const Problem& problem, const MethodEntry& method,
                      const TrainerOptions& options,
                      const std::function<void(const EpochRecord&)>& progress,
                      const std::atomic<bool>* cancel) {
  TrainResult result = method.run(problem, options, progress, cancel);
  result.model.method = method.name;
  result.model.overlooked_radius = options.overlooked_radius;
  return result;
}

}  // namespace lyap
