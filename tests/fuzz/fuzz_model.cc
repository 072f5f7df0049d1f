// model.json as `lyap verify` reads it (ParseModel: strict JSON, every field checked).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/base/error.h"
#include "core/io/model_io.h"
#include "core/systems/system_registry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const lyap::SystemRegistry registry = lyap::SystemRegistry::WithBuiltins();
  try {
    const lyap::Model model = lyap::ParseModel(
        std::string(reinterpret_cast<const char*>(data), size), registry, "fuzz.json");
    // An accepted model must evaluate at s* without throwing.
    (void)model.closed_loop().VAtEquilibrium();
  } catch (const lyap::InputError&) {
  }
  return 0;
}
