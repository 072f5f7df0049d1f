#include "core/base/version.h"

// Written at build time (core/CMakeLists.txt), so a new revision recompiles one file.
#include "lyap_git_revision.h"
namespace lyap {

const char* LyapVersion() { return LYAP_VERSION; }
const char* LyapGitRevision() { return LYAP_GIT_REVISION; }

}  // namespace lyap
