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

TEST(TrainAndCertifyTest, BadOptionsFailBeforeTraining) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const Problem problem = Problem::Default(registry.Create("pendulum", {}));
  TrainerOptions options;
  options.verify_spacing = -1.0;
  EXPECT_THROW(TrainAndCertify(problem, FindMethod("ours"), options), InputError);
}

}  // namespace
}  // namespace lyap
