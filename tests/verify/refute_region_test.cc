// The attempts to refute a sampled certificate: a known-good 4-D certificate survives them, a
// planted violation inside the set is found by the solver, a set too thin to sample is
// reported as not checked rather than as surviving, and the coverage from starts in Omega
// adds up and refutes a set its starts contradict; simulations cut off by their limits leave
// the claim to a proof.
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

  // The coverage: every start counted once, inside or outside the set; those inside converge
  // (the set is invariant), some outside leave the box (the LQR loop overshoots from its
  // corners) or converge.
  const SimulationReport& c = r.coverage;
  EXPECT_EQ(c.total, o.coverage_starts);
  EXPECT_GT(c.started_in_roa, 0);
  EXPECT_LT(c.started_in_roa, c.total);
  EXPECT_EQ(c.converged_in_roa, c.started_in_roa);
  EXPECT_TRUE(c.contradictions.empty());
  const nlohmann::json cj = RefutationJson(r, o)["coverage"];
  EXPECT_EQ(cj["starts"].get<int>(), c.total);
  EXPECT_EQ(cj["in_set"].get<int>() + cj["outside_set"].get<int>(), c.total);
  EXPECT_EQ(cj["converged_in_set"].get<int>() + cj["converged_outside_set"].get<int>(),
            c.converged);
  const double share = cj["fraction_converged"].get<double>();
  EXPECT_DOUBLE_EQ(share, static_cast<double>(c.converged) / c.total);
  EXPECT_LE(cj["fraction_converged_ci95"][0].get<double>(), share);
  EXPECT_GE(cj["fraction_converged_ci95"][1].get<double>(), share);
  EXPECT_NE(r.BriefReport().find("coverage: "), std::string::npos) << r.BriefReport();

  o.coverage_starts = 0;  // none: nothing simulated, nothing reported
  const RegionRefutation none = RefuteRegion(model, rho, o);
  EXPECT_EQ(none.coverage.total, 0);
  EXPECT_EQ(none.BriefReport().find("coverage: "), std::string::npos);
}

// The same set with the input off (x' = v, v' = 0): a start inside it with v != 0 drifts out
// of Omega. The coverage's starts inside the set contradict it and join the refuting states,
// here with no simulation from inside the set at all.
TEST(RefuteRegionTest, CoverageStartsInsideTheSetThatContradictItRefuteIt) {
  const Model good = testing::DoubleIntegratorPairLqrModel();
  const Mat P = testing::RiccatiP(good);
  const Problem& p = good.problem;
  const Model open_loop(p, std::make_unique<QuadraticClf>(P, p.s_star),
                        std::make_unique<LqrController>(Mat::Zero(2, 4), p.input_bounds, p.u_star));
  RefuteRegionOptions o;
  o.simulations = 0;
  o.coverage_starts = 40;
  const double rho = 1.0 / P.inverse().diagonal().maxCoeff();
  const RegionRefutation r = RefuteRegion(open_loop, rho, o);
  EXPECT_EQ(r.simulation.total, 0);
  ASSERT_GT(r.coverage.started_in_roa, 0);
  EXPECT_FALSE(r.coverage.contradictions.empty());
  EXPECT_TRUE(r.refuted());
  int solver_violations = 0;
  for (const LocalOptimum& opt : r.solver.optima) solver_violations += opt.violates;
  EXPECT_EQ(r.points.cols(),
            solver_violations + static_cast<long>(r.coverage.contradictions.size()));
  for (long j = solver_violations; j < r.points.cols(); ++j) {  // the coverage's, after
    EXPECT_LE(testing::EvaluateV(*open_loop.clf, r.points.col(j)), rho);
  }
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
  ASSERT_EQ(r.points_V.size(), r.points.cols());
  for (long j = 0; j < r.points.cols(); ++j) {
    EXPECT_LE(r.points.col(j).squaredNorm(), 0.5 + 1e-9);
    EXPECT_NEAR(r.points_V[j], r.points.col(j).squaredNorm(), 1e-12);  // V = |s|^2
  }
  const nlohmann::json json = RefutationJson(r, o);
  EXPECT_TRUE(json["refuted"].get<bool>());
  EXPECT_EQ(json["refuting_states"].size(), static_cast<size_t>(r.points.cols()));
}

// Simulations cut off by their horizon are no evidence either way: the claim is withdrawn
// unless the sound verifier proved the level, and true counterexamples withdraw it even then.
TEST(RefuteRegionTest, UnfinishedSimulationsWithdrawAClaimOnlyWithoutAProof) {
  const Model model = testing::DoubleIntegratorPairLqrModel();
  const double rho = 1.0 / testing::RiccatiP(model).inverse().diagonal().maxCoeff();
  RefuteRegionOptions o;
  o.simulations = 10;
  o.coverage_starts = 0;
  o.simulator.time_limit = 0.05;  // far too short to converge
  o.solver.grid_starts = 8;
  o.solver.random_starts = 8;
  const RegionRefutation r = RefuteRegion(model, rho, o);
  ASSERT_FALSE(r.refuted()) << r.BriefReport();
  ASSERT_FALSE(r.incomplete.empty());
  EXPECT_FALSE(r.stands(false));
  EXPECT_TRUE(r.stands(true));
  for (const bool proven : {false, true}) {
    nlohmann::json cert = {{"verified", true}, {"domain_verified", true}};
    const std::string text = RecordRefutation(r, o, cert, proven);
    EXPECT_EQ(cert["verified"].get<bool>(), proven) << text;
    EXPECT_EQ(text.find("NOT verified") != std::string::npos, !proven) << text;
    EXPECT_EQ(cert["refutation"].contains("incomplete_note"), proven);
  }

  RegionRefutation refuted = r;  // the same, with a refuting state
  refuted.points = Mat::Zero(4, 1);
  EXPECT_FALSE(refuted.stands(true));
  nlohmann::json cert = {{"verified", true}};
  EXPECT_NE(RecordRefutation(refuted, o, cert, true).find("REFUTED"), std::string::npos);
  EXPECT_FALSE(cert["verified"].get<bool>());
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
