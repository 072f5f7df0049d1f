#include "train/loop/trainer_options.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <type_traits>

#include "core/base/error.h"
#include "core/base/memory.h"
#include "core/base/threads.h"
#include "core/math/random_points.h"
#include "train/loop/initial_controller.h"
#include "verify/grid/grid.h"

namespace lyap {

namespace {

double ParseDouble(const std::string& name, const std::string& text) {
  return ParseFiniteNumber("option " + name, text);
}

int64_t ParseInt(const std::string& name, const std::string& text) {
  const double v = ParseDouble(name, text);
  if (v != std::floor(v) || std::abs(v) > 9e15)
    throw InputError(StrCat("option ", name, " = ", text, " must be an integer"));
  return static_cast<int64_t>(v);
}

bool ParseBool(const std::string& name, const std::string& text) {
  if (text == "true" || text == "on" || text == "1") return true;
  if (text == "false" || text == "off" || text == "0") return false;
  throw InputError(StrCat("option ", name, " = '", text, "' must be true/false (or on/off)"));
}

std::vector<int> ParseIntList(const std::string& name, const std::string& text) {
  std::vector<int> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const int64_t v = ParseInt(name, item);
    if (v < 1 || v > std::numeric_limits<int>::max())
      throw InputError(StrCat("option ", name, " = ", text, ": width ", item, " must be >= 1"));
    out.push_back(static_cast<int>(v));
  }
  if (out.empty()) throw InputError(StrCat("option ", name, " needs at least one width"));
  return out;
}

std::string Text(double v) { return StrCat(v); }

std::string IntListText(const std::vector<int>& widths) {
  std::string s;
  for (int w : widths) s += (s.empty() ? "" : ",") + std::to_string(w);
  return s;
}

// Options are reached through an accessor returning a reference to the field, so nested
// fields (loss.*, network.*) work like top-level ones.
template <typename Access>
TrainerOptionInfo Real(std::string name, std::string doc, Access field) {
  return {
      name, doc,
      [field, name](TrainerOptions& o, const std::string& t) { field(o) = ParseDouble(name, t); },
      [field](const TrainerOptions& o) { return Text(field(const_cast<TrainerOptions&>(o))); }};
}

template <typename Access>
TrainerOptionInfo Bool(std::string name, std::string doc, Access field) {
  return {name, doc,
          [field, name](TrainerOptions& o, const std::string& t) { field(o) = ParseBool(name, t); },
          [field](const TrainerOptions& o) {
            return std::string(field(const_cast<TrainerOptions&>(o)) ? "true" : "false");
          }};
}

template <typename Access>
TrainerOptionInfo Integer(std::string name, std::string doc, Access field) {
  return {
      name, doc,
      [field, name](TrainerOptions& o, const std::string& t) {
        using T = std::remove_reference_t<decltype(field(o))>;
        const int64_t v = ParseInt(name, t);
        // No wrap-around: seed = -1 is not 2^64 - 1, and an int option takes no 1e12.
        if (v < static_cast<int64_t>(std::numeric_limits<T>::min()) ||
            static_cast<uint64_t>(std::max<int64_t>(v, 0)) >
                static_cast<uint64_t>(std::numeric_limits<T>::max()))
          throw InputError(StrCat("option ", name, " = ", t, " is outside [",
                                  std::numeric_limits<T>::min(), ", ",
                                  std::numeric_limits<T>::max(), "]"));
        field(o) = static_cast<T>(v);
      },
      [field](const TrainerOptions& o) { return StrCat(field(const_cast<TrainerOptions&>(o))); }};
}

// A list of layer widths, comma-separated.
template <typename Access>
TrainerOptionInfo Widths(std::string name, std::string doc, Access field) {
  return {
      name, doc,
      [field, name](TrainerOptions& o, const std::string& t) { field(o) = ParseIntList(name, t); },
      [field](const TrainerOptions& o) {
        return IntListText(field(const_cast<TrainerOptions&>(o)));
      }};
}

#define LYAP_FIELD(expr) \
  [](TrainerOptions & o) -> auto& { return o.expr; }

}  // namespace

const std::vector<TrainerOptionInfo>& TrainerOptionTable() {
  static const std::vector<TrainerOptionInfo> table = {
      Integer("seed", "random seed of the network initialisation", LYAP_FIELD(seed)),
      Widths("hidden", "hidden layer widths of phi, comma-separated",
             LYAP_FIELD(sos.network.hidden)),
      Integer("output_dim", "output dimension l of phi", LYAP_FIELD(sos.network.output_dim)),
      {"activation", "hidden activation of phi (tanh, softplus, relu, leaky_relu, identity)",
       [](TrainerOptions& o, const std::string& t) {
         o.sos.network.hidden_activation = ActivationFromString(t);
       },
       [](const TrainerOptions& o) { return ToString(o.sos.network.hidden_activation); }},
      Real("k", "weight k of the log term of V", LYAP_FIELD(sos.network.k)),
      Real("prior_weight",
           "weight of V's fixed quadratic prior prior_weight ||H ds||^2 / eta2 (H: shape_target's; "
           "0: none)",
           LYAP_FIELD(sos.prior_weight)),
      Real("clf_volume_margin",
           "clf_volume design: V' < -m V max(V / rho_faces, floor) at its sample points, this m",
           LYAP_FIELD(sos.loss.clf_volume_margins.decrease)),
      Real("clf_volume_switching_margin",
           "clf_volume design: the same m on the switching set g^T grad V = 0",
           LYAP_FIELD(sos.loss.clf_volume_margins.switching)),
      Real("clf_volume_floor", "clf_volume design: the floor of the decay factor, in [0, 1]",
           LYAP_FIELD(sos.loss.clf_volume_margins.floor)),
      Integer("prior_power",
              "with a prior and decoupled blocks of states: the power p of the block-power prior "
              "sum_k (q_k + prior_power_weight q_k^p) (0: none; else 2 to 16)",
              LYAP_FIELD(sos.prior_power)),
      Real("prior_power_weight", "the weight of the block-power prior's powers",
           LYAP_FIELD(sos.prior_power_weight)),
      Real("prior_network_scale", "with a prior: the scale of phi's output layer at the start",
           LYAP_FIELD(sos.prior_network_scale)),
      Bool("prior_candidate",
           "with a prior: check the prior alone (phi's output layer zero) before epoch 0, a "
           "candidate like any checked model",
           LYAP_FIELD(sos.prior_candidate)),
      Real("q1", "amplitude q1 of the controller's tanh term and clip margin", LYAP_FIELD(sos.q1)),
      Real("q2", "gain q2 inside the controller's tanh term", LYAP_FIELD(sos.q2)),
      Real("epsilon", "regulariser of u1's denominator", LYAP_FIELD(sos.epsilon)),
      {"controller",
       "controller trained with the CLF: " + InitialControllerNames() +
           " (train/loop/initial_controller.h; ours-t: tanh_lqr, ours-l: lqr)",
       [](TrainerOptions& o, const std::string& t) {
         o.controller = FindInitialControllerKind(t).name;
       },
       [](const TrainerOptions& o) { return o.controller; }},
      Real("overlooked_radius", "ball around s* left unchecked by the verification (0 = none)",
           LYAP_FIELD(overlooked_radius)),
      Real("lambda1", "weight of the Lyapunov risk", LYAP_FIELD(sos.loss.lambda1)),
      Real("lambda2", "weight of the clip term", LYAP_FIELD(sos.loss.lambda2)),
      Real("margin_b", "training margin b of the Lyapunov risk", LYAP_FIELD(sos.loss.margin_b)),
      Real("decay_rate",
           "decay rate alpha (1/s) of the Lyapunov risk: it pushes V' below -alpha V - b (0: the "
           "paper's risk)",
           LYAP_FIELD(sos.loss.decay_rate)),
      Real("eta1", "weight of the shaping term", LYAP_FIELD(sos.loss.eta1)),
      Real("eta2", "scale of V in the shaping term", LYAP_FIELD(sos.loss.eta2)),
      {"shape_target",
       "what the shaping term (and the prior) fits V to: box, lqr, lqr_volume, lqr_volume_tilted, "
       "clf_volume (a quadratic chosen for the volume the training's controller decreases on), "
       "auto (box up to 2 states, lqr beyond)",
       [](TrainerOptions& o, const std::string& t) {
         ValidateShapeTarget(t);
         o.sos.loss.shape_target = t;
       },
       [](const TrainerOptions& o) { return o.sos.loss.shape_target; }},
      {"shaping",
       "add the geometric shaping term (true/false); for nlc/ulc their circle-tuning term "
       "w_tune (|s - s*| - alpha V)^2, the originals' form of it",
       [](TrainerOptions& o, const std::string& t) { o.shaping = ParseBool("shaping", t); },
       [](const TrainerOptions& o) { return std::string(o.shaping ? "true" : "false"); }},
      {"roa_objective",
       "what ROA growth (phase 2) optimises: soft_area (the soft share of the points below a "
       "soft minimum of V on the faces of the domain), shaping (the shaping term) or auto "
       "(soft_area up to 2 states, shaping beyond)",
       [](TrainerOptions& o, const std::string& t) {
         ValidateRoaObjective(t);
         o.sos.roa_objective = t;
       },
       [](const TrainerOptions& o) { return o.sos.roa_objective; }},
      Real("roa_weight", "soft_area: weight of (1 - soft area share)",
           LYAP_FIELD(sos.loss.roa_weight)),
      Real("roa_temperature", "soft_area: sigmoid width in units of the soft level",
           LYAP_FIELD(sos.loss.roa_temperature)),
      Real("roa_softmin_power", "soft_area: power p of the soft minimum of V on the faces",
           LYAP_FIELD(sos.loss.roa_softmin_power)),
      Integer("roa_face_points", "soft_area: points on the faces of the domain",
              LYAP_FIELD(sos.loss.roa_face_points)),
      {"train_precision",
       "precision of the network passes in the training loss: float32 (default) or float64 "
       "(checks and certificates are always double)",
       [](TrainerOptions& o, const std::string& t) {
         o.sos.loss.precision = BlockPrecisionFromString(t);
       },
       [](const TrainerOptions& o) { return ToString(o.sos.loss.precision); }},
      {"clip_loss", "clip term: surrogate (default) or paper",
       [](TrainerOptions& o, const std::string& t) {
         o.sos.loss.clip_loss = ClipLossFromString(t);
       },
       [](const TrainerOptions& o) { return ToString(o.sos.loss.clip_loss); }},
      Integer("baseline_samples", "nlc/ulc/lsnnc: uniform training points",
              LYAP_FIELD(baseline.samples)),
      Integer("baseline_max_epochs", "nlc/ulc/lsnnc: epoch cap", LYAP_FIELD(baseline.max_epochs)),
      Integer("baseline_verify_every", "nlc/ulc/lsnnc: epochs between checks",
              LYAP_FIELD(baseline.verify_every)),
      Integer("baseline_counterexamples_per_check",
              "nlc/ulc/lsnnc: counterexamples a check adds (the oldest go past the cap)",
              LYAP_FIELD(baseline.counterexamples_per_check)),
      {"baseline_criterion",
       "nlc/ulc/lsnnc: stop rule, domain (lyap's), disc (NLC's code) or step (LSNNC's "
       "discrete-time decrease on the whole domain)",
       [](TrainerOptions& o, const std::string& t) { o.baseline.criterion = t; },
       [](const TrainerOptions& o) { return o.baseline.criterion; }},
      Real("disc_outer_radius", "disc criterion: outer radius, 0 = the largest disc in the domain",
           LYAP_FIELD(baseline.disc_outer_radius)),
      Integer("baseline_attempts",
              "nlc/ulc/lsnnc: attempts, each from the same initialisation, keeping the "
              "counterexamples",
              LYAP_FIELD(baseline.attempts)),
      Integer("nlc_hidden", "nlc/ulc: hidden tanh units of V", LYAP_FIELD(nlc.hidden)),
      Bool("nlc_train_gain",
           "nlc/ulc: train the controller's gain K with V (true, the originals') or keep its "
           "LQR value (false)",
           LYAP_FIELD(nlc.train_gain)),
      {"lsnnc_activation", "lsnnc: activation of V and the controller, relu or leaky_relu",
       [](TrainerOptions& o, const std::string& t) {
         const Activation a = ActivationFromString(t);
         if (a != Activation::kRelu && a != Activation::kLeakyRelu)
           throw InputError("option lsnnc_activation must be relu or leaky_relu, is '" + t + "'");
         o.lsnnc.activation = a;
       },
       [](const TrainerOptions& o) { return ToString(o.lsnnc.activation); }},
      Widths("lsnnc_hidden", "lsnnc: hidden layer widths of V's network phi, comma-separated",
             LYAP_FIELD(lsnnc.hidden)),
      Widths("lsnnc_controller_hidden",
             "lsnnc: hidden layer widths of the controller's network psi, comma-separated",
             LYAP_FIELD(lsnnc.controller_hidden)),
      Real("lsnnc_lambda", "lsnnc: weight of |R (s - s*)|_1 in V", LYAP_FIELD(lsnnc.lambda)),
      {"lsnnc_l1_matrix", "lsnnc: R in V's l1 term, identity (fixed) or learned",
       [](TrainerOptions& o, const std::string& t) {
         if (t != "identity" && t != "learned")
           throw InputError("option lsnnc_l1_matrix must be identity or learned, is '" + t + "'");
         o.lsnnc.learn_l1_matrix = t == "learned";
       },
       [](const TrainerOptions& o) {
         return std::string(o.lsnnc.learn_l1_matrix ? "learned" : "identity");
       }},
      Integer("lsnnc_l1_extra_rows", "lsnnc: rows of a learned R below its identity part",
              LYAP_FIELD(lsnnc.l1_extra_rows)),
      Real("lsnnc_dt",
           "lsnnc: Euler step of the discrete-time decrease V(s + dt s') - V(s) <= -decay V(s) "
           "(0: continuous time, V' <= -decay V)",
           LYAP_FIELD(lsnnc.dt)),
      Real("lsnnc_decay", "lsnnc: rate of the decrease condition (per step when lsnnc_dt > 0)",
           LYAP_FIELD(lsnnc.decay)),
      Real("lsnnc_positivity", "lsnnc: margin in the V >= positivity |R (s - s*)|_1 condition",
           LYAP_FIELD(lsnnc.positivity)),
      Integer("lsnnc_pretrain_iterations",
              "lsnnc: Adam steps of each pre-training stage (LQR imitation, cost-to-go; 0: none)",
              LYAP_FIELD(lsnnc.pretrain_iterations)),
      Integer("lsnnc_pretrain_horizon", "lsnnc: Euler steps of the pre-training cost-to-go",
              LYAP_FIELD(lsnnc.pretrain_horizon)),
      {"lsnnc_demonstration",
       "lsnnc: the law pre-training imitates, lqr or energy_shaping (the pendulum only)",
       [](TrainerOptions& o, const std::string& t) {
         if (t != "lqr" && t != "energy_shaping")
           throw InputError(
               StrCat("option lsnnc_demonstration: '", t, "' is not one of lqr, energy_shaping"));
         o.lsnnc.demonstration = t;
       },
       [](const TrainerOptions& o) { return o.lsnnc.demonstration; }},
      Real("lsnnc_energy_gain", "lsnnc: the energy-shaping demonstration's gain",
           LYAP_FIELD(lsnnc.energy_gain)),
      Real("nlc_w_positive", "nlc/ulc: weight of relu(-V)", LYAP_FIELD(nlc.loss.w_positive)),
      Real("nlc_w_vdot", "nlc/ulc: weight of relu(V' + margin)", LYAP_FIELD(nlc.loss.w_vdot)),
      Real("nlc_vdot_margin", "nlc/ulc: margin of the V' term", LYAP_FIELD(nlc.loss.vdot_margin)),
      Real("nlc_w_tune", "nlc/ulc: weight of the tuning term", LYAP_FIELD(nlc.loss.w_tune)),
      Real("nlc_tune_alpha", "nlc/ulc: alpha of the tuning term (|s - s*| - alpha V)^2",
           LYAP_FIELD(nlc.loss.tune_alpha)),
      Real("nlc_w_origin", "nlc/ulc: weight of V(s*)^2", LYAP_FIELD(nlc.loss.w_origin)),
      Real("nlc_w_grad_origin", "nlc/ulc: weight of |grad V(s*)|",
           LYAP_FIELD(nlc.loss.w_grad_origin)),
      Real("nlc_w_grad_samples",
           "nlc/ulc: weight of the norm of the samples' dV/ds (ULC's path following: 1e-4)",
           LYAP_FIELD(nlc.loss.w_grad_samples)),
      Real("learn_spacing", "spacing of the sparse training grid", LYAP_FIELD(learn_spacing)),
      Real("check_spacing", "spacing of the grid verified inside the loop",
           LYAP_FIELD(check_spacing)),
      Real("verify_spacing", "spacing of the dense grid that certifies",
           LYAP_FIELD(verify_spacing)),
      Integer("random_points", "uniform random points checked with the dense grid",
              LYAP_FIELD(random_points)),
      {"dynamics", "dynamics trained on: true (the system) or learned (fitted MLPs)",
       [](TrainerOptions& o, const std::string& t) {
         ValidateDynamics(t);
         o.dynamics = t;
       },
       [](const TrainerOptions& o) { return o.dynamics; }},
      Widths("dynamics_hidden", "learned dynamics: hidden widths of each network, comma-separated",
             LYAP_FIELD(dynamics_fit.hidden)),
      Integer("dynamics_samples", "learned dynamics: training samples (Halton)",
              LYAP_FIELD(dynamics_fit.samples)),
      Integer("dynamics_test_samples", "learned dynamics: held-out samples for the errors",
              LYAP_FIELD(dynamics_fit.test_samples)),
      Integer("dynamics_iterations", "learned dynamics: Adam steps at dynamics_lr",
              LYAP_FIELD(dynamics_fit.iterations)),
      Real("dynamics_lr", "learned dynamics: Adam learning rate", LYAP_FIELD(dynamics_fit.lr)),
      Integer("dynamics_fine_iterations", "learned dynamics: further steps at dynamics_fine_lr",
              LYAP_FIELD(dynamics_fit.fine_iterations)),
      Real("dynamics_fine_lr", "learned dynamics: learning rate of the further steps",
           LYAP_FIELD(dynamics_fit.fine_lr)),
      Real("dynamics_margin", "learned dynamics: sample box widening, share of half-widths",
           LYAP_FIELD(dynamics_fit.margin)),
      Real("dynamics_noise", "learned dynamics: std of noise added to the measured s'",
           LYAP_FIELD(dynamics_fit.noise)),
      {"sampling", "training and check sets: grid, points (Halton + sampled check), auto",
       [](TrainerOptions& o, const std::string& t) {
         ValidateSampling(t);
         o.sampling = t;
       },
       [](const TrainerOptions& o) { return o.sampling; }},
      Integer("learn_points", "Halton training points (sampling = points)",
              LYAP_FIELD(learn_points)),
      Integer("check_points", "uniform points of a check in the loop (sampling = points)",
              LYAP_FIELD(check_points)),
      Integer("verify_points", "uniform points of the certifying check (sampling = points)",
              LYAP_FIELD(verify_points)),
      Real("lr", "Adam learning rate, phase 1", LYAP_FIELD(lr)),
      Integer("verify_every", "epochs between checks, phase 1", LYAP_FIELD(sos.verify_every)),
      Integer("max_epochs", "epoch cap of phase 1", LYAP_FIELD(sos.max_epochs)),
      Integer("find_shaping_epochs", "phase-1 epochs with shaping before it is paused",
              LYAP_FIELD(sos.find_shaping_epochs)),
      Real("grow_lr", "Adam learning rate, phase 2 (ROA growth)", LYAP_FIELD(sos.grow_lr)),
      Real("grow_risk_factor", "phase 2's Lyapunov-risk weight in units of lambda1",
           LYAP_FIELD(sos.grow_risk_factor)),
      Bool("train_prior", "train the quadratic prior P = L L^T with the network (true/false)",
           LYAP_FIELD(sos.train_prior)),
      Bool("grow_gate", "phase 2: refute each new best model at once and learn from it",
           LYAP_FIELD(sos.grow_gate)),
      Integer("grow_switching_points",
              "phase 2: training points moved onto the switching surface c = 0 per check",
              LYAP_FIELD(sos.grow_switching_points)),
      Integer("grow_set_points", "phase 2: training points drawn in {V <= risk level} per check",
              LYAP_FIELD(sos.grow_set_points)),
      Bool("grow_from_best",
           "phase 2 from the best checked model when phase 1 ends without the criterion",
           LYAP_FIELD(sos.grow_from_best)),
      Real("grow_risk_level",
           "phase 2's risk only on V <= this times the smallest V on Omega's faces (0: everywhere)",
           LYAP_FIELD(sos.grow_risk_level)),
      Integer("grow_counterexample_copies",
              "phase 2: Gaussian neighbours added to each counterexample",
              LYAP_FIELD(sos.grow_counterexample_copies)),
      Real("grow_counterexample_spread",
           "phase 2: their standard deviation, share of Omega's half-widths",
           LYAP_FIELD(sos.grow_counterexample_spread)),
      Integer("grow_verify_every", "epochs between checks, phase 2",
              LYAP_FIELD(sos.grow_verify_every)),
      Integer("grow_epochs", "epoch cap of phase 2", LYAP_FIELD(sos.grow_epochs)),
      Integer("patience", "phase-2 checks without improvement before stopping",
              LYAP_FIELD(sos.patience)),
      Real("min_improvement", "relative ROA gain that counts as an improvement",
           LYAP_FIELD(sos.min_improvement)),
      Integer("grow_restarts",
              "phase-2 restarts from the best checked model at a plateau (0: stop there; -1: "
              "auto, 2 with grids, 0 beyond)",
              LYAP_FIELD(sos.grow_restarts)),
      Real("grow_restart_lr_factor",
           "phase 2's learning rate is multiplied by this at each restart",
           LYAP_FIELD(sos.grow_restart_lr_factor)),
      Integer("dense_confirmations", "phase-2 candidates re-checked on the dense grid",
              LYAP_FIELD(sos.dense_confirmations)),
      Integer("max_train_counterexamples", "cap on counterexamples in the training set",
              LYAP_FIELD(max_train_counterexamples)),
      Integer("batch_size", "minibatch size, 0 = full batch", LYAP_FIELD(sos.batch_size)),
      Real("max_seconds", "wall-clock cap of the run, seconds", LYAP_FIELD(max_seconds)),
      Integer("attempts",
              "independent runs (attempt a: seed + 1000 a); the largest certified region wins",
              LYAP_FIELD(attempts)),
      Integer("threads", "OpenMP threads, 0 = all", LYAP_FIELD(threads)),
  };
  return table;
}

void SetTrainerOption(TrainerOptions& options, const std::string& name, const std::string& value) {
  for (const auto& info : TrainerOptionTable())
    if (info.name == name) {
      info.set(options, value);
      return;
    }
  std::string known;
  for (const auto& info : TrainerOptionTable()) known += (known.empty() ? "" : ", ") + info.name;
  throw InputError("unknown training option '" + name + "'; known: " + known);
}

void TrainerOptions::Validate() const {
  auto positive = [](const char* name, double v) {
    if (!std::isfinite(v) || !(v > 0.0))
      throw InputError(StrCat("option ", name, " = ", v, " must be positive"));
  };
  auto non_negative = [](const char* name, double v) {
    if (!std::isfinite(v) || v < 0.0)
      throw InputError(StrCat("option ", name, " = ", v, " must be >= 0"));
  };
  for (int w : sos.network.hidden)
    if (w < 1 || w > 4096)
      throw InputError(StrCat("option hidden: width ", w, " must be in [1, 4096]"));
  if (sos.network.output_dim < 1 || sos.network.output_dim > 4096)
    throw InputError(
        StrCat("option output_dim = ", sos.network.output_dim, " must be in [1, 4096]"));
  non_negative("k", sos.network.k);
  non_negative("prior_weight", sos.prior_weight);
  non_negative("prior_network_scale", sos.prior_network_scale);
  non_negative("clf_volume_margin", sos.loss.clf_volume_margins.decrease);
  non_negative("clf_volume_switching_margin", sos.loss.clf_volume_margins.switching);
  if (!(sos.loss.clf_volume_margins.floor >= 0.0 && sos.loss.clf_volume_margins.floor <= 1.0))
    throw InputError(StrCat("option clf_volume_floor = ", sos.loss.clf_volume_margins.floor,
                            " must be in [0, 1]"));
  positive("q1", sos.q1);
  positive("q2", sos.q2);
  positive("epsilon", sos.epsilon);
  non_negative("overlooked_radius", overlooked_radius);
  if (nlc.hidden < 1 || nlc.hidden > 4096 || baseline.samples < 1 || baseline.max_epochs < 0 ||
      baseline.verify_every < 1 || baseline.counterexamples_per_check < 1 ||
      baseline.attempts < 1 || baseline.attempts > 100)
    throw InputError(
        "options nlc_hidden in [1, 4096], baseline_samples >= 1, baseline_max_epochs >= 0, "
        "baseline_verify_every >= 1, baseline_counterexamples_per_check >= 1, "
        "baseline_attempts in [1, 100]");
  for (const auto* widths : {&lsnnc.hidden, &lsnnc.controller_hidden})
    for (int w : *widths)
      if (w < 1 || w > 256)
        throw InputError("options lsnnc_hidden, lsnnc_controller_hidden: widths in [1, 256]");
  non_negative("lsnnc_lambda", lsnnc.lambda);
  non_negative("lsnnc_decay", lsnnc.decay);
  non_negative("lsnnc_dt", lsnnc.dt);
  if (lsnnc.dt > 0.0 && !(lsnnc.decay < 1.0))
    throw InputError("option lsnnc_decay must be < 1 in discrete time (lsnnc_dt > 0)");
  if (lsnnc.l1_extra_rows < 0 || lsnnc.l1_extra_rows > 64 || lsnnc.pretrain_iterations < 0 ||
      lsnnc.pretrain_horizon < 1 || lsnnc.pretrain_horizon > 100000)
    throw InputError(
        "options lsnnc_l1_extra_rows in [0, 64], lsnnc_pretrain_iterations >= 0, "
        "lsnnc_pretrain_horizon in [1, 100000]");
  if (lsnnc.l1_extra_rows > 0 && !lsnnc.learn_l1_matrix)
    throw InputError("option lsnnc_l1_extra_rows needs lsnnc_l1_matrix = learned");
  non_negative("lsnnc_positivity", lsnnc.positivity);
  non_negative("lsnnc_energy_gain", lsnnc.energy_gain);
  non_negative("nlc_w_positive", nlc.loss.w_positive);
  non_negative("disc_outer_radius", baseline.disc_outer_radius);
  if (baseline.criterion != "domain" && baseline.criterion != "disc" &&
      baseline.criterion != "step")
    throw InputError("option baseline_criterion must be domain, disc or step, is " +
                     baseline.criterion);
  if (baseline.criterion == "step" && !(lsnnc.dt > 0.0))
    throw InputError("option baseline_criterion = step needs the discrete-time step lsnnc_dt > 0");
  non_negative("nlc_w_vdot", nlc.loss.w_vdot);
  non_negative("nlc_vdot_margin", nlc.loss.vdot_margin);
  non_negative("nlc_w_tune", nlc.loss.w_tune);
  non_negative("nlc_tune_alpha", nlc.loss.tune_alpha);
  non_negative("nlc_w_origin", nlc.loss.w_origin);
  non_negative("nlc_w_grad_origin", nlc.loss.w_grad_origin);
  non_negative("nlc_w_grad_samples", nlc.loss.w_grad_samples);
  FindInitialControllerKind(controller);  // InputError naming the valid ones
  non_negative("lambda1", sos.loss.lambda1);
  non_negative("lambda2", sos.loss.lambda2);
  non_negative("margin_b", sos.loss.margin_b);
  non_negative("decay_rate", sos.loss.decay_rate);
  non_negative("eta1", sos.loss.eta1);
  non_negative("eta2", sos.loss.eta2);
  if (sos.prior_weight > 0.0 && !(sos.loss.eta2 > 0.0))
    throw InputError(StrCat("option prior_weight = ", sos.prior_weight,
                            " divides by eta2, which must then be > 0 (is ", sos.loss.eta2, ")"));
  if (sos.prior_power != 0) {
    if (sos.prior_power < 2 || sos.prior_power > 16)
      throw InputError(
          StrCat("option prior_power = ", sos.prior_power, " must be 0 or in [2, 16]"));
    if (!(sos.prior_weight > 0.0))
      throw InputError("option prior_power needs a prior (prior_weight > 0)");
    if (sos.train_prior)
      throw InputError("option prior_power keeps the prior fixed: not with train_prior = true");
    positive("prior_power_weight", sos.prior_power_weight);
  }
  positive("learn_spacing", learn_spacing);
  positive("check_spacing", check_spacing);
  positive("verify_spacing", verify_spacing);
  positive("lr", lr);
  positive("grow_lr", sos.grow_lr);
  positive("max_seconds", max_seconds);
  positive("grow_risk_factor", sos.grow_risk_factor);
  non_negative("min_improvement", sos.min_improvement);
  non_negative("grow_risk_level", sos.grow_risk_level);
  non_negative("grow_counterexample_spread", sos.grow_counterexample_spread);
  if (sos.grow_switching_points < 0 || sos.grow_switching_points > (int64_t(1) << 22) ||
      sos.grow_set_points < 0 || sos.grow_set_points > (int64_t(1) << 22))
    throw InputError(
        StrCat("options grow_switching_points and grow_set_points must be in "
               "[0, 2^22] (are ",
               sos.grow_switching_points, ", ", sos.grow_set_points, ")"));
  if (sos.grow_counterexample_copies < 0 || sos.grow_counterexample_copies > 10000)
    throw InputError(StrCat("option grow_counterexample_copies must be in [0, 10000] (is ",
                            sos.grow_counterexample_copies, ")"));
  if (sos.verify_every < 1 || sos.grow_verify_every < 1)
    throw InputError("options verify_every and grow_verify_every must be >= 1");
  if (attempts < 1 || attempts > 100)
    throw InputError(StrCat("option attempts must be in [1, 100] (is ", attempts, ")"));
  if (sos.grow_restarts < -1 || sos.grow_restarts > 100)
    throw InputError(StrCat("option grow_restarts must be -1 (auto) or in [0, 100] (is ",
                            sos.grow_restarts, ")"));
  if (!(sos.grow_restart_lr_factor > 0.0 && sos.grow_restart_lr_factor <= 1.0))
    throw InputError(StrCat("option grow_restart_lr_factor must be in (0, 1] (is ",
                            sos.grow_restart_lr_factor, ")"));
  if (sos.max_epochs < 0 || sos.grow_epochs < 0 || sos.patience < 1 ||
      sos.dense_confirmations < 0 || sos.find_shaping_epochs < 0)
    throw InputError(
        "options max_epochs, grow_epochs >= 0, patience >= 1, dense_confirmations >= 0");
  ValidateThreads(threads, "option threads");
  if (max_train_counterexamples < 0 || sos.batch_size < 0 || random_points < 0)
    throw InputError("options max_train_counterexamples, batch_size, random_points must be >= 0");
  ValidateSampling(sampling);
  ValidateDynamics(dynamics);
  dynamics_fit.Validate();
  ValidateShapeTarget(sos.loss.shape_target);
  ValidateRoaObjective(sos.roa_objective);
  ValidateSoftArea(sos.loss);
  // Memory: the training set is n doubles a point, a check 8 bytes a point.
  constexpr int64_t kMaxPoints = int64_t(1) << 27;
  auto in_range = [&](const char* name, int64_t value, int64_t least) {
    if (value < least || value > kMaxPoints)
      throw InputError(
          StrCat("option ", name, " = ", value, " must be in [", least, ", ", kMaxPoints, "]"));
  };
  in_range("learn_points", learn_points, 10);
  in_range("check_points", check_points, 10);
  in_range("verify_points", verify_points, 10);
  in_range("random_points", random_points, 0);
}

void ValidateRoaObjective(const std::string& objective) {
  if (objective != "auto" && objective != "soft_area" && objective != "shaping")
    throw InputError("option roa_objective = '" + objective +
                     "' must be auto, soft_area or shaping");
}

bool GrowsSoftArea(const TrainerOptions& options, int state_dim) {
  return options.sos.roa_objective == "soft_area" ||
         (options.sos.roa_objective == "auto" && state_dim <= 2);
}

void ValidateDynamics(const std::string& dynamics) {
  if (dynamics != "true" && dynamics != "learned")
    throw InputError("option dynamics must be true or learned, is '" + dynamics + "'");
}

void ValidateSampling(const std::string& sampling) {
  if (sampling != "grid" && sampling != "points" && sampling != "auto")
    throw InputError("option sampling = '" + sampling + "' must be grid, points or auto");
}

bool UsesGrids(const TrainerOptions& options, int state_dim) {
  return options.sampling == "grid" || (options.sampling == "auto" && state_dim <= 2);
}

namespace {

// The set itself, a copy for the counterexamples joined to it, and the loss's per-point values
// and weights: about (2 n + 4) doubles a point.
void RequireTrainingSetMemory(int64_t points, int n) {
  RequireMemory(8.0 * (2.0 * n + 4.0) * static_cast<double>(points),
                StrCat("the training set of ", points, " points"),
                "choose a larger learn_spacing or fewer learn_points");
}

}  // namespace

Mat TrainingPoints(const TrainerOptions& options, const Box& domain) {
  if (UsesGrids(options, domain.dim())) {
    const Grid grid(domain, options.learn_spacing, int64_t(1) << 26);
    RequireTrainingSetMemory(grid.size(), domain.dim());
    Mat points(domain.dim(), grid.size());
    for (int64_t i = 0; i < grid.size(); ++i) grid.Point(i, points.col(i).data());
    return points;
  }
  RequireTrainingSetMemory(options.learn_points, domain.dim());
  Mat points(domain.dim(), options.learn_points);
  for (int64_t i = 0; i < options.learn_points; ++i)
    HaltonPointInBox(domain, i, points.col(i).data());
  return points;
}

GridVerifierOptions CheckOptions(const TrainerOptions& options, int state_dim, CheckLevel level) {
  GridVerifierOptions o;
  o.threads = options.threads;
  o.overlooked_radius = options.overlooked_radius;
  const bool dense = level == CheckLevel::kDense;
  if (dense) o.progress = options.dense_check_progress;
  if (UsesGrids(options, state_dim)) {
    o.spacing = dense ? options.verify_spacing : options.check_spacing;
    o.random_points = dense ? options.random_points : 0;
  } else {
    // A different stream from the loop's checks, so the certificate is not judged on the
    // points the model was selected on.
    UseSampledCheck(o, dense ? options.verify_points : options.check_points, dense ? 1 : 2);
  }
  return o;
}

GridVerifierOptions TrainingCheckOptions(const TrainerOptions& options, int state_dim,
                                         CheckLevel level, const std::atomic<bool>* cancel) {
  GridVerifierOptions o = CheckOptions(options, state_dim, level);
  o.cancel = cancel;
  o.max_counterexamples = options.max_train_counterexamples;
  return o;
}

double DiscOuterRadius(const TrainerOptions& options, const Problem& problem) {
  if (options.baseline.criterion != "disc") return 0.0;
  if (options.baseline.disc_outer_radius > 0.0) return options.baseline.disc_outer_radius;
  return std::min((problem.s_star - problem.domain.lo).minCoeff(),
                  (problem.domain.hi - problem.s_star).minCoeff());
}

}  // namespace lyap
