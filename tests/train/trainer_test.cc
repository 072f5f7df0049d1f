#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/base/error.h"
#include "core/clf/sos_clf.h"
#include "core/control/switching_points.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/loop/trainer.h"
#include "train/losses/block_powers.h"
#include "train/losses/clf_loss.h"
#include "train/methods/methods.h"

namespace lyap {
namespace {

// Coarse grids so the whole loop runs in seconds.
TrainerOptions Coarse(const SystemEntry& entry) {
  TrainerOptions o = SystemTrainerOptions(entry, entry.DefaultProblem());
  o.sos.network.hidden = {16, 16};
  o.sos.network.output_dim = 8;
  o.learn_spacing *= 2.5;
  o.check_spacing *= 2.5;
  o.verify_spacing *= 10;
  o.sos.grow_epochs = 30;
  return o;
}

// The same with the Riccati prior (shape_target lqr_volume) instead of a designed one: for the
// tests of the trainer's mechanics beyond two states, where the clf_volume design of hcw's
// default (docs/training.md) would add 20-90 s a test here and is not what they test.
TrainerOptions CoarseRiccatiPrior(const SystemEntry& entry) {
  TrainerOptions o = Coarse(entry);
  SetTrainerOption(o, "shape_target", "lqr_volume");
  return o;
}

// Small sampled training and check sets beyond two states.
void UseFewPoints(TrainerOptions& o) {
  o.learn_points = 4096;
  o.check_points = 20000;
  o.verify_points = 100000;
}

TEST(TrainerTest, ShortTrainingEndsCertified) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  for (const std::string name : {"pendulum", "path_following"}) {
    const Problem p = Problem::Default(registry.Create(name, {}));
    const TrainResult r = Trainer(Coarse(registry.Find(name))).Train(p);
    EXPECT_TRUE(r.certified) << name << ": " << r.stop_reason;
    EXPECT_TRUE(r.certificate.verified);
    EXPECT_EQ(r.certificate.violations, 0);
    EXPECT_GT(r.certificate.roa_area, 0.0);
    EXPECT_GT(r.epochs, 0);
    ASSERT_FALSE(r.history.empty());
    // The returned model really is the certified one: re-verify it independently.
    GridVerifierOptions vo;
    vo.spacing = Coarse(registry.Find(name)).verify_spacing;
    const GridVerificationSummary again = GridVerifier(vo).Verify(r.model.closed_loop());
    EXPECT_TRUE(again.verified);
    EXPECT_EQ(again.rho, r.certificate.rho);
  }
}

// Beyond two states the trainer learns on Halton points and checks without a grid; a second
// opinion (TrainerOptions::accept) that refuses every model leaves nothing certified, and
// its counterexamples join the training set.
TEST(TrainerTest, SampledTrainingIn4DAndTheSecondOpinionGate) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("hcw", {}));
  TrainerOptions o = CoarseRiccatiPrior(registry.Find("hcw"));
  UseFewPoints(o);
  o.sos.max_epochs = 40;
  o.sos.grow_epochs = 10;
  o.max_seconds = 60;
  EXPECT_FALSE(UsesGrids(o, 4));
  EXPECT_TRUE(UsesGrids(o, 2));
  EXPECT_EQ(TrainingPoints(o, p.domain).cols(), 4096);
  const GridVerifierOptions dense = CheckOptions(o, 4, CheckLevel::kDense);
  EXPECT_EQ(dense.spacing, 0.0);
  EXPECT_EQ(dense.random_points, 100000);
  EXPECT_GT(dense.boundary_points, 0);
  const TrainResult r = Trainer(o).Train(p);
  ASSERT_TRUE(r.certified) << r.stop_reason;
  EXPECT_EQ(r.certificate.verifier, "sampled");
  EXPECT_TRUE(r.certificate.verified);
  EXPECT_GT(r.certificate.roa_fraction, 0.0);
  EXPECT_EQ(r.refuted_models, 0);

  int asked = 0;
  o.accept = [&](const Model& model, const GridVerificationSummary& d, Mat* refuting) {
    ++asked;
    EXPECT_GT(d.rho, 0.0);
    EXPECT_EQ(model.problem.n(), 4);
    *refuting = Mat::Zero(4, 3);  // three "counterexamples" at (0.5, 0, 0, 0): they join S
    refuting->row(0).setConstant(0.5);
    return false;
  };
  const TrainResult refused = Trainer(o).Train(p);
  EXPECT_FALSE(refused.certified);
  EXPECT_GT(asked, 0);
  EXPECT_EQ(refused.refuted_models, asked);
}

// The final check (TrainerOptions::prove): a model it refuses is never returned as
// certified; refusing all but the phase-1 model returns that one; refusing every model
// leaves nothing certified, whatever the grid says.
TEST(TrainerTest, AModelTheFinalCheckRefusesIsNeverReturnedAsCertified) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("pendulum", {}));
  TrainerOptions o = Coarse(registry.Find("pendulum"));
  const TrainResult free_run = Trainer(o).Train(p);
  ASSERT_TRUE(free_run.certified);
  int first_epoch = -1;
  for (const EpochRecord& e : free_run.history)
    if (e.phase == TrainingPhase::kGrow) {
      first_epoch = e.epoch;  // the phase-1 model's check starts phase 2
      break;
    }
  ASSERT_GE(first_epoch, 0);
  ASSERT_GT(free_run.certified_epoch, first_epoch) << "the run must have grown the ROA";

  std::vector<double> asked_rho;
  o.prove = [&](const Model&, GridVerificationSummary& d, const TrainerOptions::LowerLevel&) {
    asked_rho.push_back(d.rho);
    return false;
  };
  const TrainResult none = Trainer(o).Train(p);
  EXPECT_FALSE(none.certified);
  EXPECT_TRUE(none.certificate.verified);  // the grid passed: the refusal is what counts
  EXPECT_EQ(none.unproven_models, static_cast<int>(asked_rho.size()));
  EXPECT_GE(none.unproven_models, 2);  // a grown candidate, then the phase-1 model

  // Runs are deterministic: the same models are asked in the same order, the phase-1 model
  // last. Accepting only that one returns it.
  size_t call = 0;
  o.prove = [&](const Model&, GridVerificationSummary&, const TrainerOptions::LowerLevel&) {
    return ++call == asked_rho.size();
  };
  const TrainResult fallback = Trainer(o).Train(p);
  EXPECT_TRUE(fallback.certified);
  EXPECT_EQ(fallback.certificate.rho, asked_rho.back());
  EXPECT_EQ(fallback.certified_epoch, first_epoch);
  EXPECT_EQ(fallback.unproven_models, none.unproven_models - 1);
  EXPECT_LT(fallback.certificate.roa_area, free_run.certificate.roa_area);
}

// A returned model the trainer did not certify (the paper's criterion never held: ours-t with
// the paper's k = 6 on the pendulum, a few epochs) may still carry a grid ROA claim; the final
// check is asked about it once, and a refusal is counted, so TrainAndCertify withdraws it.
TEST(TrainerTest, AnUncertifiedModelsGridClaimGoesToTheFinalCheck) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("pendulum", {}));
  TrainerOptions o = Coarse(registry.Find("pendulum"));
  SetTrainerOption(o, "controller", "tanh_lqr");
  SetTrainerOption(o, "k", "6");
  // 60 epochs: after 30 the final check's random points refute the grid's claim (a violation
  // at V = 3e-4), and nothing is left for the final check to be asked about.
  SetTrainerOption(o, "max_epochs", "60");
  int asked = 0;
  double last_rho = 0.0;
  o.prove = [&](const Model&, GridVerificationSummary& d, const TrainerOptions::LowerLevel&) {
    ++asked;
    last_rho = d.rho;
    return false;
  };
  const TrainResult r = Trainer(o).Train(p);
  ASSERT_FALSE(r.certified);
  ASSERT_TRUE(r.certificate.verified_outside_ball) << "the case needs a grid claim";
  EXPECT_GE(asked, 1);
  EXPECT_EQ(r.unproven_models, asked);  // each model asked once, the returned one last
  EXPECT_EQ(last_rho, r.certificate.rho);
  o.prove = [&](const Model&, GridVerificationSummary&, const TrainerOptions::LowerLevel&) {
    return true;
  };
  EXPECT_EQ(Trainer(o).Train(p).unproven_models, 0);
}

// With prior_weight w the first model's V is the prior (w / eta2) ||H ds||^2 plus the same
// random network with its output layer at prior_network_scale: the network's part is exactly
// scale^2 of the plain model's (phi - phi* is linear in the output layer). hcw, two inputs.
TEST(TrainerTest, InitialModelStartsFromTheQuadraticPrior) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("hcw", {}));
  TrainerOptions plain = CoarseRiccatiPrior(registry.Find("hcw"));
  plain.sos.prior_weight = 0.0;
  plain.sos.network.k = 0.0;
  TrainerOptions with = plain;
  with.sos.prior_weight = 1.5;
  with.sos.loss.eta2 = 0.5;
  with.sos.prior_network_scale = 0.2;
  const Model a = Trainer(plain).InitialModel(p), b = Trainer(with).InitialModel(p);
  const Mat H = ShapeTargetFactor(with.sos.loss.shape_target, p);
  std::mt19937_64 rng(4);
  Mat S(4, 20);
  for (int c = 0; c < S.cols(); ++c) S.col(c) = testing::RandomPoint(p.domain, rng);
  Vec Va(20), Vb(20);
  Mat G(4, 20);
  auto wa = a.clf->CreateWorkspace(20), wb = b.clf->CreateWorkspace(20);
  a.clf->Evaluate(S, Va, G, *wa);
  b.clf->Evaluate(S, Vb, G, *wb);
  for (int c = 0; c < S.cols(); ++c) {
    const double prior = 3.0 * (H * (S.col(c) - p.s_star)).squaredNorm();
    EXPECT_NEAR(Vb[c], prior + 0.04 * Va[c], 1e-10 * (1.0 + Vb[c])) << "point " << c;
  }
  // eta2 = 0 cannot scale a prior.
  with.sos.loss.eta2 = 0.0;
  EXPECT_THROW(with.Validate(), InputError);
}

// With prior_power the first model's prior is the block-power design (two double integrators,
// two inputs: one block each), V is its quadratic part plus its powers, and the shaping target
// follows it: at prior_weight 1 the prior alone fits it exactly (shape term 0), the network
// does not.
TEST(TrainerTest, BlockPowerPriorIsTheShapingTarget) {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = 1.0;
  const Problem p = Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 1.0));
  TrainerOptions o;
  o.sos.network.hidden = {8};
  o.sos.network.output_dim = 4;
  o.sos.network.k = 0.0;
  o.sos.q1 = 0.5;
  o.sos.loss.shape_target = "lqr";
  o.sos.prior_weight = 1.0;
  o.sos.loss.eta2 = 0.5;
  o.sos.prior_power = 4;
  o.verify_points =
      200000;  // the design's checks: a tenth of it (the relations below hold for any)
  Mat H;
  BlockPowersDesign design;
  const Model model = Trainer(o).InitialModel(p, &H, &design);
  ASSERT_FALSE(design.forms.empty());
  const auto& clf = dynamic_cast<const SosClf&>(*model.clf);
  ASSERT_NE(clf.prior_powers(), nullptr);
  EXPECT_EQ(clf.prior_powers()->power(), 4);
  EXPECT_LT((clf.prior() - design.P).norm(), 1e-12 * design.P.norm());
  EXPECT_LT((H.transpose() * H - 0.5 * design.P).norm(), 1e-10 * design.P.norm());
  SosClf alone = clf;
  alone.ScaleOutputLayer(0.0);
  std::mt19937_64 rng(6);
  Mat S(4, 64);
  for (int c = 0; c < S.cols(); ++c) S.col(c) = testing::RandomPoint(p.domain, rng);
  for (int c = 0; c < 5; ++c) {
    const Vec ds = S.col(c) - p.s_star;
    double expected = ds.dot(design.P * ds);
    for (const Mat& P : design.forms) expected += 10.0 * std::pow(ds.dot(P * ds), 4);
    EXPECT_NEAR(testing::EvaluateV(alone, S.col(c)), expected, 1e-12 * (1.0 + expected));
  }
  ClfLossOptions l = o.sos.loss;
  l.shape_factor = H;
  l.shape_powers_scale = o.sos.loss.eta2 / o.sos.prior_weight;
  l.shaping = true;
  const ClfLoss loss(l, p);
  EXPECT_LT(loss.Evaluate(alone, *model.controller, S, nullptr).shape, 1e-20);
  EXPECT_GT(loss.Evaluate(clf, *model.controller, S, nullptr).shape, 1e-8);
  // Without the powers in the target, the prior alone would not fit it.
  l.shape_powers_scale = 0.0;
  EXPECT_GT(ClfLoss(l, p).Evaluate(alone, *model.controller, S, nullptr).shape, 1e-3);
  // The option needs a fixed prior.
  o.sos.train_prior = true;
  EXPECT_THROW(o.Validate(), InputError);
  o.sos.train_prior = false;
  o.sos.prior_weight = 0.0;
  EXPECT_THROW(o.Validate(), InputError);
  o.sos.prior_weight = 1.0;
  o.sos.prior_power = 1;
  EXPECT_THROW(o.Validate(), InputError);
}

// With a prior the prior alone (phi's output layer zero) is checked before epoch 0 and is a
// candidate: when the epochs only spoil V (a learning rate of 3 on hcw), it is the model
// returned, flagged as such, with a constant network; without the option it is not.
TEST(TrainerTest, ThePriorAloneIsACandidate) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("hcw", {}));
  TrainerOptions o = CoarseRiccatiPrior(registry.Find("hcw"));
  UseFewPoints(o);
  o.lr = 3.0;
  o.sos.max_epochs = 4;
  o.sos.grow_epochs = 4;
  const TrainResult r = Trainer(o).Train(p);
  ASSERT_TRUE(r.certified) << r.stop_reason;
  EXPECT_TRUE(r.prior_alone);
  EXPECT_EQ(r.certified_epoch, 0);
  const SosClf& clf = static_cast<const SosClf&>(*r.model.clf);
  EXPECT_TRUE(clf.network_constant());
  // V is the prior's quadratic form alone (hcw's k is 0.1: the log term stays).
  const Mat& P = clf.prior();
  const Vec ds = Vec::Constant(4, 0.3);
  const double sigma = ds.sum();
  EXPECT_NEAR(testing::EvaluateV(clf, p.s_star + ds),
              ds.dot(P * ds) + clf.k() * std::log1p(sigma * sigma), 1e-12);
  o.sos.prior_candidate = false;
  const TrainResult without = Trainer(o).Train(p);
  EXPECT_FALSE(without.prior_alone);
}

TEST(TrainerTest, DeterministicForASeed) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("pendulum", {{"m", 1.2}}));
  TrainerOptions o = Coarse(registry.Find("pendulum"));
  o.sos.grow_epochs = 10;
  const TrainResult a = Trainer(o).Train(p), b = Trainer(o).Train(p);
  const auto& ca = static_cast<const SosClf&>(*a.model.clf);
  const auto& cb = static_cast<const SosClf&>(*b.model.clf);
  EXPECT_EQ((ca.parameters() - cb.parameters()).norm(), 0.0);
  EXPECT_EQ(a.epochs, b.epochs);
  o.seed = 11;
  const TrainResult c = Trainer(o).Train(p);
  EXPECT_GT((static_cast<const SosClf&>(*c.model.clf).parameters() - ca.parameters()).norm(), 0.0);
}

// grow_risk_factor weighs phase 2's Lyapunov risk and nothing else: the two runs agree up to
// phase 2, whose first step (on the same phase-1 model) sees the risk times the factor.
TEST(TrainerTest, GrowRiskFactorScalesOnlyPhaseTwosRisk) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("pendulum", {}));
  TrainerOptions o = Coarse(registry.Find("pendulum"));
  o.sos.grow_epochs = 1;
  o.sos.loss.margin_b = 5.0;  // a risk that is not zero on the phase-1 model
  const TrainResult one = Trainer(o).Train(p);
  o.sos.grow_risk_factor = 3.0;
  const TrainResult three = Trainer(o).Train(p);
  auto first_grow_step = [](const TrainResult& r) {
    for (const EpochRecord& e : r.history)
      if (e.phase == TrainingPhase::kGrow && e.stepped) return e.loss;
    return LossTerms{};
  };
  const LossTerms a = first_grow_step(one), b = first_grow_step(three);
  ASSERT_GT(a.lyapunov, 0.0);
  EXPECT_NEAR(b.lyapunov, 3.0 * a.lyapunov, 1e-12 * b.lyapunov);
  EXPECT_EQ(b.clip, a.clip);
  EXPECT_EQ(b.roa, a.roa);
  ASSERT_EQ(one.history.size(), three.history.size());
  for (size_t i = 0; i < one.history.size(); ++i) {
    if (one.history[i].phase == TrainingPhase::kFind && one.history[i].stepped) {
      EXPECT_EQ(one.history[i].loss.lyapunov, three.history[i].loss.lyapunov) << "phase 1, " << i;
    }
  }
  o.sos.grow_risk_factor = 0.0;
  EXPECT_THROW(Trainer{o}, InputError);
}

// Points moved onto the switching surface c = g^T grad V = 0 of a CLF with a quadratic prior,
// two inputs (hcw): each returned point has c = 0 to the tolerance, lies in Omega, and most
// starts converge.
TEST(TrainerTest, SwitchingSurfacePointsHaveZeroSwitchingFunction) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("hcw", {}));
  TrainerOptions o = CoarseRiccatiPrior(registry.Find("hcw"));
  const Model model = Trainer(o).InitialModel(p);
  const ClosedLoop loop = model.closed_loop();
  std::mt19937_64 rng(3);
  Mat starts(4, 200);
  for (int c = 0; c < starts.cols(); ++c) starts.col(c) = testing::RandomPoint(p.domain, rng);
  const Mat on = SwitchingSurfacePoints(loop, starts, p.domain);
  EXPECT_GT(on.cols(), 100);
  ClosedLoop::SwitchingTerms t;
  for (int c = 0; c < on.cols(); ++c) {
    loop.EvaluateSwitching(on.col(c).data(), t);
    EXPECT_LE(t.c.cwiseAbs().maxCoeff(), 1e-9 * (1.0 + t.grad_V.cwiseAbs().maxCoeff()));
    EXPECT_TRUE(p.domain.Contains(Vec(on.col(c))));
    // There the input cannot act on V: V' = a whatever u.
    PointTerms pt;
    loop.EvaluatePoint(on.col(c).data(), t.grad_V.data(), pt);
    EXPECT_NEAR(pt.V_dot, pt.a, 1e-6 * (1.0 + std::abs(pt.a)));
  }
  // The Jacobian is exact: against central differences of c.
  const Vec s = on.col(0);
  loop.EvaluateSwitching(s.data(), t);
  const Mat J = t.dc_ds;
  for (int j = 0; j < 4; ++j) {
    Vec plus = s, minus = s;
    plus[j] += 1e-6;
    minus[j] -= 1e-6;
    loop.EvaluateSwitching(plus.data(), t);
    const Vec cp = t.c;
    loop.EvaluateSwitching(minus.data(), t);
    EXPECT_LT(((cp - t.c) / 2e-6 - J.col(j)).norm(), 1e-5 * (1.0 + J.col(j).norm())) << j;
  }
}

// grow_from_best: where phase 1 stops at max_epochs without the paper's criterion (cartpole),
// phase 2 starts from the best checked model, with the prior trained, the risk restricted,
// and points drawn inside the set and on the switching surface; its start stays the
// fallback, so the run is certified; grow_gate's refusals keep refused models from becoming
// candidates.
TEST(TrainerTest, GrowFromBestGrowsTheBestCheckedModel) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("cartpole", {}));
  TrainerOptions o = Coarse(registry.Find("cartpole"));
  UseFewPoints(o);
  // The tilted Riccati prior leaves phase 2 room to grow; cartpole's default prior (clf_volume)
  // is a design that the growth has not beaten (docs/training.md).
  o.sos.loss.shape_target = "lqr_volume_tilted";
  o.sos.max_epochs = 0;
  o.sos.grow_from_best = true;
  o.sos.train_prior = true;
  o.sos.roa_objective = "soft_area";
  o.sos.network.k = 0.0;
  o.sos.grow_risk_level = 1.2;
  o.sos.grow_switching_points = 256;
  o.sos.grow_set_points = 512;
  o.sos.grow_counterexample_copies = 4;
  o.sos.grow_verify_every = 1;
  o.sos.grow_epochs = 20;
  o.sos.patience = 20;
  o.sos.grow_lr = 3e-3;
  o.sos.grow_risk_factor = 1000.0;
  o.sos.grow_gate = true;
  o.accept = [&](const Model&, const GridVerificationSummary& d, Mat* refuting) {
    EXPECT_GT(d.rho_outside_ball, 0.0);
    refuting->resize(4, 0);
    return true;
  };
  const Model start = Trainer(o).InitialModel(p);
  const TrainResult r = Trainer(o).Train(p);
  ASSERT_FALSE(r.history.empty());
  EXPECT_EQ(r.history.front().phase, TrainingPhase::kGrow);
  EXPECT_EQ(r.paper_criterion_epoch, -1);
  ASSERT_TRUE(r.certified) << r.stop_reason;
  // The returned model is the start itself (its exact parameters) or a grown one whose prior
  // moved.
  const auto& trained = static_cast<const SosClf&>(*r.model.clf);
  const auto& initial = static_cast<const SosClf&>(*start.clf);
  if (r.certified_epoch == 0) {
    SosClf alone = initial;  // the prior alone (a candidate before epoch 0), or the start
    if (r.prior_alone) alone.ScaleOutputLayer(0.0);
    EXPECT_EQ((trained.parameters() - alone.parameters()).norm(), 0.0);
  } else {
    EXPECT_GT((trained.prior() - initial.prior()).norm(), 0.0);
  }
  // Phase 2 found better checked models (so the gate was asked about them) ...
  const double start_area = r.history.front().best_area;
  ASSERT_GT(r.history.back().best_area, start_area);
  // ... and a gate that refuses every model keeps them all from becoming candidates: the best
  // stays the start's and nothing is certified (the start is refused at the end too).
  int refusals = 0;
  o.accept = [&](const Model&, const GridVerificationSummary&, Mat* refuting) {
    ++refusals;
    refuting->resize(4, 0);
    return false;
  };
  const TrainResult refused = Trainer(o).Train(p);
  for (const EpochRecord& e : refused.history) EXPECT_EQ(e.best_area, start_area) << e.epoch;
  EXPECT_FALSE(refused.certified);
  EXPECT_GE(refusals, 2);  // at least one in the loop, and the start's at the end
  EXPECT_EQ(refused.refuted_models, refusals);
  // The points drawn in the set (and the surface points, counterexamples) joined the learn
  // set S at every phase-2 check.
  for (const EpochRecord& e : r.history)
    if (e.checked) {
      EXPECT_GE(e.train_points, o.learn_points + 512) << "epoch " << e.epoch;
    }
  // Without a prior a trainable one is refused.
  o.sos.prior_weight = 0.0;
  EXPECT_THROW(Trainer(o).Train(p), InputError);
}

// At a plateau phase 2 restarts from its best checked model (grow_restarts): the run is the
// one without restarts up to that plateau, then goes on, and the model it returns is
// certified with at least that run's ROA.
TEST(TrainerTest, GrowthRestartsFromItsBestModelAtAPlateau) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p =
      Problem::Default(registry.Create("path_following", {{"kappa", 1.2}, {"v", 1.5}}));
  TrainerOptions o = Coarse(registry.Find("path_following"));
  o.sos.patience = 2;
  o.sos.grow_epochs = 200;
  o.sos.grow_restarts = 0;
  const TrainResult once = Trainer(o).Train(p);
  ASSERT_EQ(once.stop_reason, "ROA plateau");
  ASSERT_TRUE(once.certified);
  EXPECT_EQ(once.grow_restarts, 0);
  o.sos.grow_restarts = -1;  // auto: 2 with grids
  const TrainResult again = Trainer(o).Train(p);
  EXPECT_GE(again.grow_restarts, 1);
  EXPECT_LE(again.grow_restarts, 2);
  ASSERT_GT(again.history.size(), once.history.size());
  // The last record of `once` is its stop; the restarted run stepped on from there.
  for (size_t i = 0; i + 1 < once.history.size(); ++i) {
    EXPECT_EQ(again.history[i].loss.total, once.history[i].loss.total) << "epoch " << i;
    EXPECT_EQ(again.history[i].check_area, once.history[i].check_area) << "epoch " << i;
  }
  EXPECT_TRUE(again.history[once.history.size() - 1].stepped);
  ASSERT_TRUE(again.certified);
  EXPECT_GE(again.certificate.roa_area, once.certificate.roa_area);
  o.sos.grow_restart_lr_factor = 0.0;
  EXPECT_THROW(Trainer{o}, InputError);
  o.sos.grow_restart_lr_factor = 0.5;
  o.sos.grow_restarts = -2;
  EXPECT_THROW(Trainer{o}, InputError);
}

// Minibatches: several Adam steps per epoch, loss terms averaged over the batches.
TEST(TrainerTest, MinibatchesTrainAndAreDeterministic) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem p = Problem::Default(registry.Create("path_following", {}));
  TrainerOptions o = Coarse(registry.Find("path_following"));
  o.sos.batch_size = 1000;
  o.sos.grow_epochs = 10;
  const TrainResult a = Trainer(o).Train(p), b = Trainer(o).Train(p);
  EXPECT_TRUE(a.certified) << a.stop_reason;
  ASSERT_FALSE(a.history.empty());
  EXPECT_GT(a.history.front().loss.total, 0.0);
  EXPECT_EQ(a.history.front().loss.total, b.history.front().loss.total);
  EXPECT_EQ((static_cast<const SosClf&>(*a.model.clf).parameters() -
             static_cast<const SosClf&>(*b.model.clf).parameters())
                .norm(),
            0.0);
}

TEST(TrainerTest, OptionsAreValidated) {
  TrainerOptions o;
  EXPECT_THROW(SetTrainerOption(o, "learning_rate", "0.1"), InputError);
  EXPECT_THROW(SetTrainerOption(o, "lr", "fast"), InputError);
  EXPECT_THROW(SetTrainerOption(o, "lr", "nan"), InputError);
  EXPECT_THROW(SetTrainerOption(o, "max_epochs", "2.5"), InputError);
  SetTrainerOption(o, "lr", "-1");
  EXPECT_THROW(Trainer{o}, InputError);
  SetTrainerOption(o, "lr", "0.01");
  SetTrainerOption(o, "hidden", "8,4,2");
  EXPECT_EQ(o.sos.network.hidden, (std::vector<int>{8, 4, 2}));
  EXPECT_NO_THROW(Trainer{o});
  // The clf_volume design's margins reach the loss options and are checked.
  SetTrainerOption(o, "clf_volume_margin", "0.003");
  SetTrainerOption(o, "clf_volume_switching_margin", "0.03");
  SetTrainerOption(o, "clf_volume_floor", "1");
  EXPECT_EQ(o.sos.loss.clf_volume_margins.decrease, 0.003);
  EXPECT_EQ(o.sos.loss.clf_volume_margins.switching, 0.03);
  EXPECT_EQ(o.sos.loss.clf_volume_margins.floor, 1.0);
  EXPECT_NO_THROW(Trainer{o});
  SetTrainerOption(o, "clf_volume_floor", "1.5");
  EXPECT_THROW(Trainer{o}, InputError);
  SetTrainerOption(o, "clf_volume_floor", "0.5");
  SetTrainerOption(o, "clf_volume_margin", "-1e-3");
  EXPECT_THROW(Trainer{o}, InputError);
}

}  // namespace
}  // namespace lyap
