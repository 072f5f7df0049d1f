#include "verify/refute_region.h"

#include <chrono>
#include <vector>

#include "core/base/error.h"
#include "core/io/json_reader.h"
#include "core/math/wilson_interval.h"
#include "verify/grid/initial_states.h"
#include "verify/report/certificate_json.h"

namespace lyap {
namespace {

// The trajectories from the columns of `starts`, summarised against {V <= rho}.
SimulationReport SimulateFrom(const ClosedLoop& loop, const Mat& starts, double rho,
                              const SimulatorOptions& options) {
  const auto clock = std::chrono::steady_clock::now();
  const std::vector<Trajectory> trajectories = Simulator(options).SimulateMany(loop, starts);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - clock).count();
  Vec start_V(static_cast<long>(trajectories.size()));
  for (size_t j = 0; j < trajectories.size(); ++j)
    start_V[static_cast<long>(j)] = trajectories[j].samples.front().V;
  return Summarise(trajectories, start_V, rho, seconds);
}

}  // namespace

RegionRefutation RefuteRegion(const Model& model, double rho, const RefuteRegionOptions& options) {
  if (!std::isfinite(rho) || !(rho > 0.0))
    throw InputError(StrCat("no region to refute: rho = ", rho));
  const ClosedLoop loop = model.closed_loop();
  const Problem& p = model.problem;
  RegionRefutation out;
  out.rho = rho;
  std::vector<Vec> points;

  out.solver = IpoptVerifier(options.solver).Verify(loop, rho);
  for (const LocalOptimum& opt : out.solver.optima)
    if (opt.violates) points.push_back(opt.location);

  Mat starts;
  if (options.simulations > 0) {
    try {
      starts = SampleSublevelSet(*model.clf, p.domain, p.s_star, rho, options.simulations,
                                 options.seed, options.max_draws);
    } catch (const InputError& e) {
      out.incomplete = StrCat("no simulation: ", e.what());
    }
  }
  if (starts.cols() > 0) {
    out.simulation = SimulateFrom(loop, starts, rho, options.simulator);
    for (int j : out.simulation.contradictions) points.push_back(starts.col(j));
    if (out.simulation.unfinished > 0)
      out.incomplete = StrCat(out.simulation.unfinished, " of ", starts.cols(),
                              " simulations did not finish within ",
                              options.simulator.max_wall_seconds, " s of computing each");
    else if (!out.simulation.inconclusive.empty())
      out.incomplete =
          StrCat(out.simulation.inconclusive.size(), " of ", starts.cols(),
                 " simulations neither converged within ", options.simulator.time_limit,
                 " s nor contradicted the set (time limit or integrator failure)");
  }
  if (options.coverage_starts > 0) {
    // Another stream than the set's starts, so the two samples are independent.
    const Mat box_starts = SampleBox(p.domain, options.coverage_starts, options.seed + 1);
    out.coverage = SimulateFrom(loop, box_starts, rho, options.simulator);
    for (int j : out.coverage.contradictions) points.push_back(box_starts.col(j));
  }

  out.points.resize(p.n(), static_cast<long>(points.size()));
  for (size_t j = 0; j < points.size(); ++j) out.points.col(static_cast<long>(j)) = points[j];
  out.points_V.resize(out.points.cols());
  if (out.points.cols() > 0) {
    auto ws = model.clf->CreateWorkspace(static_cast<int>(out.points.cols()));
    Mat grad(p.n(), out.points.cols());
    model.clf->Evaluate(out.points, out.points_V, grad, *ws);
  }
  return out;
}

namespace {

// The coverage section of RefutationJson.
nlohmann::json CoverageJson(const SimulationReport& c, const RefuteRegionOptions& options) {
  const int outside = c.total - c.started_in_roa;
  const ProportionInterval share =
      c.total > 0 ? WilsonInterval95(c.converged, c.total) : ProportionInterval{};
  return {{"starts", c.total},
          {"converged", c.converged},
          {"fraction_converged",
           c.total > 0 ? JsonNumber(double(c.converged) / c.total) : nlohmann::json(nullptr)},
          {"fraction_converged_ci95",
           c.total > 0 ? nlohmann::json::array({share.lo, share.hi}) : nlohmann::json(nullptr)},
          {"in_set", c.started_in_roa},
          {"converged_in_set", c.converged_in_roa},
          {"outside_set", outside},
          {"converged_outside_set", c.converged - c.converged_in_roa},
          {"contradictions", c.contradictions.size()},
          {"unfinished", c.unfinished},
          {"time_limit", options.simulator.time_limit},
          {"convergence_radius", options.simulator.convergence_radius},
          {"seconds", c.seconds},
          {"statement",
           "Closed-loop simulations (CVODE) from uniform starts in Omega: the share that "
           "converge within the time limit, inside and outside {V <= rho}. How much of Omega "
           "the loop stabilises beside the certified set: no part of the certificate's claim, "
           "except that a start inside the set that contradicts it refutes it."}};
}

}  // namespace

nlohmann::json RefutationJson(const RegionRefutation& r, const RefuteRegionOptions& options) {
  nlohmann::json points = nlohmann::json::array();
  for (long j = 0; j < r.points.cols(); ++j) points.push_back(ToJson(Vec(r.points.col(j))));
  nlohmann::json points_V = nlohmann::json::array();
  for (long j = 0; j < r.points_V.size(); ++j) points_V.push_back(JsonNumber(r.points_V[j]));
  return {{"rho", JsonNumber(r.rho)},
          {"refuted", r.refuted()},
          {"incomplete", r.incomplete},
          {"statement",
           "Attempts to refute {V <= rho}: Ipopt local searches for V' >= 0 or V <= V(s*) "
           "inside it, and closed-loop simulations (CVODE) from uniform starts inside it (and, "
           "for the coverage, in Omega). A violating optimum or a contradicting trajectory is a "
           "true counterexample; finding none is evidence, not a proof."},
          {"ipopt", IpoptSectionJson(r.solver, options.solver)},
          {"simulation",
           {{"starts", r.simulation.total},
            {"converged", r.simulation.converged},
            {"v_decreasing", r.simulation.v_decreasing},
            {"contradictions", r.simulation.contradictions.size()},
            {"time_limit", options.simulator.time_limit},
            {"convergence_radius", options.simulator.convergence_radius},
            {"seconds", r.simulation.seconds}}},
          {"coverage", CoverageJson(r.coverage, options)},
          {"refuting_states", points},
          {"refuting_states_V", points_V}};
}

std::string RecordRefutation(const RegionRefutation& r, const RefuteRegionOptions& options,
                             nlohmann::json& certificate, bool level_proven) {
  certificate["refutation"] = RefutationJson(r, options);
  if (!r.stands(level_proven)) {
    certificate["verified"] = false;
    certificate["domain_verified"] = false;
  }
  if (r.refuted())
    return r.BriefReport() + "  REFUTED: the set holds true counterexamples; not verified\n";
  if (r.incomplete.empty())
    return r.BriefReport() +
           "  no counterexample found by the sampled check, the solver or the simulations: "
           "evidence, not a proof\n";
  if (!level_proven)
    return r.BriefReport() + "  NOT verified: the simulations could not run or finish\n";
  certificate["refutation"]["incomplete_note"] =
      "the sound verifier proved this level: the simulations that could not finish are no "
      "evidence against it, and the proof, not they, establishes convergence";
  return r.BriefReport() +
         "  no counterexample found; the simulations that could not finish leave the claim to "
         "the sound proof of this level\n";
}

std::string RegionRefutation::BriefReport() const {
  std::string text = StrCat("  ipopt inside {V <= ", rho, "}: ", solver.BriefReport(), "\n");
  if (!incomplete.empty()) text += StrCat("  ", incomplete, "\n");
  if (simulation.total > 0)
    text += StrCat("  simulation from inside: ", simulation.total, " starts, ",
                   simulation.converged_in_roa, " converged, V decreasing along ",
                   simulation.v_decreasing, ", ", simulation.contradictions.size(),
                   " contradict the certificate, ", simulation.seconds, " s\n");
  if (coverage.total > 0) {
    const int outside = coverage.total - coverage.started_in_roa;
    const ProportionInterval share = WilsonInterval95(coverage.converged, coverage.total);
    text += StrCat("  coverage: ", coverage.converged, " of ", coverage.total,
                   " uniform starts in Omega converge (",
                   FormatShort(100.0 * coverage.converged / coverage.total), " %, 95 % interval [",
                   FormatShort(100 * share.lo), ", ", FormatShort(100 * share.hi),
                   "] %): ", coverage.converged_in_roa, " of ", coverage.started_in_roa,
                   " inside the set, ", coverage.converged - coverage.converged_in_roa, " of ",
                   outside, " outside; ", FormatShort(coverage.seconds), " s\n");
  }
  return text;
}

}  // namespace lyap
