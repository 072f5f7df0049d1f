// The attempts to refute a sampled certificate: a known-good 4-D certificate survives them, a
// planted violation inside the set is found by the solver, and a set too thin to sample is
// reported as not checked rather than as surviving.
#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/clf/quadratic_clf.h"
#include "tests/test_utilities.h"
#include "verify/refute_region.h"

namespace lyap {
namespace {

TEST(RefuteRegionTest, KnownGood4DCertificateSurvives) {
  const Model model = testing::DoubleIntegratorPairLqrModel();
  const Vec inverse_diagonal = testing::RiccatiP(model).inverse().diagonal();
  const double rho = 1.0 / inverse_diagonal.maxCoeff();
  RefuteRegionOptions o;
  o.simulations = 30;
  const RegionRefutation r = RefuteRegion(model, rho, o);
  EXPECT_TRUE(r.survived()) << r.BriefReport();
  EXPECT_EQ(r.simulation.total, 30);
  EXPECT_EQ(r.simulation.converged_in_roa, 30);
  EXPECT_GT(r.solver.solves, 0);
  EXPECT_LT(r.solver.max_vdot, 0.0);
  EXPECT_THROW(RefuteRegion(model, 0.0, o), InputError);
  EXPECT_FALSE(RefutationJson(r, o)["refuted"].get<bool>());
}

TEST(RefuteRegionTest, PlantedViolationInsideTheSetIsFound) {
  const Vec c = (Vec(4) << 0.3, -0.2, 0.25, 0.1).finished();
  const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>(c, 0.1, 3.0));
  const Model model(p, std::make_unique<QuadraticClf>(Mat::Identity(4, 4), p.s_star),
                    std::make_unique<LqrController>(Mat::Zero(1, 4), p.input_bounds, p.u_star));
  RefuteRegionOptions o;
  o.simulations = 10;
  const RegionRefutation r = RefuteRegion(model, 0.5, o);  // the bump lies inside |s|^2 <= 0.5
  EXPECT_TRUE(r.refuted()) << r.BriefReport();
  EXPECT_FALSE(r.survived());
  EXPECT_TRUE(r.solver.violation_found);
  for (long j = 0; j < r.points.cols(); ++j) {
    EXPECT_LE(r.points.col(j).squaredNorm(), 0.5 + 1e-9);
  }
  const nlohmann::json json = RefutationJson(r, o);
  EXPECT_TRUE(json["refuted"].get<bool>());
  EXPECT_EQ(json["refuting_states"].size(), static_cast<size_t>(r.points.cols()));
}

TEST(RefuteRegionTest, ASetTooThinToSampleIsNotCountedAsSurviving) {
  const Model model = testing::DoubleIntegratorPairLqrModel();
  RefuteRegionOptions o;
  o.simulations = 10;
  o.max_draws = 0;
  const RegionRefutation r = RefuteRegion(model, 0.1, o);
  EXPECT_FALSE(r.refuted());
  EXPECT_FALSE(r.incomplete.empty());
  EXPECT_FALSE(r.survived());
}

}  // namespace
}  // namespace lyap
