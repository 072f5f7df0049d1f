// The main job as a library call (train/train_and_certify.h): what `lyap train` writes, from
// the library, without the command line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "core/io/model_io.h"
#include "core/systems/learned_system.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/train_and_certify.h"

namespace lyap {
namespace {

// The LQR baseline trains nothing, so the pipeline's joints are what is tested: the grid's
// certificate of the returned model, its sound proof at the grid's level, and the files.
TEST(TrainAndCertifyTest, CertifiesProvesAndWritesTheOutputs) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("pendulum", {}));
  const MethodEntry& lqr = FindMethod("lqr");
  TrainerOptions options = MethodTrainerOptions(registry.Find("pendulum"), lqr);
  options.verify_spacing = 0.02;
  options.random_points = 1000;
  const TrainAndCertifyResult r = TrainAndCertify(problem, lqr, options);

  ASSERT_TRUE(r.training.certified);
  EXPECT_EQ(r.certificate.at("method"), "lqr");
  EXPECT_EQ(r.certificate.at("verified"), r.training.certificate.verified);
  EXPECT_EQ(r.certificate.at("rho").get<double>(), r.training.certificate.rho);
  EXPECT_EQ(r.certificate.at("training").at("certified"), true);
  ASSERT_TRUE(r.sound.has_value()) << r.sound_not_applicable;
  EXPECT_EQ(r.sound->verdict, SoundVerdict::kAsymptoticStability) << r.sound->statement;
  // The sound level never exceeds the grid's claim it was asked to prove.
  EXPECT_LE(r.sound->rho, r.training.certificate.rho);
  EXPECT_NE(TrainingReportText(r).find("sound verifier: "), std::string::npos);

  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("lyap_tac_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  WriteTrainingOutputs(r, dir);
  for (const char* f : {"model.json", "certificate.json", "history.csv", "sound_certificate.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  const Model back = LoadModel(dir / "model.json", registry);
  EXPECT_EQ(back.method, "lqr");
  EXPECT_EQ(back.controller->kind(), "lqr");
  std::filesystem::remove_all(dir);

  // Without the sound check nothing of it is reported or written.
  TrainAndCertifyOptions no_sound;
  no_sound.sound = false;
  const TrainAndCertifyResult plain = TrainAndCertify(problem, lqr, options, no_sound);
  EXPECT_FALSE(plain.sound.has_value());
  EXPECT_EQ(TrainingReportText(plain).find("sound verifier"), std::string::npos);
}

// ours on path following, shortened: a small network, coarse training and check grids, a
// dense grid of 0.005 and a short phase 2.
TrainerOptions ShortPathFollowing(const SystemRegistry& registry, double learn_spacing,
                                  double check_spacing, int grow_epochs) {
  TrainerOptions options =
      MethodTrainerOptions(registry.Find("path_following"), FindMethod("ours"));
  options.sos.network.hidden = {16, 16};
  options.sos.network.output_dim = 8;
  options.learn_spacing = learn_spacing;
  options.check_spacing = check_spacing;
  options.verify_spacing = 0.005;
  options.random_points = 1000;
  options.sos.grow_epochs = grow_epochs;
  return options;
}

// The SOS trainer on a grid returns only a model whose dense-grid level the sound verifier
// proves, and the proof reported is that model's, at that level.
TEST(TrainAndCertifyTest, TheReturnedModelsLevelIsSoundlyProven) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("path_following", {}));
  const MethodEntry& ours = FindMethod("ours");
  const TrainerOptions options = ShortPathFollowing(registry, 0.02, 0.01, 40);
  const TrainAndCertifyResult r = TrainAndCertify(problem, ours, options);
  ASSERT_TRUE(r.training.certified) << r.training.stop_reason;
  ASSERT_TRUE(r.verified);
  ASSERT_TRUE(r.sound.has_value()) << r.sound_not_applicable;
  EXPECT_EQ(r.sound->verdict, SoundVerdict::kAsymptoticStability) << r.sound->statement;
  EXPECT_EQ(r.sound->rho, r.training.certificate.rho);
  // The level asked for: the grid's, or just above the proven one when the proof came within
  // its shortfall of it and the certificate was lowered to what it proved.
  EXPECT_GE(r.sound_options.rho, r.training.certificate.rho);
  EXPECT_GE(r.training.certificate.rho, 0.99 * r.sound_options.rho);
  // The proof holds for the returned model: replayed from scratch it is proven again.
  SoundCertificateOptions again = r.sound_options;
  again.boxes.cancel = nullptr;
  const SoundCertificate replay = CertifySound(r.training.model.closed_loop(), again);
  EXPECT_TRUE(replay.proven) << replay.statement;
  EXPECT_EQ(replay.rho, r.sound->rho);
}

// Two states and two inputs, on the grid path (the dense grid, the contour area, the sound
// verifier's structured bound for m inputs): the unstable s' = [1 0.5; 1 0.5] s + u, |u_i| <= 1,
// on [-1, 1]^2. The returned model is certified, its level proven, and its controller keeps
// both inputs in their bounds with u(s*) = u*.
TEST(TrainAndCertifyTest, TwoInputsOnTheGrid) {
  Mat A(2, 2);
  A << 1.0, 0.5, 1.0, 0.5;
  const Problem problem =
      Problem::Default(std::make_shared<testing::LinearSystem>(A, Mat::Identity(2, 2), 1.0, 1.0));
  SystemEntry entry;
  entry.name = "linear";
  entry.training_defaults = {{"q1", "0.25"}};
  TrainerOptions options = MethodTrainerOptions(entry, FindMethod("ours"), problem);
  options.sos.network.hidden = {16, 16};
  options.sos.network.output_dim = 8;
  options.learn_spacing = 0.04;
  options.check_spacing = 0.02;
  options.verify_spacing = 0.005;
  options.random_points = 1000;
  options.sos.grow_epochs = 40;
  const TrainAndCertifyResult r = TrainAndCertify(problem, FindMethod("ours"), options);
  ASSERT_TRUE(r.verified) << r.training.stop_reason;
  EXPECT_GT(r.training.certificate.roa_area, 0.05 * problem.domain.Volume());
  ASSERT_TRUE(r.sound.has_value()) << r.sound_not_applicable;
  EXPECT_EQ(r.sound->verdict, SoundVerdict::kAsymptoticStability) << r.sound->statement;
  EXPECT_EQ(r.sound->rho, r.training.certificate.rho);

  const Model& model = r.training.model;
  ASSERT_EQ(model.controller->input_dim(), 2);
  auto ws = model.closed_loop().CreateWorkspace(1);
  Vec s_dot(2), u(2);
  model.closed_loop().VectorField(problem.s_star.data(), s_dot.data(), u.data(), ws);
  EXPECT_EQ(u, problem.u_star);
  const Mat S = testing::RandomPoints(problem.domain, 2000, 5);
  for (long c = 0; c < S.cols(); ++c) {
    model.closed_loop().VectorField(S.col(c).data(), s_dot.data(), u.data(), ws);
    EXPECT_TRUE(problem.input_bounds.Contains(u)) << u.transpose();
  }
}

// Two attempts return the one of the two single runs (seeds S and S + 1000) with the larger
// certified region, with its own proof and seed, and keep both runs' epochs in the history.
TEST(TrainAndCertifyTest, TwoAttemptsReturnTheLargerOfTwoSingleRuns) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("path_following", {}));
  const MethodEntry& ours = FindMethod("ours");
  TrainerOptions options = ShortPathFollowing(registry, 0.04, 0.02, 30);
  EXPECT_EQ(options.attempts, 2);  // ours' path-following default (train/methods/methods.cc)
  options.seed = 12;
  TrainAndCertifyResult single[2];
  for (int a = 0; a < 2; ++a) {
    TrainerOptions o = options;
    o.attempts = 1;
    o.seed = options.seed + 1000 * a;  // docs/training.md, "Attempts"
    single[a] = TrainAndCertify(problem, ours, o);
    ASSERT_TRUE(single[a].verified) << a << ": " << single[a].training.stop_reason;
    EXPECT_EQ(single[a].training.attempts_run, 1);
  }
  const double area0 = single[0].training.certificate.roa_area;
  const double area1 = single[1].training.certificate.roa_area;
  // With seed 12 the second attempt certifies more (2.09 against 1.86 when written), so the
  // first attempt is not simply kept; another seed if training changes that.
  ASSERT_GT(area1, area0) << "choose a seed whose second attempt certifies more";
  const int larger = 1;

  const TrainAndCertifyResult r = TrainAndCertify(problem, ours, options);
  ASSERT_TRUE(r.verified);
  EXPECT_EQ(r.training.attempts_run, 2);
  EXPECT_EQ(r.training.attempt, larger);
  EXPECT_EQ(r.training.attempt_seed, options.seed + 1000 * larger);  // the documented rule
  EXPECT_EQ(r.training.certificate.roa_area, std::max(area0, area1));
  EXPECT_EQ(ModelHash(r.training.model), ModelHash(single[larger].training.model));
  EXPECT_EQ(r.certificate.at("seed").get<uint64_t>(), r.training.attempt_seed);
  EXPECT_EQ(r.certificate.at("training").at("attempt").get<int>(), larger);
  // The proof reported is the returned attempt's.
  ASSERT_TRUE(r.sound.has_value() && single[larger].sound.has_value());
  EXPECT_EQ(r.sound->rho, single[larger].sound->rho);
  EXPECT_EQ(r.sound->rho, r.training.certificate.rho);
  // Both runs' epochs, in order, on one clock.
  ASSERT_EQ(r.training.history.size(),
            single[0].training.history.size() + single[1].training.history.size());
  const size_t first = single[0].training.history.size();
  for (size_t i = 0; i < r.training.history.size(); ++i) {
    EXPECT_EQ(r.training.history[i].attempt, i < first ? 0 : 1) << i;
    if (i > 0) {
      EXPECT_GE(r.training.history[i].elapsed, r.training.history[i - 1].elapsed) << i;
    }
  }
  EXPECT_NE(TrainingReportText(r).find(StrCat("attempt ", larger + 1, " of 2")), std::string::npos);

  // A second attempt gets only what is left of max_seconds: none here.
  TrainerOptions short_run = options;
  short_run.max_seconds = 1e-3;
  EXPECT_EQ(TrainAndCertify(problem, ours, short_run).training.attempts_run, 1);
  short_run.attempts = 0;
  EXPECT_THROW(short_run.Validate(), InputError);
}

// Beyond two states (hcw: 4 states, 2 inputs) each attempt gets the sampled check and the
// refutation of its own. The LQR baseline trains nothing, so both attempts are the same model
// and the tie goes to the first.
TEST(TrainAndCertifyTest, AttemptsBeyondTwoStatesAreRefutedEachOnItsOwn) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("hcw", {}));
  ASSERT_EQ(problem.m(), 2);
  const MethodEntry& lqr = FindMethod("lqr");
  TrainerOptions options = MethodTrainerOptions(registry.Find("hcw"), lqr);
  options.verify_points = 100000;
  TrainAndCertifyOptions certify;
  certify.sound = false;
  certify.refute.simulations = 8;
  certify.refute.solver.grid_starts = 8;
  certify.refute.solver.random_starts = 8;
  const TrainAndCertifyResult one = TrainAndCertify(problem, lqr, options, certify);
  ASSERT_TRUE(one.verified) << one.refutation_text;
  options.attempts = 2;
  const TrainAndCertifyResult r = TrainAndCertify(problem, lqr, options, certify);
  EXPECT_EQ(r.training.attempts_run, 2);
  EXPECT_EQ(r.training.attempt, 0);
  EXPECT_TRUE(r.verified);
  EXPECT_EQ(r.certificate.at("verifier"), "sampled");
  ASSERT_TRUE(r.refutation.has_value());
  EXPECT_TRUE(r.refutation->survived());
  EXPECT_EQ(ModelHash(r.training.model), ModelHash(one.training.model));
  EXPECT_EQ(r.training.certificate.rho_outside_ball, one.training.certificate.rho_outside_ball);
  EXPECT_EQ(r.certificate.at("training").at("attempts_run").get<int>(), 2);
}

// Beyond two states a thin violation near the top of the returned set, which the sampled
// check and the solver's few starts miss, is found by the sound verifier: the level drops
// below its failed boxes and is proven there, instead of the claim being withdrawn. The bump
// system's LQR set is {0.5 (s1^2 + s2^2 + s3^2) + 0.414 s4^2 <= 0.41}; the bump of width 0.01
// sits at s1 = 0.85, V = 0.36, where V' > 0.
// The LQR baseline on the 4-D bump system with a bump at (s1, 0, 0, 0), its sampled check
// with `verify_points` uniform points, 8 simulations and no coverage.
TrainAndCertifyResult LqrOnABump(double s1, double width, double beta, int64_t verify_points,
                                 TrainAndCertifyOptions certify) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Vec bump_at = (Vec(4) << s1, 0.0, 0.0, 0.0).finished();
  const Problem problem =
      Problem::Default(std::make_shared<testing::BumpSystem>(bump_at, width, beta));
  const MethodEntry& lqr = FindMethod("lqr");
  TrainerOptions options = MethodTrainerOptions(registry.Find("hcw"), lqr);
  options.verify_points = verify_points;
  certify.refute.simulations = 8;
  certify.refute.coverage_starts = 0;
  return TrainAndCertify(problem, lqr, options, certify);
}

TEST(TrainAndCertifyTest, CounterexamplesNearTheTopOfTheSetLowerTheLevel) {
  TrainAndCertifyOptions certify;
  certify.sampled_prove_max_boxes = 4'000'000;  // the first proof stops there: test time
  certify.refute.solver.grid_starts = 8;
  certify.refute.solver.random_starts = 8;
  const TrainAndCertifyResult r = LqrOnABump(0.85, 0.01, 3.0, 100000, certify);
  const Vec bump_at = (Vec(4) << 0.85, 0.0, 0.0, 0.0).finished();
  const std::string report = TrainingReportText(r);
  ASSERT_TRUE(r.certificate.contains("level_lowered")) << report;
  EXPECT_NE(report.find("level lowered: the sound verifier found "), std::string::npos) << report;
  EXPECT_TRUE(r.verified) << report;
  ASSERT_TRUE(r.sound.has_value());
  // The decrease is proven on the lowered set (s* itself is not shown to be an exact
  // equilibrium here: the bump's interval exp leaves 4e-308 at s*, so "ultimate bound").
  EXPECT_TRUE(r.sound->decrease.proven) << r.sound->statement;
  EXPECT_EQ(r.sound->decrease.counterexamples, 0);
  const double rho = r.training.certificate.rho_outside_ball;
  EXPECT_LE(rho, r.sound->rho);
  const double v_bump = testing::EvaluateV(*r.training.model.clf, bump_at);
  EXPECT_LT(rho, v_bump);        // the bump is outside the set
  EXPECT_GT(rho, 0.5 * 0.41);    // and the set keeps more than half of the level
  EXPECT_GT(rho, 0.8 * v_bump);  // just below the bump, not far
  EXPECT_EQ(r.certificate.at("rho_outside_ball").get<double>(), rho);
  EXPECT_FALSE(r.certificate.contains("withdrawn"));
}

// The same without the sound check, with a wider bump (width 0.05, beta 20: V' > 0 within
// about 0.087 of its centre at s1 = 0.88) and a sample too small to see it: the final
// refutation's solver finds it, the level drops below the bottom of the bump's violating
// region that Ipopt finds from there (V = 0.5 (0.88 - 0.087)^2 = 0.315), and the refutation
// finds nothing below it.
TEST(TrainAndCertifyTest, RefutingStatesNearTheTopOfTheSetLowerTheLevel) {
  TrainAndCertifyOptions certify;
  certify.sound = false;
  const TrainAndCertifyResult r = LqrOnABump(0.88, 0.05, 20.0, 2000, certify);
  const std::string report = TrainingReportText(r);
  ASSERT_TRUE(r.certificate.contains("level_lowered")) << report;
  EXPECT_NE(report.find("level lowered: the refutation found "), std::string::npos) << report;
  EXPECT_TRUE(r.verified) << report;
  ASSERT_TRUE(r.refutation.has_value());
  EXPECT_FALSE(r.refutation->refuted());
  const double rho = r.training.certificate.rho_outside_ball;
  const double bottom = 0.5 * std::pow(0.88 - 0.05 * std::sqrt(std::log(20.0)), 2);
  EXPECT_LT(rho, bottom);
  EXPECT_GT(rho, 0.9 * bottom);
  EXPECT_EQ(r.certificate.at("rho_outside_ball").get<double>(), rho);
  EXPECT_EQ(r.certificate.at("refutation").at("rho").get<double>(), rho);
}

// The soft-area objective certifies, and proves, a larger ROA than the shaping growth on the
// same short, seeded run, on both built-in 2-D systems.
TEST(TrainAndCertifyTest, SoftAreaProvesALargerRegionThanShaping) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const MethodEntry& ours = FindMethod("ours");
  for (const std::string name : {"pendulum", "path_following"}) {
    const Problem problem = Problem::Default(registry.Create(name, {}));
    TrainerOptions options = MethodTrainerOptions(registry.Find(name), ours);
    options.sos.network.hidden = {16, 16};
    options.sos.network.output_dim = 8;
    // 4x coarser dense grid; at 10x it passes grown models whose level the proof refutes.
    options.verify_spacing *= 4;
    options.random_points = 10000;
    options.sos.grow_epochs = 100;
    double area[2] = {0.0, 0.0};
    for (int shaping = 0; shaping < 2; ++shaping) {
      TrainerOptions o = options;
      if (shaping) {
        o.sos.roa_objective = "shaping";
        o.sos.grow_lr = 1e-3;
      }
      const TrainAndCertifyResult r = TrainAndCertify(problem, ours, o);
      ASSERT_TRUE(r.verified) << name << " " << o.sos.roa_objective << ": "
                              << r.training.stop_reason;
      ASSERT_TRUE(r.sound.has_value() && r.sound->proven) << name << " " << o.sos.roa_objective;
      EXPECT_EQ(r.sound->rho, r.training.certificate.rho);
      area[shaping] = r.training.certificate.roa_area;
    }
    EXPECT_GT(area[0], 1.1 * area[1])
        << name << ": soft area " << area[0] << ", shaping " << area[1];
  }
}

// Learned dynamics: the method trains and is certified on the fitted model, and the same V
// and controller are checked on the true system; the reported true-system verdict is what an
// independent check of the true system gives.
TEST(TrainAndCertifyTest, LearnedDynamicsCertifiesOnTheModelAndReportsTheTrueSystem) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("path_following", {}));
  const MethodEntry& ours = FindMethod("ours");
  TrainerOptions options = MethodTrainerOptions(registry.Find("path_following"), ours);
  SetTrainerOption(options, "dynamics", "learned");
  options.dynamics_fit.hidden = {64};
  options.dynamics_fit.samples = 2048;
  options.dynamics_fit.iterations = 400;
  options.dynamics_fit.fine_iterations = 200;
  options.sos.network.hidden = {16, 16};
  options.sos.network.output_dim = 8;
  options.verify_spacing = 0.005;
  options.random_points = 1000;
  options.sos.grow_epochs = 40;
  const TrainAndCertifyResult r = TrainAndCertify(problem, ours, options);
  ASSERT_TRUE(r.dynamics_fit.has_value());
  EXPECT_LT(r.dynamics_fit->test_rms_error, 0.2);
  EXPECT_EQ(r.dynamics_fit->iterations, 600);
  // Trained and certified on the learned model.
  ASSERT_NE(dynamic_cast<const LearnedSystem*>(r.training.model.problem.system.get()), nullptr);
  ASSERT_TRUE(r.training.certified) << r.training.stop_reason;
  ASSERT_TRUE(r.verified);
  ASSERT_TRUE(r.sound.has_value() && r.sound->proven);
  const nlohmann::json& d = r.certificate.at("dynamics");
  EXPECT_EQ(d.at("kind"), "learned");
  EXPECT_EQ(d.at("margin_b").get<double>(), options.sos.loss.margin_b);
  EXPECT_GT(d.at("max_grad_v").get<double>(), 0.0);
  EXPECT_EQ(d.at("max_grad_v_region"), "{V <= rho}");
  // The true system's verdict, capped at the certified level, as an independent check of
  // the true system gives it.
  ASSERT_TRUE(r.true_system.has_value());
  const double claimed = r.training.certificate.rho_outside_ball;
  EXPECT_EQ(d.at("true_system").at("claimed_rho").get<double>(), claimed);
  EXPECT_LE(r.true_system->rho_outside_ball, claimed);
  Model on_true = r.training.model;
  on_true.problem.system = problem.system;
  GridVerifierOptions check = CheckOptions(options, 2, CheckLevel::kDense);
  check.max_rho = claimed;
  const GridVerificationSummary independent = GridVerifier(check).Verify(on_true.closed_loop());
  EXPECT_EQ(independent.rho_outside_ball, r.true_system->rho_outside_ball);
  EXPECT_EQ(independent.violations, r.true_system->violations);
  EXPECT_EQ(d.at("true_system").at("whole_claim_holds").get<bool>(),
            independent.rho_outside_ball >= claimed * (1 - 1e-12));
  if (r.true_system_sound) {
    EXPECT_LE(r.true_system_sound->rho, r.true_system->rho_outside_ball);
  }
  const std::string text = TrainingReportText(r);
  EXPECT_NE(text.find("dynamics: LEARNED"), std::string::npos) << text;
  EXPECT_NE(text.find("on the true system: "), std::string::npos) << text;
  // model.json keeps the learned model: read back, it evaluates as the one certified.
  const Model back = ModelFromJson(ModelToJson(r.training.model), registry);
  const auto* learned = dynamic_cast<const LearnedSystem*>(back.problem.system.get());
  ASSERT_NE(learned, nullptr);
  const double s[2] = {0.3, -0.4};
  double f1[2], g1[2], f2[2], g2[2];
  r.training.model.problem.system->Evaluate(s, f1, g1);
  back.problem.system->Evaluate(s, f2, g2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(f1[i], f2[i]);
    EXPECT_EQ(g1[i], g2[i]);
  }
  EXPECT_EQ(ModelHash(back), ModelHash(r.training.model));
  EXPECT_EQ(TrueSystem(back.problem.system)->name(), "path_following");
}

// ULC as its code runs it: on learned dynamics by default; a short run meets its own criterion
// (the disc) on the learned model, and the same criterion is stated for the true system.
TEST(TrainAndCertifyTest, UlcTrainsOnLearnedDynamicsAndStatesTheTrueSystemsCriterion) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("path_following", {}));
  const MethodEntry& ulc = FindMethod("ulc");
  TrainerOptions options = MethodTrainerOptions(registry.Find("path_following"), ulc);
  ASSERT_EQ(options.dynamics, "learned");
  options.dynamics_fit.hidden = {64};
  options.dynamics_fit.samples = 2048;
  options.dynamics_fit.iterations = 400;
  options.dynamics_fit.fine_iterations = 200;
  options.verify_spacing = 0.005;
  TrainAndCertifyOptions certify;
  certify.sound = false;
  const TrainAndCertifyResult r = TrainAndCertify(problem, ulc, options, certify);
  ASSERT_TRUE(r.dynamics_fit && r.true_system);
  EXPECT_TRUE(r.training.certificate.disc_verified) << r.training.stop_reason;
  EXPECT_GT(r.true_system->disc_outer_radius, 0.0);
  const nlohmann::json& d = r.certificate.at("dynamics");
  EXPECT_EQ(d.at("margin_b").get<double>(), options.nlc.loss.vdot_margin);
  EXPECT_EQ(d.at("true_system").at("disc_verified").get<bool>(), r.true_system->disc_verified);
  if (!(r.training.certificate.rho_outside_ball > 0.0)) {
    EXPECT_EQ(d.at("max_grad_v_region"), "the method's disc");
  }
  EXPECT_GT(d.at("max_grad_v").get<double>(), 0.0);
  EXPECT_NE(TrainingReportText(r).find("the method's own criterion (its disc)"), std::string::npos);
}

TEST(TrainAndCertifyTest, BadOptionsFailBeforeTraining) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("pendulum", {}));
  TrainerOptions options;
  options.verify_spacing = -1.0;
  EXPECT_THROW(TrainAndCertify(problem, FindMethod("ours"), options), InputError);
  TrainerOptions learned;
  EXPECT_THROW(SetTrainerOption(learned, "dynamics", "guessed"), InputError);
  learned.dynamics = "learned";
  learned.dynamics_fit.samples = 2;
  EXPECT_THROW(TrainAndCertify(problem, FindMethod("ours"), learned), InputError);
}

}  // namespace
}  // namespace lyap
