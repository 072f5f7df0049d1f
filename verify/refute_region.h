#pragma once
// Independent attempts to refute a sampled certificate {V <= rho} (docs/verification.md), for
// dimensions where no grid is dense: the Ipopt multistart maximising V' and minimising V inside
// the set, and closed-loop simulations from uniform starts inside it (a start that does not
// converge, or along which V rises, contradicts the certificate). Finding nothing is evidence,
// not a proof; what is found is a true counterexample (a state, with its V' or trajectory).
// Beside them, simulations from uniform starts in Omega measure the coverage: how much of Omega
// the loop stabilises, inside and outside the set.
#include <string>

#include <nlohmann/json.hpp>

#include "core/model/model.h"
#include "verify/report/simulation_files.h"
#include "verify/search/ipopt_verifier.h"
#include "verify/simulate/simulator.h"

namespace lyap {

struct RefuteRegionOptions {
  // Its starts come from uniform points around {V <= rho}: 128 + 128 per search, four times
  // the grid verifier's, since no grid backs this search. On hcw's volume-weighted model
  // (docs/systems.md) 64 per search found nothing and 256 a true violation, V' = +0.0036
  // (31 s against 8 s).
  IpoptVerifierOptions solver = [] {
    IpoptVerifierOptions o;
    o.grid_starts = 128;
    o.random_starts = 128;
    return o;
  }();
  int simulations = 100;  // starts uniform in {V <= rho}; 0 = no simulation
  // Starts uniform in Omega (0 = none): the coverage, the share of Omega from which the closed
  // loop converges, inside and outside the set, beside the set's volume. A start inside the set
  // that contradicts it refutes it like the simulations above; the rest is no verdict: starts
  // outside may leave Omega or converge, and the set claims nothing about them.
  int coverage_starts = 100;
  int64_t max_draws = 10'000'000;  // draws to find them (SampleSublevelSet)
  // Each trajectory gets 2 s of computing and 20000 solver steps per output sample at most
  // (an unfinished one leaves the refutation incomplete, so the certificate unverified), and
  // 3000 s of simulated time: a certificate claims convergence, not a rate, and a loop that
  // decays slowly is no counterexample (hcw's default at about 0.15/s takes 40-90 s to reach
  // |s - s*| < 1e-3; with n = 0.002 and the textbook coupling a trained loop took 320-400 s).
  // Trajectories stop when they converge, so fast loops pay nothing for it, and only a
  // trajectory's ends are kept (SimulatorOptions::keep_samples).
  SimulatorOptions simulator = [] {
    SimulatorOptions o;
    o.max_wall_seconds = 2.0;
    o.max_steps = 20000;
    o.time_limit = 3000.0;
    o.keep_samples = false;
    return o;
  }();
  uint64_t seed = 1;
};

struct RegionRefutation {
  double rho = 0.0;
  IpoptVerificationSummary solver;
  SimulationReport simulation;
  // From coverage_starts uniform starts in Omega (total 0: none ran); against the same rho.
  SimulationReport coverage;
  // The states that refute the certificate: solver optima that violate (inside the set) and
  // the starts of contradicting trajectories (columns; none: not refuted).
  Mat points;
  Vec points_V;  // V at each of them
  // Why the simulations could not run (no `simulations` starts found in max_draws draws: the
  // set is too thin to sample) or finish, empty when they all did.
  std::string incomplete;
  bool refuted() const { return points.cols() > 0; }
  // Nothing refuted it and every attempt ran: the model may be accepted.
  bool survived() const { return !refuted() && incomplete.empty(); }
  // The claim stands: it survived, or nothing refuted it and the sound verifier proved the
  // level, which establishes the convergence that simulations cut off by their limits could
  // not show.
  bool stands(bool level_proven) const { return survived() || (level_proven && !refuted()); }
  std::string BriefReport() const;  // one line per check
};

// InputError if rho is not positive (there is no set to refute).
RegionRefutation RefuteRegion(const Model& model, double rho, const RefuteRegionOptions& options);

// The certificate's "refutation" section: the solver's search, the simulations' summary and
// the refuting states, with a statement of what they show.
nlohmann::json RefutationJson(const RegionRefutation& r, const RefuteRegionOptions& options);

// Adds that section to `certificate`, withdraws its claim ("verified", "domain_verified")
// unless it stands (RegionRefutation::stands, `level_proven` as there), and returns the
// terminal lines: each check, then the verdict.
std::string RecordRefutation(const RegionRefutation& r, const RefuteRegionOptions& options,
                             nlohmann::json& certificate, bool level_proven = false);

}  // namespace lyap
