#pragma once
// A saved model verified as `lyap verify` does it, as a library function: the dense grid, the
// Ipopt multistart (with NLopt's boundary minimum and, alone, the level-set bisection), or
// both side by side with a comparison that refutes the grid's ROA when the solver finds a
// violation inside it. The result is certificate.json (verify/report/certificate_json.h) and
// the lines `lyap verify` prints. The sound verifier is verify/sound/sound_certificate.h.
#include <string>

#include <nlohmann/json.hpp>

#include "core/model/model.h"
#include "verify/grid/grid_verifier.h"
#include "verify/refute_region.h"
#include "verify/search/ipopt_verifier.h"

namespace lyap {

enum class GridOrSolver { kGrid, kIpopt, kBoth };
// "grid", "ipopt", "both"; InputError for any other name.
GridOrSolver ParseGridOrSolver(const std::string& name);
const char* GridOrSolverName(GridOrSolver verifier);

struct VerifyModelOptions {
  // kGrid with grid.spacing = 0 is the sampled check (n > 2), always followed by the
  // attempts to refute its set (RefuteRegion: the solver inside {V <= rho} and simulations).
  GridOrSolver verifier = GridOrSolver::kGrid;
  GridVerifierOptions grid;    // spacing, threads, random points, overlooked radius
  RefuteRegionOptions refute;  // after the sampled check
  IpoptVerifierOptions ipopt;  // starts, printing
  // Recorded in the certificate's "settings" (e.g. the model file), with "verifier" added.
  nlohmann::json settings = nlohmann::json::object();
};

struct ModelVerification {
  bool verified = false;  // the certificate's claim holds for every verifier that ran
  nlohmann::json certificate;
  std::string report;  // the terminal lines
};

ModelVerification VerifyModel(const Model& model, const VerifyModelOptions& options);

}  // namespace lyap
