#include "verify/search/ipopt_verifier.h"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

#include "core/base/error.h"
#include "core/math/random_points.h"
#include "verify/grid/grid.h"
#include "verify/grid/initial_states.h"
#include "verify/search/internal/closed_loop_nlp.h"

namespace lyap {

void IpoptVerifierOptions::Validate() const {
  if (grid_starts < 0 || random_starts < 0 || grid_starts + random_starts < 1)
    throw InputError("ipopt verifier: grid_starts and random_starts must be >= 0, not both 0");
  if (!std::isfinite(seed_spacing) || seed_spacing < 0.0)
    throw InputError("ipopt verifier: seed_spacing must be >= 0");
  if (seed_points < 1 || seed_points > int64_t(1) << 26)
    throw InputError(
        StrCat("ipopt verifier: seed_points = ", seed_points, " must be in [1, 2^26]"));
  if (neighbourhood_cells < 1) throw InputError("ipopt verifier: neighbourhood_cells must be >= 1");
  if (!std::isfinite(exclusion_radius) || exclusion_radius < 0.0)
    throw InputError("ipopt verifier: exclusion_radius must be >= 0");
  if (!std::isfinite(step_dt) || step_dt < 0.0 || !(step_rate >= 0.0 && step_rate < 1.0))
    throw InputError("ipopt verifier: step_dt must be >= 0 and step_rate in [0, 1)");
  if (!(tolerance > 0.0) || max_iterations < 1)
    throw InputError("ipopt verifier: tolerance must be > 0 and max_iterations >= 1");
}

IpoptVerifier::IpoptVerifier(IpoptVerifierOptions options) : options_(std::move(options)) {
  options_.Validate();
}

namespace {

std::string StatusName(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    default:
      return "Ipopt_status_" + std::to_string(static_cast<int>(status));
  }
}

struct Seed {
  double score;
  Vec s;
};

// Where the multistart seeds come from: a grid of the domain, or, where a grid would be too
// large, uniform points of the box around {V <= rho}; and the half-width of each solve's box.
struct SeedPlan {
  std::optional<Grid> grid;
  Box box;
  Vec reach;
  int64_t points = 0;
};

SeedPlan PlanSeeds(const ClosedLoop& loop, double rho, const IpoptVerifierOptions& o) {
  const Problem& problem = loop.problem();
  const Box& region = problem.domain;
  const int n = problem.n();
  const double spacing =
      o.seed_spacing > 0 ? o.seed_spacing : (region.hi - region.lo).maxCoeff() / 100.0;
  SeedPlan plan;
  plan.box = region;
  if (Grid::PointCount(region, spacing) <= static_cast<double>(o.seed_points)) {
    plan.grid.emplace(region, spacing, o.seed_points);
    plan.points = plan.grid->size();
    plan.reach = Vec::Constant(n, o.neighbourhood_cells * spacing);
    return plan;
  }
  if (rho > 0.0)
    plan.box = SublevelBoundingBox(loop.clf(), region, rho, problem.s_star, /*seed=*/7);
  plan.points = o.seed_points;
  plan.reach = o.neighbourhood_cells * (plan.box.hi - plan.box.lo) *
               std::pow(static_cast<double>(o.seed_points), -1.0 / n);
  return plan;
}

// The admissible seeds (outside the exclusion ball, inside {V <= rho} when rho > 0) with
// their scores: V', the decay rate V'/V, and how flat V is (-V / |s - s*|^2).
struct ScoredSeeds {
  std::vector<Seed> by_vdot, by_rate, by_v, by_step;
};

ScoredSeeds ScoreSeeds(const ClosedLoop& loop, double rho, const SeedPlan& plan,
                       double exclusion_radius, double step_dt, double step_rate) {
  const Problem& problem = loop.problem();
  const int n = problem.n();
  ScoredSeeds out;
  const int B = 256;
  ClosedLoop::Workspace ws = loop.CreateWorkspace(B);
  Mat S(n, B);
  Vec V(B), V_dot(B), V_next(B);
  const double v_star = loop.VAtEquilibrium();
  for (int64_t first = 0; first < plan.points; first += B) {
    const int count = static_cast<int>(std::min<int64_t>(B, plan.points - first));
    for (int c = 0; c < count; ++c) {
      if (plan.grid)
        plan.grid->Point(first + c, S.col(c).data());
      else
        UniformPointInBox(plan.box, 11, first + c, S.col(c).data());
    }
    loop.EvaluateBlock(S.leftCols(count), V.head(count), V_dot.head(count), ws);
    if (step_dt > 0.0) loop.EvaluateEulerStep(S.leftCols(count), step_dt, V_next.head(count), ws);
    for (int c = 0; c < count; ++c) {
      if ((S.col(c) - problem.s_star).norm() < exclusion_radius) continue;
      if (rho > 0.0 && !(V[c] <= rho)) continue;
      // Scale-free scores: near s* V' and V vanish for every CLF, so raw values would
      // pick only the points next to s*. V'/V is the local decay rate; V/|s - s*|^2
      // how flat V is.
      const double r2 = (S.col(c) - problem.s_star).squaredNorm();
      out.by_vdot.push_back({V_dot[c], S.col(c)});
      out.by_rate.push_back({V[c] > 0.0 ? V_dot[c] / V[c] : V_dot[c] > 0 ? 1e300 : 0.0, S.col(c)});
      out.by_v.push_back({-V[c] / r2, S.col(c)});
      if (step_dt > 0.0)
        out.by_step.push_back({V_next[c] - V[c] + step_rate * (V[c] - v_star), S.col(c)});
    }
  }
  return out;
}

// Quasi-random (Halton) starts in `box`, kept only where admissible.
std::vector<Vec> RandomStarts(const ClosedLoop& loop, const Box& box, double rho,
                              const IpoptVerifierOptions& o) {
  const Problem& problem = loop.problem();
  const int n = problem.n();
  std::vector<Vec> random;
  for (int64_t k = 0;
       static_cast<int>(random.size()) < o.random_starts && k < 100 * o.random_starts + 100; ++k) {
    Vec s(n);
    HaltonPointInBox(box, k, s.data());
    if ((s - problem.s_star).norm() < o.exclusion_radius) continue;
    if (rho > 0.0) {
      Vec g(n);
      if (!(loop.VWithGradient(s.data(), g.data()) <= rho)) continue;
    }
    random.push_back(s);
  }
  return random;
}

// One solve's optimum into the summary: the worst V', the smallest V or the largest step
// change so far, and whether it violates V' < 0, V > V(s*) or the step's decrease.
void Record(LocalOptimum opt, internal::NlpObjective objective, double v_star,
            IpoptVerificationSummary& out) {
  using internal::NlpObjective;
  if (opt.feasible) {
    if (objective == NlpObjective::kMaxVdot) {
      opt.violates = !(opt.value < 0.0);
      if (opt.value > out.max_vdot) out.max_vdot = opt.value, out.argmax_vdot = opt.location;
    } else if (objective == NlpObjective::kMinV) {
      opt.violates = !(opt.value > v_star);
      if (opt.value < out.min_v) out.min_v = opt.value, out.argmin_v = opt.location;
    } else {
      opt.violates = !(opt.value < 0.0);
      if (opt.value > out.max_step_change)
        out.max_step_change = opt.value, out.argmax_step_change = opt.location;
    }
  }
  if (objective == internal::NlpObjective::kMaxStepChange)
    out.step_violation_found |= opt.violates;
  else
    out.violation_found |= opt.violates;
  out.optima.push_back(std::move(opt));
}

const char* ObjectiveName(internal::NlpObjective objective) {
  switch (objective) {
    case internal::NlpObjective::kMaxVdot:
      return "max_vdot";
    case internal::NlpObjective::kMinV:
      return "min_v";
    case internal::NlpObjective::kMaxStepChange:
      return "max_step_change";
    case internal::NlpObjective::kLowestViolation:
      return "lowest_violation";
  }
  return "";
}

// Ipopt set up for the local solves: quiet (unless asked), limited-memory Hessian, the options'
// tolerance and iterations.
Ipopt::SmartPtr<Ipopt::IpoptApplication> MakeApplication(const IpoptVerifierOptions& options) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", options.print ? 5 : 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Options()->SetNumericValue("tol", options.tolerance);
  app->Options()->SetIntegerValue("max_iter", options.max_iterations);
  if (app->Initialize() != Ipopt::Solve_Succeeded)
    throw std::runtime_error("ipopt verifier: Ipopt failed to initialise");
  return app;
}

}  // namespace

IpoptVerificationSummary IpoptVerifier::Verify(const ClosedLoop& loop, double rho) const {
  using Clock = std::chrono::steady_clock;
  const auto start_time = Clock::now();
  const Problem& problem = loop.problem();
  const double v_star = loop.VAtEquilibrium();  // V > V(s*) is the positivity condition
  const Box& region = problem.domain;
  IpoptVerificationSummary out;
  out.rho = rho;

  const SeedPlan plan = PlanSeeds(loop, rho, options_);
  out.seed_points = plan.points;
  const Box& seed_box = plan.box;
  const Vec& reach = plan.reach;
  ScoredSeeds seeds =
      ScoreSeeds(loop, rho, plan, options_.exclusion_radius, options_.step_dt, options_.step_rate);
  std::vector<Seed>& by_vdot = seeds.by_vdot;
  std::vector<Seed>& by_rate = seeds.by_rate;
  std::vector<Seed>& by_v = seeds.by_v;
  auto top = [&](std::vector<Seed>& seeds, int count) {
    const size_t k = std::min<size_t>(count, seeds.size());
    std::partial_sort(seeds.begin(), seeds.begin() + k, seeds.end(),
                      [](const Seed& a, const Seed& b) { return a.score > b.score; });
    seeds.resize(k);
  };
  // Half the V' starts from the largest V' (the grid's worst points), half from the largest
  // decay rate V'/V (where V' is least negative for its level).
  top(by_vdot, (options_.grid_starts + 1) / 2);
  top(by_rate, options_.grid_starts / 2);
  by_vdot.insert(by_vdot.end(), by_rate.begin(), by_rate.end());
  top(by_v, options_.grid_starts);

  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = MakeApplication(options_);

  // One local solve from `start`, within `half_width` of it, in {V <= level} (level 0: all of
  // Omega).
  auto solve = [&](internal::NlpObjective objective, const Vec& start, const Vec& half_width,
                   double level) {
    Vec lo = region.lo, hi = region.hi;
    if (options_.local_boxes) {
      lo = lo.cwiseMax(start - half_width);
      hi = hi.cwiseMin(start + half_width);
    }
    const auto t0 = Clock::now();
    auto* raw =
        new internal::ClosedLoopNlp(loop, objective, lo, hi, start, options_.exclusion_radius,
                                    level, {options_.step_dt, options_.step_rate});
    Ipopt::SmartPtr<Ipopt::TNLP> nlp = raw;
    const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(nlp);
    LocalOptimum opt;
    opt.objective = ObjectiveName(objective);
    opt.start = start;
    opt.location = raw->solution();
    opt.value = raw->value();
    opt.status = StatusName(status);
    opt.iterations = IsValid(app->Statistics()) ? app->Statistics()->IterationCount() : 0;
    opt.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    opt.feasible = raw->feasible() && std::isfinite(opt.value);
    const bool ok_status = status == Ipopt::Solve_Succeeded ||
                           status == Ipopt::Solved_To_Acceptable_Level ||
                           status == Ipopt::Maximum_Iterations_Exceeded ||
                           status == Ipopt::Search_Direction_Becomes_Too_Small;
    out.failed_solves += !(ok_status && opt.feasible);
    out.evaluations += raw->evaluations();
    ++out.solves;
    Record(std::move(opt), objective, v_star, out);
  };

  const std::vector<Vec> random = RandomStarts(loop, seed_box, rho, options_);
  for (const Seed& seed : by_vdot) solve(internal::NlpObjective::kMaxVdot, seed.s, reach, rho);
  for (const Vec& s : random) solve(internal::NlpObjective::kMaxVdot, s, reach, rho);
  for (const Seed& seed : by_v) solve(internal::NlpObjective::kMinV, seed.s, reach, rho);
  for (const Vec& s : random) solve(internal::NlpObjective::kMinV, s, reach, rho);
  if (options_.step_dt > 0.0) {
    // The discrete-time criterion is asked of the whole domain (LSNNC's MIP checks the box), so
    // its search is not restricted to {V <= rho}: seeds, starts and solves over all of Omega.
    const SeedPlan whole = rho > 0.0 ? PlanSeeds(loop, 0.0, options_) : plan;
    ScoredSeeds all = rho > 0.0 ? ScoreSeeds(loop, 0.0, whole, options_.exclusion_radius,
                                             options_.step_dt, options_.step_rate)
                                : std::move(seeds);
    top(all.by_step, options_.grid_starts);
    for (const Seed& seed : all.by_step)
      solve(internal::NlpObjective::kMaxStepChange, seed.s, whole.reach, 0.0);
    for (const Vec& s : RandomStarts(loop, whole.box, 0.0, options_))
      solve(internal::NlpObjective::kMaxStepChange, s, whole.reach, 0.0);
  }

  out.seconds = std::chrono::duration<double>(Clock::now() - start_time).count();
  return out;
}

double LowestViolatingV(const ClosedLoop& loop, const Mat& violations,
                        const IpoptVerifierOptions& options) {
  options.Validate();
  const Problem& problem = loop.problem();
  const int n = problem.n();
  if (violations.rows() != n) throw InputError("LowestViolatingV: the states must have n rows");
  double lowest = std::numeric_limits<double>::infinity();
  if (violations.cols() == 0) return lowest;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = MakeApplication(options);
  Vec grad(n);
  for (long j = 0; j < violations.cols(); ++j) {
    const Vec start = violations.col(j);
    lowest = std::min(lowest, loop.VWithGradient(start.data(), grad.data()));
    auto* raw = new internal::ClosedLoopNlp(loop, internal::NlpObjective::kLowestViolation,
                                            problem.domain.lo, problem.domain.hi, start,
                                            options.exclusion_radius, 0.0);
    Ipopt::SmartPtr<Ipopt::TNLP> nlp = raw;
    app->OptimizeTNLP(nlp);
    // Whatever the status: a point where V' >= 0 holds exactly is a true violation.
    if (raw->feasible() && std::isfinite(raw->value())) lowest = std::min(lowest, raw->value());
  }
  return lowest;
}

std::string IpoptVerificationSummary::BriefReport() const {
  return StrCat(violation_found ? "VIOLATION found" : "no violation found", " by ", solves,
                " Ipopt solves (", failed_solves, " failed): max V' = ", max_vdot,
                ", min V = ", min_v,
                argmax_step_change.size() > 0
                    ? StrCat(", max Euler-step change = ", max_step_change,
                             step_violation_found ? " (the discrete-time criterion is VIOLATED)"
                                                  : " (no discrete-time violation found)")
                    : std::string(),
                ", ", evaluations, " evaluations, ", seconds, " s");
}

}  // namespace lyap
