#include "train/methods/methods.h"

#include "core/base/error.h"
#include "train/methods/lqr_baseline.h"
#include "train/methods/lsnnc.h"
#include "train/methods/nlc_trainer.h"
#include "train/methods/problem_defaults.h"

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

using Settings = std::vector<std::pair<std::string, std::string>>;
using PerSystem = std::vector<std::pair<std::string, Settings>>;

Settings Join(Settings a, const Settings& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// NLC's loop (its code: 500 uniform samples, Adam at 0.01, a falsifier call every 10
// iterations adding 10 points per counterexample, 2000 iterations, a second attempt from the
// same initialisation, stopping when V >= 0 and V' <= 0 hold on its disc); ULC's code keeps
// NLC's loop.
Settings NlcLoop(const Settings& extra) {
  return Join({{"baseline_samples", "500"},
               {"lr", "0.01"},
               {"baseline_verify_every", "10"},
               {"baseline_counterexamples_per_check", "10"},
               {"baseline_max_epochs", "2000"},
               {"baseline_attempts", "2"},
               {"baseline_criterion", "disc"}},
              extra);
}

// relu(-V) + w_vdot relu(V' + margin) + w_tune (|s - s*| - alpha V)^2 + w_origin V(s*)^2: the
// weights of the method's code for one system; neither original has a |grad V(s*)| term.
Settings NlcRisk(const char* w_vdot, const char* margin, const char* w_tune, const char* alpha,
                 const char* w_origin) {
  return {{"nlc_w_vdot", w_vdot},    {"nlc_vdot_margin", margin}, {"nlc_w_tune", w_tune},
          {"nlc_tune_alpha", alpha}, {"nlc_w_origin", w_origin},  {"nlc_w_grad_origin", "0"}};
}

// NLC on the pendulum as the seed paper describes it rather than as its code runs: "an LQR
// controller" (the gain fixed at the Riccati gain; the code trains it, and on lyap's pendulum
// it drifts to an unstable upright loop: 0 of 10 seeds met the disc criterion) and its tuning
// alpha (the paper's eta2, which it says it tuned per method) 4 instead of the code's 6, which
// belongs to the code's [-6, 6]^2 samples: |s - s*| / alpha then reaches the tanh output's
// bound 1 at the disc's edge, as 6 does there. Measured (docs/methods.md): 9 of 10 seeds.
// `--set nlc_train_gain=true --set nlc_tune_alpha=6` runs the code's settings.
Settings NlcPendulumAsThePaper() { return {{"nlc_train_gain", "false"}, {"nlc_tune_alpha", "4"}}; }

// The ball around s* the method's verification leaves unchecked on a system (the paper's r0:
// 0.2 for NLC and ULC on the pendulum; 0.1 for NLC, ULC, ours-t and ours-l on path
// following). Methods and systems not listed leave none.
Settings Ball(const char* radius) { return {{"overlooked_radius", radius}}; }

// ours-t and ours-l on the pendulum: k = 0.1 instead of the paper's 6 (lyap's choice; the
// paper gives k for its own method only). The log term k log(1 + (sum ds)^2) is not trained
// and near s* it dominates V (about 6 (theta + omega)^2), a form that is no Lyapunov function
// of the loop a fixed LQR-type gain makes; the CLF controller adapts to any V, these laws
// cannot. Measured (docs/methods.md): 0 of 3 seeds met the criterion with k = 6, 3 of 3 with
// k = 0.1.
Settings FixedGainLogTerm() { return {{"k", "0.1"}}; }
// ours-t and ours-l on path following keep the k = 6 they were measured with (docs/
// benchmarks.md); ours' default there is 1 since 2026-12-23 (core/systems/path_following.cc).
Settings PathFollowingFixedGain() { return Join(Ball("0.1"), {{"k", "6"}}); }

// ours on path following: two independent runs, the larger proven region returned. A run
// there can settle early: phase 2's second check certifies a set with many violations outside
// it, the next checks shrink it, and both restarts go back to that model and stall again (on
// kappa = 1.2, v = 1, 7 of 20 seeds returned the model of epoch 7). Measured over the paper's
// 90 cases (docs/training.md): the kappa = 1.2 case means rose from 1.965-1.993 to
// 2.035-2.077, all proven, in about twice the time.
Settings BestOfTwo() { return {{"attempts", "2"}}; }

// LSNNC's published settings (docs/methods.md): V = phi(s) - phi(s*) + 0.8 |R ds|_1 with phi a
// leaky ReLU 8-8-6 network and R 4 x 2 (at n = 2) learned, V >= 0.5 |R ds|_1, the decrease
// V(s+) - V(s) <= -0.001 V(s) over the Euler step of 0.01 s, both networks pre-trained, and its
// own stop rule on that step. The controller's 8-8 and the pre-training's 1000 steps are lyap's.
Settings LsnncPublished() {
  return {{"lsnnc_hidden", "8,8,6"},
          {"lsnnc_controller_hidden", "8,8"},
          {"lsnnc_activation", "leaky_relu"},
          {"lsnnc_lambda", "0.8"},
          {"lsnnc_l1_matrix", "learned"},
          {"lsnnc_l1_extra_rows", "2"},
          {"lsnnc_dt", "0.01"},
          {"lsnnc_decay", "0.001"},
          {"lsnnc_positivity", "0.5"},
          {"lsnnc_pretrain_iterations", "1000"},
          {"baseline_criterion", "step"}};
}

// LSNNC's pendulum demonstrations: the energy-shaping swing-up law away from the upright, LQR
// near it (train/losses/lsnnc_pretraining.h). Measured (docs/methods.md): the certified area
// of seeds 10-14 went from 1.7-8.9 with the LQR demonstration alone to 22.5-33.2.
Settings EnergyShapingDemonstration() { return {{"lsnnc_demonstration", "energy_shaping"}}; }

double NlcMargin(const TrainerOptions& o) { return o.nlc.loss.vdot_margin; }
// LSNNC asks V' <= -decay V: no constant margin.
double NoMargin(const TrainerOptions&) { return 0.0; }

}  // namespace

const std::vector<MethodEntry>& Methods() {
  static const std::vector<MethodEntry> methods = {
      {"ours",
       "SOS neural CLF + CLF-based bounded controller (the paper's method)",
       {},
       RunSosClfTrainer,
       /*trains=*/true,
       /*has_shaping_term=*/true,
       PerSystem{{"path_following", BestOfTwo()}}},
      {"ours-t",
       "SOS neural CLF + tanh-LQR controller u* + u_amp tanh(K ds)",
       {{"controller", "tanh_lqr"}},
       RunSosClfTrainer,
       /*trains=*/true,
       /*has_shaping_term=*/true,
       PerSystem{{"pendulum", FixedGainLogTerm()}, {"path_following", PathFollowingFixedGain()}}},
      {"ours-l",
       "SOS neural CLF + clipped LQR controller clip(u* + K ds)",
       {{"controller", "lqr"}},
       RunSosClfTrainer,
       /*trains=*/true,
       /*has_shaping_term=*/true,
       PerSystem{{"pendulum", FixedGainLogTerm()}, {"path_following", PathFollowingFixedGain()}}},
      {"lqr",
       "quadratic Riccati CLF (Q = I, R = I) + clipped LQR controller, certified, no training",
       {},
       RunLqr,
       /*trains=*/false,
       /*has_shaping_term=*/false},
      {"nlc",
       "neural Lyapunov control (Chang et al. 2019): tanh MLP V, LQR controller u* + K ds "
       "(K trained as in its code; fixed on the pendulum, as the paper), unclipped as in its "
       "code (controller=lqr: the clipped variant)",
       NlcLoop(Settings{{"controller", "lqr_unbounded"}}), TrainNlc,
       /*trains=*/true,
       /*has_shaping_term=*/true,
       PerSystem{{"pendulum", Join(Join(NlcRisk("1.5", "0.5", "2.2", "6", "1"), Ball("0.2")),
                                   NlcPendulumAsThePaper())},
                 {"path_following", Join(NlcRisk("2", "0.8", "1.5", "1", "1.2"), Ball("0.1"))}},
       NlcMargin},
      {"ulc",
       "unknown Lyapunov control (Zhou et al. 2022): as nlc with a trained tanh-LQR controller, "
       "on dynamics learned from samples (dynamics=true: on the system itself)",
       NlcLoop(Settings{{"controller", "tanh_lqr"}, {"dynamics", "learned"}}), TrainNlc,
       /*trains=*/true,
       /*has_shaping_term=*/true,
       PerSystem{{"pendulum", Join(Join(NlcRisk("1.5", "0.2", "2.2", "6", "1"), Ball("0.2")),
                                   Settings{{"baseline_max_epochs", "3000"}})},
                 {"path_following",
                  Join(Join(NlcRisk("1.2", "0.2", "0.5", "1", "1.2"), Ball("0.1")),
                       Settings{{"nlc_w_positive", "0"}, {"nlc_w_grad_samples", "1e-4"}})}},
       NlcMargin},
      {"lsnnc",
       "Lyapunov-stable neural network control (Dai et al. 2021) as published: leaky ReLU "
       "networks for V and u, V's learned l1 term, discrete-time decrease on the Euler step, "
       "pre-training on a demonstration (LQR; energy shaping on the pendulum) and its cost-to-go",
       LsnncPublished(), TrainLsnnc,
       /*trains=*/true,
       /*has_shaping_term=*/false, PerSystem{{"pendulum", EnergyShapingDemonstration()}}, NoMargin},
      {"lsnnc-ct",
       "lyap's continuous-time variant of LSNNC: ReLU networks 16-16 for V and u, R = I, "
       "V' <= -0.01 V, no pre-training",
       {},
       TrainLsnnc,
       /*trains=*/true,
       /*has_shaping_term=*/false,
       {},
       NoMargin},
  };
  return methods;
}

double DecreaseMargin(const MethodEntry& method, const TrainerOptions& options) {
  return method.decrease_margin ? method.decrease_margin(options) : options.sos.loss.margin_b;
}

const MethodEntry& FindMethod(const std::string& name) {
  std::string known;
  for (const MethodEntry& m : Methods()) {
    if (m.name == name) return m;
    known += (known.empty() ? "" : ", ") + m.name;
  }
  throw InputError("unknown method '" + name + "'; known: " + known);
}

TrainerOptions SystemTrainerOptions(const SystemEntry& system, const Problem& problem) {
  TrainerOptions options;
  for (const auto& [k, v] : ProblemTrainingDefaults(problem)) SetTrainerOption(options, k, v);
  for (const auto& [k, v] : system.training_defaults) SetTrainerOption(options, k, v);
  return options;
}

TrainerOptions MethodTrainerOptions(const SystemEntry& system, const MethodEntry& method,
                                    const Problem& problem) {
  TrainerOptions options = SystemTrainerOptions(system, problem);
  for (const auto& [k, v] : method.options) SetTrainerOption(options, k, v);
  for (const auto& [name, settings] : method.system_options)
    if (name == system.name)
      for (const auto& [k, v] : settings) SetTrainerOption(options, k, v);
  return options;
}

TrainerOptions MethodTrainerOptions(const SystemEntry& system, const MethodEntry& method) {
  return MethodTrainerOptions(system, method, system.DefaultProblem());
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
