#pragma once
// model.json (docs/model-format.md): the problem, the CLF and the controller, in a form a
// CLF trained elsewhere can be written in. Reading validates everything and throws
// InputError naming the file, the field and the rule it broke.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "core/io/json_reader.h"  // ToJson of vectors and matrices
#include "core/model/model.h"
#include "core/systems/system_registry.h"

namespace lyap {

inline constexpr int kModelFormatVersion = 1;

nlohmann::json ModelToJson(const Model& model);
Model ModelFromJson(const nlohmann::json& j, const SystemRegistry& registry);
// `source` names the file in error messages.
Model ParseModel(const std::string& text, const SystemRegistry& registry,
                 const std::string& source);
Model LoadModel(const std::filesystem::path& path, const SystemRegistry& registry);
void SaveModel(const Model& model, const std::filesystem::path& path);  // atomic

// FNV-1a (64 bit) of the model's canonical JSON (weights, system, parameters, controller), 16
// hex digits: what every certificate and box list records to say which model it is about.
// An identity check, not a cryptographic signature.
std::string ModelHash(const Model& model);
inline constexpr const char* kModelHashMethod =
    "FNV-1a 64 of the model's canonical JSON (weights, system, controller)";

}  // namespace lyap
