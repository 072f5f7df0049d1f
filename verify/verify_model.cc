#include "verify/verify_model.h"

#include <sstream>

#include "core/base/error.h"
#include "core/base/version.h"
#include "core/io/model_io.h"
#include "verify/report/certificate_json.h"
#include "verify/search/level_set.h"

namespace lyap {

GridOrSolver ParseGridOrSolver(const std::string& name) {
  if (name == "grid") return GridOrSolver::kGrid;
  if (name == "ipopt") return GridOrSolver::kIpopt;
  if (name == "both") return GridOrSolver::kBoth;
  throw InputError("unknown verifier '" + name + "' (grid, ipopt, both)");
}

const char* GridOrSolverName(GridOrSolver verifier) {
  switch (verifier) {
    case GridOrSolver::kGrid:
      return "grid";
    case GridOrSolver::kIpopt:
      return "ipopt";
    case GridOrSolver::kBoth:
      return "both";
  }
  return "?";
}

namespace {

// The solver alone: rho by NLopt (min V on the boundary) and bisection with the solver's
// searches, then the search at that rho.
nlohmann::json SolverCertificate(const Model& model, const LevelSetSummary& ls,
                                 const LevelSetOptions& level, bool verified,
                                 const nlohmann::json& settings) {
  return {{"lyap_version", LyapVersion()},
          {"verifier", "ipopt"},
          {"rho", JsonNumber(ls.rho)},
          {"rho_upper", JsonNumber(ls.rho_upper)},
          {"min_v_boundary", JsonNumber(ls.boundary_min_v)},
          {"level_set_rounds", ls.rounds},
          {"rho_tolerance", level.rho_tolerance},
          {"verified", verified},
          {"domain_verified", nullptr},
          {"statement",
           "rho: below the minimum of V on the domain's boundary (NLopt, every face) "
           "and the highest level at which the Ipopt multistart search found no "
           "violation (bisection). Local searches can miss violations: not a proof."},
          {"system",
           {{"name", model.problem.system->name()},
            {"parameters", model.problem.system->parameters()}}},
          {"settings", settings}};
}

}  // namespace

ModelVerification VerifyModel(const Model& model, const VerifyModelOptions& options) {
  const ClosedLoop loop = model.closed_loop();
  const bool use_grid = options.verifier != GridOrSolver::kIpopt;
  const bool use_ipopt = options.verifier != GridOrSolver::kGrid;
  CertificateContext ctx;
  ctx.method = model.method;
  ctx.settings = options.settings;
  ctx.settings["verifier"] = GridOrSolverName(options.verifier);
  ctx.verifier_options = options.grid;
  ModelVerification out;
  out.verified = true;
  nlohmann::json& cert = out.certificate;
  std::ostringstream text;

  GridVerificationSummary grid;
  if (use_grid) {
    grid = GridVerifier(options.grid).Verify(loop);
    cert = CertificateJson(model, grid, ctx);
    // With the solver after it, the grid's verdict is one of two: the last line gives both.
    text << CertificateText(model, grid, 0.0,
                            !use_ipopt                   ? "certificate"
                            : grid.verifier == "sampled" ? "sampled check"
                                                         : "grid check");
    out.verified = grid.verified;
    if (grid.verifier == "sampled" && options.verifier == GridOrSolver::kGrid &&
        grid.rho_outside_ball > 0.0) {
      const RegionRefutation r = RefuteRegion(model, grid.rho_outside_ball, options.refute);
      text << RecordRefutation(r, options.refute, cert);
      out.verified = out.verified && r.survived();
    }
  }
  if (use_ipopt) {
    const IpoptVerifierOptions& solver_options = options.ipopt;
    LevelSetOptions level;
    level.solver = solver_options;
    // Both: search the grid's ROA (the claim). Alone: the level set first.
    double rho = use_grid && grid.verified ? grid.rho : 0.0;
    LevelSetSummary ls;
    if (!use_grid) {
      ls = FindLevelSet(loop, level);
      rho = ls.rho;
      text << "level set (NLopt + Ipopt bisection): " << ls.BriefReport() << "\n";
    }
    const IpoptVerificationSummary solver = IpoptVerifier(solver_options).Verify(loop, rho);
    text << "ipopt (" << (rho > 0 ? "inside {V <= rho}" : "whole domain")
         << "): " << solver.BriefReport() << "\n  max dV/dt at (" << solver.argmax_vdot.transpose()
         << "), min V at (" << solver.argmin_v.transpose() << ")\n";
    if (!use_grid) {
      out.verified = ls.violation_free && !solver.violation_found;
      cert = SolverCertificate(model, ls, level, out.verified, ctx.settings);
    } else {
      Vec where;
      const double boundary = MinimumOfVOnBoundary(loop, level, &where);
      cert["nlopt_min_v_boundary"] = JsonNumber(boundary);
      cert["nlopt_argmin_v_boundary"] = ToJson(where);
      text << "NLopt: min V on the boundary = " << boundary << " at (" << where.transpose()
           << "); the grid's boundary minimum is " << grid.min_v_boundary << "\n";
    }
    cert["ipopt"] = IpoptSectionJson(solver, solver_options);
    if (use_grid) {
      const VerifierComparison cmp = CompareVerifiers(model, grid, solver);
      cert["comparison"] = ComparisonJson(cmp, grid, solver);
      text << "comparison: " << grid.verifier << " max dV/dt " << grid.max_vdot << " ("
           << grid.points_checked + grid.random_points_checked << " points, " << grid.seconds
           << " s) vs ipopt " << solver.max_vdot << " (" << solver.evaluations << " evaluations, "
           << solver.seconds << " s)\n  " << cmp.missed_by_grid.size()
           << " solver violations missed by the grid, " << cmp.missed_by_solver
           << " grid counterexamples missed by the solver, " << cmp.inside_roa.size()
           << " solver violations inside the grid's ROA\n";
      for (const Vec& p : cmp.missed_by_grid)
        text << "  missed by the grid: (" << p.transpose() << ")\n";
      if (!cmp.inside_roa.empty()) {
        text << "  the solver refutes the grid's ROA: it is NOT verified (a violation at ("
             << cmp.inside_roa.front().transpose() << ")";
        if (cmp.inside_roa.size() > 1) text << " and " << cmp.inside_roa.size() - 1 << " more";
        text << ")\n";
        cert["verified"] = false;
        cert["domain_verified"] = false;
        out.verified = false;
      }
      if (solver.violation_found) cert["domain_verified"] = false;
      const bool sampled = grid.verifier == "sampled";
      const std::string check = sampled ? "the sampled check" : "the dense grid";
      if (out.verified)
        text << "certificate: ROA " << (sampled ? "NOT REFUTED" : "VERIFIED") << " by " << check
             << ", and the solver found no violation inside it" << (sampled ? " (not a proof)" : "")
             << "\n";
      else
        text << "certificate: ROA NOT VERIFIED: "
             << (grid.verified ? "the solver refutes " + check + "'s ROA" : "by " + check) << "\n";
    }
  }
  out.report = text.str();
  return out;
}

}  // namespace lyap
