#pragma once
// certificate.json: what was checked, how, and what it established (docs/model-format.md
// lists the fields). Non-finite numbers are written as the strings "inf", "-inf", "nan".
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/model.h"
#include "train/trainer.h"
#include "verify/grid_verifier.h"

namespace lyap {

struct CertificateContext {
  GridVerifierOptions verifier_options;
  std::optional<uint64_t> seed;
  nlohmann::json settings = nlohmann::json::object();
  double train_seconds = 0.0;
  const TrainResult* training = nullptr;  // when the certificate comes from `lyap train`
};

nlohmann::json CertificateJson(const Model& model, const GridVerificationSummary& summary,
                               const CertificateContext& context);
// A few lines for the terminal.
std::string CertificateText(const Model& model, const GridVerificationSummary& summary,
                            double train_seconds);
// JSON number, or a string for inf/nan (nlohmann writes those as null).
nlohmann::json JsonNumber(double x);

}  // namespace lyap
