#pragma once
// certificate.json: what was checked, how, and what it established (docs/model-format.md
// lists the fields). Non-finite numbers are written as the strings "inf", "-inf", "nan".
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/model/model.h"
#include "verify/grid/grid_verifier.h"
#include "verify/search/ipopt_verifier.h"

namespace lyap {

struct CertificateContext {
  std::string method = "ours";  // train/methods/methods.h; "unknown" for a model verified alone
  GridVerifierOptions verifier_options;
  std::optional<uint64_t> seed;
  nlohmann::json settings = nlohmann::json::object();
  double train_seconds = 0.0;
  // The training summary when the certificate comes from training (TrainingSummaryJson in
  // train/train_and_certify.h); null otherwise.
  nlohmann::json training;
};

nlohmann::json CertificateJson(const Model& model, const GridVerificationSummary& summary,
                               const CertificateContext& context);
// A few lines for the terminal. `label` heads the verdict line ("certificate: ROA VERIFIED
// ..."): another name where the grid's verdict is not the last word (verify --verifier both).
std::string CertificateText(const Model& model, const GridVerificationSummary& summary,
                            double train_seconds, const std::string& label = "certificate");
// The solver verifier's section: options, best values, every local optimum.
nlohmann::json IpoptSectionJson(const IpoptVerificationSummary& s, const IpoptVerifierOptions& o);
// Grid vs solver on the same CLF: solver violations with no grid counterexample within one
// grid cell (the grid missed them), grid counterexamples with no solver violation within one
// cell, and solver violations inside the grid's ROA (which refute it).
struct VerifierComparison {
  std::vector<Vec> missed_by_grid;
  int64_t missed_by_solver =
      0;  // grid counterexamples (of those returned) far from every solver violation
  std::vector<Vec> inside_roa;
};
VerifierComparison CompareVerifiers(const Model& model, const GridVerificationSummary& grid,
                                    const IpoptVerificationSummary& solver);
nlohmann::json ComparisonJson(const VerifierComparison& c, const GridVerificationSummary& grid,
                              const IpoptVerificationSummary& solver);

// JSON number, or a string for inf/nan (nlohmann writes those as null).
nlohmann::json JsonNumber(double x);

}  // namespace lyap
