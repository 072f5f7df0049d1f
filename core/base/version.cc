#include "core/base/version.h"

// Defined for this file only (core/CMakeLists.txt), so a new revision recompiles one file.
namespace lyap {

const char* LyapVersion() { return LYAP_VERSION; }
const char* LyapGitRevision() { return LYAP_GIT_REVISION; }

}  // namespace lyap
