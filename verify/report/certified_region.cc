#include "verify/report/certified_region.h"

#include <cmath>
#include <fstream>

#include "core/base/error.h"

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
  std::ifstream f(path);
  if (!f) throw InputError("cannot read the certificate '" + path.string() + "'");
  nlohmann::json c;
  try {
    c = nlohmann::json::parse(f);
    const auto& system = c.at("system");
    if (system.at("name").get<std::string>() != model.problem.system->name() ||
        system.at("parameters") != nlohmann::json(model.problem.system->parameters()))
      throw InputError("the certificate '" + path.string() +
                       "' is about another system or other parameters than the model");
  } catch (const nlohmann::json::exception& e) {
    throw InputError("certificate '" + path.string() + "': " + e.what());
  }
  return c;
}

}  // namespace lyap
