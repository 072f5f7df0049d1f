#include "verify/report/certified_region.h"

#include <cmath>
#include <fstream>

#include "core/base/error.h"
#include "core/io/json_reader.h"
#include "core/io/model_io.h"
#include "core/io/text_file.h"

namespace lyap {

CertifiedRegion CertifiedRegionFromJson(const nlohmann::json& c) {
  CertifiedRegion r;
  try {
    r.verified = c.at("verified").get<bool>();
    const auto& rho = c.at("rho");
    r.rho = rho.is_number() ? rho.get<double>() : 0.0;
    if (!std::isfinite(r.rho) || r.rho < 0.0) r.rho = 0.0;
    const std::string verifier = c.value("verifier", std::string("unknown"));
    if (verifier == "grid") {
      r.description =
          StrCat("grid verifier, spacing ", c.at("spacing").get<double>(), ", ",
                 c.at("points_checked").get<int64_t>(), " points: not a proof between points");
    } else if (verifier == "sound") {
      r.description =
          StrCat("sound verifier (interval proof): ", c.value("verdict", std::string("?")));
    } else {
      r.description = StrCat(verifier, " verifier");
    }
    if (c.contains("counterexamples_sample"))
      for (const auto& point : c.at("counterexamples_sample")) {
        Vec v(point.size());
        for (size_t i = 0; i < point.size(); ++i) v[i] = point[i].get<double>();
        r.counterexamples.push_back(v);
      }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(StrCat("certificate: ", e.what()));
  }
  return r;
}

std::optional<nlohmann::json> LoadCertificate(const std::filesystem::path& explicit_path,
                                              const std::filesystem::path& model_path,
                                              const Model& model) {
  std::filesystem::path path = explicit_path;
  if (path.empty()) {
    path = model_path.parent_path() / "certificate.json";
    if (!std::filesystem::exists(path)) return std::nullopt;
  }
  const nlohmann::json c =
      ParseJson(ReadTextFile(path, kMaxCertificateFileBytes, "certificate"), path.string());
  // Bound to its model by the model's hash: a certificate of other weights, domain or
  // controller must not lend its level to this model.
  const std::string hash = ModelHash(model);
  if (!c.is_object() || !c.contains("model_hash") || !c["model_hash"].is_string())
    throw InputError("the certificate '" + path.string() +
                     "' records no model hash, so it cannot be matched to the model (written "
                     "by an older lyap?); certify the model again: lyap verify MODEL --out FILE");
  if (c["model_hash"].get<std::string>() != hash)
    throw InputError("the certificate '" + path.string() +
                     "' is about another model (its model_hash is " +
                     c["model_hash"].get<std::string>() + ", this model's is " + hash +
                     "); pass the model's own certificate, or certify it again: lyap verify "
                     "MODEL --out FILE");
  return c;
}

}  // namespace lyap
