// The training settings that follow from a problem's shape (train/methods/problem_defaults.h):
// what they are, that a system's own settings win, and that a new system beyond two states
// with no settings of its own trains to a large proven set with them.
#include <gtest/gtest.h>

#include <map>

#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "train/methods/problem_defaults.h"
#include "train/train_and_certify.h"

namespace lyap {
namespace {

std::map<std::string, std::string> AsMap(
    const std::vector<std::pair<std::string, std::string>>& settings) {
  std::map<std::string, std::string> map;
  for (const auto& [k, v] : settings) EXPECT_TRUE(map.emplace(k, v).second) << k << " twice";
  return map;
}

Problem Linear(int n, int m, double u_bound) {
  return Problem::Default(std::make_shared<testing::LinearSystem>(
      Mat::Identity(n, n), Mat::Identity(n, m), 1.0, u_bound));
}

TEST(ProblemDefaultsTest, Q1IsHalfTheSmallestRangeAroundUStarWhereTwoDoesNotFit) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  // The paper's systems keep the built-in q1 = 2 (|u| <= 20 and |u - 1| <= 5): nothing set.
  for (const std::string name : {"pendulum", "path_following"})
    EXPECT_TRUE(ProblemTrainingDefaults(Problem::Default(registry.Create(name, {}))).empty())
        << name;
  EXPECT_EQ(AsMap(ProblemTrainingDefaults(Linear(2, 2, 1.0))).at("q1"), "0.5");
  EXPECT_EQ(AsMap(ProblemTrainingDefaults(Linear(2, 2, 3.0))).at("q1"), "1.5");
  EXPECT_FALSE(AsMap(ProblemTrainingDefaults(Linear(2, 2, 4.0))).contains("q1"));
  // The smallest distance from u* over both inputs and both sides.
  Problem asymmetric = Linear(2, 2, 3.0);
  asymmetric.input_bounds.lo(1) = -0.4;
  EXPECT_EQ(AsMap(ProblemTrainingDefaults(asymmetric)).at("q1"), "0.2");
  // The quadrotor's hover u* = m g / 2 in [0, m g]: 2.38 / 2.
  const Problem quadrotor = Problem::Default(registry.Create("quadrotor2d", {}));
  EXPECT_NEAR(std::stod(AsMap(ProblemTrainingDefaults(quadrotor)).at("q1")),
              quadrotor.u_star(0) / 2, 1e-12);
}

TEST(ProblemDefaultsTest, BeyondTwoStatesStartFromTheDesignedPriorAndTheSystemsOwnWin) {
  const std::map<std::string, std::string> two = AsMap(ProblemTrainingDefaults(Linear(2, 2, 1)));
  EXPECT_FALSE(two.contains("shape_target"));
  for (int n : {3, 6}) {
    const std::map<std::string, std::string> s = AsMap(ProblemTrainingDefaults(Linear(n, 2, 1)));
    EXPECT_EQ(s.at("shape_target"), "clf_volume") << n;
    EXPECT_EQ(s.at("prior_weight"), "1") << n;
    EXPECT_EQ(s.at("batch_size"), "4096") << n;
  }
  // Applied in MethodTrainerOptions, under the system's own settings.
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  const MethodEntry& ours = FindMethod("ours");
  const TrainerOptions quadrotor = MethodTrainerOptions(registry.Find("quadrotor2d"), ours);
  EXPECT_EQ(quadrotor.sos.q1, 0.5);                                         // its own, not 2.38 / 2
  EXPECT_EQ(quadrotor.sos.network.k, 0.0);                                  // its own, not 0.1
  EXPECT_EQ(quadrotor.sos.batch_size, 4096);                                // from its shape
  EXPECT_EQ(MethodTrainerOptions(registry.Find("hcw"), ours).sos.q1, 0.5);  // from its shape
  EXPECT_EQ(MethodTrainerOptions(registry.Find("pendulum"), ours).sos.q1, 2.0);
  // The problem given wins over the entry's default one: other input bounds, another q1.
  Problem hcw = Problem::Default(registry.Create("hcw", {}));
  hcw.input_bounds = {Vec::Constant(2, -0.3), Vec::Constant(2, 0.3)};
  EXPECT_DOUBLE_EQ(MethodTrainerOptions(registry.Find("hcw"), ours, hcw).sos.q1, 0.15);
  SystemEntry no_factory;
  no_factory.name = "none";
  EXPECT_THROW(MethodTrainerOptions(no_factory, ours), InputError);
}

// A new 3-state, 2-input system with no settings of its own: the linearisation of
// x1' = x2, x2' = sin x1 + 0.2 x3 + u1, x3' = -0.5 x3 + u2 on [-1, 1]^3, |u_i| <= 1, unstable.
// With the problem's defaults its first epoch's model (the designed prior) is proven on a
// large share of Omega; with only a feasible q1, as before them, V starts from its random
// network and the same short run proves far less.
TEST(ProblemDefaultsTest, ANewSystemBeyondTwoStatesIsProvenOnALargeSet) {
  Mat A(3, 3), B = Mat::Zero(3, 2);
  A << 0, 1, 0, 1, 0, 0.2, 0, 0, -0.5;
  B(1, 0) = 1;
  B(2, 1) = 1;
  const Problem problem = Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 1.0));
  SystemEntry entry;
  entry.name = "linear";
  const MethodEntry& ours = FindMethod("ours");
  TrainAndCertifyOptions certify;
  certify.refute.simulations = 8;
  certify.refute.coverage_starts = 0;
  certify.refute.solver.grid_starts = 8;
  certify.refute.solver.random_starts = 8;
  double share[2];
  for (int with_defaults = 0; with_defaults < 2; ++with_defaults) {
    TrainerOptions options =
        with_defaults ? MethodTrainerOptions(entry, ours, problem) : TrainerOptions{};
    if (!with_defaults) options.sos.q1 = 0.5;
    options.sos.max_epochs = 3;
    options.sos.grow_epochs = 3;
    options.verify_points = 200000;
    options.check_points = 100000;
    const TrainAndCertifyResult r = TrainAndCertify(problem, ours, options, certify);
    share[with_defaults] = r.verified && r.sound.has_value() && r.sound->proven
                               ? r.training.certificate.roa_area / problem.domain.Volume()
                               : 0.0;
  }
  // 42.2 % and 4.9 % when written.
  EXPECT_GT(share[1], 0.2);
  EXPECT_LT(share[0], 0.5 * share[1]);
}

}  // namespace
}  // namespace lyap
