// A sound proof's box list as `lyap verify --replay` reads it (ParseProofBoxes).
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "core/base/error.h"
#include "verify/report/sound_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  lyap::ProofBoxesHeader header;
  try {
    (void)lyap::ParseProofBoxes(in, "fuzz.boxes", static_cast<int64_t>(size), header);
  } catch (const lyap::InputError&) {
  }
  return 0;
}
