#pragma once
// What a certificate file established, read back: the certified level and how it was checked,
// for the figures, simulation starts and the sound verifier's wanted level. Any verifier's
// certificate.json (docs/model-format.md) or sound_certificate.json.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/base/types.h"
#include "core/model/model.h"

namespace lyap {

struct CertifiedRegion {
  bool verified = false;
  double rho = 0.0;         // the certified level, 0 when none
  std::string description;  // "grid verifier, spacing 0.003, ... (not a proof between points)"
  std::vector<Vec> counterexamples;
};

// From a certificate's JSON. Throws InputError on a malformed certificate.
CertifiedRegion CertifiedRegionFromJson(const nlohmann::json& certificate);

// The certificate at `explicit_path`, else certificate.json beside `model_path` (none there:
// nullopt). Throws InputError when it cannot be read or parsed, or is about another system or
// other parameters than `model`.
std::optional<nlohmann::json> LoadCertificate(const std::filesystem::path& explicit_path,
                                              const std::filesystem::path& model_path,
                                              const Model& model);

}  // namespace lyap
