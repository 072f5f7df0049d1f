#pragma once
// The TOML run configuration of `lyap train --config FILE` (docs/cli.md):
//   [system]  name, parameters = { m = 1.2 }, domain = { lo = [...], hi = [...] },
//             input_bounds = { lo = [...], hi = [...] }
//   [train]   any option of TrainerOptionTable(), e.g. seed = 11, hidden = [32, 32]
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/math/box.h"
#include "core/systems/system.h"

namespace lyap {

struct RunConfig {
  std::optional<std::string> system;
  ParameterValues parameters;
  std::optional<Box> domain;
  std::optional<Box> input_bounds;
  // [train] entries as (name, value-as-text), in file order, for SetTrainerOption.
  std::vector<std::pair<std::string, std::string>> train;
};

// Throws InputError with the file, line and column of a syntax error, or the key of a
// value of the wrong type, or an unknown table or key.
RunConfig LoadRunConfig(const std::filesystem::path& path);
// The same from the text of a config file named `name` in messages.
RunConfig ParseRunConfig(const std::string& text, const std::string& name);

}  // namespace lyap
