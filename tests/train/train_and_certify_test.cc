// The main job as a library call (train/train_and_certify.h): what `lyap train` writes, from
// the library, without the command line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "core/io/model_io.h"
#include "core/systems/system_registry.h"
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

// The SOS trainer on a grid returns only a model whose dense-grid level the sound verifier
// proves, and the proof reported is that model's, at that level.
TEST(TrainAndCertifyTest, TheReturnedModelsLevelIsSoundlyProven) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("path_following", {}));
  const MethodEntry& ours = FindMethod("ours");
  TrainerOptions options = MethodTrainerOptions(registry.Find("path_following"), ours);
  options.sos.network.hidden = {16, 16};
  options.sos.network.output_dim = 8;
  options.learn_spacing = 0.02;
  options.check_spacing = 0.01;
  options.verify_spacing = 0.005;
  options.random_points = 1000;
  options.sos.grow_epochs = 40;
  const TrainAndCertifyResult r = TrainAndCertify(problem, ours, options);
  ASSERT_TRUE(r.training.certified) << r.training.stop_reason;
  ASSERT_TRUE(r.verified);
  ASSERT_TRUE(r.sound.has_value()) << r.sound_not_applicable;
  EXPECT_EQ(r.sound->verdict, SoundVerdict::kAsymptoticStability) << r.sound->statement;
  EXPECT_EQ(r.sound->rho, r.training.certificate.rho);
  EXPECT_EQ(r.sound_options.rho, r.training.certificate.rho);
  // The proof holds for the returned model: replayed from scratch it is proven again.
  SoundCertificateOptions again = r.sound_options;
  again.boxes.cancel = nullptr;
  const SoundCertificate replay = CertifySound(r.training.model.closed_loop(), again);
  EXPECT_TRUE(replay.proven) << replay.statement;
  EXPECT_EQ(replay.rho, r.sound->rho);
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

TEST(TrainAndCertifyTest, BadOptionsFailBeforeTraining) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("pendulum", {}));
  TrainerOptions options;
  options.verify_spacing = -1.0;
  EXPECT_THROW(TrainAndCertify(problem, FindMethod("ours"), options), InputError);
}

}  // namespace
}  // namespace lyap
