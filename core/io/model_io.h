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

}  // namespace lyap
