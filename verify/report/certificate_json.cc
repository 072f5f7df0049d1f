#include "verify/report/certificate_json.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

#include "core/base/error.h"
#include "core/base/version.h"
#include "core/io/model_io.h"

namespace lyap {

using nlohmann::json;

json JsonNumber(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return x;
}

namespace {

std::string Now() {
  std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

json Point(const Vec& v) {
  json out = json::array();
  for (double x : v) out.push_back(JsonNumber(x));
  return out;
}

std::string Statement(const GridVerificationSummary& s) {
  const bool sampled = s.verifier == "sampled";
  return StrCat(
      "Checked V(s) > V(s*) (V(s*) = 0 for lyap's SOS CLF) and dV/dt(s) < 0, in double precision "
      "and for the controller exactly as implemented, ",
      sampled ? std::string("without a grid")
              : StrCat("at every point of a regular grid over the domain (spacing ",
                       s.spacing.maxCoeff(), ", ", s.points_checked, " points, s* excluded)"),
      " at ", s.random_points_checked, " uniformly random points of the domain, ",
      s.boundary_points_checked, " on its faces, ", s.focus_points_checked,
      " in the estimated bounding box of {V <= rho} and ", s.switching_points_checked,
      " on the switching set g^T grad V = 0 (Gauss-Newton projections of ", s.switching_starts,
      " uniform starts; there dV/dt = grad V . f whatever the input). ",
      sampled ? "A sampled check is not a proof between its points"
              : "A grid check is not a proof between grid points",
      ": a violation narrower than their spacing, or arbitrarily close to s*, can be missed",
      sampled ? " (in n dimensions the points are far apart: see the solver's and the simulation's "
                "sections where present, and the sound certificate for a proof)"
              : "",
      ". rho is the largest level below min V on the domain's boundary points",
      sampled && s.boundary_search_evaluations > 0
          ? " (lowered by a local search on each face from its smallest sampled value)"
          : "",
      " and at every violating point; the ROA {V <= rho} is certified on these points only",
      sampled ? "; its volume is the share of the uniform points inside it (95 % Wilson interval)"
              : "",
      ". verified: the ROA claim holds on them; domain_verified: no violation anywhere in the "
      "domain either (the paper's success criterion).",
      s.overlooked_radius > 0
          ? StrCat(" The method leaves the ball |s - s*| < ", s.overlooked_radius,
                   " unchecked: "
                   "*_outside_ball state its claim without the ball; verified, rho and roa_area "
                   "check the ball too (what is really shown); holds_only_outside_ball flags a "
                   "certificate that passes only because of its hole.")
          : "");
}

}  // namespace

json CertificateJson(const Model& model, const GridVerificationSummary& s,
                     const CertificateContext& ctx) {
  const Problem& p = model.problem;
  json c;
  c["lyap_version"] = LyapVersion();
  c["git_revision"] = LyapGitRevision();
  c["created"] = Now();
  c["model_hash"] = ModelHash(model);
  c["model_hash_method"] = kModelHashMethod;
  c["method"] = ctx.method;
  c["verified"] = s.verified;
  c["domain_verified"] = s.domain_verified;
  c["overlooked_radius"] = s.overlooked_radius;
  c["ball_violations"] = s.ball_violations;
  c["verified_outside_ball"] = s.verified_outside_ball;
  c["domain_verified_outside_ball"] = s.domain_verified_outside_ball;
  c["rho_outside_ball"] = JsonNumber(s.rho_outside_ball);
  c["roa_area_outside_ball"] = JsonNumber(s.roa_area_outside_ball);
  c["holds_only_outside_ball"] = s.verified_outside_ball && !s.verified;
  if (s.disc_outer_radius > 0) {
    // The method's own criterion (NLC's and ULC's code), beside lyap's verdicts above.
    c["own_criterion"] = {{"region", StrCat(FormatShort(s.overlooked_radius), " <= |s - s*| <= ",
                                            FormatShort(s.disc_outer_radius), " (Euclidean)")},
                          {"conditions", "V >= 0 and dV/dt <= 0"},
                          {"disc_outer_radius", s.disc_outer_radius},
                          {"points_checked", s.disc_points},
                          {"violations", s.disc_violations},
                          {"verified", s.disc_verified}};
  }
  if (s.step_dt > 0) {
    // The discrete-time criterion (LSNNC's code), beside lyap's continuous-time verdicts.
    c["own_criterion"] = {
        {"region", "the whole domain outside the overlooked ball; the ROA: {V <= rho} in it"},
        {"conditions",
         StrCat("V > V(s*) and V(s + dt s') - V(s) < -rate (V(s) - V(s*)), the explicit Euler "
                "step of dt = ",
                FormatShort(s.step_dt), " s, rate = ", FormatShort(s.step_rate),
                " per step (discrete time; the continuous-time verdicts above are lyap's)")},
        {"step_dt", s.step_dt},
        {"step_rate", s.step_rate},
        {"violations", s.step_violations},
        {"max_step_change", JsonNumber(s.max_step_change)},
        {"domain_verified", s.step_domain_verified},
        {"verified", s.step_verified},
        {"rho", JsonNumber(s.step_rho)},
        {"roa_area", JsonNumber(s.step_roa_area)}};
  }
  c["verifier"] = s.verifier;
  c["statement"] = Statement(s);
  c["spacing"] = ctx.verifier_options.spacing;
  c["spacing_per_dim"] = ToJson(s.spacing);
  c["points_per_dim"] = json::array();
  for (int i = 0; i < s.points_per_dim.size(); ++i)
    c["points_per_dim"].push_back(s.points_per_dim[i]);
  c["region"] = {{"lo", ToJson(p.domain.lo)}, {"hi", ToJson(p.domain.hi)}};
  c["points_checked"] = s.points_checked;
  c["random_points_checked"] = s.random_points_checked;
  c["boundary_points_checked"] = s.boundary_points_checked;
  if (s.boundary_search_evaluations > 0)
    c["boundary_search_evaluations"] = s.boundary_search_evaluations;
  c["focus_points_checked"] = s.focus_points_checked;
  c["switching_starts"] = s.switching_starts;
  c["switching_points_checked"] = s.switching_points_checked;
  if (s.focus_points_checked > 0)
    c["focus_box"] = {{"lo", ToJson(s.focus_box.lo)}, {"hi", ToJson(s.focus_box.hi)}};
  c["random_seed"] = ctx.verifier_options.random_seed;
  c["equilibrium_excluded"] = s.equilibrium_on_grid;
  c["violations"] = s.violations;
  c["vdot_violations"] = s.vdot_violations;
  c["v_violations"] = s.v_violations;
  c["max_vdot"] = JsonNumber(s.max_vdot);
  c["argmax_vdot"] = Point(s.argmax_vdot);
  c["v_at_equilibrium"] = JsonNumber(s.v_star);
  c["min_v"] = JsonNumber(s.min_v);
  c["argmin_v"] = Point(s.argmin_v);
  c["min_v_boundary"] = JsonNumber(s.min_v_boundary);
  c["argmin_v_boundary"] = Point(s.argmin_v_boundary);
  c["rho"] = JsonNumber(s.rho);
  c["rho_relative_margin"] = ctx.verifier_options.rho_relative_margin;
  c["roa_area"] = JsonNumber(s.roa_area);
  c["roa_area_method"] = "grid cell count: points with V <= rho times the cell volume";
  c["roa_area_contour"] = s.roa_area_contour >= 0 ? json(s.roa_area_contour) : json(nullptr);
  c["roa_area_contour_method"] =
      "2-D: marching squares on the grid values, shoelace formula (Green's theorem)";
  if (s.roa_volume_sampled >= 0) {
    c["roa_volume_sampled"] = s.roa_volume_sampled;
    c["roa_volume_ci95"] = {s.roa_volume_ci_lo, s.roa_volume_ci_hi};
    c["roa_volume_method"] =
        "share of the uniform random points with V <= rho times the domain's volume; 95 % Wilson "
        "interval";
  }
  c["roa_fraction"] = JsonNumber(s.roa_fraction);
  c["domain_area"] = p.domain.Volume();
  json cex = json::array();
  for (long i = 0; i < std::min<long>(s.counterexamples.cols(), 200); ++i)
    cex.push_back(Point(s.counterexamples.col(i)));
  c["counterexamples_sample"] = cex;
  if (s.step_dt > 0) {
    json step_cex = json::array();
    for (long i = 0; i < std::min<long>(s.step_counterexamples.cols(), 200); ++i)
      step_cex.push_back(Point(s.step_counterexamples.col(i)));
    c["own_criterion"]["counterexamples_sample"] = step_cex;
  }
  c["train_seconds"] = ctx.train_seconds;
  c["verify_seconds"] = s.seconds;
  c["threads"] = s.threads;
  if (ctx.seed)
    c["seed"] = *ctx.seed;
  else
    c["seed"] = nullptr;
  c["settings"] = ctx.settings;
  c["system"] = {
      {"name", p.system->name()},
      {"parameters", p.system->parameters()},
      {"s_star", ToJson(p.s_star)},
      {"u_star", ToJson(p.u_star)},
      {"input_bounds", {{"lo", ToJson(p.input_bounds.lo)}, {"hi", ToJson(p.input_bounds.hi)}}}};
  c["clf"] = model.clf->kind();
  c["controller"] = model.controller->kind();
  c["controller_respects_input_bounds"] = model.controller->respects_input_bounds();
  if (!model.controller->respects_input_bounds())
    c["statement"] = c["statement"].get<std::string>() +
                     " The controller is not clipped to the input bounds (NLC's u* + K ds): "
                     "everything above is for that unbounded law, not for the bounded problem.";
  if (!ctx.training.is_null()) c["training"] = ctx.training;
  return c;
}

json IpoptSectionJson(const IpoptVerificationSummary& s, const IpoptVerifierOptions& o) {
  json optima = json::array();
  for (const LocalOptimum& opt : s.optima)
    optima.push_back({{"objective", opt.objective},
                      {"start", Point(opt.start)},
                      {"location", Point(opt.location)},
                      {"value", JsonNumber(opt.value)},
                      {"status", opt.status},
                      {"iterations", opt.iterations},
                      {"seconds", opt.seconds},
                      {"feasible", opt.feasible},
                      {"violates", opt.violates}});
  return {{"verifier", "ipopt"},
          {"statement",
           "Local maxima of dV/dt and minima of V found by Ipopt multistarts (exact first "
           "derivatives, limited-memory Hessian), outside a ball of radius exclusion_radius "
           "around s*. A violation found is real; finding none is not a proof."},
          {"options",
           {{"grid_starts", o.grid_starts},
            {"random_starts", o.random_starts},
            {"seed_spacing", o.seed_spacing},
            {"local_boxes", o.local_boxes},
            {"neighbourhood_cells", o.neighbourhood_cells},
            {"exclusion_radius", o.exclusion_radius},
            {"tolerance", o.tolerance},
            {"max_iterations", o.max_iterations}}},
          {"region_rho", JsonNumber(s.rho)},
          {"violation_found", s.violation_found},
          {"max_vdot", JsonNumber(s.max_vdot)},
          {"argmax_vdot", Point(s.argmax_vdot)},
          {"min_v", JsonNumber(s.min_v)},
          {"argmin_v", Point(s.argmin_v)},
          {"step_dt", o.step_dt},
          {"step_violation_found", s.step_violation_found},
          {"max_step_change", JsonNumber(s.max_step_change)},
          {"argmax_step_change", Point(s.argmax_step_change)},
          {"solves", s.solves},
          {"failed_solves", s.failed_solves},
          {"evaluations", s.evaluations},
          {"seed_points", s.seed_points},
          {"seconds", s.seconds},
          {"optima", optima}};
}

VerifierComparison CompareVerifiers(const Model& model, const GridVerificationSummary& grid,
                                    const IpoptVerificationSummary& solver) {
  VerifierComparison c;
  const Vec cell = grid.spacing;
  auto near = [&](const Vec& a, const Vec& b) {
    return ((a - b).cwiseAbs().array() <= cell.array() * (1.0 + 1e-9)).all();
  };
  const ClosedLoop loop = model.closed_loop();
  std::vector<Vec> solver_violations;
  for (const LocalOptimum& opt : solver.optima)
    if (opt.violates) solver_violations.push_back(opt.location);
  for (const Vec& p : solver_violations) {
    bool seen = false;
    for (long i = 0; i < grid.counterexamples.cols() && !seen; ++i)
      seen = near(p, grid.counterexamples.col(i));
    if (!seen) c.missed_by_grid.push_back(p);
    Vec g(p.size());
    if (grid.rho > 0.0 && loop.VWithGradient(p.data(), g.data()) <= grid.rho)
      c.inside_roa.push_back(p);
  }
  for (long i = 0; i < grid.counterexamples.cols(); ++i) {
    bool seen = false;
    for (const Vec& p : solver_violations) seen = seen || near(p, grid.counterexamples.col(i));
    c.missed_by_solver += !seen;
  }
  return c;
}

json ComparisonJson(const VerifierComparison& c, const GridVerificationSummary& grid,
                    const IpoptVerificationSummary& solver) {
  json missed = json::array(), inside = json::array();
  for (const Vec& p : c.missed_by_grid) missed.push_back(Point(p));
  for (const Vec& p : c.inside_roa) inside.push_back(Point(p));
  return {{"grid",
           {{"max_vdot", JsonNumber(grid.max_vdot)},
            {"argmax_vdot", Point(grid.argmax_vdot)},
            {"min_v", JsonNumber(grid.min_v)},
            {"argmin_v", Point(grid.argmin_v)},
            {"evaluations", grid.points_checked + grid.random_points_checked},
            {"seconds", grid.seconds},
            {"violations", grid.violations}}},
          {"ipopt",
           {{"max_vdot", JsonNumber(solver.max_vdot)},
            {"argmax_vdot", Point(solver.argmax_vdot)},
            {"min_v", JsonNumber(solver.min_v)},
            {"argmin_v", Point(solver.argmin_v)},
            {"evaluations", solver.evaluations},
            {"seconds", solver.seconds},
            {"violations", static_cast<int64_t>(
                               std::count_if(solver.optima.begin(), solver.optima.end(),
                                             [](const LocalOptimum& o) { return o.violates; }))}}},
          {"solver_violations_missed_by_grid", missed},
          {"grid_counterexamples_missed_by_solver", c.missed_by_solver},
          {"solver_violations_inside_grid_roa", inside}};
}

std::string CertificateText(const Model& model, const GridVerificationSummary& s,
                            double train_seconds, const std::string& label) {
  const Problem& p = model.problem;
  std::string params;
  for (const auto& [k, v] : p.system->parameters())
    params += (params.empty() ? "" : ", ") + k + "=" + StrCat(v);
  std::string out = StrCat("system:      ", p.system->name(), " (", params, ")\n");
  if (!model.controller->respects_input_bounds())
    out += StrCat("controller:  ", model.controller->kind(),
                  " is not clipped: it leaves the input bounds, and the verdict is for that "
                  "unbounded law\n");
  if (s.verifier == "sampled")
    out += StrCat(label, ": ROA ",
                  s.verified ? "NOT REFUTED (no violation found; not a proof)" : "NOT VERIFIED",
                  " by the sampled check (", s.random_points_checked, " random + ",
                  s.boundary_points_checked, " boundary + ", s.focus_points_checked, " focus + ",
                  s.switching_points_checked, " switching-set points, no grid)\n");
  else
    out += StrCat(label, ": ROA ", s.verified ? "VERIFIED" : "NOT VERIFIED",
                  " by the dense grid (spacing ", s.spacing.maxCoeff(), ", ", s.points_checked,
                  " points + ", s.random_points_checked, " random points)\n");
  out += s.violations == 0 && s.domain_verified
             ? std::string(
                   "  domain: no violation anywhere in it (the paper's success criterion is met)\n")
         : s.violations == 0
             ? std::string(
                   "  domain: no violation at the checked points, but no ROA holds a "
                   "checked point besides s*, so the paper's criterion is not met\n")
             : StrCat("  domain: ", s.violations, " violating points",
                      s.verified ? ", all outside the ROA" : "",
                      " (the paper's whole-domain criterion is not met)\n");
  if (s.overlooked_radius > 0)
    out += StrCat(
        "  overlooked ball |s - s*| < ", FormatShort(s.overlooked_radius), ": ", s.ball_violations,
        " violating points in it; outside it the ROA is ",
        s.verified_outside_ball ? StrCat("verified (rho = ", FormatShort(s.rho_outside_ball),
                                         ", area ", FormatShort(s.roa_area_outside_ball), ")")
                                : "not verified either",
        s.verified_outside_ball && !s.verified
            ? "\n  WARNING: the certificate holds only outside the ball (a \"fake\" CLF near s*)\n"
            : "\n");
  if (s.disc_outer_radius > 0)
    out += StrCat(
        "  the method's own criterion (V >= 0, dV/dt <= 0 on ", FormatShort(s.overlooked_radius),
        " <= |s - s*| <= ", FormatShort(s.disc_outer_radius), "): ",
        s.disc_verified
            ? "met"
            : StrCat("NOT met (", s.disc_violations, " of ", s.disc_points, " points violate)"),
        "; lyap's verdict is the one above\n");
  if (s.step_dt > 0)
    out += StrCat("  the method's own criterion (V(s + ", FormatShort(s.step_dt), " s') - V(s) < -",
                  FormatShort(s.step_rate), " V(s) on the whole domain, discrete time): ",
                  s.step_domain_verified
                      ? "met"
                      : StrCat("NOT met (", s.step_violations, " violating points)"),
                  s.step_verified ? StrCat("; its ROA: rho = ", FormatShort(s.step_rho), ", size ",
                                           FormatShort(s.step_roa_area))
                                  : "; no ROA",
                  "; lyap's verdict is the one above\n");
  out += StrCat("  max dV/dt = ", FormatShort(s.max_vdot), ", min V = ", FormatShort(s.min_v),
                " (s != s*)\n");
  if (p.n() == 2) {
    out += StrCat("  rho = ", FormatShort(s.rho), ", ROA area = ", FormatShort(s.roa_area), " (",
                  FormatShort(100.0 * s.roa_fraction), " % of the domain)\n");
  } else {
    const double domain = p.domain.Volume();
    out += StrCat("  rho = ", FormatShort(s.rho), ", ROA volume = ", FormatShort(s.roa_area), " (",
                  FormatShort(100.0 * s.roa_fraction), " % of the domain");
    if (s.roa_volume_sampled >= 0)
      out += StrCat("; sampled: ", FormatShort(100.0 * s.roa_volume_sampled / domain),
                    " %, 95 % interval [", FormatShort(100.0 * s.roa_volume_ci_lo / domain), ", ",
                    FormatShort(100.0 * s.roa_volume_ci_hi / domain), "] %");
    out += ")\n";
  }
  if (train_seconds > 0)
    out += StrCat("  train ", FormatShort(train_seconds), " s, ");
  else
    out += "  ";
  out += StrCat("verify ", FormatShort(s.seconds), " s\n");
  out += s.verifier == "sampled" ? "  note: a sampled check is not a proof between its points\n"
                                 : "  note: a grid check is not a proof between grid points\n";
  return out;
}

}  // namespace lyap
