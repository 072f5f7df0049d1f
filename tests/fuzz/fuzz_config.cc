// The TOML run configuration of `lyap train --config` (ParseRunConfig).
#include <cstddef>
#include <cstdint>
#include <string>

#include "cli/config_file.h"
#include "core/base/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)lyap::ParseRunConfig(std::string(reinterpret_cast<const char*>(data), size), "fuzz.toml");
  } catch (const lyap::InputError&) {
  }
  return 0;
}
